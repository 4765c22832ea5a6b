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
# The reference's own error is measured with a second, independent pt render
# of half its time (relMSE(ref2, ref) = e_ref + 2 e_ref for errors ∝ 1/time),
# and each relMSE is reported as measured and with e_ref subtracted.
#
# Environment: RES (default 64), THREADS (2), PHOTONS (photon paths for the
# equal-count timing, 10000), PASS_PHOTONS (per pass in the equal-time runs,
# 2000), EQUAL_TIME (seconds per set, 5), REF_TIME (seconds of the reference,
# 240), MIN (3), MAX (6).
set -euo pipefail
cd "$(dirname "$0")/../.."
out=${1:-target/table1}
res=${RES:-64}
threads=${THREADS:-2}
photons=${PHOTONS:-10000}
pass_photons=${PASS_PHOTONS:-2000}
equal_time=${EQUAL_TIME:-5}
ref_time=${REF_TIME:-240}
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
  "$psurf" render "$out/scene.json" "${common[@]}" --estimator pt --time "$ref_time" --spp 64 --seed 99 \
    --out "$out/reference.exr" --report "$out/reference.csv" >"$out/reference.txt"
fi

if [ ! -f "$out/reference2.csv" ]; then
  echo "reference error: a second pt render for $((ref_time / 2)) s" >&2
  "$psurf" render "$out/scene.json" "${common[@]}" --estimator pt --time "$((ref_time / 2))" --spp 64 --seed 98 \
    --reference "$out/reference.exr" --out "$out/reference2.exr" --report "$out/reference2.csv" >"$out/reference2.txt"
fi
ref_err=$(tail -n1 "$out/reference2.csv" | cut -d, -f8 | awk '{printf "%.3e", $1 / 3}')
echo "reference relMSE (estimated): $ref_err" >&2

field() { # the value after "KEY" in a render's printed summary
  grep -m1 "^$1" "$2" | sed "s/^$1 *//"
}

printf '| set | time at %s photons (s) | relMSE at %s s | minus reference error %s | passes |\n|---|---|---|---|---|\n' \
  "$photons" "$equal_time" "$ref_err"
for est in pt "${sets[@]}"; do
  tag=$(echo "$est" | tr ':,+' '__p')
  if [ "$est" = pt ]; then
    t_eq="—"
    photon_args=()
  else
    photon_args=(--estimator "$est" --only --photons "$pass_photons")
    "$psurf" render "$out/scene.json" "${common[@]}" --estimator "$est" --only --photons "$photons" --passes 1 --spp 4 --seed 1 \
      --out "$out/$tag-eq.exr" >"$out/$tag-eq.txt"
    t_eq=$(field "time:" "$out/$tag-eq.txt" | awk '{print $1}')
  fi
  "$psurf" render "$out/scene.json" "${common[@]}" "${photon_args[@]}" --time "$equal_time" --seed 2 \
    --reference "$out/reference.exr" --report "$out/$tag.csv" --out "$out/$tag.exr" >"$out/$tag.txt"
  last=$(tail -n1 "$out/$tag.csv")
  passes=$(echo "$last" | cut -d, -f1)
  relmse=$(echo "$last" | cut -d, -f8)
  net=$(awk -v a="$relmse" -v b="$ref_err" 'BEGIN {printf "%.3e", a - b}')
  printf '| %s | %s | %s | %s | %s |\n' "$est" "$t_eq" "$relmse" "$net" "$passes"
done
