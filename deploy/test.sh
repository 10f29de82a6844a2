#!/usr/bin/env bash
# Set up, build and run every test: the README's test command, and what .ci/run calls.
#  1. release build, every ctest (extra arguments go to this ctest);
#  2. the unit tests under AddressSanitizer + UndefinedBehaviorSanitizer (preset asan): every
#     library's gtest executable; the multi-process suites (integration_agents,
#     integration_dds, cli, report: they run the agents and the CLI) stay release-only;
#  3. the libFuzzer targets, PARALLAX_FUZZ_SECONDS each (default 30; deploy/fuzz.sh).
# Usage: deploy/test.sh [extra ctest args]
# PARALLAX_SANITIZERS=0 skips 2 and 3.
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/setup.sh
jobs="${PARALLAX_JOBS:-$(nproc)}"
cmake --preset release
cmake --build --preset release -j "$jobs"
ctest --preset release -j "$jobs" --timeout 900 "$@"

if [[ "${PARALLAX_SANITIZERS:-1}" == "0" ]]; then exit 0; fi
asan_tests=(test_base test_geometry test_sim test_config test_dataset test_vision test_ekf test_slam test_coop
            test_eval test_dds test_launcher test_agents test_bag)
SECONDS=0
cmake --preset asan
cmake --build --preset asan -j "$jobs" --target "${asan_tests[@]}"
# halt_on_error: a UBSan report fails the test (it only prints otherwise).
# OPENCV_VIDEOIO_PRIORITY_GPHOTO2=0: OpenCV's gphoto2 backend, probed when a video file does not
# open, leaks in libgphoto2/libusb (third-party; LeakSanitizer would fail VideoSource's tests).
OPENCV_VIDEOIO_PRIORITY_GPHOTO2=0 UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 ASAN_OPTIONS=detect_leaks=1 \
  ctest --preset asan -j "$jobs" --timeout 900 -E '_NOT_BUILT$'
echo "test.sh: sanitizer build + unit tests: ${SECONDS} s"
SECONDS=0
deploy/fuzz.sh "${PARALLAX_FUZZ_SECONDS:-30}"
echo "test.sh: fuzzers (build + run): ${SECONDS} s"
