#!/usr/bin/env bash
# Set up, build and run every test: the README's test command, and what .ci/run calls.
# Usage: deploy/test.sh [extra ctest args]
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/setup.sh
jobs="${PARALLAX_JOBS:-$(nproc)}"
cmake --preset release
cmake --build --preset release -j "$jobs"
ctest --preset release -j "$jobs" --timeout 900 "$@"
