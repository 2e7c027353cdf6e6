#!/usr/bin/env bash
# Reproduce the numbers in the README's results table (about 15 minutes on 2 cores); the figures
# beside them that other scripts make name those scripts (wrong_ok_transforms.py,
# floor_ablation.sh, heavy_floor.sh, resample_check.py).
# Usage: bash benchmarks/readme_results.sh [OUT_DIR]   (default results/)
set -euo pipefail
out=${1:-results}
mkdir -p "$out"
# fresh evaluation sets, seeds never used for training or model selection
weldgroove simulate --groove tjoint --n 1000 --distribution test --seed 4242 --workers 2 --out "$out/tjoint-test.h5" --overwrite
weldgroove simulate --groove tjoint --n 300 --distribution test --seed 4343 --preset heavy-reflection --workers 2 --out "$out/tjoint-heavy.h5" --overwrite
weldgroove simulate --groove vgroove --n 1000 --distribution test --seed 4444 --workers 2 --out "$out/vgroove-test.h5" --overwrite
weldgroove simulate --groove tjoint --n 1000 --distribution test --seed 4545 --config robust --workers 2 --out "$out/tjoint-robust.h5" --overwrite
weldgroove simulate --groove tjoint --n 1000 --distribution test --seed 4646 --config matte --workers 2 --out "$out/tjoint-matte.h5" --overwrite
weldgroove simulate --groove vgroove --n 1000 --distribution test --seed 4747 --config matte --workers 2 --out "$out/vgroove-matte.h5" --overwrite
weldgroove simulate --groove tjoint --n 1000 --distribution test --seed 4848 --config wide --workers 2 --out "$out/tjoint-wide.h5" --overwrite
weldgroove simulate --groove vgroove --n 1000 --distribution test --seed 4949 --config wide --workers 2 --out "$out/vgroove-wide.h5" --overwrite
weldgroove evaluate "$out/tjoint-test.h5" --method all --out "$out/tjoint-test" --no-progress
weldgroove evaluate "$out/tjoint-heavy.h5" --method all --out "$out/tjoint-heavy" --no-progress
weldgroove evaluate "$out/vgroove-test.h5" --method all --model vgroove-v1 --out "$out/vgroove-test" --no-progress
weldgroove evaluate "$out/tjoint-robust.h5" --method all --out "$out/tjoint-robust" --no-progress
weldgroove evaluate "$out/tjoint-matte.h5" --method all --out "$out/tjoint-matte" --no-progress
weldgroove evaluate "$out/vgroove-matte.h5" --method all --model vgroove-v1 --out "$out/vgroove-matte" --no-progress
weldgroove evaluate "$out/tjoint-wide.h5" --method all --out "$out/tjoint-wide" --no-progress
weldgroove evaluate "$out/vgroove-wide.h5" --method all --model vgroove-v1 --out "$out/vgroove-wide" --no-progress
python benchmarks/correction_floor.py "$out/tjoint-test.h5" | tee "$out/correction_floor.txt"
python benchmarks/correction_floor.py "$out/vgroove-test.h5" | tee "$out/correction_floor_vgroove.txt"
python benchmarks/correction_floor.py "$out/tjoint-heavy.h5" | tee "$out/correction_floor_heavy.txt"
# nine timing runs (this VM is quiet or contended from run to run; the README gives the range)
for k in 1 2 3 4 5 6 7 8 9; do
  weldgroove bench --data "$out/tjoint-test.h5" --n 300 --json "$out/bench-$k.json" > /dev/null
done
python benchmarks/bench_repeats.py "$out"/bench-[1-9].json --out "$out/bench.json" \
  --note "weldgroove bench --data tjoint-test.h5 --n 300, $(date -u +%Y-%m-%dT%H:%MZ)"
weldgroove demo --out "$out/demo" | tee "$out/demo.txt"
# the demo joint's seam path from the ok profiles alone, against the demo's (ok + low_confidence)
weldgroove seam "$out/demo/joint_scan.h5" --only-ok --out "$out/demo/seam_only_ok.csv" \
  --no-progress 2>&1 | tail -n 3 | tee "$out/demo_seam_only_ok.txt"
python benchmarks/seam_sources.py "$out/demo/joint_scan.h5" | tee "$out/demo_seam_sources.txt"
python benchmarks/resample_check.py "$out/demo/joint_scan.h5" | tee "$out/resample_check.txt"
python benchmarks/bench_simulate.py --n 10000 --workers 2 1 | tee "$out/bench_simulate.txt"
