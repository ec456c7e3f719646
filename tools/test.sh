#!/usr/bin/env bash
# Set up everything, then run every test: the C++ tests under ctest, then pytest (the Python
# package, and the trainer end to end) on both cores; Ray's tests share one worker.
set -euo pipefail
cd "$(dirname "$0")/.."
tools/setup.sh
jobs=$(nproc)
(cd build && ctest --output-on-failure -j "$jobs")
.venv/bin/python -m pytest -n "$jobs" --dist loadgroup
