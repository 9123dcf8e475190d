#include "irmocap/util/check.h"

#include <cstdio>
#include <cstdlib>

namespace irmocap::internal {

void AbortWithMessage(const char* file, int line, const std::string& message) {
  std::fprintf(stderr, "irmocap: %s:%d: %s\n", file, line, message.c_str());
  std::fflush(stderr);
  std::abort();
}

}  // namespace irmocap::internal
