#include "fuzz_file.h"
#include "irmocap/skeleton/mocap_config.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  irmocap::fuzz::ExpectFileErrorOrSuccess(data, size, "actor.mocap",
                                          [](const auto& path) { irmocap::MocapConfig::Load(path); });
  return 0;
}
