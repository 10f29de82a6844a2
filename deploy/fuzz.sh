#!/usr/bin/env bash
# Build the libFuzzer targets (CMake preset `fuzz`: clang++-14, ASan + UBSan) and run each on
# its corpus (fuzz/corpus/<target>/, dictionary fuzz/dict/<target>.dict if present) for a
# bounded time. Fails on any finding (crash, leak, UB, timeout, out-of-memory); the input is
# kept in build/fuzz/artifacts/<target>/ and the log in build/fuzz/logs/<target>.log.
# New inputs found go to build/fuzz/new_corpus/<target>/ (the repository's corpus is only
# read; to keep good ones, minimise with -merge=1 into fuzz/corpus/<target>/).
# Usage: deploy/fuzz.sh [seconds per target, default 60] [target ...]   (default: all)
# PARALLAX_JOBS: build jobs and fuzzers run at the same time (default: nproc).
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-60}"
shift || true
jobs="${PARALLAX_JOBS:-$(nproc)}"

cmake --preset fuzz >/dev/null
cmake --build --preset fuzz -j "$jobs"

targets=("$@")
if [[ ${#targets[@]} -eq 0 ]]; then
  for d in fuzz/corpus/*/; do targets+=("$(basename "$d")"); done
fi
bin=build/fuzz/fuzz
mkdir -p build/fuzz/logs
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1}"

run_one() {
  local t="$1"
  local art="build/fuzz/artifacts/$t/" new="build/fuzz/new_corpus/$t"
  mkdir -p "$art" "$new"
  local dict=()
  [[ -f "fuzz/dict/$t.dict" ]] && dict=("-dict=fuzz/dict/$t.dict")
  local rc=0
  "$bin/fuzz_$t" -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=10 -print_final_stats=1 \
    -artifact_prefix="$art" "${dict[@]}" "$new" "fuzz/corpus/$t" >"build/fuzz/logs/$t.log" 2>&1 || rc=$?
  echo "$rc" >"build/fuzz/logs/$t.rc"
}

echo "fuzz.sh: ${#targets[@]} targets, ${seconds} s each, ${jobs} at a time"
running=0
for t in "${targets[@]}"; do
  [[ -x "$bin/fuzz_$t" ]] || { echo "fuzz.sh: no target fuzz_$t" >&2; exit 2; }
  run_one "$t" &
  running=$((running + 1))
  if [[ $running -ge $jobs ]]; then
    wait -n || true
    running=$((running - 1))
  fi
done
wait

failed=0
printf '%-14s %6s %10s %8s %6s %6s  %s\n' target seconds runs exec/s seeds cov result
for t in "${targets[@]}"; do
  log="build/fuzz/logs/$t.log"
  rc=$(cat "build/fuzz/logs/$t.rc")
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  eps=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | cut -d' ' -f2)
  seeds=$(find "fuzz/corpus/$t" -type f | wc -l)
  if [[ "$rc" == 0 ]]; then
    result=ok
  else
    result="FINDING (exit $rc): $(grep -m1 -E '^==[0-9]+==ERROR|runtime error|deadly signal|uncaught|Timeout|out-of-memory|leak' "$log" | cut -c1-120)"
    failed=1
  fi
  printf '%-14s %6s %10s %8s %6s %6s  %s\n' "$t" "$seconds" "${runs:-?}" "${eps:-?}" "$seeds" "${cov:-?}" "$result"
done
if [[ $failed -ne 0 ]]; then
  echo "fuzz.sh: findings — inputs in build/fuzz/artifacts/, logs in build/fuzz/logs/" >&2
  exit 1
fi
echo "fuzz.sh: no findings"
