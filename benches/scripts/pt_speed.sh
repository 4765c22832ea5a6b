#!/usr/bin/env bash
# The path tracer alone, rendered: samples per second and rays per second on
# fog-room and fog-spot, `--paths all` and `medium`, 256x256,
# --max-bounces 8, on 1 and 2 threads, TIME seconds each (default 20).
#
#   benches/scripts/pt_speed.sh [OUT_DIR]
#   TIME=60 THREADS="1 2 4" PSURF_BIN=target/release/psurf benches/scripts/pt_speed.sh
#
# Prints one line per render: scene, paths, threads, spp, seconds, spp/s,
# M rays/s. EXTRA passes more flags to every render (e.g. EXTRA="--roulette off").
set -euo pipefail
cd "$(dirname "$0")/../.."
out=${1:-$(mktemp -d)}
mkdir -p "$out"
time=${TIME:-20}
threads=${THREADS:-"1 2"}
psurf=${PSURF_BIN:-target/release/psurf}
[ -x "$psurf" ] || cargo build --release -p psurf
printf '%-9s %-7s %7s %7s %8s %8s %10s\n' scene paths threads spp seconds spp/s "M rays/s"
for scene in fog-room fog-spot; do
  for paths in all medium; do
    for t in $threads; do
      log="$out/$scene-$paths-$t.log"
      # shellcheck disable=SC2086
      "$psurf" render "builtin:$scene" --estimator pt --paths "$paths" --max-bounces 8 \
        --threads "$t" --time "$time" --out "$out/$scene-$paths-$t.exr" --no-png ${EXTRA:-} >"$log" 2>&1
      spp=$(awk '/^samples:/ {print $2}' "$log")
      secs=$(awk '/^time:/ {print $2}' "$log")
      mrays=$(awk '/^rays:/ {gsub(/\(/, "", $3); print $3}' "$log")
      printf '%-9s %-7s %7s %7s %8s %8.1f %10s\n' "$scene" "$paths" "$t" "$spp" "$secs" \
        "$(awk -v a="$spp" -v b="$secs" 'BEGIN {print a / b}')" "$mrays"
    done
  done
done
