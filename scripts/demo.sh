#!/usr/bin/env bash
# The main job. Until the node suite and bags land, it runs the seed paper's scenario
# through the model CLI and writes its plots under out/demo/.
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/env.sh
out=out/demo/paper
mkdir -p "$out"
echo "[demo] seed paper scenario (Behl et al. 2012, Table 1): modes, static, 1 s simulation"
bha modes --config config/paper.yaml
bha static --config config/paper.yaml
bha simulate --config config/paper.yaml --duration 1.0 --out "$out"
echo "[demo] outputs in $out"
