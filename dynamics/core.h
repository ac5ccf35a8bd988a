// What every module shares: the random generator type and the one check for internal invariants
// (docs/DESIGN.md, "Conventions", Errors). dynamics/environment.h includes it; agent/ includes it directly.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>

namespace skillspace {

// Every random number comes from a seeded generator passed in (no global state).
using Rng = std::mt19937_64;

namespace detail {
[[noreturn]] inline void invariantViolated(const char* file, int line, const char* condition,
                                           const std::string& message) {
  std::fprintf(stderr, "%s:%d: internal invariant violated: %s (%s)\n", file, line, message.c_str(), condition);
  std::abort();
}
}  // namespace detail

}  // namespace skillspace

// A broken internal invariant (a bug in the calling code, e.g. wrong shapes) aborts with file:line
// (SIGABRT) in every build type. `message` is a C string or std::string, built only when `cond` fails.
// User input is never checked with this: it throws.
#define SKILLSPACE_CHECK(cond, message)                                                     \
  do {                                                                                      \
    if (!(cond)) ::skillspace::detail::invariantViolated(__FILE__, __LINE__, #cond, (message)); \
  } while (0)
