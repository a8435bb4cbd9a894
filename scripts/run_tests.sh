#!/usr/bin/env bash
# The test suite, with the ROS overlay and localhost-only DDS. Extra args go to pytest.
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/env.sh
exec python -m pytest test "$@"
