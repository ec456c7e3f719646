#!/usr/bin/env bash
# Set up everything, then run every test: Catch2 under ctest, and pytest.
set -euo pipefail
cd "$(dirname "$0")/.."
tools/setup.sh
(cd build && ctest --output-on-failure)
.venv/bin/python -m pytest
