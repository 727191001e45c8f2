#!/usr/bin/env bash
# Regenerates docs/images/viewer.png, the README's picture of the viewer window: the showroom
# sample opened in `usdsparkle view` under Xvfb, driven by docs/viewer_screenshot.json (it edits
# a copy of the sample, so the committed sample stays as it is).
set -euo pipefail
cd "$(dirname "$0")/.."
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cp samples/showroom.usda samples/showroom_geometry.usdc "$work/"
xvfb-run -a -s "-screen 0 1400x800x24" usdsparkle view "$work/showroom.usda" \
  --resolution 960x540 --script docs/viewer_screenshot.json
