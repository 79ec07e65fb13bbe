#!/usr/bin/env bash
# Generality check of the markerless lips (issue 13: "other clips will be used"): our own cast
# rendered saying a greeting, analysed by `facegreet analyze`, against MediaPipe FaceMesh on
# the same rendered clip. PY= a Python with mediapipe==0.10.21 (as bench/vision.sh makes).
#
#   bash bench/vision_cast.sh [CHARACTER ...]
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-target/mpenv/bin/python}
if [ ! -x "$PY" ]; then
  python3 -m venv target/mpenv || { echo "needs Python's venv: apt-get install -y python3-venv" >&2; exit 1; }
  target/mpenv/bin/pip install -q mediapipe==0.10.21
fi
cargo build --release -q
OUT=$(mktemp -d)
ids=("$@")
[ ${#ids[@]} -gt 0 ] || ids=(amara kwame walter rosa kenji lin)
for id in "${ids[@]}"; do
  ./target/release/facegreet render --character "$id" --message assets/messages/birthday-en \
    --format pc --out "$OUT/$id.mp4" >/dev/null
  ./target/release/facegreet analyze --no-overlay --video "$OUT/$id.mp4" --out "$OUT/$id" >/dev/null 2>&1
  "$PY" bench/mediapipe_compare.py "$OUT/$id.mp4" "$OUT/$id/tracks.csv" 2>/dev/null
done
rm -rf "$OUT"
