#!/usr/bin/env bash
# Single scattering from quad lights with the quad-light estimators.
#  1. builtin:fog-room --paths single (the light is 0.25 mean free paths
#     across), 128x128: psurf compare at equal time of the path tracer, beams
#     and every quad-light estimator.
#  2. An open fog (sigma_t = 1, albedo 0.8) lit by a downward quad light of
#     width 5, 1 and 0.2 (mean free paths), equal power (400 pi), seen from
#     4 mfp away, 64x64: the same comparison, and at equal photon count the
#     MIS/average ratios the paper reports (three planes; rotations).
# Each reference is a path-traced render of 30x the time per estimator; its
# own expected relMSE is in reference.log (subtract it from the tables'
# relMSE for the estimators' own error).
# Usage: docs/experiments/light-planes.sh OUT_DIR [SECONDS] [THREADS]
set -euo pipefail
out=${1:?output directory}
secs=${2:-6}
threads=${3:-1}
psurf=${PSURF:-target/release/psurf}
mkdir -p "$out"
ests=pt,beams,ut-planes,vt-planes,uv-planes,ut-planes+vt-planes+uv-planes,ua-planes,ua-planes-cmis,ua-planes-smis,ua-planes-cmis+uv-planes,light-spheres,light-cones,ut-planes+vt-planes+uv-planes+light-spheres+light-cones

run() { # dir scene
  local dir=$1 scene=$2
  "$psurf" reference "$scene" --paths single --time $((secs * 30)) --threads "$threads" \
      --out "$dir/reference.exr" --png "$dir/reference.png" > "$dir/reference.log" 2>&1
  "$psurf" compare "$scene" --paths single --estimators "$ests" --time "$secs" \
      --threads "$threads" --reference "$dir/reference.exr" --out-dir "$dir/time" > "$dir/time.log" 2>&1
  for combine in mis avg; do
    "$psurf" compare "$scene" --paths single --equal photons --passes 64 --photons 1000 \
        --estimators ut-planes+vt-planes+uv-planes,ua-planes-cmis+uv-planes --combine "$combine" \
        --threads "$threads" --reference "$dir/reference.exr" --out-dir "$dir/photons-$combine" > "$dir/photons-$combine.log" 2>&1
  done
  "$psurf" compare "$scene" --paths single --equal photons --passes 64 --photons 1000 \
      --estimators ua-planes,ua-planes-cmis,ua-planes-smis \
      --threads "$threads" --reference "$dir/reference.exr" --out-dir "$dir/photons-rot" > "$dir/photons-rot.log" 2>&1
}

for w in 5 1 0.2; do
  dir="$out/width-$w"
  mkdir -p "$dir"
  h=$(python3 -c "print($w / 2)")
  le=$(python3 -c "print(400 / ($w * $w))")
  cat > "$dir/scene.json" <<JSON
{
  "version": 1,
  "camera": {"position": [0, -1, 4], "look_at": [0, -1, 0], "up": [0, 1, 0], "fov_deg": 60, "resolution": [64, 64]},
  "medium": {"sigma_s": 0.8, "sigma_a": 0.2, "phase": {"type": "isotropic"}},
  "lights": [{"type": "quad", "corner": [-$h, 0, -$h], "edge_u": [$w, 0, 0], "edge_v": [0, 0, $w], "radiance": $le}]
}
JSON
  run "$dir" "$dir/scene.json"
done

mkdir -p "$out/fog-room"
sed -e 's/"resolution": \[256, 256\]/"resolution": [128, 128]/' cli/scenes/fog-room.json > "$out/fog-room/scene.json"
run "$out/fog-room" "$out/fog-room/scene.json"
