#!/usr/bin/env bash
# Video analysis against MediaPipe, side by side on one core (issue 13's speed figure), and
# both clips' accuracy against the MediaPipe reference tracks. Needs the shared test clips
# and a Python with mediapipe==0.10.21 (PY=, default: a venv made here in target/mpenv).
#
#   bash bench/vision.sh [ROUNDS]
#
# Each round runs ours (end to end: demux, decode, face, lips) and the peer three times each
# per clip, alternating run by run, and compares best with best: on a shared machine
# interference only ever slows a run down (our own speed moved 2x between rounds), so the
# best of three is each side's own speed. The ratio per round and clip is printed last.
set -euo pipefail
cd "$(dirname "$0")/.."
DATA=${FACEGREET_TESTDATA:-../shared/testdata}
PY=${PY:-target/mpenv/bin/python}
ROUNDS=${1:-3}
if [ ! -x "$PY" ]; then
  python3 -m venv target/mpenv || { echo "needs Python's venv: apt-get install -y python3-venv" >&2; exit 1; }
  target/mpenv/bin/pip install -q mediapipe==0.10.21
fi
cargo bench -p facegreet-bench --bench vision --no-run >/dev/null 2>&1
BIN=$(ls -t target/release/deps/vision-* | grep -v '\.d$' | head -1)
grep -m1 "model name" /proc/cpuinfo
LOG=$(mktemp)
for round in $(seq "$ROUNDS"); do
  echo "round $round (one core each, taskset -c 0):"
  for c in d11 d20; do
    for k in 1 2 3; do
      RUNS=1 CLIPS=$c FACEGREET_TESTDATA=$DATA taskset -c 0 "$BIN" | sed "s/^/ours $round /" | tee -a "$LOG"
      taskset -c 0 "$PY" bench/mediapipe_peer.py "$DATA/video/$c.mp4" "$DATA/video/$c.mediapipe.csv" 2>/dev/null \
        | sed "s/^/peer $round /" | tee -a "$LOG"
    done
  done
done
python3 - "$LOG" <<'PY'
import json, sys
ours, peer = {}, {}
for line in open(sys.argv[1]):
    who, rnd, js = line.split(" ", 2)
    j = json.loads(js)
    clip = j["clip"].replace(".mp4", "")
    if who == "ours":
        ours[(rnd, clip)] = max(ours.get((rnd, clip), 0), j["analysis_fps_best"])
    else:
        peer[(rnd, clip)] = max(peer.get((rnd, clip), 0), j["fps"])
for clip in ("d11", "d20"):
    rs = sorted(round(ours[k] / peer[k], 2) for k in ours if k[1] == clip and k in peer)
    print(f"{clip}: ours/peer (best of 3 each) per round, sorted: {rs}")
PY
rm -f "$LOG"
