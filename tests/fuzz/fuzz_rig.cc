#include "fuzz_file.h"
#include "irmocap/camera/rig.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  irmocap::fuzz::ExpectFileErrorOrSuccess(data, size, "rig.toml", [](const auto& path) { irmocap::Rig::Load(path); });
  return 0;
}
