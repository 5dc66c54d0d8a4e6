// One assertion for programmer errors (CONVENTIONS.md §10), in every build type: a
// broken internal invariant (an unbalanced instruction stream, a blend without its probe)
// is reported with where it was found and the function that found it, then the process
// aborts, as the rest of the pure layers already do for impossible states. Unlike
// `assert`, it does not vanish under NDEBUG (RelWithDebInfo and Release define it), so a
// release server stops at the broken invariant instead of evaluating garbage.
//
// Not for bad input: input is validated and answered with a Status (scene/status.h)
// before it reaches code that checks invariants.
#pragma once

#include <cstdio>
#include <cstdlib>

namespace dfm::detail {

[[noreturn]] inline void check_failed(const char* file, int line, const char* function, const char* condition,
                                      const char* message) {
  std::fprintf(stderr, "%s:%d: %s(): %s (failed: %s)\n", file, line, function, message, condition);
  std::abort();
}

}  // namespace dfm::detail

// DFM_CHECK(condition, "what must hold"): the message is a string literal stating the
// contract, e.g. DFM_CHECK(hd == 1, "unbalanced program").
#define DFM_CHECK(condition, message)                                                 \
  do {                                                                                \
    if (!(condition)) ::dfm::detail::check_failed(__FILE__, __LINE__, __func__, #condition, message); \
  } while (false)

// For a branch that must not be reached (an operation of the wrong role at this point).
#define DFM_UNREACHABLE(message) ::dfm::detail::check_failed(__FILE__, __LINE__, __func__, "unreachable", message)
