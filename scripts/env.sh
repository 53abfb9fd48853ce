# Source this file (`source scripts/env.sh`) for a shell in which the INFANTE nodes,
# scripts and generated interfaces work. Run `make setup` once first.
_infante_repo="$(cd "$(dirname "${BASH_SOURCE[0]:-$0}")/.." && pwd)"
if [ ! -f "$_infante_repo/ros2_ws/install/setup.bash" ]; then
  echo "env.sh: no built workspace; run 'make setup' in $_infante_repo first" >&2
  return 1 2>/dev/null || exit 1
fi
# shellcheck disable=SC1091
source "$_infante_repo/.venv/bin/activate"
if [ "${ROS_DISTRO:-}" != "jazzy" ]; then
  # PyPI wheels: the ROS prefix is the venv itself; keep it on the ament index at run time.
  export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
fi
# shellcheck disable=SC1091
source "$_infante_repo/ros2_ws/install/setup.bash"
export PYTHONPATH="$_infante_repo${PYTHONPATH:+:$PYTHONPATH}"
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
# Security default: DDS stays on this machine unless the user says otherwise, every socket on the loopback:
# the Fast DDS profile infante_ros/fastdds_localhost.xml with the range SYSTEM_DEFAULT (rmw's own LOCALHOST
# range binds two sockets per participant on 0.0.0.0; see infante_ros.discovery.localhost_only). A range of
# SUBNET, or a Fast DDS profile of the user's, is left as it is.
_infante_range="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
_infante_profile="$_infante_repo/ros2_ws/src/infante_ros/infante_ros/fastdds_localhost.xml"
_infante_user_profile="${FASTRTPS_DEFAULT_PROFILES_FILE:-${FASTDDS_DEFAULT_PROFILES_FILE:-}}"
if { [ "$_infante_range" = "LOCALHOST" ] && [ -z "$_infante_user_profile" ]; } \
    || [ "$_infante_user_profile" = "$_infante_profile" ]; then
  export FASTRTPS_DEFAULT_PROFILES_FILE="$_infante_profile" FASTDDS_DEFAULT_PROFILES_FILE="$_infante_profile"
  export ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT
else
  export ROS_AUTOMATIC_DISCOVERY_RANGE="$_infante_range"
fi
unset _infante_range _infante_profile _infante_user_profile
export INFANTE_REPO="$_infante_repo"
unset _infante_repo
