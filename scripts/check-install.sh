#!/usr/bin/env bash
# Installs the build tree into a temporary prefix and builds a tiny consumer project against it with
# find_package(skillspace): the proof that the installed package config works.
set -euo pipefail
cd "$(dirname "$0")/.."
prefix=$(mktemp -d)
consumer=$(mktemp -d)
trap 'rm -rf "$prefix" "$consumer"' EXIT
cmake --install build --prefix "$prefix" >/dev/null
cat > "$consumer/CMakeLists.txt" <<'CMAKE'
cmake_minimum_required(VERSION 3.22)
project(consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(skillspace REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE skillspace::skillspace_dynamics skillspace::skillspace_reports)
CMAKE
cat > "$consumer/main.cpp" <<'CPP'
#include <iostream>
#include "dynamics/point_mass.h"
#include "skillspace_version.h"
int main() {
  skillspace::dynamics::PointMass env{skillspace::dynamics::PointMassConfig{}};
  skillspace::Rng rng(0);
  env.reset(0, rng);
  const auto r = env.step(Eigen::Vector2d(1.0, 0.0));
  std::cout << "skillspace " << SKILLSPACE_VERSION << " consumer: x = " << r.observation[0] << "\n";
  return r.observation[0] > 0 ? 0 : 1;
}
CPP
cmake -S "$consumer" -B "$consumer/build" -DCMAKE_PREFIX_PATH="$prefix" >/dev/null
cmake --build "$consumer/build" -j"$(nproc)" >/dev/null
"$consumer/build/consumer"
