#include "irmocap/util/cpu_features.h"

namespace irmocap {
namespace {

struct CpuFeatures {
  bool avx = false, avx2 = false;
};

const CpuFeatures& Detected() {
  static const CpuFeatures features = [] {
    CpuFeatures f;
#if defined(__GNUC__) && defined(__x86_64__)
    // __builtin_cpu_init first: a static initialiser may run before libgcc's own.
    __builtin_cpu_init();
    f.avx = __builtin_cpu_supports("avx") != 0;
    f.avx2 = __builtin_cpu_supports("avx2") != 0;
#endif
    return f;
  }();
  return features;
}

}  // namespace

bool CpuHasAvx() { return Detected().avx; }
bool CpuHasAvx2() { return Detected().avx2; }

}  // namespace irmocap
