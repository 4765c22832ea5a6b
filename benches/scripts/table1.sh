#!/usr/bin/env bash
# The analogue of Table 1 of Deng et al. 2019 on fog-room: for each estimator
# set, render time at equal photon count, and relMSE at equal time against a
# long path-traced reference. All renders compute the same paths: all-medium
# paths of MIN..MAX scattering vertices (--paths medium --min-bounces MIN
# --max-bounces MAX), the lengths every set in the list covers
# (planes:1,3 and planes:2,3 start at 3).
#
#   benches/scripts/table1.sh [OUT_DIR]
#
# Environment: RES (default 64), THREADS (2), PHOTONS (10000), EQUAL_TIME
# (seconds per set, 20), REF_TIME (seconds of the reference, 300), MIN (3), MAX (6).
set -euo pipefail
cd "$(dirname "$0")/../.."
out=${1:-target/table1}
res=${RES:-64}
threads=${THREADS:-2}
photons=${PHOTONS:-10000}
equal_time=${EQUAL_TIME:-20}
ref_time=${REF_TIME:-300}
min=${MIN:-3}
max=${MAX:-6}
mkdir -p "$out"
cargo build --release -q -p psurf
psurf=target/release/psurf
sed "s/\"resolution\": \[256, 256\]/\"resolution\": [$res, $res]/" cli/scenes/fog-room.json >"$out/scene.json"
common=(--paths medium --min-bounces "$min" --max-bounces "$max" --threads "$threads" --no-png)
sets=(planes:1,2 planes:1,3 planes:2,3 3-planes cones cylinders spheres cones+spheres cones+cylinders 3-planes+cones+cylinders)

if [ ! -f "$out/reference.exr" ]; then
  echo "reference: pt for ${ref_time} s" >&2
  "$psurf" render "$out/scene.json" "${common[@]}" --time "$ref_time" --spp 64 --seed 99 \
    --out "$out/reference.exr" --report "$out/reference.csv" >"$out/reference.txt"
fi

field() { # the value after "KEY" in a render's printed summary
  grep -m1 "^$1" "$2" | sed "s/^$1 *//"
}

printf '| set | time at %s photons (s) | relMSE at %s s | passes at %s s |\n|---|---|---|---|\n' \
  "$photons" "$equal_time" "$equal_time"
for est in pt "${sets[@]}"; do
  tag=$(echo "$est" | tr ':,+' '__p')
  if [ "$est" = pt ]; then
    t_eq="—"
    photon_args=()
  else
    photon_args=(--estimator "$est" --only --photons "$photons")
    "$psurf" render "$out/scene.json" "${common[@]}" "${photon_args[@]}" --passes 1 --spp 4 --seed 1 \
      --out "$out/$tag-eq.exr" >"$out/$tag-eq.txt"
    t_eq=$(field "time:" "$out/$tag-eq.txt" | awk '{print $1}')
  fi
  "$psurf" render "$out/scene.json" "${common[@]}" "${photon_args[@]}" --time "$equal_time" --seed 2 \
    --reference "$out/reference.exr" --report "$out/$tag.csv" --out "$out/$tag.exr" >"$out/$tag.txt"
  last=$(tail -n1 "$out/$tag.csv")
  passes=$(echo "$last" | cut -d, -f1)
  relmse=$(echo "$last" | cut -d, -f8)
  printf '| %s | %s | %s | %s |\n' "$est" "$t_eq" "$relmse" "$passes"
done
