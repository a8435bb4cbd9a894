#!/usr/bin/env bash
# The main job (after `make setup`): `bha demo`, both scenarios, outputs under out/demo/.
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/env.sh
exec bha demo --out out/demo "$@"
