#include "fuzz_file.h"
#include "irmocap/io/c3d.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  irmocap::fuzz::ExpectFileErrorOrSuccess(data, size, "input.c3d", [](const auto& path) { irmocap::ReadC3d(path); });
  return 0;
}
