#!/usr/bin/env bash
# Video analysis against MediaPipe, side by side on one core (issue 13's speed figure), and
# both clips' accuracy against the MediaPipe reference tracks. Needs the shared test clips
# and a Python with mediapipe==0.10.21 (PY=, default: a venv made here in target/mpenv).
#
#   bash bench/vision.sh
set -euo pipefail
cd "$(dirname "$0")/.."
DATA=${FACEGREET_TESTDATA:-../shared/testdata}
PY=${PY:-target/mpenv/bin/python}
if [ ! -x "$PY" ]; then
  python3 -m venv target/mpenv || { echo "needs Python's venv: apt-get install -y python3-venv" >&2; exit 1; }
  target/mpenv/bin/pip install -q mediapipe==0.10.21
fi
cargo bench -p facegreet-bench --bench vision --no-run >/dev/null 2>&1
BIN=$(ls -t target/release/deps/vision-* | grep -v '\.d$' | head -1)
grep -m1 "model name" /proc/cpuinfo
for round in 1 2 3; do
  echo "round $round (one core each, taskset -c 0):"
  RUNS=3 FACEGREET_TESTDATA=$DATA taskset -c 0 "$BIN"
  for c in d11 d20; do
    taskset -c 0 "$PY" bench/mediapipe_peer.py "$DATA/video/$c.mp4" "$DATA/video/$c.mediapipe.csv" 2>/dev/null
  done
done
