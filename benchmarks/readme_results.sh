#!/usr/bin/env bash
# Reproduce every number in the README's results table (about 10 minutes on 2 cores).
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
weldgroove bench --data "$out/tjoint-test.h5" --n 300 --json "$out/bench.json"
weldgroove demo --out "$out/demo"
python benchmarks/bench_simulate.py --n 10000 --workers 2 1 | tee "$out/bench_simulate.txt"
