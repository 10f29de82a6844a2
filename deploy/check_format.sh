#!/usr/bin/env bash
# Formatting check: every C++ file of the repository is as .clang-format says.
# Exit 0 when it is, 1 with clang-format's diagnostics (file:line) when not.
# Fix with: deploy/check_format.sh --fix
set -euo pipefail
cd "$(dirname "$0")/.."
if git rev-parse --is-inside-work-tree >/dev/null 2>&1; then
  mapfile -t files < <(git ls-files '*.cpp' '*.hpp' '*.h' '*.cc')
else
  mapfile -t files < <(find agents common tests bench fuzz -name '*.cpp' -o -name '*.hpp' -o -name '*.h' 2>/dev/null)
fi
if [[ "${1:-}" == "--fix" ]]; then
  clang-format -i "${files[@]}"
  exit 0
fi
clang-format --dry-run --Werror "${files[@]}"
echo "check_format.sh: ${#files[@]} files formatted as .clang-format says"
