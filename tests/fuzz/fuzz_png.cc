// A recorded camera image, decoded as the replay source decodes it: whatever the bytes, the
// decoder returns (decoded, unreadable with a reason, or another image) -- never a crash, a
// write beyond the frame buffer, a hang or a message printed by libpng.
#include <vector>

#include "fuzz_file.h"
#include "irmocap/source/png_reader.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  constexpr uint32_t kWidth = 64, kHeight = 48;  // the seeds' size: a header of another is refused early
  std::vector<uint8_t> pixels(kWidth * kHeight);
  const irmocap::PngDecodeResult result =
      irmocap::DecodeGreyPng(std::span<const uint8_t>(data, size), kWidth, kHeight, pixels.data(), kWidth);
  if (result.status == irmocap::PngDecodeResult::Status::kUnreadable && result.problem.empty()) {
    irmocap::fuzz::Fail("an unreadable PNG without a reason");
  }
  return 0;
}
