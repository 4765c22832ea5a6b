#!/usr/bin/env bash
# Single scattering from fog-room's quad light (0.5 wide) at three optical
# sizes of the light: 5, 1 and 0.2 mean free paths across (sigma_t = 10, 2,
# 0.4; albedo 0.8), 64x64 pixels. For each: psurf compare at equal time of
# the path tracer, beams and every quad-light estimator, and at equal photon
# count the MIS/average ratios the paper reports (3 planes; rotations).
# Usage: docs/experiments/light-planes.sh OUT_DIR [SECONDS] [THREADS]
set -euo pipefail
out=${1:?output directory}
secs=${2:-8}
threads=${3:-1}
psurf=${PSURF:-target/release/psurf}
mkdir -p "$out"
ests=pt,beams,ut-planes,vt-planes,uv-planes,ut-planes+vt-planes+uv-planes,ua-planes,ua-planes-cmis,ua-planes-smis,ua-planes-cmis+uv-planes,light-spheres,light-cones,ut-planes+vt-planes+uv-planes+light-spheres+light-cones
for k in 5 1 0.2; do
  st=$(python3 -c "print(2*$k)")
  ss=$(python3 -c "print(0.8*2*$k)")
  sa=$(python3 -c "print(0.2*2*$k)")
  dir="$out/mfp-$k"
  mkdir -p "$dir"
  sed -e 's/"resolution": \[256, 256\]/"resolution": [64, 64]/' \
      -e "s/\"sigma_s\": 0.4/\"sigma_s\": $ss/" -e "s/\"sigma_a\": 0.1/\"sigma_a\": $sa/" \
      cli/scenes/fog-room.json > "$dir/scene.json"
  "$psurf" reference "$dir/scene.json" --paths single --time $((secs * 8)) --threads "$threads" \
      --out "$dir/reference.exr" --png "$dir/reference.png" > "$dir/reference.log" 2>&1
  "$psurf" compare "$dir/scene.json" --paths single --estimators "$ests" --time "$secs" \
      --threads "$threads" --reference "$dir/reference.exr" --out-dir "$dir/time" > "$dir/time.log" 2>&1
  for combine in mis avg; do
    "$psurf" compare "$dir/scene.json" --paths single --equal photons --passes 32 --photons 2000 \
        --estimators ut-planes+vt-planes+uv-planes,ua-planes-cmis+uv-planes --combine "$combine" \
        --threads "$threads" --reference "$dir/reference.exr" --out-dir "$dir/photons-$combine" > "$dir/photons-$combine.log" 2>&1
  done
  "$psurf" compare "$dir/scene.json" --paths single --equal photons --passes 32 --photons 2000 \
      --estimators ua-planes,ua-planes-cmis,ua-planes-smis \
      --threads "$threads" --reference "$dir/reference.exr" --out-dir "$dir/photons-rot" > "$dir/photons-rot.log" 2>&1
done
