#!/usr/bin/env bash
# Every benchmark under bench/, each printing one JSON object.
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/env.sh
for b in bench/*.py; do
  echo "# $b" >&2
  python "$b"
done
