#!/usr/bin/env bash
# Fails when any C++ file in the tree differs from .clang-format's layout.
# Usage: scripts/check-format.sh [clang-format binary] [--fix]
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-clang-format}
mapfile -t files < <(git ls-files --cached --others --exclude-standard '*.h' '*.cc')
if [ "${2:-}" = "--fix" ]; then
  "$bin" -i "${files[@]}"
  exit 0
fi
"$bin" --dry-run --Werror "${files[@]}"
echo "format: ${#files[@]} files clean"
