# Source from the repo root (or anywhere): `source env.sh`.
# Gives a shell in which `crane-sim`, `import rclpy` and the crane_msgs types work.
# Uses a sourced system ROS 2 (Jazzy/Kilted) when there is one, else the ROS 2 wheels in .venv/.

if [ -n "${BASH_SOURCE:-}" ]; then _crane_root="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
elif [ -n "${ZSH_VERSION:-}" ]; then _crane_root="$(cd "$(dirname "${(%):-%x}")" && pwd)"
else _crane_root="$(pwd)"; fi

_crane_venv="$_crane_root/.venv"
if [ ! -x "$_crane_venv/bin/python" ]; then
  echo "env.sh: $_crane_venv is missing: run 'make setup' first" >&2
else
  export VIRTUAL_ENV="$_crane_venv"
  case ":$PATH:" in *":$_crane_venv/bin:"*) ;; *) export PATH="$_crane_venv/bin:$PATH" ;; esac
  if [ -z "${ROS_DISTRO:-}" ] || [ -n "${CRANE_SIM_WHEELS:-}" ]; then
    # ROS 2 from the PyPI wheels: the venv is the ROS prefix.
    export CRANE_SIM_WHEELS=1
    _crane_pyver="$("$_crane_venv/bin/python" -c 'import sys; print(f"{sys.version_info[0]}.{sys.version_info[1]}")')"
    _crane_site="$_crane_venv/lib/python$_crane_pyver/site-packages"
    case ":${AMENT_PREFIX_PATH:-}:" in *":$_crane_venv:"*) ;; *) export AMENT_PREFIX_PATH="$_crane_venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}" ;; esac
    case ":${CMAKE_PREFIX_PATH:-}:" in *":$_crane_venv:"*) ;; *) export CMAKE_PREFIX_PATH="$_crane_venv${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}" ;; esac
    # What ros-wheels-bootstrapper would set by re-executing Python; setting it here saves the re-exec.
    _crane_ld="$_crane_venv/lib"
    for _d in "$_crane_site"/ros_*.libs; do [ -d "$_d" ] && _crane_ld="$_crane_ld:$_d"; done
    export LD_LIBRARY_PATH="$_crane_ld${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
    export _ROS_WHEELS_BOOTSTRAP_COMPLETE=1
    export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
    unset _crane_pyver _crane_site _crane_ld _d
  fi
  if [ -f "$_crane_root/install/local_setup.sh" ]; then
    # colcon's setup scripts need to know where they are when sourced from a non-bash shell.
    COLCON_CURRENT_PREFIX="$_crane_root/install" . "$_crane_root/install/local_setup.sh"
  fi
fi
unset _crane_root _crane_venv
