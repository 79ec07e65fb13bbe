#!/usr/bin/env bash
# A/B two builds of facegreet on the product render path, interleaved (this VM is noisy):
#   bash bench/ab.sh OLD_BINARY NEW_BINARY [SIZE] [CHARACTER]
# Prints, per binary, the minimum and the median raster ms per frame over 7 runs.
set -euo pipefail
a=$1 b=$2 size=${3:-640x480} who=${4:-ada}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for i in 1 2 3 4 5 6 7; do
  for k in a b; do
    bin=${!k}
    "$bin" bench render --character "$who" --frames 150 --threads 1 --samples 4 --size "$size" \
      | tail -1 | sed 's/.*raster_ms":\([0-9.]*\).*/\1/' >> "$tmp/$k"
  done
done
for k in a b; do
  echo "${!k}: min $(sort -n "$tmp/$k" | head -1) ms, median $(sort -n "$tmp/$k" | sed -n 4p) ms"
done
