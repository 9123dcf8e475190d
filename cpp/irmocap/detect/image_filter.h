#pragma once
// Optional pre-detection filter (SYSTEM.md §2.2): suppresses the static background (glints,
// lamps, reflective objects) learnt from frames of the empty volume, then stretches contrast.
//   out = saturate(gain * (in - strength * background - offset))
// strength 0 turns background suppression off; gain 1 and offset 0 leave contrast alone.
#include <cstdint>
#include <vector>

#include "irmocap/source/frame.h"

namespace irmocap {

struct ImageFilterOptions {
  double background_strength = 1.0;  // 0..2: how much of the learnt background to subtract
  double offset = 0.0;               // grey levels subtracted after the background
  double gain = 1.0;                 // contrast factor (> 0)
  int background_dilate_px = 1;      // grow the learnt background by this many pixels (tolerates jitter)
  void Check() const;  // throws std::invalid_argument naming the field and its allowed range
};

class ImageFilter {
 public:
  explicit ImageFilter(ImageFilterOptions options = {});

  // Adds an image of the empty volume to the background (per-pixel maximum).
  void LearnBackground(const ImageView& image);
  void ClearBackground();
  bool HasBackground() const { return !background_.empty(); }

  // Writes the filtered image to *out (resized on first use, then reused).
  void Apply(const ImageView& in, FrameBuffer* out);

  const ImageFilterOptions& options() const { return options_; }

 private:
  void BuildLookup();
  ImageFilterOptions options_;
  int width_ = 0, height_ = 0;
  std::vector<uint8_t> background_;  // learnt maximum, dilated
  std::vector<uint8_t> raw_max_;     // learnt maximum before dilation
  std::vector<uint8_t> scaled_background_;  // strength * background, precomputed
  uint8_t lookup_[256];              // gain/offset curve
};

}  // namespace irmocap
