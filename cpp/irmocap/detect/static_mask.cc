#include "irmocap/detect/static_mask.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace irmocap {
namespace {

// What is kept is bounded whatever the recording: a minute and a half at 100 frames/s (the
// empty volume needs a few seconds), and a frame with more spots than this is not empty anyway
// (its spots are not kept: a noisy sensor under a low threshold gives thousands).
constexpr uint64_t kMaxFrames = 10000;
constexpr size_t kMaxSpotsPerFrame = 256;

// `bits` grown by `margin` pixels (a square neighbourhood): rows first, then columns.
std::vector<uint8_t> Dilate(const std::vector<uint8_t>& bits, int width, int height, int margin) {
  if (margin <= 0) return bits;
  std::vector<uint8_t> rows(bits.size(), 0), out(bits.size(), 0);
  for (int y = 0; y < height; ++y) {
    const uint8_t* in = &bits[static_cast<size_t>(y) * width];
    uint8_t* o = &rows[static_cast<size_t>(y) * width];
    for (int x = 0; x < width; ++x) {
      if (in[x] == 0) continue;
      for (int k = std::max(0, x - margin); k <= std::min(width - 1, x + margin); ++k) o[k] = 1;
    }
  }
  for (int y = 0; y < height; ++y) {
    const uint8_t* in = &rows[static_cast<size_t>(y) * width];
    for (int x = 0; x < width; ++x) {
      if (in[x] == 0) continue;
      for (int k = std::max(0, y - margin); k <= std::min(height - 1, y + margin); ++k)
        out[static_cast<size_t>(k) * width + x] = 1;
    }
  }
  return out;
}

}  // namespace

void StaticMaskOptions::Check() const {
  auto fail = [](const std::string& message) { throw std::invalid_argument("StaticMaskOptions: " + message); };
  if (threshold < 1 || threshold > 255) fail("threshold must be in 1..255");
  if (!(min_bright_fraction > 0.0 && min_bright_fraction <= 1.0)) fail("min_bright_fraction must be in (0, 1]");
  if (margin_px < 0 || margin_px > 50) fail("margin_px must be in 0..50");
  if (!(max_wander_px > 0.0)) fail("max_wander_px must be positive");
  if (band_rows < 1 || band_rows > 1000) fail("band_rows must be in 1..1000");
}

uint64_t StaticMaskResult::EmptyFrames() const {
  return static_cast<uint64_t>(std::count(empty.begin(), empty.end(), uint8_t{1}));
}

static BlobDetectorOptions SpotDetectorOptions(int threshold) {
  BlobDetectorOptions options;
  options.threshold = threshold;
  options.min_area_px = 1.0;   // a hot pixel is a spot too
  options.max_area_px = 1e6;   // and so is a lamp
  options.min_roundness = 0.0;
  options.split_merged = false;
  return options;
}

StaticMaskLearner::StaticMaskLearner(int width, int height, StaticMaskOptions options)
    : options_(options), width_(width), height_(height), detector_((options.Check(), SpotDetectorOptions(options.threshold))) {
  if (width <= 0 || height <= 0) throw std::invalid_argument("StaticMaskLearner: the image size must be positive");
  bright_count_.assign(static_cast<size_t>(width) * static_cast<size_t>(height), 0);
}

void StaticMaskLearner::Add(const ImageView& image) {
  if (image.width != width_ || image.height != height_) {
    throw std::invalid_argument("StaticMaskLearner: a " + std::to_string(image.width) + " x " +
                                std::to_string(image.height) + " image among " + std::to_string(width_) + " x " +
                                std::to_string(height_) + " ones");
  }
  if (frames_ >= kMaxFrames) return;
  const auto threshold = static_cast<uint8_t>(options_.threshold);
  for (int y = 0; y < height_; ++y) {
    const uint8_t* row = image.Row(y);
    uint16_t* count = &bright_count_[static_cast<size_t>(y) * width_];
    for (int x = 0; x < width_; ++x) count[x] = static_cast<uint16_t>(count[x] + (row[x] >= threshold ? 1 : 0));
  }
  detector_.Detect(image, nullptr, &markers_);
  crowded_.push_back(markers_.size() > kMaxSpotsPerFrame ? 1 : 0);
  if (crowded_.back() == 0) {
    for (const Marker2D& m : markers_)
      spots_.push_back({static_cast<uint32_t>(frames_), static_cast<float>(m.pixel.x), static_cast<float>(m.pixel.y)});
  }
  ++frames_;
}

StaticMaskResult StaticMaskLearner::Finish() const {
  StaticMaskResult result;
  result.frames = frames_;
  result.empty.assign(frames_, 1);
  for (size_t f = 0; f < crowded_.size(); ++f)
    if (crowded_[f]) result.empty[f] = 0;
  if (frames_ == 0) return result;
  const size_t n = bright_count_.size();
  const double least = std::max(1.0, std::ceil(options_.min_bright_fraction * static_cast<double>(frames_) - 1e-9));
  std::vector<uint8_t> fixed(n, 0);
  for (size_t i = 0; i < n; ++i) fixed[i] = bright_count_[i] >= least ? 1 : 0;
  const std::vector<uint8_t> grown = Dilate(fixed, width_, height_, options_.margin_px);

  // Regions: 8-connected components of the grown static pixels, with their bounding boxes.
  std::vector<int32_t> region(n, -1);
  std::vector<MaskRect> boxes;
  std::vector<int32_t> stack;
  for (size_t start = 0; start < n; ++start) {
    if (grown[start] == 0 || region[start] >= 0) continue;
    const auto id = static_cast<int32_t>(boxes.size());
    const int sx = static_cast<int>(start % width_), sy = static_cast<int>(start / width_);
    MaskRect box{sx, sy, sx, sy};
    region[start] = id;
    stack.assign(1, static_cast<int32_t>(start));
    while (!stack.empty()) {
      const int32_t k = stack.back();
      stack.pop_back();
      const int x = k % width_, y = k / width_;
      box = {std::min(box.x0, x), std::min(box.y0, y), std::max(box.x1, x), std::max(box.y1, y)};
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          const int nx = x + dx, ny = y + dy;
          if (nx < 0 || ny < 0 || nx >= width_ || ny >= height_) continue;
          const size_t j = static_cast<size_t>(ny) * width_ + nx;
          if (grown[j] == 0 || region[j] >= 0) continue;
          region[j] = id;
          stack.push_back(static_cast<int32_t>(j));
        }
      }
    }
    boxes.push_back(box);
  }

  // Each region's spots: how far a spot's centre is from the same region's nearest spot half
  // the recording later tells a marker held still (it sways: a pixel or more) from a
  // reflection (sensor noise: hundredths). The median over the region's spots, so that a
  // marker passing through in a few frames does not count, nor two glints in one region.
  auto region_of = [&](const Spot& s) -> int32_t {
    const int x = std::clamp(static_cast<int>(std::lround(s.x)), 0, width_ - 1);
    const int y = std::clamp(static_cast<int>(std::lround(s.y)), 0, height_ - 1);
    return region[static_cast<size_t>(y) * width_ + x];
  };
  std::vector<size_t> frame_first(frames_ + 1, 0);  // spots_ are in frame order
  for (const Spot& s : spots_) ++frame_first[s.frame + 1];
  for (size_t f = 0; f < frames_; ++f) frame_first[f + 1] += frame_first[f];
  std::vector<std::vector<double>> distances(boxes.size());
  const uint64_t lag = std::max<uint64_t>(1, frames_ / 2);
  for (const Spot& s : spots_) {
    const int32_t r = region_of(s);
    if (r < 0) continue;
    const uint64_t later = (s.frame + lag) % frames_;
    double nearest = std::numeric_limits<double>::infinity();
    for (size_t j = frame_first[later]; j < frame_first[later + 1]; ++j)
      if (region_of(spots_[j]) == r)
        nearest = std::min(nearest, std::hypot(double{spots_[j].x} - s.x, double{spots_[j].y} - s.y));
    if (std::isfinite(nearest)) distances[static_cast<size_t>(r)].push_back(nearest);  // (not there then: no say)
  }
  std::vector<uint8_t> masked(boxes.size(), 1);
  for (size_t r = 0; r < boxes.size(); ++r) {
    std::vector<double>& d = distances[r];
    if (d.size() < 3) continue;
    std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
    if (d[d.size() / 2] > options_.max_wander_px) {
      masked[r] = 0;
      ++result.moving_spots;
    }
  }
  for (const Spot& s : spots_) {
    const int32_t r = region_of(s);
    if (r < 0 || masked[static_cast<size_t>(r)] == 0) result.empty[s.frame] = 0;
  }

  // Rectangles: each masked region cut into bands of band_rows rows, each band's extent.
  std::vector<size_t> first_band(boxes.size() + 1, 0);
  for (size_t r = 0; r < boxes.size(); ++r) {
    const size_t bands = masked[r] ? static_cast<size_t>((boxes[r].y1 - boxes[r].y0) / options_.band_rows + 1) : 0;
    first_band[r + 1] = first_band[r] + bands;
  }
  std::vector<MaskRect> bands(first_band.back(), MaskRect{std::numeric_limits<int>::max(), 0, -1, 0});
  for (int y = 0; y < height_; ++y) {
    for (int x = 0; x < width_; ++x) {
      const int32_t r = region[static_cast<size_t>(y) * width_ + x];
      if (r < 0 || masked[static_cast<size_t>(r)] == 0) continue;
      const size_t band_index = (y - boxes[static_cast<size_t>(r)].y0) / options_.band_rows;
      MaskRect& b = bands[first_band[static_cast<size_t>(r)] + band_index];
      if (b.x1 < 0) b.y0 = b.y1 = y;
      b.x0 = std::min(b.x0, x);
      b.x1 = std::max(b.x1, x);
      b.y1 = std::max(b.y1, y);
    }
  }
  std::vector<MaskRect> rects;
  for (size_t r = 0; r < boxes.size(); ++r) {
    const size_t first = rects.size();
    for (size_t k = first_band[r]; k < first_band[r + 1]; ++k) {
      const MaskRect& b = bands[k];
      if (b.x1 < 0) continue;
      MaskRect* last = rects.size() > first ? &rects.back() : nullptr;
      if (last != nullptr && last->x0 == b.x0 && last->x1 == b.x1 && last->y1 + 1 == b.y0) {
        last->y1 = b.y1;  // the band below is as wide: one rectangle
      } else {
        rects.push_back(b);
      }
    }
  }
  result.static_regions = static_cast<size_t>(std::count(masked.begin(), masked.end(), uint8_t{1}));
  result.mask = ImageMask(std::move(rects));
  result.masked_pixels = result.mask.MaskedPixels(width_, height_);
  return result;
}

}  // namespace irmocap
