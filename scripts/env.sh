# Source this file to get the workspace environment (venv + colcon overlay).
_gargaml_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if [ -n "${ROS_DISTRO:-}" ] && [ -f "/opt/ros/${ROS_DISTRO}/setup.bash" ]; then
  source "/opt/ros/${ROS_DISTRO}/setup.bash"
fi
source "$_gargaml_root/.venv/bin/activate"
if [ "${ROS_DISTRO:-}" != "jazzy" ]; then
  export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
fi
# Offscreen rendering (videos, camera images) through OSMesa where it is installed (scripts/setup.sh).
if [ -z "${MUJOCO_GL:-}" ] && { ldconfig -p || /sbin/ldconfig -p; } 2>/dev/null | grep -q 'libOSMesa\.so'; then
  export MUJOCO_GL=osmesa
fi
# colcon's setup scripts read unset variables; keep them quiet under `set -u`.
set +u
source "$_gargaml_root/install/setup.bash"
unset _gargaml_root
