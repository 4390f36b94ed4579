/* Fuzz-target helper: an invariant that must hold for every accepted input. */
#pragma once

#include <cstdio>
#include <cstdlib>

/** Abort (a finding for libFuzzer) when cond is false. */
#define PCL_WGICP_FUZZ_CHECK(cond)                                                     \
  do {                                                                                 \
    if (!(cond)) {                                                                     \
      std::fprintf(                                                                    \
          stderr, "fuzz invariant failed: %s (%s:%d)\n", #cond, __FILE__, __LINE__);   \
      std::abort();                                                                    \
    }                                                                                  \
  } while (false)
