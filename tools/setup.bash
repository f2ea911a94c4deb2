# Source this in a terminal to get the project's environment, the counterpart of a full install's
# `source /opt/ros/jazzy/setup.bash && source ros2_ws/install/setup.bash`:
#   source tools/setup.bash          # venv, built workspace, localhost-only discovery
#   ros2 run uvms_sim simulator ...  # .venv/bin/ros2, the venv's stand-in for ros2cli
# UVMS_NO_WORKSPACE=1 skips the workspace (for building it). tools/with_env runs one command in it.
_uvms_here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
if [ ! -x "$_uvms_here/.venv/bin/python" ]; then
  echo "setup.bash: $_uvms_here/.venv is missing; run 'make build' first" >&2; return 2
fi
# shellcheck disable=SC1091
source "$_uvms_here/.venv/bin/activate"
export CMAKE_PREFIX_PATH="$VIRTUAL_ENV${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"
export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export UVMS_REPO_ROOT="$_uvms_here"
if [ "${UVMS_NO_WORKSPACE:-0}" != 1 ]; then
  if [ ! -f "$_uvms_here/ros2_ws/install/setup.bash" ]; then
    echo "setup.bash: ros2_ws is not built; run 'make build' first" >&2; return 2
  fi
  # colcon's setup scripts reference unset variables; relax -u while sourcing.
  set +u
  # shellcheck disable=SC1091
  source "$_uvms_here/ros2_ws/install/setup.bash"
fi
unset _uvms_here
