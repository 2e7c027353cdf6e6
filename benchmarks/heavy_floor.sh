#!/usr/bin/env bash
# What limits the heavy-reflection accuracy: 400 `test` profiles (seed 77) with the
# heavy-reflection preset's noise, once as the preset has it and once without its bead glow
# (`bead_glow_mm: 0`, every other value the preset's); the correction started from the truth
# (benchmarks/correction_floor.py) and the shipped network with and without the correction
# (weldgroove evaluate). docs/extractor.md, "The floor".
# Usage: bash benchmarks/heavy_floor.sh [OUT_DIR]   (default results/heavy-floor; about 2 minutes)
set -euo pipefail
export COLUMNS=200  # one line per summary from weldgroove evaluate
out=${1:-results/heavy-floor}
mkdir -p "$out"
# the heavy-reflection preset (weldgroove.simulate.noise.PRESETS) written out, so that one value
# can change: a --config file pins what it sets, and --preset would override it
heavy="exposure_jitter: 0.6, ghost_gain: 12.0, bounce_gain: 5.0, mirror_min_specular: 0.1,
  speckle_scale: 3.0, dropout_rate: 0.02, dropout_run_rate: 1.5, spike_rate: 0.02,
  glint_bias_max: 0.2"
for v in "heavy=0.4" "heavy-no-glow=0.0"; do
  name=${v%%=*}
  echo "reflection: {$heavy, bead_glow_mm: ${v#*=}}" > "$out/$name.yaml"
  weldgroove simulate --groove tjoint --n 400 --distribution test --config "$out/$name.yaml" \
    --seed 77 --workers 2 --out "$out/$name.h5" --overwrite > /dev/null
  echo "== $name: bead_glow_mm ${v#*=}"
  python benchmarks/correction_floor.py "$out/$name.h5" --n 400 | tail -n 4
  weldgroove evaluate "$out/$name.h5" --method cnn --method cnn-only --no-report --no-progress \
    --out "$out/$name" 2>&1 | grep -E "^cnn"
done | tee "$out/heavy_floor.txt"
