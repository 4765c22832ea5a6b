#!/usr/bin/env bash
# Large meshes: load, BVH build and tracing speed on fog-room (19 quads),
# builtin:fog-furnished (201k triangles; also read back from the OBJ files
# `psurf convert` writes) and a 1M-triangle binary PLY in fog-room (as a
# Mitsuba XML scene), for the path tracer and for a photon render.
#
#   benches/scripts/large_mesh.sh [OUT_DIR]
#
# Prints, per scene: the command's wall time and peak memory, psurf's
# scene set-up (BVH build) time, samples and rays per second.
# Environment: THREADS (2), SPP (4), PSURF_BIN.
set -euo pipefail
cd "$(dirname "$0")/../.."
out=${1:-target/large-mesh}
threads=${THREADS:-2}
spp=${SPP:-4}
mkdir -p "$out"
[ -n "${PSURF_BIN:-}" ] || cargo build --release -q -p psurf
psurf=${PSURF_BIN:-$PWD/target/release/psurf}
"$psurf" convert builtin:fog-furnished --out "$out/furnished.json" >/dev/null
"$psurf" convert builtin:fog-room --out "$out/room.xml" >/dev/null
# A bumpy sphere of 2 x 707 x 707 = 999,698 triangles (less the poles'), binary PLY.
python3 - "$out" <<'PY'
import math, struct, sys
out = sys.argv[1]
n = 707
verts = []
for i in range(n + 1):
    th = math.pi * i / n
    for j in range(n + 1):
        ph = 2 * math.pi * j / n
        r = 0.3 * (1 + 0.05 * math.sin(11 * th) * math.cos(9 * ph))
        verts.append((0.45 + r * math.sin(th) * math.cos(ph), 0.9 + r * math.cos(th), -0.4 + r * math.sin(th) * math.sin(ph)))
faces = []
for i in range(n):
    for j in range(n):
        a, b, c, d = i * (n + 1) + j, (i + 1) * (n + 1) + j, (i + 1) * (n + 1) + j + 1, i * (n + 1) + j + 1
        faces.append((a, b, c)); faces.append((a, c, d))
with open(f"{out}/mesh1m.ply", "wb") as f:
    f.write(f"ply\nformat binary_little_endian 1.0\nelement vertex {len(verts)}\nproperty float x\nproperty float y\nproperty float z\nelement face {len(faces)}\nproperty list uchar int vertex_indices\nend_header\n".encode())
    f.write(b"".join(struct.pack("<3f", *v) for v in verts))
    f.write(b"".join(struct.pack("<B3i", 3, *t) for t in faces))
xml = open(f"{out}/room.xml").read()
shape = '    <shape type="ply"><string name="filename" value="mesh1m.ply"/></shape>\n</scene>'
open(f"{out}/scene1m.xml", "w").write(xml.replace("</scene>", shape))
PY
run() {
  local label=$1
  shift
  local log="$out/log.txt"
  /usr/bin/time -f "%e %M" -o "$out/time.txt" "$psurf" render "$@" --paths all --max-bounces 8 --threads "$threads" \
    --passes 1 --no-png --out "$out/image.exr" >"$log" 2>&1
  read -r wall mem <"$out/time.txt"
  local setup rays spp
  setup=$(sed -n 's/.*scene set-up \([0-9.]*\) s.*/\1/p' "$log")
  rays=$(sed -n 's/^rays: *[0-9]* (\([0-9.]*\) M rays\/s).*/\1/p' "$log")
  secs=$(sed -n 's/^time: *\([0-9.]*\) s.*/\1/p' "$log")
  printf '| %s | %s | %s | %s | %s | %s |\n' "$label" "$wall" "$((mem / 1024))" "$setup" "$secs" "$rays"
}
echo "| scene, estimator | command wall (s) | peak MiB | BVH set-up (s) | render time (s) | M rays/s |"
echo "|---|---|---|---|---|---|"
for s in builtin:fog-room builtin:fog-furnished "$out/furnished.json" "$out/scene1m.xml"; do
  run "$(basename "$s"), pt $spp spp" "$s" --estimator pt --spp "$spp"
done
for s in builtin:fog-room builtin:fog-furnished; do
  run "$(basename "$s"), 3-planes+spheres 2000 photons" "$s" --estimator 3-planes+spheres --photons 2000 --spp 1 --spp-pt 1
done
