#!/usr/bin/env bash
# Installs the Debian 12 packages skillspace needs. Idempotent: installs only what is missing,
# runs `apt-get update` once and only when something is missing. Needs root (or sudo).
set -euo pipefail

packages=(
  build-essential cmake pkg-config git
  libsimbody-dev libeigen3-dev libnlopt-cxx-dev libsundials-dev
  libcli11-dev libtomlplusplus-dev nlohmann-json3-dev
  libgtest-dev googletest
  # JIT GEMM kernels for the networks (agent/mlp.cpp; optional for CMake, which falls back to Eigen)
  libxsmm-dev
  gnuplot-nox
  # A one-node SLURM on localhost for the batch-sweep integration test (tests/slurm/); no services are
  # enabled or started by the test, it runs the daemons itself.
  slurmctld slurmd slurm-client munge
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [[ ${#missing[@]} -eq 0 ]]; then
  echo "install-deps: all ${#packages[@]} packages present" >&2
  exit 0
fi

sudo=""
if [[ $(id -u) -ne 0 ]]; then
  command -v sudo >/dev/null || { echo "install-deps: need root or sudo to install: ${missing[*]}" >&2; exit 1; }
  sudo=sudo
fi
echo "install-deps: installing ${missing[*]}" >&2
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -q
# --no-install-recommends: libsundials-dev otherwise pulls ~140 packages (PETSc, hypre, MPI).
$sudo apt-get install -y -q --no-install-recommends "${missing[@]}"
