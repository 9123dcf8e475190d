#include "fuzz_file.h"
#include "irmocap/io/raw.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  irmocap::fuzz::ExpectFileErrorOrSuccess(data, size, "input.raw", [](const auto& path) { irmocap::ReadRaw(path); });
  return 0;
}
