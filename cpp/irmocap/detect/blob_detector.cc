#include "irmocap/detect/blob_detector.h"
#include "irmocap/util/cpu_features.h"

#include <cmath>
#include <iostream>
#include <stdexcept>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#if defined(__SSE2__) && defined(__GNUC__) && defined(__x86_64__)
#include <immintrin.h>
#define IRMOCAP_DETECT_AVX2 1  // FindForeground skips dark pixels 128 at a time with AVX2, chosen at run time
#endif

namespace irmocap {
namespace {

#if defined(IRMOCAP_DETECT_AVX2)
const bool kHasAvx2 = CpuHasAvx2();

// The first x from `x` on, in steps of 128, whose next 128 pixels are not all below threshold
// (or fewer than 128 remain): the dark stretch before a blob in a quarter of the SSE2 loop's
// instructions. The caller's scan then finds the foreground pixel itself, so it finds the same one.
__attribute__((target("avx2"))) int SkipDarkAvx2(const uint8_t* row, int x, int width, uint8_t threshold) {
  const __m256i t = _mm256_set1_epi8(static_cast<char>(threshold));
  for (; x + 128 <= width; x += 128) {
    const auto* p = reinterpret_cast<const __m256i*>(row + x);
    const __m256i a = _mm256_loadu_si256(p), b = _mm256_loadu_si256(p + 1);
    const __m256i c = _mm256_loadu_si256(p + 2), d = _mm256_loadu_si256(p + 3);
    const __m256i m = _mm256_max_epu8(_mm256_max_epu8(a, b), _mm256_max_epu8(c, d));
    if (_mm256_movemask_epi8(_mm256_cmpeq_epi8(_mm256_max_epu8(m, t), m)) != 0) break;  // some pixel >= t
  }
  return x;
}
#endif

// First x in [x, width) with row[x] >= threshold, or width.
inline int FindForeground(const uint8_t* row, int x, int width, uint8_t threshold) {
#if defined(IRMOCAP_DETECT_AVX2)
  if (kHasAvx2 && x + 128 <= width) x = SkipDarkAvx2(row, x, width, threshold);
#endif
#if defined(__SSE2__)
  const __m128i t = _mm_set1_epi8(static_cast<char>(threshold));
  // Most of an IR image is dark: skip 64 bytes per step while their maximum is below threshold.
  for (; x + 64 <= width; x += 64) {
    const auto* p = reinterpret_cast<const __m128i*>(row + x);
    const __m128i a = _mm_loadu_si128(p), b = _mm_loadu_si128(p + 1), c = _mm_loadu_si128(p + 2), d = _mm_loadu_si128(p + 3);
    const __m128i m = _mm_max_epu8(_mm_max_epu8(a, b), _mm_max_epu8(c, d));
    if (_mm_movemask_epi8(_mm_cmpeq_epi8(_mm_max_epu8(m, t), m)) != 0) {
      // The first foreground pixel of the 64, from their four masks at once (v >= t).
      auto mask = [&](__m128i v) {
        return static_cast<uint64_t>(static_cast<unsigned>(_mm_movemask_epi8(_mm_cmpeq_epi8(_mm_max_epu8(v, t), v))));
      };
      return x + __builtin_ctzll(mask(a) | mask(b) << 16 | mask(c) << 32 | mask(d) << 48);
    }
  }
  for (; x + 16 <= width; x += 16) {
    const __m128i v = _mm_loadu_si128(reinterpret_cast<const __m128i*>(row + x));
    const int mask = _mm_movemask_epi8(_mm_cmpeq_epi8(_mm_max_epu8(v, t), v));  // v >= t
    if (mask != 0) return x + __builtin_ctz(static_cast<unsigned>(mask));
  }
  if (x < width && width >= 16) {  // the last 16 of the row, without the ones before x
    const int start = width - 16;
    const __m128i v = _mm_loadu_si128(reinterpret_cast<const __m128i*>(row + start));
    const unsigned mask = static_cast<unsigned>(_mm_movemask_epi8(_mm_cmpeq_epi8(_mm_max_epu8(v, t), v))) &
                          ~((1u << (x - start)) - 1u);
    return mask != 0 ? start + __builtin_ctz(mask) : width;
  }
#endif
  for (; x < width; ++x)
    if (row[x] >= threshold) return x;
  return width;
}

// First x in [x, width) with row[x] < threshold, or width.
inline int FindBackground(const uint8_t* row, int x, int width, uint8_t threshold) {
  for (; x < width; ++x)
    if (row[x] < threshold) return x;
  return width;
}

// A run's integer sums: weight (grey - threshold + 1), weight * x, weight * x^2, and its brightest grey.
struct RunSums {
  int64_t w = 0, wx = 0, wxx = 0;
  uint8_t peak = 0;
};

// The run that starts at x0 (row[x0] >= threshold) and ends before `limit`: its end, and its sums.
inline int MeasureRun(const uint8_t* row, int x0, int limit, int width, uint8_t threshold, RunSums* sums) {
#if defined(__SSE2__)
  // Most runs of a marker are shorter than 16 pixels: one load gives the run's end and its sums
  // (no loop whose exit the branch predictor misses). The sums are integers, exact in any order.
  if (x0 + 16 <= width) {
    const __m128i v = _mm_loadu_si128(reinterpret_cast<const __m128i*>(row + x0));
    const __m128i t = _mm_set1_epi8(static_cast<char>(threshold));
    unsigned background = ~static_cast<unsigned>(_mm_movemask_epi8(_mm_cmpeq_epi8(_mm_max_epu8(v, t), v))) & 0xFFFFu;
    if (limit - x0 < 16) background |= 0xFFFFu << (limit - x0);  // masked pixels end the run too
    if (background != 0) {
      const int length = __builtin_ctz(background);
      const __m128i lane = _mm_setr_epi8(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
      const __m128i in_run = _mm_cmpgt_epi8(_mm_set1_epi8(static_cast<char>(length)), lane);
      const __m128i grey = _mm_and_si128(v, in_run);
      const __m128i weight = _mm_and_si128(_mm_subs_epu8(v, _mm_set1_epi8(static_cast<char>(threshold - 1))), in_run);
      const __m128i zero = _mm_setzero_si128();
      const __m128i sad = _mm_sad_epu8(weight, zero);
      const __m128i w_lo = _mm_unpacklo_epi8(weight, zero), w_hi = _mm_unpackhi_epi8(weight, zero);
      const __m128i j_lo = _mm_setr_epi16(0, 1, 2, 3, 4, 5, 6, 7), j_hi = _mm_setr_epi16(8, 9, 10, 11, 12, 13, 14, 15);
      const __m128i jj_lo = _mm_setr_epi16(0, 1, 4, 9, 16, 25, 36, 49);
      const __m128i jj_hi = _mm_setr_epi16(64, 81, 100, 121, 144, 169, 196, 225);
      __m128i wj = _mm_add_epi32(_mm_madd_epi16(w_lo, j_lo), _mm_madd_epi16(w_hi, j_hi));
      __m128i wjj = _mm_add_epi32(_mm_madd_epi16(w_lo, jj_lo), _mm_madd_epi16(w_hi, jj_hi));
      wj = _mm_add_epi32(wj, _mm_shuffle_epi32(wj, _MM_SHUFFLE(1, 0, 3, 2)));
      wj = _mm_add_epi32(wj, _mm_shuffle_epi32(wj, _MM_SHUFFLE(2, 3, 0, 1)));
      wjj = _mm_add_epi32(wjj, _mm_shuffle_epi32(wjj, _MM_SHUFFLE(1, 0, 3, 2)));
      wjj = _mm_add_epi32(wjj, _mm_shuffle_epi32(wjj, _MM_SHUFFLE(2, 3, 0, 1)));
      __m128i peak = _mm_max_epu8(grey, _mm_srli_si128(grey, 8));
      peak = _mm_max_epu8(peak, _mm_srli_si128(peak, 4));
      peak = _mm_max_epu8(peak, _mm_srli_si128(peak, 2));
      peak = _mm_max_epu8(peak, _mm_srli_si128(peak, 1));
      // Pixel x0 + j: weight * x = weight * x0 + weight * j, weight * x^2 likewise.
      const int64_t w = _mm_cvtsi128_si32(sad) + _mm_extract_epi16(sad, 4);
      const int64_t sum_j = _mm_cvtsi128_si32(wj), sum_jj = _mm_cvtsi128_si32(wjj);
      sums->w = w;
      sums->wx = w * x0 + sum_j;
      sums->wxx = w * x0 * x0 + 2 * sum_j * x0 + sum_jj;
      sums->peak = static_cast<uint8_t>(_mm_cvtsi128_si32(peak) & 0xFF);
      return x0 + length;
    }
  }
#endif
  const int x1 = FindBackground(row, x0, limit, threshold);
  const int weight_offset = threshold - 1;
  int64_t sw = 0, swx = 0, swxx = 0;
  uint8_t peak = 0;
  for (int i = x0; i < x1; ++i) {
    const int64_t w = row[i] - weight_offset;
    sw += w;
    swx += w * i;
    swxx += w * i * i;
    if (row[i] > peak) peak = row[i];
  }
  sums->w = sw;
  sums->wx = swx;
  sums->wxx = swxx;
  sums->peak = peak;
  return x1;
}


// A small blob flagged merged by its shape may be one marker a limb cuts: its pixels are then
// lopsided across its narrow axis (flat on the cut side), while two touching markers are
// symmetric about their middle. Rendered walks (2 cameras, ~1 px discs): |skewness| along the
// narrow axis <= 0.08 for 95 % of merged pairs, median 0.31 for cut discs. The centroid of a cut
// disc lies on its visible part, off the centre along that axis by about kCutDiscShift x radius x
// (1 - roundness) (fitted there: 0.258 -> 0.111 px RMS).
constexpr double kMaxCutDiscAreaPx = 30.0;     // larger blobs are the splitter's (crescent fit)
constexpr double kMinCutDiscRoundness = 0.66;  // thinner: a sliver, less than half a disc (0.3-0.65)
constexpr double kCutDiscSkewness = 0.15;
// A thinner blob (a sliver, roundness kMinPredictedCutDiscRoundness .. kMinCutDiscRoundness) is
// taken for one cut disc without a prediction only when it is far more lopsided, as a sliver is
// (its centroid lies further off the centre, so a wrong side costs more; the 2-camera misses of a
// hockey shot were such slivers, left uncentred, 6-8 mm off in depth). Surveyed on the rendered
// walks' 2-camera takes with body occlusion (every blob that might be one cut disc, matched to
// the truth): of the blobs with roundness 0.5-0.58 and |skewness| >= 0.5 all 223 held one marker
// (placed 0.32 px median, 0.60 p90 from its centre; the side right in every one); of 0.58-0.66
// and >= 0.3, 548 of 549.
constexpr double kSliverSkewness = 0.5;
constexpr double kCutDiscShift = 0.6;
constexpr double kCutDiscUncertaintyPx = 0.12;
// With the one marker the previous frames predict inside the blob (and no other), the blob is that
// marker whatever its skewness: the prediction tells which side the limb cut (a cut disc barely
// lopsided, |skewness| < 0.15, gives its side by skewness only half the time: 0.20 px RMS against
// 0.10 from the prediction's side on PiG One's 2-camera render), and a thinner blob down to
// kMinPredictedCutDiscRoundness is still half a disc (0.18 px RMS at roundness 0.5-0.66). The centre
// must lie within kPredictedCutDiscGatePx of the prediction (a sliver's estimate does not; 0.5 took
// a touching pair for one marker on a rendered walk), and nearer to it than what the splitter
// gives (its centroid, for a blob barely cut whose shape is no cut's; two halves of a cut disc).
constexpr double kMinPredictedCutDiscRoundness = 0.5;
constexpr double kPredictedCutDiscGatePx = 0.45;
// A small blob flagged merged that is neither lopsided enough to tell its side, nor split, nor has
// more than one marker predicted inside it, nor was centred by the one predicted (none followed there
// yet: a marker coming out from behind a limb, or missed in the frames before; or a prediction its
// cut-disc centre does not meet) stays merged, with the uncertainty of one cut disc centred at its
// centroid: the shift the cut-disc model gives (the centre lies that far to one side or the other,
// kCutDiscShift x radius x (1 - roundness)). The reconstruction may use it as one marker's view
// whose centre is not known (Marker2D::MayBeOneCutDisc): it weighs little among three or more views
// and never confirms a point of two (it may be two touching markers, and of two views its error
// along the epipolar line is depth).

// A part of a split blob holding less than this share of the flux of the blob's brightest part is
// a sliver the body leaves of a marker beside a whole one (or a wisp of noise), not a disc: its
// fitted centre lies about a pixel or more off the marker's. Rendered walks under occlusion and
// blur (2 and 4 cameras, 9069 split parts): below 0.12 all 16 parts were > 1 px off (3-17 % of
// their discs visible), 0.12-0.15 10 of 19 (the others 0.8-1 px off but one, slivers too), 0.15-0.2
// 18 of 42 with 7 right parts of markers at least half visible. Such a part gives no position, so
// no 3D point is made of it (with 4 cameras one was confirmed with a recentred view of its marker
// in another camera, 7.8 mm off).
constexpr double kSliverFluxShare = 0.15;

// The narrow axis of a blob of second moments sxx, syy, sxy (a unit vector: the eigenvector of the
// smaller moment, in its better conditioned form) and that moment; false when the blob is too thin
// or round to tell.
bool NarrowAxis(double sxx, double syy, double sxy, Vec2d* axis, double* minor) {
  const double half_trace = 0.5 * (sxx + syy);
  *minor = half_trace - std::sqrt(std::max(0.0, 0.25 * (sxx - syy) * (sxx - syy) + sxy * sxy));
  if (!(*minor > 1e-6)) return false;
  const Vec2d v = std::abs(sxy) + std::abs(*minor - sxx) >= std::abs(*minor - syy) + std::abs(sxy) ? Vec2d(sxy, *minor - sxx)
                                                                                                  : Vec2d(*minor - syy, sxy);
  const double norm = glm::length(v);
  if (!(norm > 1e-12)) return false;
  *axis = v / norm;
  return true;
}

// The centre of a cut disc (one marker a limb cuts): its centroid moved across its narrow axis to
// the flat side. `side_hint` (optional): a point on the side the centre lies (the prediction);
// without it the blob must be lopsided enough to tell its side itself.
bool CutDiscCentre(const ImageView& image, int threshold, const PixelBox& box, double cx, double cy, double sxx,
                   double syy, double sxy, double area_px, double roundness, const Vec2d* side_hint, double min_skewness,
                   Vec2d* centre) {
  double minor = 0.0;
  Vec2d axis;
  if (!NarrowAxis(sxx, syy, sxy, &axis, &minor)) return false;
  double sum_w = 0.0, sum_t3 = 0.0;
  for (int y = box.y0; y <= box.y1; ++y) {
    const uint8_t* row = image.Row(y);
    for (int x = box.x0; x <= box.x1; ++x) {
      if (row[x] < threshold) continue;
      const double w = row[x] - threshold + 1;
      const double t = (x - cx) * axis.x + (y - cy) * axis.y;
      sum_w += w;
      sum_t3 += w * t * t * t;
    }
  }
  const double skewness = sum_t3 / sum_w / (minor * std::sqrt(minor));
  const double shift = kCutDiscShift * std::sqrt(area_px / 3.14159265358979) * (1.0 - roundness);
  double towards;  // +1: the centre lies along +axis from the centroid
  if (std::abs(skewness) >= min_skewness) {
    towards = skewness > 0.0 ? -1.0 : 1.0;  // the long tail points away from the cut
  } else if (side_hint != nullptr) {
    towards = (side_hint->x - cx) * axis.x + (side_hint->y - cy) * axis.y >= 0.0 ? 1.0 : -1.0;
  } else {
    return false;
  }
  *centre = Vec2d(cx, cy) + towards * shift * axis;
  return true;
}

}  // namespace

void BlobDetectorOptions::Check() const {
  auto fail = [](const char* message) { throw std::invalid_argument(std::string("BlobDetectorOptions: ") + message); };
  if (threshold < 1 || threshold > 255) return fail("threshold must be in 1..255");
  if (!(min_area_px >= 1.0)) return fail("min_area_px must be at least 1");
  if (!(max_area_px >= min_area_px)) return fail("max_area_px must be at least min_area_px");
  if (!(min_roundness >= 0.0 && min_roundness <= 1.0)) return fail("min_roundness must be in [0, 1]");
  if (!(merged_roundness >= min_roundness && merged_roundness <= 1.0))
    return fail("merged_roundness must be in [min_roundness, 1]");
  if (max_blobs == 0) return fail("max_blobs must be positive");
  if (max_markers_per_blob < 2 || max_markers_per_blob > 6) return fail("max_markers_per_blob must be in 2..6");
}

BlobDetector::BlobDetector(BlobDetectorOptions options) { set_options(options); }

void BlobDetector::set_options(const BlobDetectorOptions& options) {
  options.Check();
  options_ = options;
  BlobSplitterOptions split_options;
  split_options.max_markers = options.max_markers_per_blob;
  split_options.crescents = options.crescents;
  splitter_.set_options(split_options);
  splitter_.Reserve(options.max_area_px);
}

void BlobDetector::set_mask(ImageMask mask) {
  mask_ = std::move(mask);
  mask_width_ = mask_height_ = 0;  // built for the next image's size
  mask_rows_ = MaskedRows();
  walls_.reserve(4);
}

bool BlobDetector::MaskWallsBeside(const PixelBox& box, std::vector<PixelWall>* walls) const {
  walls->clear();
  bool touches = false;
  for (const MaskRect& r : mask_.rects()) {
    if (r.x0 > box.x1 + 1 || r.x1 < box.x0 - 1 || r.y0 > box.y1 + 1 || r.y1 < box.y0 - 1) continue;
    const bool rows_meet = r.y0 <= box.y1 && r.y1 >= box.y0, columns_meet = r.x0 <= box.x1 && r.x1 >= box.x0;
    PixelWall wall;
    if (box.x1 < r.x0 && rows_meet) {
      wall = {1.0, 0.0, r.x0 - 0.5};
    } else if (box.x0 > r.x1 && rows_meet) {
      wall = {-1.0, 0.0, -(r.x1 + 0.5)};
    } else if (box.y1 < r.y0 && columns_meet) {
      wall = {0.0, 1.0, r.y0 - 0.5};
    } else if (box.y0 > r.y1 && columns_meet) {
      wall = {0.0, -1.0, -(r.y1 + 0.5)};
    } else {
      // Only a corner of the box meets the rectangle, or the rectangle reaches into the box
      // (the blob wraps it): no one straight side cuts the blob.
      touches = touches || (rows_meet && columns_meet);
      continue;
    }
    touches = true;
    const bool known = std::any_of(walls->begin(), walls->end(), [&](const PixelWall& w) {
      return w.nx == wall.nx && w.ny == wall.ny && w.c == wall.c;
    });
    if (!known && walls->size() < 4) walls->push_back(wall);
  }
  return touches;
}

int BlobDetector::FindRoot(int label) {
  while (parent_[static_cast<size_t>(label)] != label) {
    parent_[static_cast<size_t>(label)] = parent_[static_cast<size_t>(parent_[static_cast<size_t>(label)])];
    label = parent_[static_cast<size_t>(label)];
  }
  return label;
}

const std::vector<Vec2d>* BlobDetector::PredictedIn(const PixelBox& box, const std::vector<Vec2d>& predicted_px) {
  predicted_in_blob_.clear();
  for (const Vec2d& p : predicted_px)
    if (p.x >= box.x0 - 1.0 && p.x <= box.x1 + 1.0 && p.y >= box.y0 - 1.0 && p.y <= box.y1 + 1.0)
      predicted_in_blob_.push_back(p);
  return predicted_in_blob_.empty() ? nullptr : &predicted_in_blob_;
}

void BlobDetector::Detect(const ImageView& image, const CameraModel* camera, std::vector<Marker2D>* markers,
                          const std::vector<Vec2d>* predicted_px) {
  markers->clear();
  if (split_.capacity() < 8) split_.reserve(8);  // (a copied detector has no spare room)
  if (predicted_px != nullptr && predicted_in_blob_.capacity() < predicted_px->size())
    predicted_in_blob_.reserve(std::max<size_t>(64, predicted_px->size()));
  previous_runs_.clear();
  parent_.clear();
  moments_.clear();
  ++stats_.frames;
  const auto threshold = static_cast<uint8_t>(options_.threshold);
  const bool masked = !mask_.empty();
  if (masked && walls_.capacity() < 4) walls_.reserve(4);  // (a copied detector has no spare room)
  if (masked && (mask_width_ != image.width || mask_height_ != image.height)) {
    mask_.Check(image.width, image.height);  // (a mask for another camera's size)
    mask_rows_.Build(mask_, image.width, image.height);
    mask_width_ = image.width;
    mask_height_ = image.height;
  }

  for (int y = 0; y < image.height; ++y) {
    const uint8_t* row = image.Row(y);
    current_runs_.clear();
    size_t p = 0;  // first previous run that may still touch
    int x = 0;
    const MaskedRows::Span* span = masked ? mask_rows_.begin(y) : nullptr;
    const MaskedRows::Span* const spans_end = masked ? mask_rows_.end(y) : nullptr;
    while (true) {
      x = FindForeground(row, x, image.width, threshold);
      if (x >= image.width) break;
      int run_limit = image.width;
      if (span != spans_end) {  // masked pixels are background
        while (span != spans_end && span->x1 <= x) ++span;
        if (span != spans_end && span->x0 <= x) {
          x = span->x1;
          if (x >= image.width) break;
          continue;
        }
        if (span != spans_end) run_limit = span->x0;
      }
      const int x0 = x;
      // Moments of this run: integer sums over the run (exact), converted once.
      RunSums sums;
      x = MeasureRun(row, x0, run_limit, image.width, threshold, &sums);
      const int x1 = x;
      Moments m;
      m.peak = sums.peak;
      m.w = static_cast<double>(sums.w);
      m.wx = static_cast<double>(sums.wx);
      m.wxx = static_cast<double>(sums.wxx);
      m.wy = m.w * y;
      m.wyy = m.w * y * y;
      m.wxy = m.wx * y;
      m.area = x1 - x0;
      m.box = {x0, y, x1 - 1, y};
      // 8-connectivity: previous runs overlapping [x0-1, x1] join this one.
      int label = -1;
      while (p < previous_runs_.size() && previous_runs_[p].x1 < x0) ++p;  // ends before x0-1+1
      for (size_t q = p; q < previous_runs_.size() && previous_runs_[q].x0 <= x1; ++q) {
        const int root = FindRoot(previous_runs_[q].label);
        if (label < 0) {
          label = root;
        } else if (root != label) {
          parent_[static_cast<size_t>(root)] = label;  // merge: moments of `root` are summed at the end
        }
      }
      if (label < 0) {
        label = static_cast<int>(parent_.size());
        parent_.push_back(label);
        moments_.emplace_back();
        moments_.back().box = {x0, y, x1 - 1, y};
        moments_.back().seed_x = x0;
        moments_.back().seed_y = y;
      }
      moments_[static_cast<size_t>(label)].Add(m);
      current_runs_.push_back({x0, x1, label});
      if (x >= image.width) break;
    }
    std::swap(previous_runs_, current_runs_);
  }

  // Fold each label's own runs into its final root (labels joined by a later row).
  for (size_t i = 0; i < parent_.size(); ++i) {
    const int root = FindRoot(static_cast<int>(i));
    if (static_cast<size_t>(root) == i) continue;
    moments_[static_cast<size_t>(root)].Add(moments_[i]);
  }

  for (size_t i = 0; i < parent_.size(); ++i) {
    if (parent_[i] != static_cast<int>(i)) continue;
    const Moments& m = moments_[i];
    if (m.area < options_.min_area_px || m.area > options_.max_area_px) {
      ++stats_.rejected_area;
      continue;
    }
    const double cx = m.wx / m.w, cy = m.wy / m.w;
    const double sxx = m.wxx / m.w - cx * cx, syy = m.wyy / m.w - cy * cy, sxy = m.wxy / m.w - cx * cy;
    const double half_trace = 0.5 * (sxx + syy);
    const double disc = std::sqrt(std::max(0.0, 0.25 * (sxx - syy) * (sxx - syy) + sxy * sxy));
    const double major = half_trace + disc, minor = std::max(0.0, half_trace - disc);
    const double roundness = major > 0.0 ? std::sqrt(minor / major) : 1.0;
    Marker2D marker;
    marker.pixel = Vec2d(cx, cy);
    marker.area_px = m.area;
    marker.flux = m.w;
    marker.peak = m.peak;
    marker.roundness = roundness;
    if (m.area >= options_.min_merged_area_px) {
      if (roundness < options_.min_roundness) {
        ++stats_.rejected_shape;
        continue;
      }
      if (roundness < options_.merged_roundness) {
        marker.merged = true;
        ++stats_.merged;
      }
    }
    // A blob the image's edge cuts has its centroid pulled inside: it is centred again on its
    // visible part (and may hold touching markers too).
    // So is a blob beside the mask: its masked pixels are not its own.
    const bool beside_mask = masked && MaskWallsBeside(m.box, &walls_);
    if (beside_mask) ++stats_.beside_mask;
    const bool cut_by_edge =
        m.box.x0 == 0 || m.box.y0 == 0 || m.box.x1 == image.width - 1 || m.box.y1 == image.height - 1 || beside_mask;
    bool split = (marker.merged || (cut_by_edge && m.area >= options_.min_merged_area_px)) &&
                 options_.split_merged &&
                 splitter_.Split(image, options_.threshold, m.box, m.seed_x, m.seed_y, m.area, &split_,
                                 SplitHints{masked ? &mask_rows_ : nullptr, beside_mask ? &walls_ : nullptr,
                                            predicted_px != nullptr ? PredictedIn(m.box, *predicted_px) : nullptr});
    // Beside the mask only one marker is recentred: what the mask hid may have been a second
    // marker's, and touching markers cut by it are too uncertain to split (a wrong split there
    // made confirmed ghosts on rendered walks). A blob beside the mask that is not recentred
    // has its centroid pulled off the marker: it gives no position (flagged merged).
    if (beside_mask && split && split_.size() >= 2) split = false;
    if (beside_mask && !split) {
      marker.merged = true;
      marker.truncated = true;
    }
    Vec2d cut_centre;
    if (marker.merged && !cut_by_edge && !beside_mask && m.area <= kMaxCutDiscAreaPx) {
      // A small blob that is one marker: a cut disc. With the one marker predicted inside, the
      // prediction tells the side of the cut, and the cut disc's centre wins over the splitter's
      // answer when it lies nearer the prediction than every marker of that answer (the one
      // predicted marker at its centroid, which lies on the visible part; or two halves of the
      // cut disc); without a prediction, only a lopsided blob the splitter left is taken.
      const std::vector<Vec2d>* in_blob = predicted_px != nullptr ? PredictedIn(m.box, *predicted_px) : nullptr;
      const Vec2d* prediction = in_blob != nullptr && in_blob->size() == 1 ? &(*in_blob)[0] : nullptr;
      bool centred = false;
      if (prediction != nullptr && roundness >= kMinPredictedCutDiscRoundness &&
          CutDiscCentre(image, options_.threshold, m.box, cx, cy, sxx, syy, sxy, m.area, roundness, prediction,
                        kCutDiscSkewness, &cut_centre)) {
        const double from_prediction = glm::length(cut_centre - *prediction);
        centred = from_prediction <= kPredictedCutDiscGatePx;
        if (split)
          for (const SplitMarker& part : split_) centred &= from_prediction < glm::length(part.pixel - *prediction);
      }
      if (!centred && !split && roundness >= kMinPredictedCutDiscRoundness)
        centred = CutDiscCentre(image, options_.threshold, m.box, cx, cy, sxx, syy, sxy, m.area, roundness, nullptr,
                                roundness >= kMinCutDiscRoundness ? kCutDiscSkewness : kSliverSkewness, &cut_centre);
      if (centred) {
        split = false;
        marker.pixel = cut_centre;  // one marker a limb cuts, centred on its whole disc
        marker.merged = false;
        marker.truncated = true;
        marker.uncertainty_px = kCutDiscUncertaintyPx;
        ++stats_.truncated;
      } else if (!split && (in_blob == nullptr || in_blob->size() == 1) && roundness >= kMinPredictedCutDiscRoundness) {
        // Still merged (it may be two touching markers), but maybe one cut disc whose centre lies
        // on either side of the centroid: the stated uncertainty says so, and cut_shift_px where (the
        // narrow axis and the model's shift; another camera's epipolar line may tell the side). So is
        // one with the one predicted marker inside that its cut-disc centre does not meet (it lies
        // beyond kPredictedCutDiscGatePx of the prediction, or the splitter's answer nearer): that says
        // nothing against one cut disc, and frame by frame the same blob may be one (rendered walks,
        // --occlusion-blur --reflections: such blobs given no position were 2-camera misses the line
        // places). Two predicted inside: two markers.
        const double shift_px = kCutDiscShift * std::sqrt(m.area / 3.14159265358979) * (1.0 - roundness);
        marker.uncertainty_px = std::max(kCutDiscUncertaintyPx, shift_px);
        Vec2d axis;
        double narrow_moment = 0.0;
        if (NarrowAxis(sxx, syy, sxy, &axis, &narrow_moment)) marker.cut_shift_px = shift_px * axis;
        ++stats_.uncentred;
      }
    }
    if (split) {
      if (split_.size() == 1) {  // one marker the image edge or a limb cuts
        marker.pixel = split_[0].pixel;
        marker.merged = false;
        marker.truncated = true;
        marker.uncertainty_px = split_[0].uncertainty_px;
        marker.undistorted = camera != nullptr ? camera->UndistortPixel(marker.pixel) : marker.pixel;
        ++stats_.truncated;
        if (markers->size() >= options_.max_blobs) {
          ++stats_.clipped_frames;
          break;
        }
        markers->push_back(marker);
        continue;
      }
      ++stats_.split_blobs;
      if (markers->size() + split_.size() > options_.max_blobs) {
        ++stats_.clipped_frames;
        break;
      }
      double brightest = 0.0;
      for (const SplitMarker& part : split_) brightest = std::max(brightest, part.flux);
      for (const SplitMarker& part : split_) {
        if (part.flux < kSliverFluxShare * brightest) {
          ++stats_.slivers;
          continue;
        }
        Marker2D one = marker;
        one.merged = false;
        one.split = true;
        one.truncated = cut_by_edge;
        one.pixel = part.pixel;
        one.area_px = 3.14159265358979 * part.radius_px * part.radius_px;
        one.flux = part.flux;
        one.roundness = 1.0;
        one.uncertainty_px = part.uncertainty_px;
        one.undistorted = camera != nullptr ? camera->UndistortPixel(one.pixel) : one.pixel;
        markers->push_back(one);
        ++stats_.split_markers;
      }
      continue;
    }
    marker.undistorted = camera != nullptr ? camera->UndistortPixel(marker.pixel) : marker.pixel;
    if (markers->size() >= options_.max_blobs) {
      ++stats_.clipped_frames;
      break;
    }
    markers->push_back(marker);
  }
}

}  // namespace irmocap
