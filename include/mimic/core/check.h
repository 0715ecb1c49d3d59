// Invariants: conditions that hold whatever the user gives, so that a
// failure is a bug in mimic, not bad input (that is mimic::Error, error.h).
// Unlike assert, MIMIC_CHECK stays in Release builds (which define NDEBUG):
// a broken invariant stops the program with its place instead of computing
// on garbage. Cheap conditions only; not for hot loops.
#pragma once

namespace mimic::internal {

// Prints "mimic: internal error: FILE:LINE: check failed: CONDITION" to
// stderr and aborts.
[[noreturn]] void CheckFailed(const char* condition, const char* file, int line);

}  // namespace mimic::internal

#define MIMIC_CHECK(condition)        \
  ((condition) ? static_cast<void>(0) \
               : ::mimic::internal::CheckFailed(#condition, __FILE__, __LINE__))
