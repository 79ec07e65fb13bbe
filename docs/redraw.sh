#!/usr/bin/env bash
# Redraw the pictures under docs/ that show the cast's faces and mouths, after a change to the
# rig, the shading or the renderer: bash docs/redraw.sh WHEEL (the anny 0.6.2 wheel, for the
# faceunit sheets; without it those are left as they are). Run from the checkout.
set -euo pipefail
wheel=${1:-}
cargo build --release -q
cargo build --release -q -p studio --example mouths
fg=./target/release/facegreet
for c in amara kenji rosa kwame lin walter; do
  "$fg" sheet --character "$c" --out "docs/cast/$c.png"
done
for c in ada kofi mei lee; do
  "$fg" sheet --character "$c" --out "docs/sheet-$c.png"
done
./target/release/examples/mouths docs/cast/mouths.png amara kenji rosa kwame lin walter ada lee
if [ -n "$wheel" ]; then
  "$fg" cast faceunit-reference "$wheel"
fi
statue=../shared/testdata/heads/nemetona.glb
if [ -f "$statue" ]; then
  tmp=$(mktemp -d)
  "$fg" character inspect --out "$tmp" "$statue" >/dev/null
  ffmpeg -loglevel error -y -i "$tmp/sheet.png" -vf scale=960:-1 -q:v 3 docs/admin/statue-sheet.jpg
  rm -rf "$tmp"
fi
git status --short docs assets/cast
