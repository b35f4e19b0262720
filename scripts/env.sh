# Source me: the workspace environment (venv + ROS + our install space).
#   . scripts/env.sh
# Run scripts/setup.sh first (the ./k11 commands do).
_k11_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
# Generated message classes check every field's type and size on assignment
# (Jazzy skips the checks unless this is 1): a bad message fails where it is built.
export ROS_PYTHON_CHECK_FIELDS=1
# shellcheck disable=SC1091
. "$_k11_root/.venv/bin/activate"
if [ "${ROS_DISTRO:-}" != jazzy ]; then
  # ROS from the PyPI wheels: the venv is the underlay prefix.
  export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
fi
# colcon's setup scripts read unset variables: relax nounset around them.
case $- in *u*) _k11_nounset=1; set +u;; *) _k11_nounset=0;; esac
# shellcheck disable=SC1091
. "$_k11_root/install/setup.bash"
[ "$_k11_nounset" = 1 ] && set -u
unset _k11_root _k11_nounset
