#include "irmocap/detect/blob_splitter.h"
#include "irmocap/util/cpu_features.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#if defined(__SSE2__) && defined(__GNUC__) && defined(__x86_64__)
#include <immintrin.h>
#define IRMOCAP_SPLITTER_AVX 1  // WindowSumsOfAPair has an AVX path, chosen at run time
#endif

namespace irmocap {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kMaxIterations = 16;
// The fit stops when no centre moves more than kConvergedPx in a step. Its centres' error is the
// windowed centroid's own bias, not the distance left to its fixed point: on the bench's touching
// pairs (irmocap_bench_detect --split-accuracy, 16 seeds, 38 768 split centres) the RMS error is
// 0.0613 px at 0.01, 0.0621 px run to 1e-5 and 0.0614 px at 0.03 (VGA: 0.0624, 0.0638, 0.0611),
// which takes about 3.8 steps a fit instead of 4.9. Where a count hangs on the last steps the
// tighter test stays: a blob an image edge or a wall cuts (one disc against two by a narrow margin
// of mismatch: at 0.03 three of the bench's blobs past the edge changed count); two discs closer
// than kNearMergeRadii of the larger's radius, which may still be drifting into one (the fit then
// fails on min_separation; stopped short at 0.03, a large crescent and 10 small cut discs of
// BlobSplitter's tests were split in two); and a blob below kFewestShapePixels (on a rendered walk,
// bench/reconstruction_recall.py, a few such small blobs changed between merged and recentred).
constexpr double kConvergedPx = 0.03;
constexpr double kConvergedTightPx = 0.01;
constexpr double kNearMergeRadii = 0.8;
// Below this many pixels a blob's outline is too coarse to tell a crescent from touching
// markers (rendered pairs of 1.2 px radius: 12 of 40 were taken for crescents below it).
constexpr size_t kFewestShapePixels = 30;
// Lines that may end a blob: the image's edges and the masked rectangles' sides (FitDiscs has
// room for these beside the power lines to its neighbours).
constexpr size_t kMaxEdges = 4;
// How far a blob's centroid may lie from the one marker predicted inside it for the blob to be
// taken for that marker alone (twice that for the centre of a disc behind a limb).
constexpr double kOnePredictedMarkerPx = 0.35;
// Zero cells after the grid's last row, so that 16 cells can be read from anywhere in it.
constexpr size_t kGridSlack = 32;

// The limit of the sequence x0, x1, x2 if it converges geometrically; x2 when it does not.
inline double Aitken(double x0, double x1, double x2) {
  const double d1 = x1 - x0, d2 = x2 - x1, curvature = d2 - d1;
  if (std::abs(curvature) < 1e-9 || d1 * d2 <= 0.0) return x2;
  const double limit = x2 - d2 * d2 / curvature;
  return std::abs(limit - x2) <= 4.0 * std::abs(d2) ? limit : x2;  // at most a few steps ahead
}

// Fraction of a unit pixel at signed distance `s` inside a straight edge (s > 0: inside).
inline float InsideFraction(float s) { return std::clamp(0.5f + s, 0.0f, 1.0f); }

// The radius whose disc has `area` inside the slab |u| <= h through its centre, by Newton's
// method from `start`. That area is 2 (h sqrt(r^2 - h^2) + r^2 asin(h / r)) while the slab cuts
// the disc (pi r^2 after); it grows with r, dA/dr = 4 r asin(h / r).
double RadiusFromSlabArea(double area, double h, double start, int max_steps = 8) {
  const double whole = std::sqrt(area / kPi);  // the disc lies inside the slab
  if (whole <= h) return whole;
  double r = std::max(start, whole);
  for (int i = 0; i < max_steps; ++i) {
    const double angle = r > h ? std::asin(h / r) : 0.5 * kPi;
    const double inside = r > h ? 2.0 * (h * std::sqrt(r * r - h * h) + r * r * angle) : kPi * r * r;
    const double step = (inside - area) / (4.0 * r * angle);
    r = std::max(whole, r - step);
    if (std::abs(step) < 1e-4) break;
  }
  return r;
}

}  // namespace

void BlobSplitterOptions::Check() const {
  auto fail = [](const char* message) { throw std::invalid_argument(std::string("BlobSplitterOptions: ") + message); };
  if (max_markers < 2 || max_markers > 6) return fail("max_markers must be in 2..6");
  if (!(max_mismatch > 0.0 && max_mismatch < 1.0)) return fail("max_mismatch must be in (0, 1)");
  if (!(min_separation > 0.0 && min_separation <= 2.0)) return fail("min_separation must be in (0, 2]");
}

BlobSplitter::BlobSplitter(BlobSplitterOptions options) {
  set_options(options);
  Reserve(1024);
}

void BlobSplitter::Reserve(double max_area_px) {
  max_pixels_ = static_cast<size_t>(std::max(16.0, max_area_px));
  // Pixel lists padded to a multiple of 4 (SIMD); the grid holds the box grown by a border of 1
  // and rows padded to a multiple of 4, for boxes of up to 4 max_pixels_.
  // (a box holds up to 4 max_pixels_; +8: CollectPixels writes 8 entries at a time past the end)
  for (auto* v : {&px_, &py_, &pw_, &pc_}) v->resize(4 * max_pixels_ + 8);
  stack_.reserve(max_pixels_);
  const size_t grid = 4 * max_pixels_ + 8 * static_cast<size_t>(std::sqrt(4.0 * static_cast<double>(max_pixels_))) + 64;
  grid_.reserve(grid + kGridSlack);
  foreground_.reserve(grid);
  in_image_.reserve(grid);
  evidence_.reserve(grid);
  edges_.reserve(kMaxEdges + 1);  // (+1: a crescent's occluding line)
  peaks_.resize(max_pixels_);  // filled by index (PeakStarts)
  best_.reserve(8);
  trial_.reserve(8);
}

void BlobSplitter::set_options(const BlobSplitterOptions& options) {
  options.Check();
  options_ = options;
}

#if defined(IRMOCAP_SPLITTER_AVX)
namespace {

const bool kCollectWithAvx2 = CpuHasAvx2();

// For each set of 8 lanes (a byte mask), the set lanes in order, one byte each (unused: 0).
struct LaneLists {
  uint64_t lanes[256];
  constexpr LaneLists() : lanes() {
    for (unsigned mask = 0; mask < 256; ++mask) {
      uint64_t list = 0;
      int count = 0;
      for (unsigned lane = 0; lane < 8; ++lane)
        if ((mask >> lane) & 1u) list |= static_cast<uint64_t>(lane) << (8 * count++);
      lanes[mask] = list;
    }
  }
};
constexpr LaneLists kLaneLists;

// CollectPixels' 16 grid cells from `gx` on in row `gy`: their weights (0 where not the blob's;
// `bits`: the blob's cells) appended to the pixel lists at n, 8 cells at a time (AVX2 lane
// permutes instead of a loop over the set bits: the same entries in the same order; it writes up
// to 8 entries past the new end), and added to the integer centroid sums. Returns the new n.
__attribute__((target("avx2"))) size_t AppendCellsAvx2(__m128i weights, unsigned bits, int gx, int gy, float* xs,
                                                       float* ys, float* ws, float* cs, size_t n, int64_t* sum_w,
                                                       int64_t* sum_x, int64_t* sum_y) {
  const __m256 y = _mm256_set1_ps(static_cast<float>(gy)), one = _mm256_set1_ps(1.0f);
  const __m256i lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  for (int half = 0; half < 2; ++half) {
    const unsigned mask = (bits >> (8 * half)) & 0xFFu;
    if (mask == 0) continue;
    const __m128i w8 = half == 0 ? weights : _mm_srli_si128(weights, 8);
    const __m256i w = _mm256_cvtepu8_epi32(w8);
    const __m256i x = _mm256_add_epi32(lane, _mm256_set1_epi32(gx + 8 * half));
    const __m256i order = _mm256_cvtepu8_epi32(_mm_cvtsi64_si128(static_cast<long long>(kLaneLists.lanes[mask])));
    _mm256_storeu_ps(xs + n, _mm256_cvtepi32_ps(_mm256_permutevar8x32_epi32(x, order)));
    _mm256_storeu_ps(ys + n, y);
    _mm256_storeu_ps(ws + n, _mm256_cvtepi32_ps(_mm256_permutevar8x32_epi32(w, order)));
    _mm256_storeu_ps(cs + n, one);
    n += static_cast<size_t>(__builtin_popcount(mask));
  }
  // Sums of weight and weight x lane over the 16 (integers, exact): weight <= 255, lane <= 15.
  const __m128i zero = _mm_setzero_si128();
  const __m128i total = _mm_sad_epu8(weights, zero);
  const int64_t w = _mm_cvtsi128_si32(total) + _mm_extract_epi16(total, 4);
  const __m128i by_lane = _mm_madd_epi16(_mm_maddubs_epi16(weights, _mm_setr_epi8(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15)),
                                         _mm_set1_epi16(1));
  const __m128i pairs = _mm_add_epi32(by_lane, _mm_shuffle_epi32(by_lane, _MM_SHUFFLE(1, 0, 3, 2)));
  const int64_t wj = _mm_cvtsi128_si32(_mm_add_epi32(pairs, _mm_shuffle_epi32(pairs, _MM_SHUFFLE(2, 3, 0, 1))));
  *sum_w += w;
  *sum_x += w * gx + wj;
  *sum_y += w * gy;
  return n;
}

}  // namespace
#endif

void BlobSplitter::CollectPixels(const ImageView& image, int threshold, const PixelBox& box, int seed_x, int seed_y,
                                 int area_px, const MaskedRows* mask, const std::vector<PixelWall>* walls) {
  if (mask != nullptr && mask->empty()) mask = nullptr;
  box_ = box;
  const int w = box.x1 - box.x0 + 1, h = box.y1 - box.y0 + 1;
  grid_width_ = (w + 2 + 3) & ~3;
  grid_height_ = h + 2;
  grid_cells_ = static_cast<size_t>(grid_width_) * static_cast<size_t>(grid_height_);
  grid_.assign(grid_cells_ + kGridSlack, 0);  // (zeros after the last row: PeakStarts reads 16 cells at a time)
  raster_order_ = true;
  // The lists are sized for the largest box (Reserve) and filled by index; padded_pixels_ ends them.
  size_t n = 0;
  float *xs = px_.data(), *ys = py_.data(), *ws = pw_.data(), *cs = pc_.data();  // (locals: no reloads)
  uint8_t* grid = grid_.data();
  const int grid_width = grid_width_;
  // The weighted sums of the centroid, as integers (a background pixel adds 0): exact, so the
  // same as any order of adding them in double (each term and sum is far below 2^53).
  int64_t sum_w = 0, sum_x = 0, sum_y = 0;
  int brightest = 0;  // the largest weight
  auto add = [&](int weight, int x, int y) {
    brightest = std::max(brightest, weight);
    sum_w += weight;
    sum_x += static_cast<int64_t>(weight) * x;
    sum_y += static_cast<int64_t>(weight) * y;
  };
  auto take = [&](int gx, int gy, int weight) {
    grid[gy * grid_width + gx] = static_cast<uint8_t>(std::min(255, weight));
    xs[n] = static_cast<float>(gx);
    ys[n] = static_cast<float>(gy);
    ws[n] = static_cast<float>(weight);
    cs[n] = 1.0f;
    add(weight, gx, gy);
    ++n;
  };
  // Usually the box holds this blob alone: every foreground pixel in it is the blob's (the
  // count says so). The grid holds each pixel's weight (grey - threshold + 1 >= 1), 0 elsewhere.
  for (int y = box.y0; y <= box.y1; ++y) {
    const uint8_t* row = image.Row(y);
    if (mask != nullptr && mask->begin(y) != mask->end(y)) {
      for (int x = box.x0; x <= box.x1; ++x)
        if (row[x] >= threshold && !mask->Masked(x, y)) take(x - box.x0 + 1, y - box.y0 + 1, row[x] - threshold + 1);
      continue;
    }
    const int gy = y - box.y0 + 1;
    uint8_t* grid_row = grid + gy * grid_width + 1;
    int gx = 1;
#if defined(__SSE2__)
    // 16 pixels a step: their weights into the grid row at once (zeros past the box, into cells
    // not written yet or left empty), the foreground ones into the lists.
    const __m128i t = _mm_set1_epi8(static_cast<char>(threshold));
    const __m128i offset = _mm_set1_epi8(static_cast<char>(threshold - 1));
    const __m128i lane = _mm_setr_epi8(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
    __m128i row_brightest = _mm_setzero_si128();
    for (; gx <= w && box.x0 + gx - 1 + 16 <= image.width; gx += 16) {
      const __m128i v = _mm_loadu_si128(reinterpret_cast<const __m128i*>(row + box.x0 + gx - 1));
      const __m128i in_box = _mm_cmpgt_epi8(_mm_set1_epi8(static_cast<char>(std::min(16, w - gx + 1))), lane);
      const __m128i foreground = _mm_and_si128(_mm_cmpeq_epi8(_mm_max_epu8(v, t), v), in_box);
      const __m128i weight = _mm_and_si128(_mm_subs_epu8(v, offset), foreground);  // grey - threshold + 1
      _mm_storeu_si128(reinterpret_cast<__m128i*>(grid_row + gx - 1), weight);
      row_brightest = _mm_max_epu8(row_brightest, weight);
      const unsigned set = static_cast<unsigned>(_mm_movemask_epi8(foreground));
#if defined(IRMOCAP_SPLITTER_AVX)
      if (kCollectWithAvx2) {
        if (set != 0) n = AppendCellsAvx2(weight, set, gx, gy, xs, ys, ws, cs, n, &sum_w, &sum_x, &sum_y);
        continue;
      }
#endif
      const uint8_t* weights = grid_row + gx - 1;
      for (unsigned bits = static_cast<unsigned>(_mm_movemask_epi8(foreground)); bits != 0; bits &= bits - 1) {
        const int j = __builtin_ctz(bits);
        xs[n] = static_cast<float>(gx + j);
        ys[n] = static_cast<float>(gy);
        ws[n] = static_cast<float>(weights[j]);
        cs[n] = 1.0f;
        add(weights[j], gx + j, gy);
        ++n;
      }
    }
    if (gx > 1) {  // the row's largest weight of the 16-pixel steps
      row_brightest = _mm_max_epu8(row_brightest, _mm_srli_si128(row_brightest, 8));
      row_brightest = _mm_max_epu8(row_brightest, _mm_srli_si128(row_brightest, 4));
      row_brightest = _mm_max_epu8(row_brightest, _mm_srli_si128(row_brightest, 2));
      row_brightest = _mm_max_epu8(row_brightest, _mm_srli_si128(row_brightest, 1));
      brightest = std::max(brightest, _mm_cvtsi128_si32(row_brightest) & 0xFF);
    }
#endif
    // Every pixel is written, and kept (n advances) when foreground: no branch on the pixel.
    for (int x = box.x0 + gx - 1; x <= box.x1; ++x, ++gx) {
      const int weight = row[x] - threshold + 1;
      const int foreground = weight > 0 ? 1 : 0;
      grid_row[gx - 1] = static_cast<uint8_t>(std::min(255, weight) * foreground);
      xs[n] = static_cast<float>(gx);
      ys[n] = static_cast<float>(gy);
      ws[n] = static_cast<float>(weight);
      cs[n] = 1.0f;
      add(weight * foreground, gx, gy);
      n += static_cast<size_t>(foreground);
    }
  }
  if (static_cast<int>(n) != area_px) {
    // Another blob reaches into the box: flood fill from the seed (8-connected, as the
    // detector joins runs).
    std::fill(grid_.begin(), grid_.end(), uint8_t{0});
    raster_order_ = false;
    n = 0;
    sum_w = sum_x = sum_y = 0;
    brightest = 0;
    stack_.clear();
    auto push = [&](int x, int y) {
      if (x < box.x0 || x > box.x1 || y < box.y0 || y > box.y1) return;
      const int gx = x - box.x0 + 1, gy = y - box.y0 + 1;
      const int grey = image.At(x, y);
      if (grid[gy * grid_width + gx] != 0 || grey < threshold) return;
      if (mask != nullptr && mask->Masked(x, y)) return;
      take(gx, gy, grey - threshold + 1);
      stack_.push_back(gy * grid_width_ + gx);
    };
    push(seed_x, seed_y);
    while (!stack_.empty()) {
      const int k = stack_.back();
      stack_.pop_back();
      const int x = box.x0 + k % grid_width_ - 1, y = box.y0 + k / grid_width_ - 1;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx)
          if (dx != 0 || dy != 0) push(x + dx, y + dy);
    }
  }
  num_pixels_ = n;
  centroid_sums_[0] = static_cast<double>(sum_w), centroid_sums_[1] = static_cast<double>(sum_x),
  centroid_sums_[2] = static_cast<double>(sum_y);
  brightest_weight_ = static_cast<float>(brightest);
  while (n % 4 != 0) {  // padding: no weight, no area
    xs[n] = ys[n] = ws[n] = cs[n] = 0.0f;
    ++n;
  }
  padded_pixels_ = n;
  foreground_.resize(grid_cells_);
  for (size_t k = 0; k < grid_cells_; ++k) foreground_[k] = grid_[k] != 0 ? 1.0f : 0.0f;
  // The image edges the box touches (the image ends half a pixel beyond its outer pixels).
  edges_.clear();
  if (box.x0 == 0) edges_.push_back({-1.0, 0.0, -0.5});
  if (box.y0 == 0) edges_.push_back({0.0, -1.0, -0.5});
  if (box.x1 == image.width - 1) edges_.push_back({1.0, 0.0, image.width - 0.5 - box.x0 + 1});
  if (box.y1 == image.height - 1) edges_.push_back({0.0, 1.0, image.height - 0.5 - box.y0 + 1});
  if (walls != nullptr) {  // in grid coordinates: x = gx + box.x0 - 1
    for (const PixelWall& wall : *walls) {
      if (edges_.size() >= kMaxEdges) break;
      edges_.push_back({wall.nx, wall.ny, wall.c - wall.nx * (box.x0 - 1) - wall.ny * (box.y0 - 1)});
    }
  }
  in_image_.clear();  // empty: the whole grid lies inside the image and is seen
  if (edges_.empty() && mask == nullptr) return;
  in_image_.assign(grid_cells_, 1.0f);
  for (int gy = 0; gy < grid_height_; ++gy) {
    for (int gx = 0; gx < grid_width_; ++gx) {
      const int x = box.x0 + gx - 1, y = box.y0 + gy - 1;
      if (x < 0 || y < 0 || x >= image.width || y >= image.height || (mask != nullptr && mask->Masked(x, y)))
        in_image_[static_cast<size_t>(gy * grid_width_ + gx)] = 0.0f;
    }
  }
}

#if defined(IRMOCAP_SPLITTER_AVX)
namespace {

// WindowSumsOfAPair's loop with 8 pixels per step (AVX, no FMA): each lane computes exactly what
// the SSE loop computes, and each 4-pixel half is added to 4-lane sums in the SSE loop's order,
// so the sums are the same to the bit. Returns the 8 sums' lanes (w, x, y, area of a; of b).
// The low 4 pixels of v, then the high 4, added to a 4-lane sum: the SSE loop's order.
__attribute__((target("avx"))) inline __m128 AddHalves(__m128 sum, __m256 v) {
  return _mm_add_ps(_mm_add_ps(sum, _mm256_castps256_ps128(v)), _mm256_extractf128_ps(v, 1));
}

__attribute__((target("avx"))) void PairSumsAvx(const float* px, const float* py, const float* pw, const float* pc,
                                                size_t padded, float nx, float ny, float offset, float cut_a,
                                                float cut_b, __m128 sums[8]) {
  const __m256 half = _mm256_set1_ps(0.5f), zero = _mm256_setzero_ps(), one = _mm256_set1_ps(1.0f);
  const __m256 n_x = _mm256_set1_ps(nx), n_y = _mm256_set1_ps(ny), origin = _mm256_set1_ps(offset);
  const __m256 distance = _mm256_set1_ps(cut_a + cut_b);
  const __m256 ca = _mm256_add_ps(half, _mm256_set1_ps(cut_a)), cb = _mm256_add_ps(half, _mm256_set1_ps(cut_b));
  __m128 acc[8];
  for (__m128& a : acc) a = _mm_setzero_ps();
  size_t i = 0;
  for (; i + 8 <= padded; i += 8) {
    const __m256 x = _mm256_loadu_ps(px + i), y = _mm256_loadu_ps(py + i), w = _mm256_loadu_ps(pw + i),
                 c = _mm256_loadu_ps(pc + i);
    const __m256 u = _mm256_sub_ps(_mm256_add_ps(_mm256_mul_ps(x, n_x), _mm256_mul_ps(y, n_y)), origin);
    const __m256 v = _mm256_sub_ps(distance, u);
    const __m256 own_a = _mm256_min_ps(one, _mm256_max_ps(zero, _mm256_sub_ps(ca, u)));
    const __m256 mirror_a = _mm256_min_ps(one, _mm256_max_ps(zero, _mm256_add_ps(ca, u)));
    const __m256 own_b = _mm256_min_ps(one, _mm256_max_ps(zero, _mm256_sub_ps(cb, v)));
    const __m256 mirror_b = _mm256_min_ps(one, _mm256_max_ps(zero, _mm256_add_ps(cb, v)));
    const __m256 m_a = _mm256_mul_ps(own_a, mirror_a), m_b = _mm256_mul_ps(own_b, mirror_b);
    const __m256 shift_a = _mm256_mul_ps(half, _mm256_sub_ps(own_a, mirror_a));
    const __m256 shift_b = _mm256_mul_ps(half, _mm256_sub_ps(mirror_b, own_b));
    const __m256 mw_a = _mm256_mul_ps(m_a, w), mw_b = _mm256_mul_ps(m_b, w);
    acc[0] = AddHalves(acc[0], mw_a);
    acc[1] = AddHalves(acc[1], _mm256_mul_ps(mw_a, _mm256_add_ps(x, _mm256_mul_ps(shift_a, n_x))));
    acc[2] = AddHalves(acc[2], _mm256_mul_ps(mw_a, _mm256_add_ps(y, _mm256_mul_ps(shift_a, n_y))));
    acc[3] = AddHalves(acc[3], _mm256_mul_ps(m_a, c));
    acc[4] = AddHalves(acc[4], mw_b);
    acc[5] = AddHalves(acc[5], _mm256_mul_ps(mw_b, _mm256_add_ps(x, _mm256_mul_ps(shift_b, n_x))));
    acc[6] = AddHalves(acc[6], _mm256_mul_ps(mw_b, _mm256_add_ps(y, _mm256_mul_ps(shift_b, n_y))));
    acc[7] = AddHalves(acc[7], _mm256_mul_ps(m_b, c));
  }
  if (i < padded) {  // a last 4 pixels: the SSE loop's step
    const __m128 h = _mm_set1_ps(0.5f), z = _mm_setzero_ps(), o = _mm_set1_ps(1.0f);
    const __m128 n_x4 = _mm_set1_ps(nx), n_y4 = _mm_set1_ps(ny);
    const __m128 ca4 = _mm256_castps256_ps128(ca), cb4 = _mm256_castps256_ps128(cb);
    const __m128 x = _mm_loadu_ps(px + i), y = _mm_loadu_ps(py + i), w = _mm_loadu_ps(pw + i), c = _mm_loadu_ps(pc + i);
    const __m128 u = _mm_sub_ps(_mm_add_ps(_mm_mul_ps(x, n_x4), _mm_mul_ps(y, n_y4)), _mm_set1_ps(offset));
    const __m128 v = _mm_sub_ps(_mm256_castps256_ps128(distance), u);
    const __m128 own_a = _mm_min_ps(o, _mm_max_ps(z, _mm_sub_ps(ca4, u)));
    const __m128 mirror_a = _mm_min_ps(o, _mm_max_ps(z, _mm_add_ps(ca4, u)));
    const __m128 own_b = _mm_min_ps(o, _mm_max_ps(z, _mm_sub_ps(cb4, v)));
    const __m128 mirror_b = _mm_min_ps(o, _mm_max_ps(z, _mm_add_ps(cb4, v)));
    const __m128 m_a = _mm_mul_ps(own_a, mirror_a), m_b = _mm_mul_ps(own_b, mirror_b);
    const __m128 shift_a = _mm_mul_ps(h, _mm_sub_ps(own_a, mirror_a));
    const __m128 shift_b = _mm_mul_ps(h, _mm_sub_ps(mirror_b, own_b));
    const __m128 mw_a = _mm_mul_ps(m_a, w), mw_b = _mm_mul_ps(m_b, w);
    acc[0] = _mm_add_ps(acc[0], mw_a);
    acc[1] = _mm_add_ps(acc[1], _mm_mul_ps(mw_a, _mm_add_ps(x, _mm_mul_ps(shift_a, n_x4))));
    acc[2] = _mm_add_ps(acc[2], _mm_mul_ps(mw_a, _mm_add_ps(y, _mm_mul_ps(shift_a, n_y4))));
    acc[3] = _mm_add_ps(acc[3], _mm_mul_ps(m_a, c));
    acc[4] = _mm_add_ps(acc[4], mw_b);
    acc[5] = _mm_add_ps(acc[5], _mm_mul_ps(mw_b, _mm_add_ps(x, _mm_mul_ps(shift_b, n_x4))));
    acc[6] = _mm_add_ps(acc[6], _mm_mul_ps(mw_b, _mm_add_ps(y, _mm_mul_ps(shift_b, n_y4))));
    acc[7] = _mm_add_ps(acc[7], _mm_mul_ps(m_b, c));
  }
  for (int k = 0; k < 8; ++k) sums[k] = acc[k];
}

// Mismatch's sum over the grid cells [first, end) (multiples of 4; rows of `width` cells, a
// multiple of 4), 8 cells a step; as PairSumsAvx, each lane computes what the SSE loop computes
// and each 4-cell half is added in its order.
__attribute__((target("avx"))) __m128 MismatchSumAvx(const float* foreground, const float* inside, int width, int first,
                                                     int end, const float* disc_x, const float* disc_y,
                                                     const float* disc_r, size_t k_count) {
  const __m256 half = _mm256_set1_ps(0.5f), zero = _mm256_setzero_ps(), one = _mm256_set1_ps(1.0f);
  const __m256 sign = _mm256_set1_ps(-0.0f);
  const __m128 step = _mm_set_ps(3.0f, 2.0f, 1.0f, 0.0f);
  __m128 acc = _mm_setzero_ps();
  int k = first;
  for (; k + 8 <= end; k += 8) {
    const int x0 = k % width, y0 = k / width, x1 = (k + 4) % width, y1 = (k + 4) / width;
    const __m256 x = _mm256_set_m128(_mm_add_ps(_mm_set1_ps(static_cast<float>(x1)), step),
                                     _mm_add_ps(_mm_set1_ps(static_cast<float>(x0)), step));
    const __m256 y = _mm256_set_m128(_mm_set1_ps(static_cast<float>(y1)), _mm_set1_ps(static_cast<float>(y0)));
    __m256 covered = zero;
    for (size_t j = 0; j < k_count; ++j) {
      const __m256 dx = _mm256_sub_ps(x, _mm256_set1_ps(disc_x[j]));
      const __m256 dy = _mm256_sub_ps(y, _mm256_set1_ps(disc_y[j]));
      const __m256 d = _mm256_sqrt_ps(_mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy)));
      const __m256 c = _mm256_add_ps(half, _mm256_sub_ps(_mm256_set1_ps(disc_r[j]), d));
      covered = _mm256_max_ps(covered, _mm256_min_ps(one, _mm256_max_ps(zero, c)));
    }
    __m256 difference = _mm256_andnot_ps(sign, _mm256_sub_ps(_mm256_loadu_ps(foreground + k), covered));
    if (inside != nullptr) difference = _mm256_mul_ps(difference, _mm256_loadu_ps(inside + k));
    acc = AddHalves(acc, difference);
  }
  if (k < end) {  // a last 4 cells: the SSE loop's step
    const __m128 h = _mm_set1_ps(0.5f), z = _mm_setzero_ps(), o = _mm_set1_ps(1.0f), sg = _mm_set1_ps(-0.0f);
    const __m128 x = _mm_add_ps(_mm_set1_ps(static_cast<float>(k % width)), step);
    const __m128 y = _mm_set1_ps(static_cast<float>(k / width));
    __m128 covered = z;
    for (size_t j = 0; j < k_count; ++j) {
      const __m128 dx = _mm_sub_ps(x, _mm_set1_ps(disc_x[j]));
      const __m128 dy = _mm_sub_ps(y, _mm_set1_ps(disc_y[j]));
      const __m128 d = _mm_sqrt_ps(_mm_add_ps(_mm_mul_ps(dx, dx), _mm_mul_ps(dy, dy)));
      const __m128 c = _mm_add_ps(h, _mm_sub_ps(_mm_set1_ps(disc_r[j]), d));
      covered = _mm_max_ps(covered, _mm_min_ps(o, _mm_max_ps(z, c)));
    }
    const __m128 difference = _mm_andnot_ps(sg, _mm_sub_ps(_mm_loadu_ps(foreground + k), covered));
    acc = _mm_add_ps(acc, inside != nullptr ? _mm_mul_ps(difference, _mm_loadu_ps(inside + k)) : difference);
  }
  return acc;
}

const bool kHasAvx = CpuHasAvx();

}  // namespace
#endif

#if defined(__SSE2__)
void BlobSplitter::WindowSumsOfAPair(float nx, float ny, float offset, float cut_a, float cut_b, double* sum_w,
                                     double* sum_x, double* sum_y, double* sum_a) const {
  auto total = [](__m128 v) {
    float lanes[4];
    _mm_storeu_ps(lanes, v);
    return static_cast<double>(lanes[0]) + lanes[1] + lanes[2] + lanes[3];
  };
#if defined(IRMOCAP_SPLITTER_AVX)
  if (kHasAvx) {
    __m128 sums[8];
    PairSumsAvx(px_.data(), py_.data(), pw_.data(), pc_.data(), padded_pixels_, nx, ny, offset, cut_a, cut_b, sums);
    sum_w[0] = total(sums[0]), sum_x[0] = total(sums[1]), sum_y[0] = total(sums[2]), sum_a[0] = total(sums[3]);
    sum_w[1] = total(sums[4]), sum_x[1] = total(sums[5]), sum_y[1] = total(sums[6]), sum_a[1] = total(sums[7]);
    return;
  }
#endif
  // Two discs, one line between them: disc b's coordinate along b -> a is the distance
  // between the centres minus disc a's coordinate along a -> b, so one dot product serves both.
  const __m128 half = _mm_set1_ps(0.5f), zero = _mm_setzero_ps(), one = _mm_set1_ps(1.0f);
  const __m128 n_x = _mm_set1_ps(nx), n_y = _mm_set1_ps(ny), origin = _mm_set1_ps(offset);
  const __m128 distance = _mm_set1_ps(cut_a + cut_b);  // the two cuts meet on the line
  const __m128 ca = _mm_add_ps(half, _mm_set1_ps(cut_a)), cb = _mm_add_ps(half, _mm_set1_ps(cut_b));
  __m128 w_a = zero, x_a = zero, y_a = zero, area_a = zero, w_b = zero, x_b = zero, y_b = zero, area_b = zero;
  for (size_t i = 0; i < padded_pixels_; i += 4) {
    const __m128 x = _mm_loadu_ps(&px_[i]), y = _mm_loadu_ps(&py_[i]), w = _mm_loadu_ps(&pw_[i]), c = _mm_loadu_ps(&pc_[i]);
    const __m128 u = _mm_sub_ps(_mm_add_ps(_mm_mul_ps(x, n_x), _mm_mul_ps(y, n_y)), origin);  // from a toward b
    const __m128 v = _mm_sub_ps(distance, u);                                                 // from b toward a
    const __m128 own_a = _mm_min_ps(one, _mm_max_ps(zero, _mm_sub_ps(ca, u)));
    const __m128 mirror_a = _mm_min_ps(one, _mm_max_ps(zero, _mm_add_ps(ca, u)));
    const __m128 own_b = _mm_min_ps(one, _mm_max_ps(zero, _mm_sub_ps(cb, v)));
    const __m128 mirror_b = _mm_min_ps(one, _mm_max_ps(zero, _mm_add_ps(cb, v)));
    const __m128 m_a = _mm_mul_ps(own_a, mirror_a), m_b = _mm_mul_ps(own_b, mirror_b);
    // The centroid of a cut pixel's part inside: shifted along the line's normal.
    const __m128 shift_a = _mm_mul_ps(half, _mm_sub_ps(own_a, mirror_a));
    const __m128 shift_b = _mm_mul_ps(half, _mm_sub_ps(mirror_b, own_b));  // b's normal is -n
    const __m128 mw_a = _mm_mul_ps(m_a, w), mw_b = _mm_mul_ps(m_b, w);
    w_a = _mm_add_ps(w_a, mw_a);
    x_a = _mm_add_ps(x_a, _mm_mul_ps(mw_a, _mm_add_ps(x, _mm_mul_ps(shift_a, n_x))));
    y_a = _mm_add_ps(y_a, _mm_mul_ps(mw_a, _mm_add_ps(y, _mm_mul_ps(shift_a, n_y))));
    area_a = _mm_add_ps(area_a, _mm_mul_ps(m_a, c));
    w_b = _mm_add_ps(w_b, mw_b);
    x_b = _mm_add_ps(x_b, _mm_mul_ps(mw_b, _mm_add_ps(x, _mm_mul_ps(shift_b, n_x))));
    y_b = _mm_add_ps(y_b, _mm_mul_ps(mw_b, _mm_add_ps(y, _mm_mul_ps(shift_b, n_y))));
    area_b = _mm_add_ps(area_b, _mm_mul_ps(m_b, c));
  }
  sum_w[0] = total(w_a), sum_x[0] = total(x_a), sum_y[0] = total(y_a), sum_a[0] = total(area_a);
  sum_w[1] = total(w_b), sum_x[1] = total(x_b), sum_y[1] = total(y_b), sum_a[1] = total(area_b);
}
#endif

bool BlobSplitter::FitDiscs(std::vector<Disc>& discs) const {
  const size_t k_count = discs.size();
  // Per disc, the lines that cut its window: one per neighbour (the two discs' power line) and
  // one per image edge the blob touches. Each as the unit normal pointing away from the disc,
  // the disc centre's coordinate along it and the line's distance from the centre.
  constexpr size_t kMaxCuts = 6 + kMaxEdges;
  float nx[6][kMaxCuts], ny[6][kMaxCuts], offset[6][kMaxCuts], cut[6][kMaxCuts];
  size_t cuts[6];
  double sum_w[6], sum_x[6], sum_y[6], sum_a[6];
  double before[6][4];  // per disc: the last two x, the last two y
  for (size_t a = 0; a < k_count; ++a) {
    before[a][0] = before[a][1] = discs[a].x;
    before[a][2] = before[a][3] = discs[a].y;
  }
  const size_t padded = padded_pixels_;
#if defined(__SSE2__)
  const bool pair = k_count == 2 && edges_.empty();  // WindowSumsOfAPair: of disc b's line only its cut
#else
  const bool pair = false;
#endif
  double distance[6][6];  // between the centres; b -> a is a -> b negated, the same to the bit
  const double loose_px = edges_.empty() && num_pixels_ >= kFewestShapePixels ? kConvergedPx : kConvergedTightPx;
  for (int iteration = 0; iteration < kMaxIterations; ++iteration) {
    for (size_t a = 0; a < k_count; ++a) {
      size_t j = 0;
      for (size_t b = 0; b < k_count; ++b) {
        if (a == b) continue;
        const double dx = discs[b].x - discs[a].x, dy = discs[b].y - discs[a].y;
        if (b > a) distance[a][b] = distance[b][a] = std::max(1e-6, std::sqrt(dx * dx + dy * dy));
        const double d = distance[a][b];
        const double power_line = (d * d + discs[a].r * discs[a].r - discs[b].r * discs[b].r) / (2.0 * d);
        if (!(pair && a == 1)) {
          nx[a][j] = static_cast<float>(dx / d);
          ny[a][j] = static_cast<float>(dy / d);
          offset[a][j] = static_cast<float>((discs[a].x * dx + discs[a].y * dy) / d);
        }
        cut[a][j] = static_cast<float>(std::clamp(power_line, 0.2 * d, 0.8 * d));
        ++j;
      }
      for (const Edge& e : edges_) {  // the image ends here: the window is mirrored inside it
        nx[a][j] = static_cast<float>(e.nx);
        ny[a][j] = static_cast<float>(e.ny);
        offset[a][j] = static_cast<float>(e.nx * discs[a].x + e.ny * discs[a].y);
        cut[a][j] = static_cast<float>(std::max(0.5, e.c - offset[a][j]));
        ++j;
      }
      cuts[a] = j;
    }
    // Each disc's window: its own side of every line, and the mirror image of that side about
    // its centre; a pixel the window's edge cuts counts with the fraction inside.
#if defined(__SSE2__)
    if (pair) {
      WindowSumsOfAPair(nx[0][0], ny[0][0], offset[0][0], cut[0][0], cut[1][0], sum_w, sum_x, sum_y, sum_a);
    } else
#endif
    for (size_t a = 0; a < k_count; ++a) {
#if defined(__SSE2__)
      const __m128 half = _mm_set1_ps(0.5f), zero = _mm_setzero_ps(), one = _mm_set1_ps(1.0f);
      __m128 acc_w = zero, acc_x = zero, acc_y = zero, acc_a = zero;
      for (size_t i = 0; i < padded; i += 4) {
        const __m128 x = _mm_loadu_ps(&px_[i]), y = _mm_loadu_ps(&py_[i]);
        __m128 m = one, shift_x = zero, shift_y = zero;
        for (size_t j = 0; j < cuts[a]; ++j) {
          const __m128 n_x = _mm_set1_ps(nx[a][j]), n_y = _mm_set1_ps(ny[a][j]);
          const __m128 u = _mm_sub_ps(_mm_add_ps(_mm_mul_ps(x, n_x), _mm_mul_ps(y, n_y)), _mm_set1_ps(offset[a][j]));
          const __m128 c = _mm_add_ps(half, _mm_set1_ps(cut[a][j]));
          const __m128 own = _mm_min_ps(one, _mm_max_ps(zero, _mm_sub_ps(c, u)));
          const __m128 mirror = _mm_min_ps(one, _mm_max_ps(zero, _mm_add_ps(c, u)));
          m = _mm_mul_ps(m, _mm_mul_ps(own, mirror));
          // A pixel a line cuts counts at the centroid of its part inside, not at its centre.
          const __m128 shift = _mm_mul_ps(half, _mm_sub_ps(own, mirror));
          shift_x = _mm_add_ps(shift_x, _mm_mul_ps(shift, n_x));
          shift_y = _mm_add_ps(shift_y, _mm_mul_ps(shift, n_y));
        }
        const __m128 mw = _mm_mul_ps(m, _mm_loadu_ps(&pw_[i]));
        acc_w = _mm_add_ps(acc_w, mw);
        acc_x = _mm_add_ps(acc_x, _mm_mul_ps(mw, _mm_add_ps(x, shift_x)));
        acc_y = _mm_add_ps(acc_y, _mm_mul_ps(mw, _mm_add_ps(y, shift_y)));
        acc_a = _mm_add_ps(acc_a, _mm_mul_ps(m, _mm_loadu_ps(&pc_[i])));
      }
      float lanes[4][4];
      _mm_storeu_ps(lanes[0], acc_w);
      _mm_storeu_ps(lanes[1], acc_x);
      _mm_storeu_ps(lanes[2], acc_y);
      _mm_storeu_ps(lanes[3], acc_a);
      sum_w[a] = static_cast<double>(lanes[0][0]) + lanes[0][1] + lanes[0][2] + lanes[0][3];
      sum_x[a] = static_cast<double>(lanes[1][0]) + lanes[1][1] + lanes[1][2] + lanes[1][3];
      sum_y[a] = static_cast<double>(lanes[2][0]) + lanes[2][1] + lanes[2][2] + lanes[2][3];
      sum_a[a] = static_cast<double>(lanes[3][0]) + lanes[3][1] + lanes[3][2] + lanes[3][3];
#else
      sum_w[a] = sum_x[a] = sum_y[a] = sum_a[a] = 0.0;
      for (size_t i = 0; i < padded; ++i) {
        float m = 1.0f, shift_x = 0.0f, shift_y = 0.0f;
        for (size_t j = 0; j < cuts[a]; ++j) {
          const float u = px_[i] * nx[a][j] + py_[i] * ny[a][j] - offset[a][j];
          const float own = InsideFraction(cut[a][j] - u), mirror = InsideFraction(cut[a][j] + u);
          m *= own * mirror;
          shift_x += 0.5f * (own - mirror) * nx[a][j];  // the centroid of the pixel's part inside
          shift_y += 0.5f * (own - mirror) * ny[a][j];
        }
        const double mw = static_cast<double>(m * pw_[i]);
        sum_w[a] += mw;
        sum_x[a] += mw * (px_[i] + shift_x);
        sum_y[a] += mw * (py_[i] + shift_y);
        sum_a[a] += m * pc_[i];
      }
#endif
    }
    double largest_move_sq = 0.0;
    for (size_t a = 0; a < k_count; ++a) {
      if (sum_w[a] <= 0.0 || sum_a[a] < 2.0) return false;
      Disc& disc = discs[a];
      const double x = sum_x[a] / sum_w[a], y = sum_y[a] / sum_w[a];
      largest_move_sq = std::max(largest_move_sq, (x - disc.x) * (x - disc.x) + (y - disc.y) * (y - disc.y));
      // The windowed centroid approaches its fixed point geometrically (each step about 0.6
      // of the last, the same way): every third step jumps to the limit (Aitken's delta-squared).
      if (iteration % 3 == 2) {
        disc.x = Aitken(before[a][0], before[a][1], x);
        disc.y = Aitken(before[a][2], before[a][3], y);
      } else {
        disc.x = x;
        disc.y = y;
      }
      before[a][0] = before[a][1];
      before[a][1] = disc.x;
      before[a][2] = before[a][3];
      before[a][3] = disc.y;
      double h = 1e9;
      for (size_t j = 0; j < cuts[a]; ++j) h = std::min(h, static_cast<double>(cut[a][j]));
      disc.slab_half_width = h;
      disc.flux = sum_w[a];
      disc.area = sum_a[a];
      // One Newton step per iteration: the radius converges along with the centres.
      disc.r = RadiusFromSlabArea(sum_a[a], h, disc.r, 1);
    }
    // The largest move below converged_px (the square root only near the limit: it rounds
    // monotonically, so the comparison is the one of the moves themselves).
    double converged_px = loose_px;
    for (size_t a = 0; a < k_count && converged_px > kConvergedTightPx; ++a)
      for (size_t b = a + 1; b < k_count; ++b) {
        const double dx = discs[b].x - discs[a].x, dy = discs[b].y - discs[a].y;
        const double near = kNearMergeRadii * std::max(discs[a].r, discs[b].r);
        if (dx * dx + dy * dy < near * near) converged_px = kConvergedTightPx;
      }
    const double converged_sq = converged_px * converged_px;
    if (largest_move_sq < converged_sq * (1.0 - 1e-9) ||
        (largest_move_sq <= converged_sq * (1.0 + 1e-9) && std::sqrt(largest_move_sq) < converged_px))
      break;
  }
  for (Disc& disc : discs) disc.r = RadiusFromSlabArea(disc.area, disc.slab_half_width, disc.r);
  for (size_t a = 0; a < k_count; ++a)
    for (size_t b = a + 1; b < k_count; ++b)
      if (std::hypot(discs[a].x - discs[b].x, discs[a].y - discs[b].y) <
          options_.min_separation * std::max(discs[a].r, discs[b].r))
        return false;
  return true;
}

double BlobSplitter::Mismatch(const std::vector<Disc>& discs) const {
  // Over the grid (the box grown by one pixel): |foreground - covered by a disc|, the discs'
  // edges counted by the fraction of the pixel they cover.
  const size_t k_count = std::min<size_t>(discs.size(), 6);
  double mismatch = 0.0;
#if defined(__SSE2__)
  const __m128 half = _mm_set1_ps(0.5f), zero = _mm_setzero_ps(), one = _mm_set1_ps(1.0f);
  const __m128 sign = _mm_set1_ps(-0.0f);
  const __m128 step = _mm_set_ps(3.0f, 2.0f, 1.0f, 0.0f);
  __m128 acc = zero;
  // The grid's first and last rows hold no foreground: where no disc reaches them (with a margin
  // far beyond rounding) every cell adds exactly 0.
  auto reached = [&](int gy) {
    for (size_t k = 0; k < k_count; ++k)
      if (std::abs(gy - discs[k].y) <= discs[k].r + 0.5 + 1e-3) return true;
    return false;
  };
  const int first_row = reached(0) ? 0 : 1, last_row = reached(grid_height_ - 1) ? grid_height_ - 1 : grid_height_ - 2;
#if defined(IRMOCAP_SPLITTER_AVX)
  if (kHasAvx) {
    float disc_x[6], disc_y[6], disc_r[6];
    for (size_t k = 0; k < k_count; ++k) {
      disc_x[k] = static_cast<float>(discs[k].x);
      disc_y[k] = static_cast<float>(discs[k].y);
      disc_r[k] = static_cast<float>(discs[k].r);
    }
    acc = MismatchSumAvx(foreground_.data(), in_image_.empty() ? nullptr : in_image_.data(), grid_width_,
                         first_row * grid_width_, (last_row + 1) * grid_width_, disc_x, disc_y, disc_r, k_count);
  } else
#endif
  for (int gy = first_row; gy <= last_row; ++gy) {
    const float* row = &foreground_[static_cast<size_t>(gy) * static_cast<size_t>(grid_width_)];
    const float* inside = in_image_.empty() ? nullptr : &in_image_[static_cast<size_t>(gy) * static_cast<size_t>(grid_width_)];
    for (int gx = 0; gx < grid_width_; gx += 4) {
      const __m128 x = _mm_add_ps(_mm_set1_ps(static_cast<float>(gx)), step);
      const __m128 y = _mm_set1_ps(static_cast<float>(gy));
      __m128 covered = zero;
      for (size_t k = 0; k < k_count; ++k) {
        const __m128 dx = _mm_sub_ps(x, _mm_set1_ps(static_cast<float>(discs[k].x)));
        const __m128 dy = _mm_sub_ps(y, _mm_set1_ps(static_cast<float>(discs[k].y)));
        const __m128 d = _mm_sqrt_ps(_mm_add_ps(_mm_mul_ps(dx, dx), _mm_mul_ps(dy, dy)));
        const __m128 c = _mm_add_ps(half, _mm_sub_ps(_mm_set1_ps(static_cast<float>(discs[k].r)), d));
        covered = _mm_max_ps(covered, _mm_min_ps(one, _mm_max_ps(zero, c)));
      }
      const __m128 difference = _mm_andnot_ps(sign, _mm_sub_ps(_mm_loadu_ps(row + gx), covered));
      acc = _mm_add_ps(acc, inside != nullptr ? _mm_mul_ps(difference, _mm_loadu_ps(inside + gx)) : difference);  // beyond the image: no evidence
    }
  }
  float lanes[4];
  _mm_storeu_ps(lanes, acc);
  mismatch = static_cast<double>(lanes[0]) + lanes[1] + lanes[2] + lanes[3];
#else
  for (int gy = 0; gy < grid_height_; ++gy) {
    for (int gx = 0; gx < grid_width_; ++gx) {
      float covered = 0.0f;
      for (size_t k = 0; k < k_count; ++k) {
        const float d = static_cast<float>(std::hypot(gx - discs[k].x, gy - discs[k].y));
        covered = std::max(covered, InsideFraction(static_cast<float>(discs[k].r) - d));
      }
      const size_t k = static_cast<size_t>(gy * grid_width_ + gx);
      mismatch += std::abs(foreground_[k] - covered) * (in_image_.empty() ? 1.0f : in_image_[k]);
    }
  }
#endif
  return mismatch / std::max<double>(1.0, static_cast<double>(num_pixels_));
}

void BlobSplitter::PeakStarts(std::vector<Disc>* discs) {
  discs->clear();
  peaks_distinct_ = false;
  // Local maxima of the weights; of equal neighbours the first in raster order wins (a flat
  // top gives one). The grid's border of zeros needs no bounds checks.
  const int gw = grid_width_;
  const int offsets[8] = {-gw - 1, -gw, -gw + 1, -1, 1, gw - 1, gw, gw + 1};
  size_t num_peaks = 0;
  int32_t* peaks = peaks_.data();  // room for every pixel (Reserve; num_pixels_ <= max_pixels_)
  // A marker's peak is at least a quarter of the brightest: dimmer pixels are its flanks.
  const float *weight = pw_.data(), *gx = px_.data(), *gy = py_.data();  // (locals: no reloads in the loop)
  const uint8_t* grid = grid_.data();
  const float brightest = brightest_weight_;
  const float dimmest_peak = 0.25f * brightest;
#if defined(__SSE2__)
  if (raster_order_) {
    // The pixels are the grid's foreground cells in raster order: test 16 cells at a time.
    // A weight (an integer) is >= dimmest_peak when it is >= its ceiling.
    const __m128i lowest = _mm_set1_epi8(static_cast<char>(static_cast<int>(std::ceil(dimmest_peak))));
    const __m128i zero = _mm_setzero_si128();
    const int w = box_.x1 - box_.x0 + 1, h = box_.y1 - box_.y0 + 1;
    auto at = [&](int k) { return _mm_loadu_si128(reinterpret_cast<const __m128i*>(grid + k)); };
    for (int row = 1; row <= h; ++row) {
      for (int col = 1; col <= w; col += 16) {
        const int k = row * gw + col;
        const __m128i v = at(k);
        // Earlier neighbours must be below (v - n > 0), later ones not above (n - v == 0).
        const __m128i below = _mm_min_epu8(_mm_min_epu8(_mm_subs_epu8(v, at(k + offsets[0])), _mm_subs_epu8(v, at(k + offsets[1]))),
                                           _mm_min_epu8(_mm_subs_epu8(v, at(k + offsets[2])), _mm_subs_epu8(v, at(k + offsets[3]))));
        const __m128i above = _mm_or_si128(_mm_or_si128(_mm_subs_epu8(at(k + offsets[4]), v), _mm_subs_epu8(at(k + offsets[5]), v)),
                                           _mm_or_si128(_mm_subs_epu8(at(k + offsets[6]), v), _mm_subs_epu8(at(k + offsets[7]), v)));
        const __m128i bright = _mm_cmpeq_epi8(_mm_max_epu8(v, lowest), v);
        const unsigned fails = static_cast<unsigned>(_mm_movemask_epi8(_mm_cmpeq_epi8(below, zero)));
        const unsigned holds = static_cast<unsigned>(_mm_movemask_epi8(_mm_and_si128(_mm_cmpeq_epi8(above, zero), bright)));
        unsigned bits = holds & ~fails & (w - col + 1 >= 16 ? 0xFFFFu : (1u << (w - col + 1)) - 1u);
        for (; bits != 0; bits &= bits - 1) peaks[num_peaks++] = k + __builtin_ctz(bits);
      }
    }
  } else
#endif
  for (size_t i = 0; i < num_pixels_; ++i) {
    const int k = static_cast<int>(gy[i]) * gw + static_cast<int>(gx[i]);
    const int v = grid[k];
    // Above every neighbour earlier in raster order, at least level with every later one (one
    // test, no branch per neighbour: which neighbour ends the test is unpredictable).
    const uint8_t* c = grid + k;
    const bool is_peak = ((c[offsets[0]] < v) & (c[offsets[1]] < v) & (c[offsets[2]] < v) & (c[offsets[3]] < v) &
                          (c[offsets[4]] <= v) & (c[offsets[5]] <= v) & (c[offsets[6]] <= v) & (c[offsets[7]] <= v) &
                          (weight[i] >= dimmest_peak)) != 0;
    peaks[num_peaks] = k;  // kept when a peak
    num_peaks += is_peak ? 1 : 0;
  }
  if (num_peaks < 2) return;
  std::sort(peaks, peaks + num_peaks, [&](int32_t a, int32_t b) { return grid_[static_cast<size_t>(a)] > grid_[static_cast<size_t>(b)]; });
  // A peak is a marker of its own when the dip on the straight way to every brighter distinct
  // peak falls below 3/4 of its height above the threshold (noise on a flat top does not).
  size_t distinct = 0;
  for (size_t i = 0; i < num_peaks; ++i) {
    const int px = peaks[i] % gw, py = peaks[i] / gw;
    const double height = grid_[static_cast<size_t>(peaks[i])];
    bool own = true;
    for (size_t j = 0; j < distinct && own; ++j) {
      const int qx = peaks[j] % gw, qy = peaks[j] / gw;
      const int steps = 2 * std::max(std::abs(qx - px), std::abs(qy - py));
      double dip = height;
      for (int s = 1; s < steps; ++s) {
        // (grid coordinates are >= 0: truncating x + 0.5 rounds)
        const int x = static_cast<int>(px + (qx - px) * static_cast<double>(s) / steps + 0.5);
        const int y = static_cast<int>(py + (qy - py) * static_cast<double>(s) / steps + 0.5);
        dip = std::min(dip, static_cast<double>(grid_[static_cast<size_t>(y * gw + x)]));
      }
      own = dip < 0.75 * height;
    }
    if (own) peaks[distinct++] = peaks[i];
  }
  if (distinct < 2) return;
  peaks_distinct_ = true;
  // Each start at the weighted centroid of its peak's 3 x 3 pixels (nearer the centre than
  // the peak pixel: fewer iterations).
  const double r = std::sqrt(static_cast<double>(num_pixels_) / (kPi * static_cast<double>(distinct)));
  for (size_t i = 0; i < distinct && static_cast<int>(i) < options_.max_markers; ++i) {
    const int k = peaks[i];
    static constexpr int kDx[8] = {-1, 0, 1, -1, 1, -1, 0, 1}, kDy[8] = {-1, -1, -1, 0, 0, 1, 1, 1};  // of offsets[]
    double w = grid_[static_cast<size_t>(k)], wx = 0.0, wy = 0.0;
    for (int j = 0; j < 8; ++j) {
      const double n = grid_[static_cast<size_t>(k + offsets[j])];
      w += n;
      wx += n * kDx[j];
      wy += n * kDy[j];
    }
    discs->push_back(Disc{k % gw + wx / w, k / gw + wy / w, r});
  }
}

size_t BlobSplitter::WorstExplainedPixel() const {
  double worst = 1.0;  // a pixel this far outside every disc needs a disc of its own
  size_t at = num_pixels_;
  auto consider = [&](size_t i) {
    // A pixel within a disc's reach (by the squared distance, with a margin far beyond
    // rounding) is less than `worst` (>= 1) outside it: no square root needed.
    bool within_reach = false;
    for (const Disc& d : trial_) {
      const double dx = px_[i] - d.x, dy = py_[i] - d.y;
      within_reach = within_reach || dx * dx + dy * dy < (d.r + 1.0) * (d.r + 1.0) * (1.0 - 1e-9);
    }
    if (within_reach) return;
    double outside = 1e9;
    for (const Disc& d : trial_)
      outside = std::min(outside, std::sqrt((px_[i] - d.x) * (px_[i] - d.x) + (py_[i] - d.y) * (py_[i] - d.y)) - d.r);
    if (outside > worst) {
      worst = outside;
      at = i;
    }
  };
#if defined(__SSE2__)
  // Most pixels lie well within a disc's reach: 4 at a time in float, with a margin (a thousandth
  // of the reach) far beyond float's rounding; only the others are looked at one by one.
  if (trial_.size() <= 6) {
    float reach_sq[6], disc_x[6], disc_y[6];
    const size_t k_count = trial_.size();
    for (size_t k = 0; k < k_count; ++k) {
      reach_sq[k] = static_cast<float>((trial_[k].r + 1.0) * (trial_[k].r + 1.0) * (1.0 - 1e-3));
      disc_x[k] = static_cast<float>(trial_[k].x);
      disc_y[k] = static_cast<float>(trial_[k].y);
    }
    for (size_t i = 0; i < num_pixels_; i += 4) {
      const __m128 x = _mm_loadu_ps(&px_[i]), y = _mm_loadu_ps(&py_[i]);
      __m128 near = _mm_setzero_ps();
      for (size_t k = 0; k < k_count; ++k) {
        const __m128 dx = _mm_sub_ps(x, _mm_set1_ps(disc_x[k])), dy = _mm_sub_ps(y, _mm_set1_ps(disc_y[k]));
        near = _mm_or_ps(near, _mm_cmplt_ps(_mm_add_ps(_mm_mul_ps(dx, dx), _mm_mul_ps(dy, dy)), _mm_set1_ps(reach_sq[k])));
      }
      const int within = _mm_movemask_ps(near);
      if (within == 0xF) continue;
      for (size_t j = 0; j < 4 && i + j < num_pixels_; ++j)
        if ((within & (1 << j)) == 0) consider(i + j);
    }
    return at;
  }
#endif
  for (size_t i = 0; i < num_pixels_; ++i) consider(i);
  return at;
}

bool BlobSplitter::TryFit(double* best_mismatch) {
  if (!FitDiscs(trial_)) return false;
  Consider(best_mismatch, false);
  return true;
}

void BlobSplitter::Consider(double* best_mismatch, bool cut_by_a_wall) {
  // The explanation with the lowest mismatch wins, each further disc and an occluding line
  // paying a toll: more must explain clearly more.
  constexpr double kTollPerDisc = 0.05, kTollForAWall = 0.05;
  const double mismatch = Mismatch(trial_);
  const double score = mismatch + kTollPerDisc * static_cast<double>(trial_.size() - 1) + (cut_by_a_wall ? kTollForAWall : 0.0);
  if (score < best_score_) {
    best_ = trial_;
    best_score_ = score;
    best_cut_by_a_wall_ = cut_by_a_wall;
    *best_mismatch = mismatch;
  }
}

const BlobSplitter::Moments& BlobSplitter::BlobMoments() const {
  if (moments_ready_) return moments_;
  moments_ready_ = true;
  const double sw = centroid_sums_[0], sx = centroid_sums_[1], sy = centroid_sums_[2];  // (CollectPixels)
  Moments& m = moments_;
  m.cx = sx / sw;
  m.cy = sy / sw;
  double sxx = 0, syy = 0, sxy = 0;
  for (size_t i = 0; i < num_pixels_; ++i) {
    const double dx = px_[i] - m.cx, dy = py_[i] - m.cy;
    sxx += pw_[i] * dx * dx;
    syy += pw_[i] * dy * dy;
    sxy += pw_[i] * dx * dy;
  }
  sxx /= sw;
  syy /= sw;
  sxy /= sw;
  const double half_trace = 0.5 * (sxx + syy);
  const double spread = std::sqrt(std::max(0.0, 0.25 * (sxx - syy) * (sxx - syy) + sxy * sxy));
  m.major = half_trace + spread;
  m.minor = std::max(0.0, half_trace - spread);
  m.major_angle = 0.5 * std::atan2(2.0 * sxy, sxx - syy);
  return m;
}

bool BlobSplitter::BlobHasAWaist() const {
  if (waist_ < 0) {  // once per Split
    const Moments& m = BlobMoments();
    waist_ = HasAWaist(m.cx, m.cy, m.major_angle) ? 1 : 0;
  }
  return waist_ != 0;
}

bool BlobSplitter::HasAWaist(double cx, double cy, double major_angle) const {
  // The blob's width along its long axis (pixels per 1 px bin, smoothed over three bins: a
  // slanted outline steps by a pixel here and there). A waist: after narrowing by a quarter of
  // the widest (and 2 px), it widens as much again.
  const double ax = std::cos(major_angle), ay = std::sin(major_angle);
  int width[64] = {0};
  double lowest = 1e9;
  for (size_t i = 0; i < num_pixels_; ++i) lowest = std::min(lowest, (px_[i] - cx) * ax + (py_[i] - cy) * ay);
  int bins = 0;
  for (size_t i = 0; i < num_pixels_; ++i) {
    const int bin = std::min(63, static_cast<int>((px_[i] - cx) * ax + (py_[i] - cy) * ay - lowest));
    ++width[bin];
    bins = std::max(bins, bin + 1);
  }
  double smooth[64], widest = 0.0;
  for (int b = 0; b < bins; ++b) {
    smooth[b] = 0.5 * width[b] + 0.25 * (b > 0 ? width[b - 1] : 0) + 0.25 * (b + 1 < bins ? width[b + 1] : 0);
    widest = std::max(widest, smooth[b]);
  }
  const double dip = std::max(1.0, 0.12 * widest);
  for (int direction : {1, -1}) {
    double peak_so_far = 0.0, narrowest = 1e9;
    for (int k = 0; k < bins; ++k) {
      const int b = direction > 0 ? k : bins - 1 - k;
      if (peak_so_far - narrowest >= dip && smooth[b] - narrowest >= dip) return true;
      if (smooth[b] >= peak_so_far) {
        peak_so_far = smooth[b];
        narrowest = smooth[b];
      } else {
        narrowest = std::min(narrowest, smooth[b]);
      }
    }
  }
  return false;
}

bool BlobSplitter::TryCrescent(double* best_mismatch, bool consider) {
  // A small marker cut is a handful of pixels: its shape cannot tell a crescent from touching
  // markers (rendered pairs of 1.2 px radius: 12 of 40 were taken for crescents below these).
  constexpr double kSmallestCrescentRadiusPx = 3.0;  // at the threshold
  if (num_pixels_ < kFewestShapePixels) return false;
  // A marker partly behind a limb: a disc cut by a straight line. The line runs along the
  // blob's long axis, on its flat side (the side its mass leans to: a circular segment is
  // heaviest at its chord), through its outermost pixels there.
  const Moments& moments = BlobMoments();
  const double cx = moments.cx, cy = moments.cy, major_angle = moments.major_angle;
  // Touching markers leave a waist between them; a disc cut by a line has none.
  if (BlobHasAWaist()) return false;
  const double angle = major_angle + 0.5 * kPi;  // the minor axis
  double nx = std::cos(angle), ny = std::sin(angle), skew = 0.0;
  // One pass for the skew and how far the blob reaches either way along the normal (the far
  // side's reach is minus the near side's: negation rounds exactly).
  double reach_plus = -1e9, reach_minus = 1e9;
  const float interior = brightest_weight_;
  for (size_t i = 0; i < num_pixels_; ++i) {
    const double u = (px_[i] - cx) * nx + (py_[i] - cy) * ny;
    skew += pw_[i] * u * u * u;
    const double along = px_[i] * nx + py_[i] * ny;
    reach_plus = std::max(reach_plus, along);
    reach_minus = std::min(reach_minus, along);
  }
  double reach = reach_plus;
  if (skew > 0.0) {  // the long tail points away from the chord
    nx = -nx;
    ny = -ny;
    reach = -reach_minus;
  }
  // The line itself: where the light falls to half the interior's. A pixel the line covers by
  // a fraction f (its brightness over the interior's) has its centre f - 1/2 inside the line.
  // A limb cuts through the marker's bright interior: the blob is bright right up to the line.
  // A round edge (touching markers, a small marker) fades out there.
  const float brightest = interior;
  float brightest_at_line = 0.0f;
  double line = -1e9;
  for (size_t i = 0; i < num_pixels_; ++i) {
    const double along = px_[i] * nx + py_[i] * ny;
    const double covered = std::min(1.0, static_cast<double>(pw_[i]) / interior);
    if (covered >= 0.1) line = std::max(line, along + covered - 0.5);
    if (along >= reach - 0.75) brightest_at_line = std::max(brightest_at_line, pw_[i]);
  }
  if (brightest_at_line < 0.4f * brightest) return false;
  const Edge wall{nx, ny, line};
  // Beyond the line the image holds no evidence (the limb hides what is there). Only the
  // mismatch of the explanation (consider) needs it.
  if (consider) {
    evidence_.assign(grid_cells_, 1.0f);
    for (int gy = 0; gy < grid_height_; ++gy)
      for (int gx = 0; gx < grid_width_; ++gx) {
        const size_t k = static_cast<size_t>(gy * grid_width_ + gx);
        if ((!in_image_.empty() && in_image_[k] == 0.0f) || gx * nx + gy * ny > wall.c) evidence_[k] = 0.0f;
      }
    in_image_.swap(evidence_);
    edges_.push_back(wall);
  }
  auto restore = [&] {
    if (!consider) return;
    edges_.pop_back();
    in_image_.swap(evidence_);
  };
  // The centre: a circle fitted (algebraically, Kasa) to the blob's outline away from the line,
  // the arc the limb leaves. Outline pixels lie about half a pixel inside the threshold
  // contour all round: that shrinks the circle, it does not move its centre.
  double sxx2 = 0, sxy2 = 0, syy2 = 0, sx1 = 0, sy1 = 0, s1 = 0, sxz = 0, syz = 0, sz = 0;
  const int gw = grid_width_;
  for (size_t i = 0; i < num_pixels_; ++i) {
    if (px_[i] * nx + py_[i] * ny > line - 1.0) continue;  // on (or near) the line
    const int k = static_cast<int>(py_[i]) * gw + static_cast<int>(px_[i]);
    if (grid_[static_cast<size_t>(k - 1)] != 0 && grid_[static_cast<size_t>(k + 1)] != 0 &&
        grid_[static_cast<size_t>(k - gw)] != 0 && grid_[static_cast<size_t>(k + gw)] != 0)
      continue;  // inside
    const double x = px_[i], y = py_[i], z = x * x + y * y;
    sxx2 += x * x, sxy2 += x * y, syy2 += y * y, sx1 += x, sy1 += y, s1 += 1.0;
    sxz += x * z, syz += y * z, sz += z;
  }
  if (s1 < 8.0) {  // too little arc to fit
    restore();
    return false;
  }
  // [x y 1] [D E F]^T = -(x^2 + y^2), least squares: the 3 x 3 normal equations (Cramer).
  const double m[3][3] = {{sxx2, sxy2, sx1}, {sxy2, syy2, sy1}, {sx1, sy1, s1}}, rhs[3] = {-sxz, -syz, -sz};
  auto det3 = [](const double q[3][3]) {
    return q[0][0] * (q[1][1] * q[2][2] - q[1][2] * q[2][1]) - q[0][1] * (q[1][0] * q[2][2] - q[1][2] * q[2][0]) +
           q[0][2] * (q[1][0] * q[2][1] - q[1][1] * q[2][0]);
  };
  const double det = det3(m);
  double solution[3] = {0, 0, 0};
  for (int col = 0; col < 3 && std::abs(det) > 1e-9; ++col) {
    double q[3][3];
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) q[r][c] = c == col ? rhs[r] : m[r][c];
    solution[col] = det3(q) / det;
  }
  const double centre_x = -0.5 * solution[0], centre_y = -0.5 * solution[1];
  const double outline_radius_sq = centre_x * centre_x + centre_y * centre_y - solution[2];
  if (std::abs(det) <= 1e-9 || !(outline_radius_sq > 0.0)) {
    restore();
    return false;
  }
  Disc disc{centre_x, centre_y, std::sqrt(outline_radius_sq) + 0.5};  // the outline pixels' centres lie inside
  disc.slab_half_width = line - (centre_x * nx + centre_y * ny);     // the centre's distance to the line
  // Plausible as a marker behind a limb: big enough, cut by the line in front of its centre
  // (at least half of it shows) and by a good part, reaching beyond the blob only across the line.
  double t_low = 1e9, t_high = -1e9, n_low = 1e9;
  for (size_t i = 0; i < num_pixels_; ++i) {
    const double t = -px_[i] * ny + py_[i] * nx, n = px_[i] * nx + py_[i] * ny;
    t_low = std::min(t_low, t);
    t_high = std::max(t_high, t);
    n_low = std::min(n_low, n);
  }
  const double t_centre = -disc.x * ny + disc.y * nx, n_centre = disc.x * nx + disc.y * ny;
  const bool plausible = disc.r >= kSmallestCrescentRadiusPx && disc.slab_half_width >= 0.0 &&
                         disc.slab_half_width <= 0.8 * disc.r && t_centre - disc.r >= t_low - 1.5 &&
                         t_centre + disc.r <= t_high + 1.5 && n_centre - disc.r >= n_low - 1.5;
  if (plausible && consider) {
    double flux = 0.0, area = 0.0;
    for (size_t i = 0; i < num_pixels_; ++i) flux += pw_[i], area += 1.0;
    disc.flux = flux;
    disc.area = area;
    trial_.assign(1, disc);
    Consider(best_mismatch, true);
  }
  restore();
  return plausible;
}

bool BlobSplitter::Split(const ImageView& image, int threshold, const PixelBox& box, int seed_x, int seed_y,
                         int area_px, std::vector<SplitMarker>* markers, const SplitHints& hints) {
  markers->clear();
  const size_t box_area = static_cast<size_t>(box.x1 - box.x0 + 1) * static_cast<size_t>(box.y1 - box.y0 + 1);
  if (box.x1 < box.x0 || box.y1 < box.y0 || box_area > 4 * max_pixels_) return false;
  // A copied splitter has empty buffers (vector copies keep no spare room): reserve on first use.
  if (stack_.capacity() < max_pixels_) Reserve(static_cast<double>(max_pixels_));
  CollectPixels(image, threshold, box, seed_x, seed_y, area_px, hints.mask, hints.walls);
  if (num_pixels_ > max_pixels_ || num_pixels_ < 4) return false;
  moments_ready_ = false;
  waist_ = -1;

  best_.clear();
  best_score_ = std::numeric_limits<double>::infinity();
  best_cut_by_a_wall_ = false;
  double best_mismatch = std::numeric_limits<double>::infinity();
  const size_t predicted = hints.predicted_px != nullptr ? hints.predicted_px->size() : 0;
  auto to_grid = [&](const Vec2d& p) { return Vec2d(p.x - box.x0 + 1, p.y - box.y0 + 1); };

  // One marker predicted here, and no sign of a second (two distinct peaks, a waist): the blob
  // is that marker, its shape cut by a limb or spread by blooming.
  if (predicted == 1 && edges_.empty()) {
    PeakStarts(&trial_);
    if (!peaks_distinct_ && !BlobHasAWaist() && TakeThePredictedMarker(to_grid((*hints.predicted_px)[0]), &best_mismatch))
      return WriteMarkers(box, best_mismatch, markers);
  }

  // A blob the image's edge cuts may be one marker: a disc centred in the window mirrored
  // about the edge. More discs must then explain the blob clearly better.
  if (!edges_.empty()) {
    trial_.assign(1, Disc{BlobMoments().cx, BlobMoments().cy, std::sqrt(static_cast<double>(num_pixels_) / kPi)});
    TryFit(&best_mismatch);
  }
  // Several markers predicted: discs start where they were predicted.
  if (predicted >= 2 && predicted <= static_cast<size_t>(options_.max_markers)) {
    trial_.clear();
    const double r0 = std::max(1.0, std::sqrt(static_cast<double>(num_pixels_) / (kPi * static_cast<double>(predicted))));
    for (const Vec2d& p : *hints.predicted_px) {
      const Vec2d g = to_grid(p);
      trial_.push_back(Disc{g.x, g.y, r0});
    }
    TryFit(&best_mismatch);
  }

  // Start 1: the blob's distinct brightness peaks (small blurred blobs, unequal markers).
  PeakStarts(&trial_);
  if (trial_.size() >= 2) TryFit(&best_mismatch);
  if (best_.size() < 2 || best_mismatch > 0.5 * options_.max_mismatch) {
    // Start 2: two discs along the blob's major axis (from its moments), then one more at a
    // time where the discs explain the blob worst (flat-topped blobs, whose peaks are noise).
    const Moments& moments = BlobMoments();
    const double cx = moments.cx, cy = moments.cy, major = moments.major, minor = moments.minor;
    const double angle = moments.major_angle;
    const double offset = std::sqrt(std::max(major - minor, 0.25));
    const double r0 = std::max(1.0, 2.0 * std::sqrt(minor));
    trial_.assign({Disc{cx + offset * std::cos(angle), cy + offset * std::sin(angle), r0},
                   Disc{cx - offset * std::cos(angle), cy - offset * std::sin(angle), r0}});
    for (int k = 2; k <= options_.max_markers; ++k) {
      if (k > 2) {
        const size_t at = WorstExplainedPixel();
        if (at == num_pixels_) break;
        double mean_r = 0.0;
        for (const Disc& d : trial_) mean_r += d.r / static_cast<double>(trial_.size());
        trial_.push_back(Disc{px_[at], py_[at], mean_r});
      }
      if (!TryFit(&best_mismatch)) break;
    }
  }
  // A large blob that looks like one marker behind a limb (convex, one plateau, bright up to a
  // straight side) is only taken for several markers on evidence of them: two distinct
  // brightness peaks, or a waist. Otherwise it is one marker behind a limb, or markers too
  // close to tell; either way not a split.
  if (best_.size() >= 2 && num_pixels_ >= kFewestShapePixels && !peaks_distinct_ && !BlobHasAWaist() &&
      edges_.empty() && TryCrescent(&best_mismatch, /*consider=*/false)) {
    best_.clear();
    best_score_ = std::numeric_limits<double>::infinity();
    best_mismatch = std::numeric_limits<double>::infinity();
  }
  // Start 3: one marker partly hidden behind a limb (a crescent), only when no set of whole
  // discs explains the blob (a crescent taken for touching markers would report one marker
  // between two) and the image edge does not cut it.
  if (options_.crescents && edges_.empty() && !(best_.size() >= 2 && best_mismatch <= options_.max_mismatch))
    TryCrescent(&best_mismatch, /*consider=*/true);
  if (best_mismatch > options_.max_mismatch || best_.empty() ||
      (best_.size() < 2 && edges_.empty() && !best_cut_by_a_wall_))
    return false;
  return WriteMarkers(box, best_mismatch, markers);
}

bool BlobSplitter::TakeThePredictedMarker(const Vec2d& predicted, double* best_mismatch) {
  best_.clear();
  best_score_ = std::numeric_limits<double>::infinity();
  best_cut_by_a_wall_ = false;
  double mismatch = std::numeric_limits<double>::infinity();
  const Moments& moments = BlobMoments();
  const double from_centroid = std::hypot(predicted.x - moments.cx, predicted.y - moments.cy);
  if (from_centroid <= kOnePredictedMarkerPx) {
    // The centroid is where the marker was predicted: the blob is that marker, and a second
    // one the previous frames did not see (it was hidden) would have pulled it away.
    trial_.assign(1, Disc{moments.cx, moments.cy, std::sqrt(static_cast<double>(num_pixels_) / kPi)});
    if (!FitDiscs(trial_)) return false;
    best_ = trial_;
    mismatch = Mismatch(best_);
  } else if (!(TryCrescent(&mismatch, /*consider=*/true) && best_.size() == 1 &&
               std::hypot(predicted.x - best_[0].x, predicted.y - best_[0].y) <= 2.0 * kOnePredictedMarkerPx)) {
    // Nor is it a disc behind a limb centred where the marker was predicted.
    best_.clear();
    return false;
  }
  if (mismatch > options_.max_mismatch) {
    best_.clear();
    return false;
  }
  *best_mismatch = mismatch;
  return true;
}

bool BlobSplitter::WriteMarkers(const PixelBox& box, double best_mismatch, std::vector<SplitMarker>* markers) const {
  for (const Disc& d : best_) {
    SplitMarker m;
    m.pixel = Vec2d(box.x0 - 1 + d.x, box.y0 - 1 + d.y);  // grid -> image coordinates
    m.radius_px = d.r;
    m.flux = d.flux;
    // The less of its disc a marker keeps, the less its centre is known (a first estimate:
    // the windowed centroid's spread on rendered pairs, plus what the discs leave unexplained).
    const double kept = std::min(1.0, d.slab_half_width / std::max(d.r, 1e-6));
    m.uncertainty_px = 0.03 + 0.25 * (1.0 - kept) + 0.5 * best_mismatch / static_cast<double>(best_.size());
    markers->push_back(m);
  }
  return true;
}

}  // namespace irmocap
