#!/usr/bin/env bash
# Set up everything, then run the main job on the built-in defaults.
set -euo pipefail
cd "$(dirname "$0")/.."
tools/setup.sh
.venv/bin/python -m pendulum_core simulate "$@"
