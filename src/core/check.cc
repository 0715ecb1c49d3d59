#include "mimic/core/check.h"

#include <cstdio>
#include <cstdlib>

namespace mimic::internal {

void CheckFailed(const char* condition, const char* file, int line) {
  std::fprintf(stderr, "mimic: internal error: %s:%d: check failed: %s\n", file, line, condition);
  std::abort();
}

}  // namespace mimic::internal
