#include "fuzz_file.h"
#include "irmocap/track/model_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  irmocap::fuzz::ExpectFileErrorOrSuccess(data, size, "models.toml",
                                          [](const auto& path) { irmocap::LoadModels(path); });
  return 0;
}
