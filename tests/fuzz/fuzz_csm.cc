#include "fuzz_file.h"
#include "irmocap/io/csm.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  irmocap::fuzz::ExpectFileErrorOrSuccess(data, size, "input.csm", [](const auto& path) { irmocap::ReadCsm(path); });
  return 0;
}
