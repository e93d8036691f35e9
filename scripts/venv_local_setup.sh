# Underlay setup for the .venv ament prefix (POSIX sh, bash and zsh).
#
# The Makefile copies this file to .venv/local_setup.{sh,bash,zsh}. The venv
# holds the ROS 2 Jazzy wheels in an ament prefix layout ($VENV/share/<pkg>,
# $VENV/lib), like /opt/ros/jazzy on a full install; with this script in place
# colcon chains it from install/setup.bash, so `source install/setup.bash` alone
# gives the complete environment.
_wmr_venv="${COLCON_CURRENT_PREFIX:-}"
if [ -z "$_wmr_venv" ] || [ ! -x "$_wmr_venv/bin/python" ]; then
  echo "wmr: the venv underlay needs COLCON_CURRENT_PREFIX; source install/setup.bash instead" 1>&2
else
  case ":${AMENT_PREFIX_PATH:-}:" in
    *":$_wmr_venv:"*) ;;
    *) export AMENT_PREFIX_PATH="$_wmr_venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}" ;;
  esac
  case ":${CMAKE_PREFIX_PATH:-}:" in
    *":$_wmr_venv:"*) ;;
    *) export CMAKE_PREFIX_PATH="$_wmr_venv${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}" ;;
  esac
  case ":${PATH:-}:" in
    *":$_wmr_venv/bin:"*) ;;
    *) export PATH="$_wmr_venv/bin${PATH:+:$PATH}" ;;
  esac
fi
unset _wmr_venv
