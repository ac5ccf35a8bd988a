// Broken internal invariants abort with file:line (SIGABRT), in every build type (DESIGN.md,
// "Conventions": three kinds of failure). User input is never checked with this: it throws.
#pragma once

#include <cstdio>
#include <cstdlib>

#define SKILLSPACE_CHECK(cond, msg)                                                                 \
  do {                                                                                              \
    if (!(cond)) {                                                                                  \
      std::fprintf(stderr, "%s:%d: internal invariant violated: %s (%s)\n", __FILE__, __LINE__, #cond, \
                   msg);                                                                            \
      std::abort();                                                                                 \
    }                                                                                               \
  } while (0)
