#!/usr/bin/env bash
# Install hapteleop into ./.venv, with the Debian packages it needs. Safe to run again.
#   ./setup.sh          the application (then: .venv/bin/hapteleop train)
#   ./setup.sh --test   plus the test dependencies and the compiled test fixtures
set -euo pipefail
cd "$(dirname "$0")"

with_tests=0
case "${1:-}" in
  --test) with_tests=1 ;;
  "") ;;
  -h|--help) sed -n '2,4p' "$0"; exit 0 ;;
  *) echo "setup.sh: unknown option '$1' (use --test or nothing)" >&2; exit 2 ;;
esac

# Qt's xcb platform (a real window, also under Xvfb), Xvfb for screenshots, gcc for fixtures,
# Mesa's drivers for the map's 3-D tab (software rendering where there is no GPU).
apt_packages=(gcc libegl1 libgl1 libgl1-mesa-dri libfontconfig1 libdbus-1-3 libxkbcommon0 libxkbcommon-x11-0
  libxcb-cursor0 libxcb-icccm4 libxcb-keysyms1 libxcb-image0 libxcb-render-util0 libxcb-shape0
  libxcb-xinerama0 libxcb-randr0 libxcb-xfixes0 libxcb-sync1 libxcb-xkb1 libx11-xcb1 xvfb xauth)
missing=()
if command -v dpkg-query >/dev/null 2>&1; then
  for p in "${apt_packages[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
fi
if [ ${#missing[@]} -gt 0 ]; then
  sudo=""
  [ "$(id -u)" -eq 0 ] || sudo="sudo"
  if [ -z "$sudo" ] || command -v sudo >/dev/null 2>&1; then
    echo "setup.sh: installing Debian packages: ${missing[*]}"
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
  else
    echo "setup.sh: warning: cannot install ${missing[*]} (not root, no sudo); the GUI may not start" >&2
  fi
fi

python=${PYTHON:-python3}
if ! "$python" -c 'import sys; sys.exit(sys.version_info < (3, 11))'; then
  echo "setup.sh: Python >= 3.11 is required (found: $("$python" --version 2>&1)); set PYTHON=" >&2
  exit 1
fi
[ -x .venv/bin/python ] || "$python" -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
if [ "$with_tests" -eq 1 ]; then
  .venv/bin/python -m pip install -q -e ".[test]"
  # MAVProxy, a second independent MAVLink client of fc-sim (tests/drone_link/mavlink/
  # test_fc_sim_mavproxy.py), without its map/GUI dependencies: those pull opencv-python, whose
  # cv2 would replace opencv-python-headless's.
  .venv/bin/python -m pip install -q --no-deps "MAVProxy>=1.8" pynmeagps defusedxml "pyserial>=3.0"
  [ ! -f tests/fixtures/build.sh ] || bash tests/fixtures/build.sh
else
  .venv/bin/python -m pip install -q -e .
fi
# Compile the simulator's and the odometry's numba kernels once now (≈ 20 s of CPU), into their
# on-disk cache, so that the first simulated flight starts at once. 3 s of hover: past the
# take-off at 1 s, so that the odometry tracks frames and its per-iteration kernels compile too.
warm=$(mktemp -d)
.venv/bin/hapteleop simulate --scenario hover --duration 3 --out "$warm" --quiet >/dev/null
rm -rf "$warm"
# And the haptic loop's (station/teleop/cycle_kernel.py), so that the first haptic process
# does not compile them before it reports ready (it would, within its start timeout).
.venv/bin/python -c "from station.teleop.haptic_loop import warm_up; warm_up()"
echo "setup.sh: hapteleop installed in $(pwd)/.venv"
