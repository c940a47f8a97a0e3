#!/bin/sh
# Remake docs/report-demo.png: the first screen (1400 x 1400 px) of `modelgen demo`'s report in
# headless Chromium (Debian: apt install chromium). Run from the repository's top level.
set -eu
out=$(mktemp -d)
modelgen demo --out "$out" > /dev/null 2>&1
chromium --headless --no-sandbox --disable-gpu --hide-scrollbars --window-size=1400,1400 \
    --virtual-time-budget=20000 --screenshot="$PWD/docs/report-demo.png" \
    "file://$out/report.html" 2> /dev/null
rm -rf "$out"
echo "wrote docs/report-demo.png"
