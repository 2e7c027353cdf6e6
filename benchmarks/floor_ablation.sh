#!/usr/bin/env bash
# Which noise sets the correction's floor: 400 `test` profiles (seed 77) per noise variant, one
# source changed at a time, the correction started from the truth (benchmarks/correction_floor.py)
# and the shipped network + correction (weldgroove evaluate --method cnn). docs/extractor.md.
# Usage: bash benchmarks/floor_ablation.sh [OUT_DIR]   (default results/ablation; about 5 minutes)
set -euo pipefail
export COLUMNS=200  # one line per summary from weldgroove evaluate
out=${1:-results/ablation}
mkdir -p "$out"
variants=(  # name, then the reflection overrides merged over the `test` distribution
  "default={}"
  "no-speckle={speckle_scale: 0.0}"
  "half-speckle={speckle_scale: 1.0}"
  "no-ghosts={ghosts: false, bounces: false}"
  "no-quantise={quantise: false}"
  "no-glint-bias={glint_bias_max: 0.0}"
  "no-dropouts={dropout_rate: 0.0, dropout_run_rate: 0.0, spike_rate: 0.0}"
  "clean={ghosts: false, bounces: false, speckle_scale: 0.0, dropout_rate: 0.0, dropout_run_rate: 0.0, spike_rate: 0.0, exposure_jitter: 0.0}"
)
for v in "${variants[@]}"; do
  name=${v%%=*}
  echo "reflection: ${v#*=}" > "$out/$name.yaml"
  weldgroove simulate --groove tjoint --n 400 --distribution test --config "$out/$name.yaml" --seed 77 \
    --workers 2 --out "$out/$name.h5" --overwrite > /dev/null
  echo "== $name: reflection ${v#*=}"
  python benchmarks/correction_floor.py "$out/$name.h5" --n 400 | tail -n 4
  weldgroove evaluate "$out/$name.h5" --method cnn --method cnn-only --no-report --no-progress \
    --out "$out/$name" 2>&1 | grep -E "^cnn"
done | tee "$out/floor_ablation.txt"
