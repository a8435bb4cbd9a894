# Source me: venv + colcon overlay + localhost-only DDS.
_bha_root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
. "$_bha_root/.venv/bin/activate"
# colcon's setup scripts read unset variables; relax nounset while sourcing.
case $- in *u*) _bha_u=1; set +u;; *) _bha_u=;; esac
. "$_bha_root/install/setup.bash"
[ -n "$_bha_u" ] && set -u
export ROS_AUTOMATIC_DISCOVERY_RANGE=${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}
export RMW_IMPLEMENTATION=${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}
unset _bha_root _bha_u
