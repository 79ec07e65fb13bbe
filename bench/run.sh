#!/usr/bin/env bash
# One run, three renderers, same exported head: ours, euc 0.5.3, Mesa llvmpipe (1 thread).
set -euo pipefail
cd "$(dirname "$0")/.."
FRAMES=${FRAMES:-300}
cargo build --release -q
mkdir -p target/bench
./target/release/facegreet export --character "${CHARACTER:-ada}" --out target/bench/ada.glb >/dev/null
FACEGREET_BENCH_FRAMES=$FRAMES cargo bench -q -p facegreet-bench 2>/dev/null | grep renderer
EGL_PLATFORM=surfaceless LP_NUM_THREADS=1 python3 bench/llvmpipe.py target/bench/ada.glb "$FRAMES"
