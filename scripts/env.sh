# Source me (bash/zsh):  . scripts/env.sh
# Activates the project venv and sets the ROS 2 environment so that DDS stays on the loopback interface.
# Run scripts/setup.sh (or `make setup`) first.

if [ -n "${BASH_SOURCE:-}" ]; then
    _walker_env_file="${BASH_SOURCE[0]}"
elif [ -n "${ZSH_VERSION:-}" ]; then
    _walker_env_file="${(%):-%x}"
else
    _walker_env_file="$0"
fi
_walker_root="$(cd "$(dirname "$_walker_env_file")/.." && pwd)"

if [ ! -f "$_walker_root/.venv/bin/activate" ]; then
    echo "[env] no venv at $_walker_root/.venv: run 'make setup' (or bash scripts/setup.sh) first" >&2
    unset _walker_env_file _walker_root
    return 1 2>/dev/null || exit 1
fi

# shellcheck disable=SC1091
. "$_walker_root/.venv/bin/activate"

# Never let DDS discovery leave this machine; keep a project default domain unless the caller chose one.
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-42}"
export RMW_IMPLEMENTATION=rmw_fastrtps_cpp
# The ROS wheels install their ament index under the venv prefix.
case ":${AMENT_PREFIX_PATH:-}:" in
    *":$VIRTUAL_ENV:"*) ;;
    *) export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}" ;;
esac
export MPLBACKEND=Agg

unset _walker_env_file _walker_root
