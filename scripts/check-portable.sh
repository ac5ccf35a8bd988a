#!/usr/bin/env bash
# The portable builds' promise (docs/DESIGN.md, "One rounding on every CPU"): built with -DSKILLSPACE_ARCH=
# x86-64-v3 (AVX2+FMA, libxsmm's hsw kernels fixed by the build) or x86-64-v4 (AVX-512, skx kernels), a seed
# trains to the same bytes on every CPU that runs the build. For each of the two that this CPU can run, this
# builds it into build-portable-ARCH/, runs a short two-goal unit pair (seed 0, 4,000 steps) and compares the
# SHA-256 of every CSV, training.csv without its wall-time column, with tests/golden/portable-two-goal-ARCH.sha256,
# which --update wrote on one machine (its first line names the CPU).
#   bash scripts/check-portable.sh                    # check both (exit 1 and the files that differ on a mismatch)
#   bash scripts/check-portable.sh --arch x86-64-v3   # check one
#   bash scripts/check-portable.sh --update [--arch A] # rewrite the golden files, after a change that moves the floats
# A mismatch means either that this CPU rounds otherwise (the promise fails here: report it with the CPU's
# `lscpu`) or that a change moved the learner's floats (then --update on a CPU that runs both, and say so in
# the commit).
set -euo pipefail
cd "$(dirname "$0")/.."
usage="use no argument to check, --update to rewrite the golden files, --arch x86-64-v3 or x86-64-v4 for one"
update=0
archs=(x86-64-v3 x86-64-v4)
while (($#)); do
  case "$1" in
    --update) update=1 ;;
    --arch)
      [[ ${2:-} == x86-64-v3 || ${2:-} == x86-64-v4 ]] ||
        { echo "check-portable.sh: --arch needs x86-64-v3 or x86-64-v4, got '${2:-}'" >&2; exit 2; }
      archs=("$2"); shift ;;
    *) echo "check-portable.sh: unknown argument '$1' ($usage)" >&2; exit 2 ;;
  esac
  shift
done
cpu="$(lscpu | sed -n 's/^Model name: *//p' | head -1), CPU family $(lscpu | sed -n 's/^CPU family: *//p')"
has() { local f; for f; do grep -qw "$f" /proc/cpuinfo || return 1; done; }
out=""
trap 'rm -rf "$out"' EXIT

# check ARCH FEATURES GEMM ISA: build, run, and compare (or --update) one portable build.
check() {
  local arch=$1 features=$2 gemm=$3 isa=$4
  local golden=tests/golden/portable-two-goal-$arch.sha256 build_dir=build-portable-$arch
  # shellcheck disable=SC2086
  if ! has $features; then
    echo "check-portable.sh: $arch skipped: this CPU lacks one of $features" >&2
    return 0
  fi
  cmake -S . -B "$build_dir" -DCMAKE_BUILD_TYPE=Release -DSKILLSPACE_ARCH="$arch" -DSKILLSPACE_GEMM_TARGET=auto \
    -DSKILLSPACE_BUILD_TESTS=OFF >/dev/null
  cmake --build "$build_dir" -j"${SKILLSPACE_JOBS:-$(nproc)}" --target skillspace
  out=$(mktemp -d)  # global, for the EXIT trap
  env -u LIBXSMM_TARGET "$build_dir/skillspace" run two-goal --out "$out/run" --seeds 0 --jobs 2 --quiet \
    --set env_steps=4000 >/dev/null
  local numerics
  numerics=$(grep -o '"numerics": "[^"]*"' "$out/run/manifest.json")
  if [[ $numerics != *"$isa; float GEMM: libxsmm JIT for $gemm, fixed by the build"* ]]; then
    echo "check-portable.sh: the $arch build's numerics are $numerics, not $isa with $gemm fixed by the build" >&2
    return 1
  fi
  local f hashes=""
  for f in "$out"/run/*.csv; do
    # training.csv's wall_time_s is the one column that is not a function of the seed.
    if [[ $(basename "$f") == training.csv ]]; then
      hashes+="$(awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == "wall_time_s") skip = i }
                 { line = ""; for (i = 1; i <= NF; i++) if (i != skip) line = line (line == "" ? "" : ",") $i; print line }' "$f" |
                 sha256sum | cut -d' ' -f1)  training.csv"$'\n'
    else
      hashes+="$(cd "$out/run" && sha256sum "$(basename "$f")")"$'\n'
    fi
  done
  rm -rf "$out"
  if ((update)); then
    mkdir -p "$(dirname "$golden")"
    { echo "# scripts/check-portable.sh --update on $cpu, $(date -u +%F); $numerics"; printf '%s' "$hashes"; } > "$golden"
    echo "check-portable.sh: wrote $golden" >&2
    return 0
  fi
  if [[ ! -f $golden ]]; then
    echo "check-portable.sh: $golden is missing (bash scripts/check-portable.sh --update --arch $arch makes it)" >&2
    return 2
  fi
  local differs
  differs=$(diff <(grep -v '^#' "$golden") <(printf '%s' "$hashes") | sed -n 's/^> [0-9a-f]*  //p' || true)
  if [[ -z $differs ]]; then
    echo "check-portable.sh: $arch: every CSV equals the golden run's ($(grep -vc '^#' "$golden") files;" \
         "$(sed -n 1p "$golden" | cut -c3-))" >&2
  else
    echo "check-portable.sh: the $arch build's two-goal run differs from $golden on this CPU ($cpu):" >&2
    printf '  differs: %s\n' $differs >&2
    echo "  either this CPU rounds otherwise (the promise fails here) or a change moved the floats (--update)" >&2
    return 1
  fi
}

# Called plainly, so that set -e stops at a failed build or run and a check's return code is the exit code.
for arch in "${archs[@]}"; do
  case $arch in
    x86-64-v3) check "$arch" "avx2 fma" hsw "AVX2+FMA" ;;
    x86-64-v4) check "$arch" "avx512f avx512bw avx512cd avx512dq avx512vl fma" skx "AVX-512+FMA" ;;
  esac
done
