#!/usr/bin/env bash
# Create .venv and install rdsr_model (editable) with numba, rclpy (unofficial Jazzy wheels from
# PyPI), the test tools and colcon. On Debian as root it first installs the ament linters and
# the namespace tools from apt, and bases the venv on the system Python so that it sees them.
set -euo pipefail
cd "$(dirname "$0")/.."
python=python3
site=()
if command -v apt-get >/dev/null 2>&1 && [ "$(id -u)" = 0 ]; then
  wanted="python3-venv python3-ament-copyright python3-ament-flake8 python3-ament-pep257 iproute2 util-linux"
  missing=$(for p in $wanted; do dpkg -s "$p" >/dev/null 2>&1 || echo "$p"; done)
  if [ -n "$missing" ]; then
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $missing >/dev/null
  fi
  python=/usr/bin/python3
  site=(--system-site-packages)
fi
if [ ! -x .venv/bin/python ]; then
  "$python" -m venv "${site[@]}" .venv
fi
.venv/bin/python -m pip install --quiet --upgrade pip
.venv/bin/python -m pip install --quiet -e '.[fast,test,ros,batch,docs]' colcon-common-extensions
