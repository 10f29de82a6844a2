#!/usr/bin/env bash
# The main job: set up, build, and run the cooperative demo on the built-in synthetic world —
# by default deploy/scenarios/corridor.pbtxt, a robot driving down a corridor (its own
# motion gives the features ahead little parallax) with a person walking behind it — the
# robot also solo on the same frames; ends with the summary table, "Did cooperation help?"
# (coop vs solo depth and trajectory errors) and a run folder holding report.html.
# Usage: deploy/demo.sh [SCENARIO] [extra `parallax run` options]
set -euo pipefail
cd "$(dirname "$0")/.."
scenario="${1:-deploy/scenarios/corridor.pbtxt}"
shift || true
bash deploy/setup.sh
jobs="${PARALLAX_JOBS:-$(nproc)}"
cmake --preset release >/dev/null
cmake --build --preset release -j "$jobs" --target parallax parallax-robot parallax-human parallax-initializer
exec build/release/bin/parallax run "$scenario" --solo "$@"
