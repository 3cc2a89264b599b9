#!/usr/bin/env bash
# Installs, then runs the simulated demo: the UR5e picks an object from the table and
# lifts it; prints what happened and writes a Meshcat recording (one HTML file).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install.sh
mkdir -p out
.venv/bin/handover pick --object "${1:-bottle}" --record out/pick.html
