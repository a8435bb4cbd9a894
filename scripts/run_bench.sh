#!/usr/bin/env bash
# Every benchmark under bench/, each printing one JSON object; each is also kept in
# out/bench/<name>.json, with the machine and its load before and after in out/bench/machine.json.
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/env.sh
out=out/bench
mkdir -p "$out"
# Arguments per benchmark beyond its defaults: the step cost is compared, in the same run,
# with the full-model kernel this project's speed goals are measured against.
declare -A ARGS=([model_step_cost]="--baseline 5a8b5b3")
{
  echo "{\"cpu\": \"$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)\", \"cores\": $(nproc),"
  echo " \"python\": \"$(python -c 'import platform; print(platform.python_version())')\","
  echo " \"os\": \"$(. /etc/os-release && echo "$PRETTY_NAME")\", \"runs\": {"
} > "$out/machine.json"
first=1
for b in bench/*.py; do
  name=$(basename "$b" .py)
  load_before=$(cut -d' ' -f1 /proc/loadavg)
  start=$(date +%s)
  echo "# $b ${ARGS[$name]:-} (started $(date -u +%H:%M:%S), load $load_before)" >&2
  # shellcheck disable=SC2086  # the extra arguments are words
  python "$b" ${ARGS[$name]:-} | tee "$out/$name.json"
  [ $first = 1 ] || echo "," >> "$out/machine.json"
  first=0
  echo -n " \"$name\": {\"seconds\": $(( $(date +%s) - start )), \"load_1min_before\": $load_before, \"load_1min_after\": $(cut -d' ' -f1 /proc/loadavg)}" >> "$out/machine.json"
done
echo "}}" >> "$out/machine.json"
echo "# results in $out/" >&2
