#!/usr/bin/env bash
# The full learner update of `skillspace bench learner` (T = 4, 32 sequences x 8 steps, 1 action sample, paper
# sizes) against PyTorch doing the same update (scripts/bench_pytorch_update.py: the same layers, passes and
# Adam steps; its header lists the differences), PyTorch on OpenBLAS with one thread. The two run interleaved,
# ROUNDS times each; every run reports the median of 200 updates; the script prints the median of those
# medians, wall and thread-CPU time, and the ratio PyTorch / skillspace of each.
#
#   scripts/bench-vs-pytorch.sh [SKILLSPACE_BINARY]      (default build/skillspace; ROUNDS=5 in the environment)
#
# Installs python3-torch and libopenblas0-pthread (apt-get; needs root or sudo) if they are missing. Installing
# OpenBLAS would make it the system's libblas.so.3 / liblapack.so.3 (Simbody, and so skillspace, link them), so
# the script puts those two alternatives back to what they were and gives PyTorch OpenBLAS through
# LD_LIBRARY_PATH only. Debian's reference BLAS would make PyTorch about 6x slower.
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-build/skillspace}
rounds=${ROUNDS:-5}
[[ -x $bin ]] || { echo "bench-vs-pytorch: no executable $bin (run scripts/build.sh)" >&2; exit 2; }
python=/usr/bin/python3  # Debian's, the one python3-torch installs into
arch=$(dpkg --print-architecture | sed 's/amd64/x86_64/;s/arm64/aarch64/')-linux-gnu
openblas_dir=/usr/lib/$arch/openblas-pthread

installed() { dpkg-query -W -f='${Status}' "$1" 2>/dev/null | grep -q "install ok installed"; }
missing=()
for p in python3-torch libopenblas0-pthread; do installed "$p" || missing+=("$p"); done
if [[ ${#missing[@]} -gt 0 ]]; then
  sudo=""
  [[ $(id -u) -eq 0 ]] || sudo=sudo
  alternatives=(libblas.so.3-$arch liblapack.so.3-$arch)
  declare -A before
  # the alternative chosen: one link level (readlink -f gives the file behind it, which update-alternatives
  # does not know as an alternative)
  for a in "${alternatives[@]}"; do before[$a]=$(readlink "/etc/alternatives/$a" 2>/dev/null || true); done
  echo "bench-vs-pytorch: installing ${missing[*]}" >&2
  $sudo apt-get update -q >/dev/null
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -q --no-install-recommends "${missing[@]}" >/dev/null
  for a in "${alternatives[@]}"; do
    if [[ -n ${before[$a]} && $(readlink "/etc/alternatives/$a") != "${before[$a]}" ]]; then
      $sudo update-alternatives --set "$a" "${before[$a]}" >/dev/null
      echo "bench-vs-pytorch: kept $a at ${before[$a]}" >&2
    fi
  done
fi
[[ -e $openblas_dir/libblas.so.3 ]] || { echo "bench-vs-pytorch: $openblas_dir/libblas.so.3 missing" >&2; exit 1; }

torch_run() {
  LD_LIBRARY_PATH=$openblas_dir OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1 \
    "$python" scripts/bench_pytorch_update.py --tasks 4 --sequences 32 --sequence-length 8 --action-samples 1
}
# check once that PyTorch really runs on OpenBLAS
LD_LIBRARY_PATH=$openblas_dir "$python" - <<'EOF' >&2
import torch, re
maps = open("/proc/self/maps").read()
blas = sorted(set(m for m in re.findall(r"\S+lib(?:open)?blas\S*\.so\S*", maps)))
print("bench-vs-pytorch: torch", torch.__version__, "BLAS:", ", ".join(blas))
EOF

sk_wall=() sk_cpu=() pt_wall=() pt_cpu=()
for ((r = 1; r <= rounds; ++r)); do
  # skillspace: the full_update row (wall) and full_cpu (thread CPU time) of T=4, 32x8, M=1
  out=$(SKILLSPACE_LEARNER_BENCH="4:32x8:1" "$bin" bench learner)
  w=$(awk '/full_update/ {print $(NF-3)}' <<<"$out")
  c=$(awk '/full_cpu/ {print $(NF-3)}' <<<"$out")
  # PyTorch: median_us, cpu_us
  IFS=, read -r _ _ _ _ _ pw pc <<<"$(torch_run)"
  printf 'round %d: skillspace %8.1f us (cpu %8.1f)   pytorch %8.1f us (cpu %8.1f)\n' "$r" "$w" "$c" "$pw" "$pc"
  sk_wall+=("$w") sk_cpu+=("$c") pt_wall+=("$pw") pt_cpu+=("$pc")
done
median() { printf '%s\n' "$@" | sort -g | awk '{v[NR] = $1} END {print (NR % 2) ? v[(NR + 1) / 2] : 0.5 * (v[NR / 2] + v[NR / 2 + 1])}'; }
sw=$(median "${sk_wall[@]}") sc=$(median "${sk_cpu[@]}") pw=$(median "${pt_wall[@]}") pc=$(median "${pt_cpu[@]}")
echo "median of $rounds rounds (each the median of 200 updates), T=4, 32x8, M=1:"
printf '  skillspace %8.1f us wall  %8.1f us cpu\n' "$sw" "$sc"
printf '  pytorch    %8.1f us wall  %8.1f us cpu\n' "$pw" "$pc"
awk -v sw="$sw" -v sc="$sc" -v pw="$pw" -v pc="$pc" \
  'BEGIN {printf "  ratio pytorch/skillspace: %.2fx wall, %.2fx cpu\n", pw / sw, pc / sc}'
