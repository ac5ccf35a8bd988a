#!/usr/bin/env bash
# The portable build's promise (docs/DESIGN.md, "One rounding on every CPU"): built with
# -DSKILLSPACE_ARCH=x86-64-v3 (AVX2+FMA, libxsmm's hsw kernels fixed by the build), a seed trains to the same
# bytes on every CPU that runs it. This builds it into build-portable/, runs a short two-goal unit pair
# (seed 0, 4,000 steps) and compares the SHA-256 of every CSV, training.csv without its wall-time column,
# with tests/golden/portable-two-goal.sha256, which --update wrote on one machine (its first line names the CPU).
#   bash scripts/check-portable.sh            # check (exit 1 and the files that differ on a mismatch)
#   bash scripts/check-portable.sh --update   # rewrite the golden file, after a change that moves the floats
# A mismatch means either that this CPU rounds otherwise (the promise fails here: report it with the CPU's
# `lscpu`) or that a change moved the learner's floats (then --update, and say so in the commit).
set -euo pipefail
cd "$(dirname "$0")/.."
golden=tests/golden/portable-two-goal.sha256
update=0
case "${1:-}" in
  "") ;;
  --update) update=1 ;;
  *) echo "check-portable.sh: unknown argument '$1' (use no argument to check, --update to rewrite $golden)" >&2
     exit 2 ;;
esac
if ! grep -qw avx2 /proc/cpuinfo || ! grep -qw fma /proc/cpuinfo; then
  echo "check-portable.sh: skipped: this CPU has no AVX2 and FMA, which the x86-64-v3 build needs" >&2
  exit 0
fi
build_dir=${SKILLSPACE_PORTABLE_BUILD_DIR:-build-portable}
cmake -S . -B "$build_dir" -DCMAKE_BUILD_TYPE=Release -DSKILLSPACE_ARCH=x86-64-v3 -DSKILLSPACE_GEMM_TARGET=auto \
  -DSKILLSPACE_BUILD_TESTS=OFF >/dev/null
cmake --build "$build_dir" -j"${SKILLSPACE_JOBS:-$(nproc)}" --target skillspace
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
env -u LIBXSMM_TARGET "$build_dir/skillspace" run two-goal --out "$out/run" --seeds 0 --jobs 2 --quiet \
  --set env_steps=4000 >/dev/null
numerics=$(grep -o '"numerics": "[^"]*"' "$out/run/manifest.json")
case "$numerics" in
  *"AVX2+FMA; float GEMM: libxsmm JIT for hsw, fixed by the build"*) ;;
  *) echo "check-portable.sh: the portable build's numerics are $numerics, not AVX2+FMA with hsw fixed by the build" >&2
     exit 1 ;;
esac
# training.csv's wall_time_s is the one column that is not a function of the seed.
hashes() {
  local f
  for f in "$out"/run/*.csv; do
    if [[ $(basename "$f") == training.csv ]]; then
      awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == "wall_time_s") skip = i }
               { line = ""; for (i = 1; i <= NF; i++) if (i != skip) line = line (line == "" ? "" : ",") $i; print line }' "$f" |
        sha256sum | sed "s|-\$|$(basename "$f")|"
    else
      (cd "$out/run" && sha256sum "$(basename "$f")")
    fi
  done
}
if ((update)); then
  mkdir -p "$(dirname "$golden")"
  { echo "# scripts/check-portable.sh --update on $(lscpu | sed -n 's/^Model name: *//p' | head -1), CPU family $(lscpu | sed -n 's/^CPU family: *//p'), $(date -u +%F); $numerics"
    hashes; } > "$golden"
  echo "check-portable.sh: wrote $golden" >&2
  exit 0
fi
if [[ ! -f $golden ]]; then
  echo "check-portable.sh: $golden is missing (bash scripts/check-portable.sh --update makes it)" >&2
  exit 2
fi
if diff <(grep -v '^#' "$golden") <(hashes) > "$out/diff"; then
  echo "check-portable.sh: every CSV equals the golden run's ($(grep -vc '^#' "$golden") files; $(sed -n 1p "$golden" | cut -c3-))" >&2
else
  echo "check-portable.sh: the portable build's two-goal run differs from $golden on this CPU" \
       "($(lscpu | sed -n 's/^Model name: *//p' | head -1)):" >&2
  grep '^>' "$out/diff" | awk '{print "  differs: " $3}' >&2
  echo "  either this CPU rounds otherwise (the promise fails here) or a change moved the floats (--update)" >&2
  exit 1
fi
