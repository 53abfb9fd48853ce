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
# Security default: DDS discovery stays on this machine unless the user says otherwise.
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export INFANTE_REPO="$_infante_repo"
unset _infante_repo
