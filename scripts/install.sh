#!/usr/bin/env bash
# Installs everything the project needs on a fresh Debian machine with Python 3.11:
# the Debian libraries rendering and open3d load (when missing), and a .venv at the repo
# root with the package and its test extras. Safe to run again; it skips what is there.
set -euo pipefail
cd "$(dirname "$0")/.."

need_debs=()
for pkg in libegl1 libgl1 libgomp1 libusb-1.0-0 libx11-6 libxrender1 espeak-ng sox; do
  dpkg -s "$pkg" >/dev/null 2>&1 || need_debs+=("$pkg")
done
if [ ${#need_debs[@]} -gt 0 ]; then
  echo "installing Debian packages: ${need_debs[*]}"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${need_debs[@]}" >/dev/null
fi

PY=${PYTHON:-python3.11}
command -v "$PY" >/dev/null 2>&1 || PY=python3
[ -x .venv/bin/python ] || "$PY" -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip >/dev/null
.venv/bin/python -m pip install -q -e ".[test]"
echo "installed: $(.venv/bin/python -c 'import pydrake, torch; print("drake", pydrake.__version__ if hasattr(pydrake, "__version__") else "ok", "torch", torch.__version__)')"
