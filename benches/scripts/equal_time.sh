#!/usr/bin/env bash
# Equal-time benchmark: the path tracer, `auto` and the best fixed set of a
# measured pilot, each under the same --time budget, on fog-room and
# fog-spot (256x256, --max-bounces 8) for --paths single, medium and all.
#
#   benches/scripts/equal_time.sh [OUT_DIR]
#
# References: two independent pt renders per case of REF_FACTOR x TIME
# seconds each, cached in CACHE (outside git) and merged; their difference
# gives their own relMSE (relMSE(A, B) / 4 for the merged mean of two of
# equal time), which the table subtracts ("net").
#
# The best fixed set is the non-pt candidate with the lowest relMSE x seconds
# in `psurf estimators --measure` (a pilot of TIME / 20 seconds); it is then
# rendered like the others, with its split chosen by its own pilot.
#
# REF_ESTIMATOR (default pt) renders the references with another unbiased
# estimator: on fog-spot the path tracer's own error (a spot light in view:
# next-event estimation at vertices near it) is larger than what the
# photon estimators reach, so its references there are rendered with
# light-spheres+light-cones (single) or light-spheres+light-cones+3-planes
# (medium); the reference's name records which.
#
# Environment: TIME (seconds per render, 60), REF_FACTOR (8), THREADS (2),
# SCENES ("fog-room fog-spot"), CLASSES ("single medium all"), SEEDS ("0";
# several give one row each), CACHE (~/.cache/psurf-bench), REFS_ONLY (1:
# render the missing references and stop).
set -euo pipefail
cd "$(dirname "$0")/../.."
out=${1:-target/equal-time}
time=${TIME:-60}
factor=${REF_FACTOR:-8}
threads=${THREADS:-2}
scenes=${SCENES:-fog-room fog-spot}
classes=${CLASSES:-single medium all}
seeds=${SEEDS:-0}
cache=${CACHE:-$HOME/.cache/psurf-bench}
[ -n "${PSURF_BIN:-}" ] || cargo build --release -q -p psurf
psurf=${PSURF_BIN:-$PWD/target/release/psurf}
mkdir -p "$out" "$cache"
# Measured picks are cached with the results, not in the user's cache.
export PSURF_CACHE_DIR="$out/cache"
common=(--max-bounces 8 --threads "$threads" --no-png)
ref_time=$((time * factor))
table="$out/table.md"
{
  echo "TIME=$time s per render, references 2 x $ref_time s, $threads threads, $(date -u +%F)"
  echo
  echo "| scene | paths | estimator | seed | wall (s) | relMSE | net relMSE | net vs pt | top 0.1% share |"
  echo "|---|---|---|---|---|---|---|---|---|"
} >"$table"
field() { sed -n "s/.*$1 \([^ ]*\).*/\1/p" | head -1; }
for scene in $scenes; do
  for paths in $classes; do
    ref_est=${REF_ESTIMATOR:-pt}
    key="$scene-$paths-b8-$ref_time"
    [ "$ref_est" = pt ] || key="$key-$ref_est"
    for r in 1 2; do
      if [ ! -f "$cache/$key-ref$r.exr" ]; then
        echo "reference $key #$r ($ref_est, $ref_time s)" >&2
        "$psurf" render "builtin:$scene" --paths "$paths" "${common[@]}" --estimator "$ref_est" \
          --time "$ref_time" --seed $((1000 + r)) --out "$cache/$key-ref$r.exr" >/dev/null
      fi
    done
    [ "${REFS_ONLY:-0}" = 1 ] && continue
    [ -f "$cache/$key-ref.exr" ] ||
      "$psurf" merge "$cache/$key-ref.exr" "$cache/$key-ref1.exr" "$cache/$key-ref2.exr" >/dev/null
    own=$("$psurf" error "$cache/$key-ref1.exr" "$cache/$key-ref2.exr" | field relMSE)
    own=$(awk -v e="$own" 'BEGIN { printf "%.4e", e / 4 }')
    "$psurf" estimators "builtin:$scene" --paths "$paths" --max-bounces 8 --threads "$threads" \
      --measure --time "$(awk -v t="$time" 'BEGIN { print t / 20 }')" >"$out/$key-measure.txt"
    best=$(awk '/^candidate/ { on = 1; next } /^measured pick/ { on = 0 }
      on && NF >= 4 && $1 != "pt" && $3 ~ /e/ { print $3, $1 }' \
      "$out/$key-measure.txt" | sort -g | head -1 | cut -d' ' -f2)
    pt_net=""
    for seed in $seeds; do
      for est in pt auto ${best:+"$best"}; do
        log="$out/$key-$est-$seed.txt"
        t0=$(date +%s.%N)
        "$psurf" render "builtin:$scene" --paths "$paths" "${common[@]}" --estimator "$est" \
          --time "$time" --seed "$seed" --reference "$cache/$key-ref.exr" \
          --out "$out/$key-$est-$seed.exr" >"$log"
        wall=$(awk -v a="$t0" -v b="$(date +%s.%N)" 'BEGIN { printf "%.2f", b - a }')
        rel=$(sed -n 's/^error: *relMSE \([^,]*\),.*/\1/p' "$log")
        top=$(sed -n 's/.*top 0.1% of pixels \([^%]*\)%.*/\1/p' "$log")
        net=$(awk -v e="$rel" -v o="$own" 'BEGIN { printf "%.4e", e - o }')
        [ "$est" = pt ] && pt_net=$net
        ratio=$(awk -v n="$net" -v p="$pt_net" 'BEGIN { if (p > 0) printf "%.3f", n / p; else print "-" }')
        label=$est
        [ "$est" = auto ] && label="auto ($(sed -n 's/^estimator:  \([^ ]*\).*/\1/p' "$log"))"
        echo "| $scene | $paths | $label | $seed | $wall | $rel | $net | $ratio | $top% |" >>"$table"
        echo "$scene $paths $est seed $seed: relMSE $rel (net $net, ${ratio}x pt), $wall s" >&2
      done
    done
    echo "| $scene | $paths | (reference own relMSE $own) | | | | | | |" >>"$table"
  done
done
cat "$table"
