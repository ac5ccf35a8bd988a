#!/usr/bin/env bash
# Builds the unit tests with sanitizers into build-<name>/ and runs them; any finding fails.
#   scripts/sanitize.sh address,undefined    (AddressSanitizer + UndefinedBehaviorSanitizer)
#   scripts/sanitize.sh thread               (ThreadSanitizer, for the threaded actors)
set -euo pipefail
cd "$(dirname "$0")/.."
san=${1:-address,undefined}
dir=build-${san//,/-}
cmake -S . -B "$dir" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSKILLSPACE_SANITIZE="$san" >/dev/null
cmake --build "$dir" -j"$(nproc)"
export ASAN_OPTIONS=${ASAN_OPTIONS:-abort_on_error=1:detect_leaks=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
export TSAN_OPTIONS=${TSAN_OPTIONS:-halt_on_error=1:second_deadlock_stack=1}
cd "$dir"
ctest -L "${SKILLSPACE_SANITIZE_LABELS:-unit}" -j"$(nproc)" --output-on-failure --timeout 900
