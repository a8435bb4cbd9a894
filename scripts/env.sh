# Source me: venv + colcon overlay + localhost-only DDS.
_bha_root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
. "$_bha_root/.venv/bin/activate"
# colcon's setup scripts read unset variables; relax nounset while sourcing.
case $- in *u*) _bha_u=1; set +u;; *) _bha_u=;; esac
. "$_bha_root/install/setup.bash"
[ -n "$_bha_u" ] && set -u
# The venv's ROS packages (std_msgs, rcl_interfaces, ...) are in its share/ament_index, like
# any ROS prefix, but hold no colcon setup script the overlay could chain: put the venv
# behind the overlay in the ament index by hand, once.
case ":${AMENT_PREFIX_PATH:-}:" in
  *":$VIRTUAL_ENV:"*) ;;
  *) export AMENT_PREFIX_PATH=${AMENT_PREFIX_PATH:+$AMENT_PREFIX_PATH:}$VIRTUAL_ENV;;
esac
export ROS_AUTOMATIC_DISCOVERY_RANGE=${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}
export RMW_IMPLEMENTATION=${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}
unset _bha_root _bha_u
