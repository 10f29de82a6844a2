#!/usr/bin/env bash
# Idempotent install of every Debian package Parallax needs to build, test and run its demo.
# Runs `apt-get update` only when something is missing. Safe to run repeatedly.
set -euo pipefail

PACKAGES=(
  build-essential cmake ninja-build pkg-config git
  cyclonedds-dev cyclonedds-tools
  libeigen3-dev
  libopencv-dev libopencv-contrib-dev
  libprotobuf-dev protobuf-compiler
  libgtest-dev libgmock-dev libbenchmark-dev
  libspdlog-dev libfmt-dev libcli11-dev nlohmann-json3-dev
  libyaml-cpp-dev  # EuRoC sensor.yaml
  libsqlite3-dev  # recordings (parallax record / replay)
  libboost-dev libjs-three  # the live viewer (parallax view): Boost.Beast; three.js served from /usr/share/javascript/three
  iproute2 procps
  clang-format
  # libFuzzer targets (deploy/fuzz.sh): clang++-14 and its runtimes (libFuzzer, ASan, UBSan)
  clang-14 libclang-rt-14-dev
  # Real photographs with ground truth for the matcher's tests and its comparison table
  # (OpenCV's sample data: a stereo pair with true disparity, a chessboard stereo set, a
  # planar wall under a viewpoint change with its true homography).
  opencv-doc
)
# The HTML report test drives a real headless browser.
if [[ "${PARALLAX_NO_BROWSER:-0}" != "1" ]]; then
  PACKAGES+=(chromium)
fi

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [[ ${#missing[@]} -eq 0 ]]; then
  echo "setup.sh: all ${#PACKAGES[@]} packages present"
  exit 0
fi

echo "setup.sh: installing ${missing[*]}"
SUDO=""
if [[ $(id -u) -ne 0 ]]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
echo "setup.sh: done"
