# Enter the heli_ft_control workspace in an interactive shell:  source workspace.bash
# Activates the venv underlay (ROS 2 Jazzy wheels), points ament/CMake at it, keeps DDS on
# loopback, and sources the colcon overlay in install/ if it has been built.
_ws_root="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
# shellcheck disable=SC1091
source "${_ws_root}/.venv/bin/activate"
export AMENT_PREFIX_PATH="${_ws_root}/.venv${AMENT_PREFIX_PATH:+:${AMENT_PREFIX_PATH}}"
export CMAKE_PREFIX_PATH="${_ws_root}/.venv${CMAKE_PREFIX_PATH:+:${CMAKE_PREFIX_PATH}}"
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
if [ -f "${_ws_root}/install/setup.bash" ]; then
  # shellcheck disable=SC1091
  source "${_ws_root}/install/setup.bash"
  # the package's executables (where `ros2 run heli_ft_control <name>` finds them)
  export PATH="${_ws_root}/install/heli_ft_control/lib/heli_ft_control:${PATH}"
fi
unset _ws_root
