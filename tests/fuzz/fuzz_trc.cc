#include "fuzz_file.h"
#include "irmocap/io/trc.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  irmocap::fuzz::ExpectFileErrorOrSuccess(data, size, "input.trc", [](const auto& path) { irmocap::ReadTrc(path); });
  return 0;
}
