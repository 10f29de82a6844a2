#!/usr/bin/env bash
# The main job: set up, build, and run the cooperative demo on the built-in synthetic world
# (two robots and one human), each robot also solo for comparison; ends with the summary
# table and a run folder holding report.html.
# Usage: deploy/demo.sh [SCENARIO] [extra `parallax run` options]
set -euo pipefail
cd "$(dirname "$0")/.."
scenario="${1:-deploy/scenarios/two_robots.pbtxt}"
shift || true
bash deploy/setup.sh
jobs="${PARALLAX_JOBS:-$(nproc)}"
cmake --preset release >/dev/null
cmake --build --preset release -j "$jobs" --target parallax parallax-robot parallax-human parallax-initializer
exec build/release/bin/parallax run "$scenario" --solo "$@"
