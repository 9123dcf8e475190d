#include "irmocap/reconstruct/reconstructor.h"
#include "irmocap/util/cpu_features.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <functional>
#include <iostream>
#include <limits>
#include <numeric>
#include <stdexcept>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#if defined(__GNUC__) && (defined(__x86_64__) || defined(__i386__))
#include <immintrin.h>
#endif

namespace irmocap {
namespace {

Mat3d Skew(const Vec3d& t) {
  Mat3d m(0.0);  // column-major: m[col][row]
  m[1][0] = -t.z;
  m[2][0] = t.y;
  m[0][1] = t.z;
  m[2][1] = -t.x;
  m[0][2] = -t.y;
  m[1][2] = t.x;
  return m;
}

Mat3d IntrinsicMatrix(const CameraModel& m) {
  Mat3d k(1.0);
  k[0][0] = m.fx;
  k[1][1] = m.fy;
  k[2][0] = m.cx;
  k[2][1] = m.cy;
  return k;
}

// The pairing's first epipolar test (MakeNearMasks) for camera j's points [begin, end) (at most 64)
// against the line (lx, ly, lz) of a point a: bit q - begin of `pairing` set when point q is clearly
// beyond the tolerance, algebraic > (tolerance x shorter normal) x (1 + 1e-9), and of `wide` when it
// is beyond the near masks' wider one (the same test with wide_tolerance for epipolar_tolerance). The
// same operations in the same order in every variant (no fused multiply-add: the same numbers), two
// or four points at a time.
#if defined(__GNUC__) && (defined(__x86_64__) || defined(__i386__))
#define IRMOCAP_AVX_DISPATCH 1
#endif

struct Beyond {
  uint64_t pairing = 0, wide = 0;
};

inline Beyond BeyondTailPlain(Beyond beyond, size_t q, size_t begin, size_t end, const double* xs, const double* ys,
                              const double* norms, const double* uncertainties, double lx, double ly, double lz,
                              double norm_a, double uncertainty_a, double epipolar_tolerance, double wide_tolerance) {
  for (; q < end; ++q) {
    const double spread = 3.0 * (uncertainty_a + uncertainties[q]);
    const double algebraic = std::abs(xs[q] * lx + ys[q] * ly + lz);
    const double shorter_norm = std::min(norm_a, norms[q]);
    beyond.pairing |= static_cast<uint64_t>(algebraic > (epipolar_tolerance + spread) * shorter_norm * (1.0 + 1e-9)) << (q - begin);
    beyond.wide |= static_cast<uint64_t>(algebraic > (wide_tolerance + spread) * shorter_norm * (1.0 + 1e-9)) << (q - begin);
  }
  return beyond;
}

inline Beyond BeyondTailCertain(Beyond beyond, size_t q, size_t begin, size_t end, const double* xs, const double* ys,
                                const double* limits, const double* wide_limits, double lx, double ly, double lz,
                                double limit_a, double wide_limit_a) {
  for (; q < end; ++q) {
    const double algebraic = std::abs(xs[q] * lx + ys[q] * ly + lz);
    beyond.pairing |= static_cast<uint64_t>(algebraic > std::min(limit_a, limits[q])) << (q - begin);
    beyond.wide |= static_cast<uint64_t>(algebraic > std::min(wide_limit_a, wide_limits[q])) << (q - begin);
  }
  return beyond;
}

Beyond BeyondMaskPlain(const double* xs, const double* ys, const double* norms, const double* uncertainties,
                       size_t begin, size_t end, double lx, double ly, double lz, double norm_a, double uncertainty_a,
                       double epipolar_tolerance, double wide_tolerance) {
  Beyond beyond;
  size_t q = begin;
#if defined(__SSE2__)
  const __m128d v_lx = _mm_set1_pd(lx), v_ly = _mm_set1_pd(ly), v_lz = _mm_set1_pd(lz);
  const __m128d v_norm_a = _mm_set1_pd(norm_a), v_ua = _mm_set1_pd(uncertainty_a);
  const __m128d v_epipolar = _mm_set1_pd(epipolar_tolerance), v_wide = _mm_set1_pd(wide_tolerance);
  const __m128d v_three = _mm_set1_pd(3.0), v_margin = _mm_set1_pd(1.0 + 1e-9), v_sign = _mm_set1_pd(-0.0);
  for (; q + 2 <= end; q += 2) {
    const __m128d spread = _mm_mul_pd(v_three, _mm_add_pd(v_ua, _mm_loadu_pd(uncertainties + q)));
    const __m128d sum =
        _mm_add_pd(_mm_add_pd(_mm_mul_pd(_mm_loadu_pd(xs + q), v_lx), _mm_mul_pd(_mm_loadu_pd(ys + q), v_ly)), v_lz);
    const __m128d algebraic = _mm_andnot_pd(v_sign, sum);
    const __m128d shorter_norm = _mm_min_pd(_mm_loadu_pd(norms + q), v_norm_a);  // norms[q] < norm_a ? norms[q] : norm_a
    const __m128d limit = _mm_mul_pd(_mm_mul_pd(_mm_add_pd(v_epipolar, spread), shorter_norm), v_margin);
    const __m128d wide_limit = _mm_mul_pd(_mm_mul_pd(_mm_add_pd(v_wide, spread), shorter_norm), v_margin);
    beyond.pairing |= static_cast<uint64_t>(_mm_movemask_pd(_mm_cmpgt_pd(algebraic, limit))) << (q - begin);
    beyond.wide |= static_cast<uint64_t>(_mm_movemask_pd(_mm_cmpgt_pd(algebraic, wide_limit))) << (q - begin);
  }
#endif
  return BeyondTailPlain(beyond, q, begin, end, xs, ys, norms, uncertainties, lx, ly, lz, norm_a, uncertainty_a,
                         epipolar_tolerance, wide_tolerance);
}

// No uncertainty on either side: limits[q] and limit_a (wide_limits[q], wide_limit_a) are each point's
// tolerance x normal x margin.
Beyond BeyondMaskCertainPlain(const double* xs, const double* ys, const double* limits, const double* wide_limits,
                              size_t begin, size_t end, double lx, double ly, double lz, double limit_a,
                              double wide_limit_a) {
  Beyond beyond;
  size_t q = begin;
#if defined(__SSE2__)
  const __m128d v_lx = _mm_set1_pd(lx), v_ly = _mm_set1_pd(ly), v_lz = _mm_set1_pd(lz);
  const __m128d v_limit_a = _mm_set1_pd(limit_a), v_wide_limit_a = _mm_set1_pd(wide_limit_a);
  const __m128d v_sign = _mm_set1_pd(-0.0);
  for (; q + 2 <= end; q += 2) {
    const __m128d sum =
        _mm_add_pd(_mm_add_pd(_mm_mul_pd(_mm_loadu_pd(xs + q), v_lx), _mm_mul_pd(_mm_loadu_pd(ys + q), v_ly)), v_lz);
    const __m128d algebraic = _mm_andnot_pd(v_sign, sum);
    const __m128d limit = _mm_min_pd(_mm_loadu_pd(limits + q), v_limit_a);
    const __m128d wide_limit = _mm_min_pd(_mm_loadu_pd(wide_limits + q), v_wide_limit_a);
    beyond.pairing |= static_cast<uint64_t>(_mm_movemask_pd(_mm_cmpgt_pd(algebraic, limit))) << (q - begin);
    beyond.wide |= static_cast<uint64_t>(_mm_movemask_pd(_mm_cmpgt_pd(algebraic, wide_limit))) << (q - begin);
  }
#endif
  return BeyondTailCertain(beyond, q, begin, end, xs, ys, limits, wide_limits, lx, ly, lz, limit_a, wide_limit_a);
}

#if defined(IRMOCAP_AVX_DISPATCH)
__attribute__((target("avx"))) Beyond BeyondMaskAvx(const double* xs, const double* ys, const double* norms,
                                                    const double* uncertainties, size_t begin, size_t end, double lx,
                                                    double ly, double lz, double norm_a, double uncertainty_a,
                                                    double epipolar_tolerance, double wide_tolerance) {
  Beyond beyond;
  size_t q = begin;
  const __m256d v_lx = _mm256_set1_pd(lx), v_ly = _mm256_set1_pd(ly), v_lz = _mm256_set1_pd(lz);
  const __m256d v_norm_a = _mm256_set1_pd(norm_a), v_ua = _mm256_set1_pd(uncertainty_a);
  const __m256d v_epipolar = _mm256_set1_pd(epipolar_tolerance), v_wide = _mm256_set1_pd(wide_tolerance);
  const __m256d v_three = _mm256_set1_pd(3.0), v_margin = _mm256_set1_pd(1.0 + 1e-9), v_sign = _mm256_set1_pd(-0.0);
  for (; q + 4 <= end; q += 4) {
    const __m256d spread = _mm256_mul_pd(v_three, _mm256_add_pd(v_ua, _mm256_loadu_pd(uncertainties + q)));
    const __m256d sum = _mm256_add_pd(
        _mm256_add_pd(_mm256_mul_pd(_mm256_loadu_pd(xs + q), v_lx), _mm256_mul_pd(_mm256_loadu_pd(ys + q), v_ly)), v_lz);
    const __m256d algebraic = _mm256_andnot_pd(v_sign, sum);
    const __m256d shorter_norm = _mm256_min_pd(_mm256_loadu_pd(norms + q), v_norm_a);
    const __m256d limit = _mm256_mul_pd(_mm256_mul_pd(_mm256_add_pd(v_epipolar, spread), shorter_norm), v_margin);
    const __m256d wide_limit = _mm256_mul_pd(_mm256_mul_pd(_mm256_add_pd(v_wide, spread), shorter_norm), v_margin);
    beyond.pairing |= static_cast<uint64_t>(_mm256_movemask_pd(_mm256_cmp_pd(algebraic, limit, _CMP_GT_OQ))) << (q - begin);
    beyond.wide |= static_cast<uint64_t>(_mm256_movemask_pd(_mm256_cmp_pd(algebraic, wide_limit, _CMP_GT_OQ))) << (q - begin);
  }
  return BeyondTailPlain(beyond, q, begin, end, xs, ys, norms, uncertainties, lx, ly, lz, norm_a, uncertainty_a,
                         epipolar_tolerance, wide_tolerance);
}

__attribute__((target("avx"))) Beyond BeyondMaskCertainAvx(const double* xs, const double* ys, const double* limits,
                                                           const double* wide_limits, size_t begin, size_t end, double lx,
                                                           double ly, double lz, double limit_a, double wide_limit_a) {
  Beyond beyond;
  size_t q = begin;
  const __m256d v_lx = _mm256_set1_pd(lx), v_ly = _mm256_set1_pd(ly), v_lz = _mm256_set1_pd(lz);
  const __m256d v_limit_a = _mm256_set1_pd(limit_a), v_wide_limit_a = _mm256_set1_pd(wide_limit_a);
  const __m256d v_sign = _mm256_set1_pd(-0.0);
  for (; q + 4 <= end; q += 4) {
    const __m256d sum = _mm256_add_pd(
        _mm256_add_pd(_mm256_mul_pd(_mm256_loadu_pd(xs + q), v_lx), _mm256_mul_pd(_mm256_loadu_pd(ys + q), v_ly)), v_lz);
    const __m256d algebraic = _mm256_andnot_pd(v_sign, sum);
    const __m256d limit = _mm256_min_pd(_mm256_loadu_pd(limits + q), v_limit_a);
    const __m256d wide_limit = _mm256_min_pd(_mm256_loadu_pd(wide_limits + q), v_wide_limit_a);
    beyond.pairing |= static_cast<uint64_t>(_mm256_movemask_pd(_mm256_cmp_pd(algebraic, limit, _CMP_GT_OQ))) << (q - begin);
    beyond.wide |= static_cast<uint64_t>(_mm256_movemask_pd(_mm256_cmp_pd(algebraic, wide_limit, _CMP_GT_OQ))) << (q - begin);
  }
  return BeyondTailCertain(beyond, q, begin, end, xs, ys, limits, wide_limits, lx, ly, lz, limit_a, wide_limit_a);
}

const bool kHasAvx = CpuHasAvx();
#endif

Beyond BeyondMask(const double* xs, const double* ys, const double* norms, const double* uncertainties, size_t begin,
                  size_t end, double lx, double ly, double lz, double norm_a, double uncertainty_a,
                  double epipolar_tolerance, double wide_tolerance) {
#if defined(IRMOCAP_AVX_DISPATCH)
  if (kHasAvx)
    return BeyondMaskAvx(xs, ys, norms, uncertainties, begin, end, lx, ly, lz, norm_a, uncertainty_a, epipolar_tolerance,
                         wide_tolerance);
#endif
  return BeyondMaskPlain(xs, ys, norms, uncertainties, begin, end, lx, ly, lz, norm_a, uncertainty_a, epipolar_tolerance,
                         wide_tolerance);
}

Beyond BeyondMaskCertain(const double* xs, const double* ys, const double* limits, const double* wide_limits,
                         size_t begin, size_t end, double lx, double ly, double lz, double limit_a, double wide_limit_a) {
#if defined(IRMOCAP_AVX_DISPATCH)
  if (kHasAvx) return BeyondMaskCertainAvx(xs, ys, limits, wide_limits, begin, end, lx, ly, lz, limit_a, wide_limit_a);
#endif
  return BeyondMaskCertainPlain(xs, ys, limits, wide_limits, begin, end, lx, ly, lz, limit_a, wide_limit_a);
}


}  // namespace

Reconstructor::EpipolarLine Reconstructor::EpipolarLine::Of(const Mat3d& f, const Vec2d& x) {
  const Vec3d line = f * Vec3d(x, 1.0);
  return {line, std::sqrt(line.x * line.x + line.y * line.y)};
}

void ReconstructorOptions::Check() const {
  auto fail = [](const char* message) { throw std::invalid_argument(std::string("ReconstructorOptions: ") + message); };
  if (!(epipolar_tolerance_px > 0.0)) return fail("epipolar_tolerance_px must be positive");
  if (!(reprojection_tolerance_px > 0.0)) return fail("reprojection_tolerance_px must be positive");
  if (!(ghost_margin_px >= 0.0)) return fail("ghost_margin_px must not be negative");
  if (!(min_depth_mm >= 0.0 && max_depth_mm > min_depth_mm)) return fail("need 0 <= min_depth_mm < max_depth_mm");
  if (use_volume && !(volume_min_mm.x < volume_max_mm.x && volume_min_mm.y < volume_max_mm.y &&
                      volume_min_mm.z < volume_max_mm.z))
    return fail("volume_min_mm must be below volume_max_mm on every axis");
}

Reconstructor::Reconstructor(Rig rig, ReconstructorOptions options) : rig_(std::move(rig)), options_(options) {
  options_.Check();
  if (rig_.size() < 2) throw std::invalid_argument("reconstruction needs a rig with at least 2 cameras");
  if (rig_.size() > 64) throw std::invalid_argument("reconstruction supports at most 64 cameras");
  const size_t n = rig_.size();
  grids_.resize(n);
  cut_uncertainty_.assign(n, 0.0);
  cut_of_candidate_.assign(n, 0.0);
  judged_views_.assign(n, 0);
  dropped_views_.assign(n, 0);
  off_camera_.assign(n, 0);
  scaled_width_.reserve(n);
  flux_reference_.assign(n, 0.0);
  flux_scratch_.resize(n);
  fundamental_.assign(n * n, Mat3d(0.0));
  for (size_t i = 0; i < n; ++i) {
    for (size_t j = 0; j < n; ++j) {
      if (i == j) continue;
      const Rigid3 j_from_i = rig_[j].cam_from_world * rig_[i].cam_from_world.Inverse();
      const Mat3d essential = Skew(j_from_i.translation) * j_from_i.rotation;
      const Mat3d ki_inv = glm::inverse(IntrinsicMatrix(rig_[i].model));
      const Mat3d kj_inv = glm::inverse(IntrinsicMatrix(rig_[j].model));
      fundamental_[i * n + j] = glm::transpose(kj_inv) * essential * ki_inv;
    }
  }
}

bool Reconstructor::InsideLimits(const Vec3d& point) const {
  if (options_.use_volume) {
    for (int a = 0; a < 3; ++a)
      if (point[a] < options_.volume_min_mm[a] || point[a] > options_.volume_max_mm[a]) return false;
  }
  return true;
}

bool Reconstructor::FindCutViews(const Candidate& candidate, const Vec3d& point) {
  // Each view's width scaled to the marker's size (width x depth / fx) is the same in every camera
  // that sees the whole disc; the second widest view is the reference (one view may be wider: a
  // blob bloomed into a neighbour's). A view clearly narrower is cut: its centroid may lie off the
  // centre by up to the missing part of the radius.
  const size_t n = rig_.size();
  std::fill(cut_uncertainty_.begin(), cut_uncertainty_.end(), 0.0);
  if (width_px_.empty()) return false;
  scaled_width_.clear();
  for (size_t c = 0; c < n; ++c) {
    const int32_t k = Key(candidate, c);
    if (k >= 0) scaled_width_.push_back(width_px_[c][static_cast<size_t>(k)] * rig_[c].DepthOf(point) / rig_[c].model.fx);
  }
  if (scaled_width_.size() < 3) return false;
  std::nth_element(scaled_width_.begin(), scaled_width_.begin() + 1, scaled_width_.end(), std::greater<double>());
  const double reference = scaled_width_[1];
  bool cut = false;
  for (size_t c = 0; c < n; ++c) {
    const int32_t k = Key(candidate, c);
    if (k < 0) continue;
    const double expected_px = reference * rig_[c].model.fx / rig_[c].DepthOf(point);
    const double width = width_px_[c][static_cast<size_t>(k)];
    if (width >= kCutWidthRatio * expected_px) continue;
    cut_uncertainty_[c] = expected_px - width;
    cut = true;
  }
  return cut;
}

bool Reconstructor::HasACentreUnknownView(const Candidate& candidate) const {
  for (size_t c = 0; c < rig_.size(); ++c) {
    const int32_t k = Key(candidate, c);
    if (k >= 0 && IsCentreUnknown(c, k)) return true;
  }
  return false;
}

bool Reconstructor::HasASliverView(const Candidate& candidate) const {
  // Of two views, the one a limb leaves a sliver of is much narrower than the other at the
  // marker's depth (scaled widths, as in FindCutViews); a plain blob there (not recentred by the
  // detector) has its centroid on the sliver, up to a pixel off the centre: 10-20 mm in depth
  // with the thesis' two cameras. Without a third view nothing tells where the marker is.
  const size_t n = rig_.size();
  size_t cams[2], k = 0;
  for (size_t c = 0; c < n && k < 2; ++c)
    if (Key(candidate, c) >= 0) cams[k++] = c;
  if (k < 2) return false;
  double scaled[2];
  for (int v = 0; v < 2; ++v)
    scaled[v] = width_px_[cams[v]][static_cast<size_t>(Key(candidate, cams[v]))] * rig_[cams[v]].DepthOf(candidate.point) /
                rig_[cams[v]].model.fx;
  const int narrow = scaled[0] < scaled[1] ? 0 : 1;
  // A centre the detector estimated (a cut disc recentred, a split) may be that narrow: only a
  // narrower one is a sliver's.
  const bool estimated = UncertaintyOf(cams[narrow], Key(candidate, cams[narrow])) > 0.0;
  return scaled[narrow] < (estimated ? kSliverOfAnEstimatedCentreRatio : kCutWidthRatio) * scaled[1 - narrow];
}

bool Reconstructor::TriangulateCandidate(Candidate& candidate, std::span<const std::vector<Vec2d>> points_px) {
  const size_t n = rig_.size();
  std::fill(cut_uncertainty_.begin(), cut_uncertainty_.end(), 0.0);
  observations_.clear();
  for (size_t c = 0; c < n; ++c) {
    const int32_t k = keys_[candidate.key_offset + c];
    if (k >= 0)
      observations_.push_back({&rig_[c], points_px[c][static_cast<size_t>(k)], UncertaintyOf(c, k), RayOf(c, k)});
  }
  TriangulationResult t = Triangulate(observations_);
  if (!t.ok) return false;
  if (observations_.size() >= 3 && FindCutViews(candidate, t.point)) {
    // Again, the cut views weighing what their centres are worth.
    observations_.clear();
    for (size_t c = 0; c < n; ++c) {
      const int32_t k = keys_[candidate.key_offset + c];
      if (k >= 0)
        observations_.push_back({&rig_[c], points_px[c][static_cast<size_t>(k)], ViewUncertainty(c, k), RayOf(c, k)});
    }
    t = Triangulate(observations_);
    if (!t.ok) return false;
  }
  for (size_t c = 0; c < n; ++c) {
    if (keys_[candidate.key_offset + c] < 0) continue;
    const double depth = rig_[c].DepthOf(t.point);
    if (depth < options_.min_depth_mm || depth > options_.max_depth_mm) return false;
  }
  if (!InsideLimits(t.point)) return false;
  candidate.point = t.point;
  candidate.error_px = t.rms_error_px;
  candidate.num_views = static_cast<int>(observations_.size());
  candidate.hidden_in = candidate.empty_in = -1;  // (looked at again where asked: HowOtherCamerasSeeIt)
  return true;
}

void Reconstructor::HowOtherCamerasSeeIt(Candidate& candidate, std::span<const std::vector<Vec2d>> points_px) {
  if (candidate.hidden_in >= 0) return;
  int hidden = 0, empty = 0;
  for (size_t k = 0; k < rig_.size(); ++k) {
    if (Key(candidate, k) >= 0) continue;
    const Vec3d q = rig_[k].cam_from_world * candidate.point;
    if (q.z <= 0.0) continue;
    const Vec2d projected = rig_[k].model.IdealPixelFromNormalized({q.x / q.z, q.y / q.z});
    if (!rig_[k].model.InImage(projected)) continue;  // (ideal pixels: near enough to the image's edges)
    bool over_a_blob = false;
    for (size_t b = 0; b < points_px[k].size() && !over_a_blob; ++b) {
      const double half_width_px = width_px_.empty() ? 0.0 : 0.5 * width_px_[k][b];
      over_a_blob = glm::length(points_px[k][b] - projected) <= options_.reprojection_tolerance_px + half_width_px;
    }
    ++(over_a_blob ? hidden : empty);
  }
  candidate.hidden_in = static_cast<int8_t>(hidden);
  candidate.empty_in = static_cast<int8_t>(empty);
}

void Reconstructor::Reconstruct(std::span<const std::vector<Vec2d>> points_px, Reconstruction* out,
                                std::span<const std::vector<uint32_t>> index_of,
                                std::span<const std::vector<Vec3d>> merged_px,
                                std::span<const std::vector<double>> uncertainty_px,
                                std::span<const std::vector<double>> width_px,
                                std::span<const std::vector<double>> flux,
                                std::span<const std::vector<uint8_t>> recentred,
                                std::span<const std::vector<Vec2d>> cut_shift_px) {
  const size_t n = rig_.size();
  if (points_px.size() != n) throw std::invalid_argument("Reconstruct: need one point list per rig camera");
  if (!index_of.empty() && index_of.size() != n) throw std::invalid_argument("Reconstruct: index_of needs one list per camera");
  if (!merged_px.empty() && merged_px.size() != n) throw std::invalid_argument("Reconstruct: merged_px needs one list per camera");
  if (!uncertainty_px.empty()) {
    if (uncertainty_px.size() != n) throw std::invalid_argument("Reconstruct: uncertainty_px needs one list per camera");
    for (size_t c = 0; c < n; ++c)
      if (uncertainty_px[c].size() != points_px[c].size())
        throw std::invalid_argument("Reconstruct: uncertainty_px needs one value per point");
  }
  if (!width_px.empty()) {
    if (width_px.size() != n) throw std::invalid_argument("Reconstruct: width_px needs one list per camera");
    for (size_t c = 0; c < n; ++c)
      if (width_px[c].size() != points_px[c].size())
        throw std::invalid_argument("Reconstruct: width_px needs one value per point");
  }
  if (flux.empty() != recentred.empty()) throw std::invalid_argument("Reconstruct: flux and recentred go together");
  if (!flux.empty()) {
    if (flux.size() != n || recentred.size() != n)
      throw std::invalid_argument("Reconstruct: flux and recentred need one list per camera");
    for (size_t c = 0; c < n; ++c)
      if (flux[c].size() != points_px[c].size() || recentred[c].size() != points_px[c].size())
        throw std::invalid_argument("Reconstruct: flux and recentred need one value per point");
  }
  if (!cut_shift_px.empty()) {
    if (cut_shift_px.size() != n) throw std::invalid_argument("Reconstruct: cut_shift_px needs one list per camera");
    for (size_t c = 0; c < n; ++c)
      if (cut_shift_px[c].size() != points_px[c].size())
        throw std::invalid_argument("Reconstruct: cut_shift_px needs one value per point");
  }
  uncertainty_px_ = uncertainty_px;
  width_px_ = width_px;
  cut_shift_px_ = cut_shift_px;
  flux_ = flux;
  recentred_ = recentred;
  out->Clear();
  ++stats_.frames;

  StartFrame(points_px);
  MakeNearMasks(points_px);
  MakePairCandidates(points_px);
  RemoveDuplicates();
  KeepTheViewsOfAnOffCamera(points_px);
  RemoveWithTheDroppedView();
  AddFreeTwoViewCandidates(points_px);
  PlaceCentresOnTheirAxes(points_px);
  stats_.candidates += candidates_.size();
  MarkTwoViewDoubts(0, points_px, merged_px);
  ResolveBestFirst(points_px);
  bool any_recentred = false;  // (most frames have none: nothing to judge)
  for (size_t c = 0; c < recentred.size() && !any_recentred; ++c)
    any_recentred = std::any_of(recentred[c].begin(), recentred[c].end(), [](uint8_t r) { return r != 0; });
  bool any_estimated = any_recentred;  // a recentred or split centre: judged by its flux
  for (size_t c = 0; c < uncertainty_px.size() && !any_estimated && !flux.empty(); ++c)
    any_estimated = std::any_of(uncertainty_px[c].begin(), uncertainty_px[c].end(), [](double u) { return u > 0.0; });
  if (any_estimated && MarkRecentredViewsNotOneMarker()) {
    // A confirmed candidate was a sliver's: the resolution again without it (its rivals may win).
    // The pairs AddFreeTwoViewCandidates left out join it now (the markers that took their points may
    // not be confirmed again), marked as the others were.
    if (!skipped_.empty()) {
      const size_t first = candidates_.size();
      for (const PointPair& pair : skipped_) AddPairCandidate(pair, points_px, true);
      skipped_.clear();
      PlaceCentresOnTheirAxes(points_px);  // (the new ones; the others are placed again as they were)
      stats_.candidates += candidates_.size() - first;
      MarkTwoViewDoubts(first, points_px, merged_px);
      MarkRecentredViewsNotOneMarker();  // (the same references: the new ones are open)
    }
    for (Candidate& c : candidates_) {
      if (c.state == 2) --stats_.ruled_out;
      if (c.state == 1 || c.state == 2) c.state = 0;
    }
    ResolveBestFirst(points_px);
  }
  if (any_recentred) DropRecentredViewsNotOneMarker(points_px);
  if (!flux.empty()) DropFaintPlainViews(points_px, any_estimated);
  GroupAmbiguous();
  WriteOutput(points_px, index_of, out);
  uncertainty_px_ = {};  // (the caller's lists live for this call only)
  width_px_ = {};
  flux_ = {};
  recentred_ = {};
  cut_shift_px_ = {};
}

void Reconstructor::PlaceCentresOnTheirAxes(std::span<const std::vector<Vec2d>> points_px) {
  // A merged blob that may be one cut disc has its centre on its narrow axis through the centroid,
  // on a side nothing in its camera tells. Of two views, the other view's epipolar line in its camera
  // is where the marker's image must lie: the centre is where the line crosses the axis. (With the
  // centroid, the point's error along the line is depth: 5-15 mm at the thesis' geometry.)
  if (cut_shift_px_.empty() || recentred_.empty()) return;
  const size_t n = rig_.size();
  for (Candidate& c : candidates_) {
    if (c.state == 3 || c.num_views != 2) continue;
    size_t cams[2], k = 0;
    for (size_t cam = 0; cam < n && k < 2; ++cam)
      if (Key(c, cam) >= 0) cams[k++] = cam;
    const bool first_unknown = IsCentreUnknown(cams[0], Key(c, cams[0]));
    if (first_unknown == IsCentreUnknown(cams[1], Key(c, cams[1]))) continue;  // (none, or both unknown)
    const size_t unknown = first_unknown ? cams[0] : cams[1], other = first_unknown ? cams[1] : cams[0];
    const auto u = static_cast<size_t>(Key(c, unknown));
    const auto o = static_cast<size_t>(Key(c, other));
    const Vec2d shift = cut_shift_px_[unknown][u];
    const double shift_px = glm::length(shift);
    if (!(shift_px > 0.0)) continue;  // (no axis: the centroid, as before)
    const Vec2d axis = shift / shift_px;
    const Vec3d line = fundamental_[other * n + unknown] * Vec3d(points_px[other][o], 1.0);
    const double norm = std::sqrt(line.x * line.x + line.y * line.y);
    if (!(norm > 0.0)) continue;
    const Vec2d& centroid = points_px[unknown][u];
    const double centroid_distance = (line.x * centroid.x + line.y * centroid.y + line.z) / norm;  // signed
    const double crossing = (line.x * axis.x + line.y * axis.y) / norm;  // cos(axis, the line's normal)
    if (std::abs(crossing) < kMinAxisCrossing) continue;  // nearly along the line: the side is not told
    const double offset_px = -centroid_distance / crossing;  // along the axis, to the line
    const double width_px = width_px_.empty() ? 0.0 : width_px_[unknown][u];
    if (!(std::abs(offset_px) <= kMaxCentreOffsetWidths * width_px)) continue;  // no centre of this blob
    const Vec2d centre = centroid + offset_px * axis;
    observations_.clear();
    observations_.push_back({&rig_[other], points_px[other][o], UncertaintyOf(other, static_cast<int32_t>(o)),
                             RayOf(other, static_cast<int32_t>(o))});
    observations_.push_back({&rig_[unknown], centre, 0.0, nullptr});
    const TriangulationResult t = Triangulate(observations_);
    if (!t.ok || !InsideLimits(t.point)) continue;
    bool in_depth = true;
    for (size_t cam : cams) {
      const double depth = rig_[cam].DepthOf(t.point);
      in_depth &= depth >= options_.min_depth_mm && depth <= options_.max_depth_mm;
    }
    if (!in_depth) continue;
    c.point = t.point;  // (error_px stays the centroid's: the candidates rank as before)
    c.hidden_in = c.empty_in = -1;  // (the other cameras are looked at again for this point)
    // The side beyond doubt: the axis crosses the line steeply, the centroid lies clearly off the line
    // (the candidate centre on the other side at least as far off again), and the other view is a
    // whole blob's centroid (no estimated centre, not recentred).
    const double sigma_px = std::hypot(kCentroidSigmaPx, kCentroidSigmaPx);
    c.centre_placed = std::abs(crossing) >= kConfirmAxisCrossing && std::abs(centroid_distance) > 3.0 * sigma_px &&
                      std::abs(offset_px) <= kMaxConfirmedOffsetShifts * shift_px &&
                      UncertaintyOf(other, static_cast<int32_t>(o)) == 0.0 && !IsRecentred(other, static_cast<int32_t>(o));
    // Nor when another camera of the rig has the point in its image and saw no view of it: it disagrees,
    // or something hides the marker there; either way the two views alone decide nothing (rendered
    // 4-camera walks: such placed points confirmed raised the confirmed ghosts, 234 -> 239, 37 -> 39).
    for (size_t cam = 0; cam < n && c.centre_placed; ++cam) {
      if (cam == cams[0] || cam == cams[1]) continue;
      const Vec3d q = rig_[cam].cam_from_world * t.point;
      if (q.z <= 0.0) continue;
      const Vec2d seen = rig_[cam].model.IdealPixelFromNormalized({q.x / q.z, q.y / q.z});
      c.centre_placed = !(seen.x >= 0.0 && seen.y >= 0.0 && seen.x < rig_[cam].model.width && seen.y < rig_[cam].model.height);
    }
    // Nor when another candidate shares the blob: it makes no rivals (ResolveBestFirst), so one pairing
    // of it must be the only one (a marker the other camera's dropout left alone paired with a blob of two
    // other markers, 1 m off, on a rendered walk with lens distortion).
    for (uint32_t y : users_[point_offset_[unknown] + static_cast<uint32_t>(u)])
      if (&candidates_[y] != &c && candidates_[y].state != 3 && Key(candidates_[y], unknown) == static_cast<int32_t>(u))
        c.centre_placed = false;
  }
}

static_assert(kFluxDepthExponent == 2, "LearnFluxReferences and WholeMarkerFluxShare scale by depth * depth");

void Reconstructor::LearnFluxReferences() {
  // A whole marker's flux at a depth, per camera, from this frame alone: the plain blobs (neither
  // split nor recentred, no stated uncertainty) of the confirmed candidates, each scaled to a common
  // depth (flux x depth^2, kFluxDepthExponent); their median is robust to the few cut ones among
  // them. (One pass over the candidates for every camera.)
  const size_t n = rig_.size();
  for (std::vector<double>& values : flux_scratch_) values.clear();
  for (const Candidate& c : candidates_) {
    if (c.state != 1) continue;
    for (size_t camera = 0; camera < n; ++camera) {
      const int32_t k = Key(c, camera);
      if (k < 0 || UncertaintyOf(camera, k) > 0.0 || IsRecentred(camera, k)) continue;
      const double flux = flux_[camera][static_cast<size_t>(k)];
      if (!(flux > 0.0)) continue;
      const double depth = rig_[camera].DepthOf(c.point);
      flux_scratch_[camera].push_back(flux * depth * depth);
    }
  }
  for (size_t camera = 0; camera < n; ++camera) {
    std::vector<double>& values = flux_scratch_[camera];
    flux_reference_[camera] = std::numeric_limits<double>::quiet_NaN();
    if (values.size() < kMinFluxReferences) continue;
    const auto middle = values.begin() + static_cast<std::ptrdiff_t>(values.size() / 2);
    std::nth_element(values.begin(), middle, values.end());
    flux_reference_[camera] = *middle;
  }
}

double Reconstructor::WholeMarkerFluxShare(size_t camera, int32_t point, const Vec3d& at) {
  const double reference = flux_reference_[camera];
  if (std::isnan(reference)) return reference;
  const double depth = rig_[camera].DepthOf(at);
  return flux_[camera][static_cast<size_t>(point)] * depth * depth / reference;
}

bool Reconstructor::MarkRecentredViewsNotOneMarker() {
  // A cut disc the detector recentred assumes the visible part is most of a disc; a sliver the body
  // leaves is recentred on a guess of the side of the cut, 1.1-1.5 px off on the rendered walks,
  // and with two views the other agrees with it along the epipolar line (an error in depth only).
  // Its blob holds much less flux than a whole marker of its camera at its depth. The same holds
  // for a split marker (a stated uncertainty, not recentred): the part a splitter takes out of a
  // merged blob for a sliver's marker is placed on a guess too (19 mm markers, 2 cameras: 1.1-1.4 px
  // off, holding 0.22-0.27 of a whole marker's flux; right splits 0.27 / 0.48 / 0.67 at 0.5 / 1 / 5 %).
  // A recentred blob holding much more than a whole marker (kBrightRecentredFluxShare) is two markers.
  const size_t n = rig_.size();
  LearnFluxReferences();
  bool unconfirmed = false;
  for (Candidate& c : candidates_) {
    if (c.state != 3 && c.num_views >= 3 && HasACentreUnknownView(c)) {
      // A view whose centre is unknown weighs little: the point stands on the others. With fewer
      // than kMinKnownViewsBesideAnUnknownCentre of them it is unchecked along a view's epipolar line,
      // as of two views (rendered 4-camera walks: three slivers' views agreeing on a point 10-16 mm off;
      // two unknown centres 0.8-1.0 px off and one split, 7 mm off; two known views and a blob of two
      // markers). (Of three views, a sliver among the other two was the reason before the bound was 3.)
      int known = 0;
      for (size_t cam = 0; cam < n; ++cam) {
        const int32_t k = Key(c, cam);
        known += k >= 0 && !IsCentreUnknown(cam, k);
      }
      if (known < kMinKnownViewsBesideAnUnknownCentre) {
        unconfirmed |= c.state == 1;
        c.doubtful = true;
      }
      continue;
    }
    if (c.state == 3 || c.num_views != 2) continue;
    for (size_t cam = 0; cam < n; ++cam) {
      const int32_t k = Key(c, cam);
      if (k < 0 || !(IsRecentred(cam, k) || UncertaintyOf(cam, k) > 0.0)) continue;
      if (c.centre_placed && IsCentreUnknown(cam, k) && !(WholeMarkerFluxShare(cam, k, c.point) <= kMaxCutDiscFluxShare)) {
        // A centre placed on its axis is one cut disc's only when its blob holds less than a whole
        // marker (else two touching markers: kMaxCutDiscFluxShare); NaN (no reference) is no proof.
        unconfirmed |= c.state == 1;
        c.doubtful = true;
        continue;
      }
      if (!NotOneMarkersFlux(WholeMarkerFluxShare(cam, k, c.point), IsRecentred(cam, k))) continue;
      unconfirmed |= c.state == 1;
      c.doubtful = true;
    }
  }
  return unconfirmed;
}

void Reconstructor::DropRecentredViewsNotOneMarker(std::span<const std::vector<Vec2d>> points_px) {
  // Of a confirmed point with >= 3 views, a recentred view too faint for a whole marker is a
  // sliver's centre (rendered 4-camera walks: 1.0-1.1 px off, kept within the tolerance of its
  // stated uncertainty, weighing little; or, where the detector centres a lopsided sliver itself,
  // 0.3-0.6 px off, within kDisagreeingCentrePx, and the point 5-7 mm off); so is one too bright
  // for one marker that the point lies farther than kDisagreeingCentrePx from. The point stands on
  // its other views, and no view of it names that blob. (Keeping the faint views the point agrees
  // with, as before: on the 90 4-camera takes of bench/reconstruction_recall.py's conditions, 199
  // fewer markers found, 196 more confirmed ghosts, 26 more confirmed points with a wrong recentred
  // view. A camera's reference, once learnt in this frame, is kept.)
  const size_t n = rig_.size();
  for (Candidate& c : candidates_) {
    if (c.state != 1 || c.num_views < 3) continue;
    for (size_t cam = 0; cam < n && c.num_views >= 3; ++cam) {
      const int32_t k = Key(c, cam);
      if (k < 0 || !IsRecentred(cam, k)) continue;
      const double share = WholeMarkerFluxShare(cam, k, c.point);
      const bool agrees =
          ReprojectionError(rig_[cam], c.point, points_px[cam][static_cast<size_t>(k)]) <= kDisagreeingCentrePx;
      if (agrees ? !(share < kFaintRecentredFluxShare) : !NotOneMarkersFlux(share, true)) continue;
      const Candidate with_it = c;
      keys_[c.key_offset + cam] = -1;
      if (TriangulateCandidate(c, points_px)) continue;
      keys_[c.key_offset + cam] = k;
      c = with_it;
    }
  }
}

void Reconstructor::DropFaintPlainViews(std::span<const std::vector<Vec2d>> points_px, bool references_learnt) {
  // Of a confirmed point with >= 3 views, a plain view (neither recentred nor split) whose blob
  // holds less than kFaintRecentredFluxShare of a whole marker's flux at its depth is a sliver the
  // body leaves, which the detector did not take for a cut disc: its centroid lies on the visible
  // part (rendered 4-camera walks: 0.3-0.7 px off, the points 5-11 mm off). The point stands on its
  // other views. (The references are learnt here when no recentred or split view asked for them.)
  if (!references_learnt) LearnFluxReferences();
  const size_t n = rig_.size();
  for (Candidate& c : candidates_) {
    if (c.state != 1 || c.num_views < 3) continue;
    for (size_t cam = 0; cam < n && c.num_views >= 3; ++cam) {
      const int32_t k = Key(c, cam);
      if (k < 0 || IsRecentred(cam, k) || UncertaintyOf(cam, k) > 0.0) continue;
      if (!(WholeMarkerFluxShare(cam, k, c.point) < kFaintRecentredFluxShare)) continue;
      const Candidate with_it = c;
      keys_[c.key_offset + cam] = -1;
      if (TriangulateCandidate(c, points_px)) continue;
      keys_[c.key_offset + cam] = k;
      c = with_it;
    }
  }
}

void Reconstructor::StartFrame(std::span<const std::vector<Vec2d>> points_px) {
  const size_t n = rig_.size();
  candidates_.clear();
  keys_.clear();
  // Who uses which 2D point (filled as candidates are made; used again for the resolution).
  point_offset_.assign(n + 1, 0);
  for (size_t c = 0; c < n; ++c) point_offset_[c + 1] = point_offset_[c] + static_cast<uint32_t>(points_px[c].size());
  if (users_.size() < point_offset_[n]) {
    // Grown with room to spare (more 2D points than ever before: a frame of split blobs), so
    // that a frame with a few more points than the last does not allocate again.
    const size_t grown = std::max<size_t>(point_offset_[n], users_.size() * 2);
    const size_t before = users_.size();
    users_.resize(grown);
    for (size_t p = before; p < grown; ++p) users_[p].reserve(8);
  }
  for (uint32_t p = 0; p < point_offset_[n]; ++p) users_[p].clear();
  // LearnFluxReferences takes at most one value per 2D point of a camera (it runs every frame with
  // the detector's flux): room for them, with room to spare, so that it does not allocate later.
  for (size_t c = 0; c < n; ++c)
    if (flux_scratch_[c].capacity() < points_px[c].size())
      flux_scratch_[c].reserve(std::max(points_px[c].size(), 2 * flux_scratch_[c].capacity()));
  // Each point's ray terms, once: a point takes part in several candidates (8 cameras, 100 markers:
  // ~1500 triangulations a frame, most of two views), each of which computed them again.
  ray_terms_.resize(point_offset_[n]);
  for (size_t c = 0; c < n; ++c)
    for (size_t p = 0; p < points_px[c].size(); ++p) ray_terms_[point_offset_[c] + p] = RayTermsOf(rig_[c], points_px[c][p]);
  if (n > 2) {  // grids for the extension into third cameras
    for (size_t c = 0; c < n; ++c) {
      grids_[c].Build(points_px[c], rig_[c].model.width, rig_[c].model.height,
                      std::max(4.0, 2.0 * options_.reprojection_tolerance_px));
    }
  }
}

void Reconstructor::MakeNearMasks(std::span<const std::vector<Vec2d>> points_px) {
  // For every camera pair, which points of the one lie near which points' epipolar lines in the
  // other: one bit per pair of points (both directions), from the first epipolar test of the pairing
  // (the same numbers, the same operations in the same order), with the tolerance
  // NearMaskTolerancePx(): the pairing's own with two cameras, wider with more (a third view must lie
  // near both points' lines; see MayHaveAThirdView). The lines are kept for the pairing's exact test.
  const size_t n = rig_.size();
  double mask_tolerance = NearMaskTolerancePx();
  mask_words_.resize(n);
  for (size_t c = 0; c < n; ++c) mask_words_[c] = (points_px[c].size() + 63) / 64;
  near_masks_.resize(n * n);
  pairing_masks_.resize(n * n);
  lines_.resize(n * n);
  for (size_t i = 0; i < n; ++i) {
    for (size_t j = i + 1; j < n; ++j) {
      const Mat3d& f = fundamental_[i * n + j];
      const Mat3d f_transposed = glm::transpose(f);
      std::vector<EpipolarLine>& lines_in_j = lines_[i * n + j];  // of camera i's points
      std::vector<EpipolarLine>& lines_in_i = lines_[j * n + i];  // of camera j's points
      lines_in_j.clear();
      for (const Vec2d& x : points_px[i]) lines_in_j.push_back(EpipolarLine::Of(f, x));
      lines_in_i.clear();
      for (const Vec2d& x : points_px[j]) lines_in_i.push_back(EpipolarLine::Of(f_transposed, x));
      // Camera j's points side by side (x, y, their line's normal length, uncertainty) for the test,
      // run over all of them without a branch.
      const size_t m = points_px[j].size();
      near_x_.resize(m);
      near_y_.resize(m);
      near_norm_.resize(m);
      near_uncertainty_.resize(m);
      for (size_t b = 0; b < m; ++b) {
        near_x_[b] = points_px[j][b].x;
        near_y_[b] = points_px[j][b].y;
        near_norm_[b] = lines_in_i[b].norm;
        near_uncertainty_[b] = UncertaintyOf(j, static_cast<int32_t>(b));
      }
      // No point of camera j with a stated uncertainty (the common case): for a point a without one
      // either, the test's limit (tolerance x the shorter normal x margin) is the smaller of the two
      // points' own limits (rounding is monotonic), each computed once.
      bool all_certain = true;
      for (size_t b = 0; b < m; ++b) all_certain &= near_uncertainty_[b] == 0.0;
      near_limit_.resize(m);
      wide_limit_.resize(m);
      if (all_certain) {
        for (size_t b = 0; b < m; ++b) {
          near_limit_[b] = options_.epipolar_tolerance_px * near_norm_[b] * (1.0 + 1e-9);
          wide_limit_[b] = mask_tolerance * near_norm_[b] * (1.0 + 1e-9);
        }
      }
      const size_t words_j = mask_words_[j], words_i = mask_words_[i];
      std::vector<uint64_t>& pairing = pairing_masks_[i * n + j];  // row a: camera j's points that may pair with a
      std::vector<uint64_t>& near_j = near_masks_[i * n + j];  // row a: camera j's points near a's line
      std::vector<uint64_t>& near_i = near_masks_[j * n + i];  // row b: camera i's points near b's line
      pairing.assign(points_px[i].size() * words_j, 0);
      const bool third_views = n > 2;  // (two cameras: no near masks, only the pairing's)
      near_j.assign(third_views ? points_px[i].size() * words_j : 0, 0);
      near_i.assign(third_views ? m * words_i : 0, 0);
      const double epipolar_tolerance = options_.epipolar_tolerance_px;
      for (size_t a = 0; a < points_px[i].size(); ++a) {
        const EpipolarLine& line_j = lines_in_j[a];
        const double uncertainty_a = UncertaintyOf(i, static_cast<int32_t>(a));
        const double lx = line_j.line.x, ly = line_j.line.y, lz = line_j.line.z, norm_a = line_j.norm;
        const double limit_a = all_certain ? epipolar_tolerance * norm_a * (1.0 + 1e-9) : 0.0;
        const double wide_limit_a = all_certain ? mask_tolerance * norm_a * (1.0 + 1e-9) : 0.0;
        for (size_t chunk = 0; chunk < m; chunk += 64) {
          const size_t end = std::min(m, chunk + 64);
          const Beyond beyond =  // bit q - chunk: point q is clearly beyond the tolerance
              all_certain && uncertainty_a == 0.0
                  ? BeyondMaskCertain(near_x_.data(), near_y_.data(), near_limit_.data(), wide_limit_.data(), chunk, end,
                                      lx, ly, lz, limit_a, wide_limit_a)
                  : BeyondMask(near_x_.data(), near_y_.data(), near_norm_.data(), near_uncertainty_.data(), chunk, end,
                               lx, ly, lz, norm_a, uncertainty_a, epipolar_tolerance, mask_tolerance);
          const uint64_t in_chunk = end - chunk == 64 ? ~uint64_t{0} : (uint64_t{1} << (end - chunk)) - 1;
          pairing[a * words_j + chunk / 64] = ~beyond.pairing & in_chunk;
          if (!third_views) continue;
          const uint64_t near = ~beyond.wide & in_chunk;
          near_j[a * words_j + chunk / 64] = near;
          for (uint64_t bits = near; bits != 0; bits &= bits - 1) {
            const size_t b = chunk + static_cast<size_t>(std::countr_zero(bits));
            near_i[b * words_i + a / 64] |= uint64_t{1} << (a % 64);
          }
        }
      }
    }
  }
}

bool Reconstructor::MayHaveAThirdView(size_t i, size_t a, size_t j, size_t b, double pair_tolerance_px,
                                      std::span<const std::vector<Vec2d>> points_px) const {
  // The point two views give lies on both rays within their residuals, so a third camera's point
  // within the reprojection tolerance of it lies near both points' epipolar lines there: first, some
  // point of a third camera must be in both near masks (NearMaskTolerancePx leaves room for the
  // residuals as they look from there).
  const size_t n = rig_.size();
  uint64_t cameras = 0;  // bit k: camera k has points near both lines
  for (size_t k = 0; k < n; ++k) {
    if (k == i || k == j) continue;
    const size_t words = mask_words_[k];
    const uint64_t* near_a = near_masks_[i * n + k].data() + a * words;
    const uint64_t* near_b = near_masks_[j * n + k].data() + b * words;
    for (size_t w = 0; w < words; ++w) {
      if ((near_a[w] & near_b[w]) != 0) {
        cameras |= uint64_t{1} << k;
        break;
      }
    }
  }
  if (cameras == 0) return false;
  // Then, where the rays pass closest to each other (the linear step of Triangulate: the middle of
  // their common perpendicular). The two-view point lies on that perpendicular too (moving off it
  // brings it no nearer either ray, to first order), less than its length from the middle; that
  // length is the pair's epipolar distance (at most pair_tolerance_px) at the depth of the point, and
  // from a third camera it looks as long times the ratio of the depths (kThirdViewDepthRatio). Rays
  // within a few degrees of parallel meet nowhere in particular: such a pair goes on without this look.
  const RayTerms* ray_a = RayOf(i, static_cast<int32_t>(a));
  const RayTerms* ray_b = RayOf(j, static_cast<int32_t>(b));
  const Mat3d m = ray_a->projector + ray_b->projector;
  // (Of two unit rays at an angle t: det = 2 sin^2 t.)
  if (!(glm::determinant(m) > 2.0 * kThirdViewMinSinAngle * kThirdViewMinSinAngle)) return true;
  const Vec3d closest = glm::inverse(m) * (ray_a->projector_times_center + ray_b->projector_times_center);
  const double radius_px = options_.reprojection_tolerance_px + kThirdViewDepthRatio * pair_tolerance_px;
  for (uint64_t bits = cameras; bits != 0; bits &= bits - 1) {
    const auto k = static_cast<size_t>(std::countr_zero(bits));
    const Vec3d q = rig_[k].cam_from_world * closest;
    if (q.z <= 0.0) return true;  // (behind camera k: left to the triangulation)
    const Vec2d projected = rig_[k].model.IdealPixelFromNormalized({q.x / q.z, q.y / q.z});
    const size_t words = mask_words_[k];
    const uint64_t* near_a = near_masks_[i * n + k].data() + a * words;
    const uint64_t* near_b = near_masks_[j * n + k].data() + b * words;
    for (size_t w = 0; w < words; ++w) {
      for (uint64_t both = near_a[w] & near_b[w]; both != 0; both &= both - 1) {
        const size_t c = w * 64 + static_cast<size_t>(std::countr_zero(both));
        if (glm::length(points_px[k][c] - projected) <= radius_px) return true;
      }
    }
  }
  return false;
}

void Reconstructor::MakePairCandidates(std::span<const std::vector<Vec2d>> points_px) {
  // For every camera pair, every pair of 2D points on each other's epipolar line; a marker
  // seen by many cameras is generated once (from its first pair), then extended.
  // A pair's distance is the larger of x_j's from the line F x_i and x_i's from F^T x_j: one
  // algebraic residual x_j^T F x_i over the shorter of the two lines' normals. The lines are
  // computed once per point and camera pair (MakeNearMasks), and the pairs its mask leaves out are
  // beyond the tolerance; a pair clearly beyond it is left without a division; the distances compared
  // are the same numbers as before, bit for bit.
  // With three or more cameras, a pair with no point of any other camera near both its points' lines
  // (MayHaveAThirdView: it cannot be extended) waits in deferred_ (AddFreeTwoViewCandidates): most such
  // pairs are ghosts whose points a marker of three or more views takes.
  const size_t n = rig_.size();
  deferred_.clear();
  for (size_t i = 0; i < n; ++i) {
    for (size_t j = i + 1; j < n; ++j) {
      const std::vector<EpipolarLine>& lines_in_j = lines_[i * n + j];
      const std::vector<EpipolarLine>& lines_in_i = lines_[j * n + i];
      const size_t words_j = mask_words_[j];
      const uint64_t* pairing = pairing_masks_[i * n + j].data();
      for (size_t a = 0; a < points_px[i].size(); ++a) {
        const auto& users_of_a = users_[point_offset_[i] + static_cast<uint32_t>(a)];
        const EpipolarLine& line_j = lines_in_j[a];
        for (size_t word = 0; word < words_j; ++word) {
          for (uint64_t passing = pairing[a * words_j + word]; passing != 0; passing &= passing - 1) {
            const size_t b = word * 64 + static_cast<size_t>(std::countr_zero(passing));
            const double tolerance = options_.epipolar_tolerance_px +
                                     3.0 * (UncertaintyOf(i, static_cast<int32_t>(a)) + UncertaintyOf(j, static_cast<int32_t>(b)));
            const double algebraic = std::abs(glm::dot(Vec3d(points_px[j][b], 1.0), line_j.line));
            const double shorter_norm = std::min(line_j.norm, lines_in_i[b].norm);
            // (Clearly beyond: no division; the margin is far above the product's rounding.)
            if (algebraic > tolerance * shorter_norm * (1.0 + 1e-9)) continue;
            if (algebraic / shorter_norm > tolerance) continue;
            bool known = false;  // already part of a candidate found from an earlier camera pair
            for (uint32_t u : users_of_a) known |= Key(candidates_[u], j) == static_cast<int32_t>(b);
            if (known) continue;
            const PointPair pair{static_cast<uint32_t>(i), static_cast<uint32_t>(a), static_cast<uint32_t>(j),
                                 static_cast<uint32_t>(b)};
            if (n > 2 && !MayHaveAThirdView(i, a, j, b, tolerance, points_px)) {
              deferred_.push_back(pair);
              continue;
            }
            AddPairCandidate(pair, points_px, false);
          }
        }
      }
    }
  }
}

void Reconstructor::AddPairCandidate(const PointPair& pair, std::span<const std::vector<Vec2d>> points_px,
                                     bool unless_duplicate) {
  const size_t n = rig_.size();
  Candidate candidate{};
  candidate.key_offset = static_cast<uint32_t>(keys_.size());
  keys_.resize(keys_.size() + n, -1);
  keys_[candidate.key_offset + pair.camera_a] = static_cast<int32_t>(pair.point_a);
  keys_[candidate.key_offset + pair.camera_b] = static_cast<int32_t>(pair.point_b);
  if (!TriangulateCandidate(candidate, points_px) || !ExtendIntoOtherViews(candidate, pair.camera_a, pair.camera_b, points_px)) {
    keys_.resize(candidate.key_offset);
    return;
  }
  if (unless_duplicate) {
    // The same views as a candidate made before (from another pair, which lost its other view): that
    // one stands for them, as RemoveDuplicates keeps the first.
    size_t first = 0;
    while (Key(candidate, first) < 0) ++first;
    for (uint32_t y : users_[point_offset_[first] + static_cast<uint32_t>(Key(candidate, first))]) {
      if (candidates_[y].state == 3) continue;
      bool same = true;
      for (size_t c = 0; c < n && same; ++c) same = Key(candidate, c) == Key(candidates_[y], c);
      if (same) {
        keys_.resize(candidate.key_offset);
        return;
      }
    }
  }
  const auto index = static_cast<uint32_t>(candidates_.size());
  candidates_.push_back(candidate);
  for (size_t cam = 0; cam < n; ++cam) {
    const int32_t p = Key(candidate, cam);
    if (p >= 0) users_[point_offset_[cam] + static_cast<uint32_t>(p)].push_back(index);
  }
}

void Reconstructor::AddFreeTwoViewCandidates(std::span<const std::vector<Vec2d>> points_px) {
  // A two-view candidate never decides the fate of one with three or more views (ResolveBestFirst:
  // those beat it, and it is confirmed only once none of them that shares a point is open), so the
  // resolution of the candidates made so far tells which 2D points markers of >= 3 views take. A
  // deferred pair with such a point would be ruled out by that marker: it is left out (skipped_, made
  // after all if the resolution must run again, Reconstruct). The others are made now, as they would
  // have been (their pairs could not be extended, so no later pair saw them).
  skipped_.clear();
  if (deferred_.empty()) return;
  const size_t n = rig_.size();
  saved_candidates_ = candidates_;
  saved_all_keys_ = keys_;
  const ReconstructorStats saved_stats = stats_;
  ResolveBestFirst(points_px);
  taken_by_marker_.assign(point_offset_[n], 0);
  for (const Candidate& c : candidates_) {
    if (c.state != 1 || c.num_views < 3) continue;
    for (size_t cam = 0; cam < n; ++cam)
      if (Key(c, cam) >= 0) taken_by_marker_[point_offset_[cam] + static_cast<uint32_t>(Key(c, cam))] = 1;
  }
  candidates_.swap(saved_candidates_);  // as before the resolution (KeepFreeViews changed keys)
  keys_.swap(saved_all_keys_);
  stats_ = saved_stats;
  for (const PointPair& pair : deferred_) {
    if (taken_by_marker_[point_offset_[pair.camera_a] + pair.point_a] ||
        taken_by_marker_[point_offset_[pair.camera_b] + pair.point_b]) {
      skipped_.push_back(pair);
      continue;
    }
    AddPairCandidate(pair, points_px, true);
  }
}

bool Reconstructor::ExtendIntoOtherViews(Candidate& candidate, size_t i, size_t j,
                                         std::span<const std::vector<Vec2d>> points_px) {
  // The nearest 2D point in every other camera that reprojects within tolerance joins; the
  // candidate is triangulated again from all its views, and views that no longer fit leave.
  const size_t n = rig_.size();
  bool extended = false;
  for (size_t k = 0; k < n; ++k) {
    if (k == i || k == j || points_px[k].empty()) continue;
    const Vec3d q = rig_[k].cam_from_world * candidate.point;
    if (q.z <= 0.0) continue;  // (behind camera k: its DepthOf)
    double best = options_.reprojection_tolerance_px;
    int32_t best_index = -1;
    const Vec2d projected = rig_[k].model.IdealPixelFromNormalized({q.x / q.z, q.y / q.z});
    grids_[k].ForEachNear(projected, options_.reprojection_tolerance_px, [&](uint32_t p) {
      const double e = glm::length(points_px[k][p] - projected);
      if (e < best) {
        best = e;
        best_index = static_cast<int32_t>(p);
      }
    });
    if (best_index >= 0) {
      keys_[candidate.key_offset + k] = best_index;
      extended = true;
    }
  }
  if (!extended) return true;
  const Candidate pair_only = candidate;
  if (!TriangulateCandidate(candidate, points_px)) candidate = pair_only;
  bool removed = false;
  for (size_t k = 0; k < n; ++k) {
    const int32_t p = keys_[candidate.key_offset + k];
    if (p < 0 || k == i || k == j) continue;
    if (ReprojectionError(rig_[k], candidate.point, points_px[k][static_cast<size_t>(p)]) >
        options_.reprojection_tolerance_px + 3.0 * cut_uncertainty_[k]) {
      keys_[candidate.key_offset + k] = -1;
      removed = true;
    }
  }
  if (removed && !TriangulateCandidate(candidate, points_px)) return false;
  DropADisagreeingCentre(candidate, points_px);
  DropAnotherMarkersView(candidate, points_px);
  return true;
}

void Reconstructor::DropADisagreeingCentre(Candidate& candidate, std::span<const std::vector<Vec2d>> points_px) {
  // A centre the detector estimated (a split or recentred marker, with a stated uncertainty) is
  // one of this marker's views only when the others agree with it within that uncertainty: a
  // split that put its marker between two (a wrong one) lies a pixel or more off where the other
  // views put the marker. Each such view is checked against the point its other views give
  // (with it, it would pull the point towards itself); the worst one beyond 3 sigma and
  // kDisagreeingCentrePx leaves, when two or more views stay.
  if (candidate.num_views < 3 || uncertainty_px_.empty()) return;
  const size_t n = rig_.size();
  size_t worst = n;
  double worst_sigmas = 0.0;
  for (size_t c = 0; c < n; ++c) {
    const int32_t k = Key(candidate, c);
    if (k < 0 || UncertaintyOf(c, k) <= 0.0) continue;
    const double sigma = std::hypot(kCentroidSigmaPx, UncertaintyOf(c, k));
    const double limit = std::max(kDisagreeingCentrePx, 3.0 * sigma);
    // First a cheap look at the point fitted with it: a centre far inside the limit there is kept
    // without the check (8 cameras: the check on every split view cost 10-15 % of the
    // reconstruction; on the 4-camera walks it also keeps right splits the check dropped).
    if (ReprojectionError(rig_[c], candidate.point, points_px[c][static_cast<size_t>(k)]) < 0.25 * limit) continue;
    Candidate others = candidate;  // (shares keys_: the key is put back below)
    keys_[candidate.key_offset + c] = -1;
    const bool solved = TriangulateCandidate(others, points_px);
    keys_[candidate.key_offset + c] = k;
    if (!solved) continue;
    const double residual = ReprojectionError(rig_[c], others.point, points_px[c][static_cast<size_t>(k)]);
    if (residual <= limit) continue;
    if (residual / sigma > worst_sigmas) {
      worst_sigmas = residual / sigma;
      worst = c;
    }
  }
  if (worst == n) return;
  const Candidate with_it = candidate;
  const int32_t key = keys_[candidate.key_offset + worst];
  keys_[candidate.key_offset + worst] = -1;
  if (TriangulateCandidate(candidate, points_px)) return;
  keys_[candidate.key_offset + worst] = key;
  candidate = with_it;
}

void Reconstructor::DropAnotherMarkersView(Candidate& candidate, std::span<const std::vector<Vec2d>> points_px) {
  // A plain blob (no stated uncertainty, not cut) joins a candidate when it reprojects within the
  // tolerance; another marker's blob can, where that marker lies near this one's ray in that camera
  // (a head marker seen behind another from a far camera: 1.5 px is 12 mm at 5 m). With three or
  // more other views (kPlainViewJudgedFrom) they tell which view is not this marker's: the one
  // without which the others agree best, when it lies farther than kDisagreeingCentrePx (and 3
  // sigma) from the point they give. (The view farthest from its leave-one-out point is not it:
  // with a wrong view among the others, an outer camera's point moves most.)
  if (candidate.num_views < kPlainViewJudgedFrom) return;
  const size_t n = rig_.size();
  double largest_px = 0.0;  // a cheap look first: most candidates fit every view well
  for (size_t c = 0; c < n; ++c) {
    const int32_t k = Key(candidate, c);
    if (k < 0) continue;
    largest_px = std::max(largest_px, ReprojectionError(rig_[c], candidate.point, points_px[c][static_cast<size_t>(k)]));
  }
  if (largest_px < 0.25 * kDisagreeingCentrePx) return;
  FindCutViews(candidate, candidate.point);  // which views are cut (each triangulation below resets it)
  std::copy(cut_uncertainty_.begin(), cut_uncertainty_.end(), cut_of_candidate_.begin());
  size_t outlier = n;
  double best_error_px = std::numeric_limits<double>::infinity();
  for (size_t c = 0; c < n; ++c) {
    const int32_t k = Key(candidate, c);
    if (k < 0 || UncertaintyOf(c, k) > 0.0) continue;  // (estimated centres: DropADisagreeingCentre)
    Candidate others = candidate;  // (shares keys_: the key is put back below)
    keys_[candidate.key_offset + c] = -1;
    const bool solved = TriangulateCandidate(others, points_px);
    keys_[candidate.key_offset + c] = k;
    if (!solved || others.error_px >= best_error_px) continue;
    const double sigma = std::hypot(kCentroidSigmaPx, cut_of_candidate_[c]);  // a cut view may lie off
    if (ReprojectionError(rig_[c], others.point, points_px[c][static_cast<size_t>(k)]) <= std::max(kDisagreeingCentrePx, 3.0 * sigma)) {
      best_error_px = others.error_px;  // (the best subset keeps this view: no other one leaves)
      outlier = n;
      continue;
    }
    best_error_px = others.error_px;
    outlier = c;
  }
  if (outlier == n) {
    std::copy(cut_of_candidate_.begin(), cut_of_candidate_.end(), cut_uncertainty_.begin());
    return;
  }
  const Candidate with_it = candidate;
  const int32_t key = keys_[candidate.key_offset + outlier];
  keys_[candidate.key_offset + outlier] = -1;
  if (TriangulateCandidate(candidate, points_px)) {
    candidate.dropped_camera = static_cast<int32_t>(outlier);
    candidate.dropped_key = key;
    return;
  }
  keys_[candidate.key_offset + outlier] = key;
  candidate = with_it;
}

void Reconstructor::RemoveDuplicates() {
  // Exact duplicates (the same views found from several camera pairs) go; duplicates share
  // every point, so only candidates sharing the first point are compared. A strict subset
  // stays: it is the same marker with fewer views and loses to its superset in the
  // resolution, unless the superset's extra view belongs to another marker and the superset
  // is ruled out; then the subset is the right answer.
  const size_t n = rig_.size();
  for (size_t x = 0; x < candidates_.size(); ++x) {
    Candidate& cx = candidates_[x];
    if (cx.state == 3) continue;
    size_t first = 0;
    while (Key(cx, first) < 0) ++first;
    for (uint32_t y : users_[point_offset_[first] + static_cast<uint32_t>(Key(cx, first))]) {
      if (y <= x || candidates_[y].state == 3) continue;
      bool same = true;
      for (size_t c = 0; c < n && same; ++c) same = Key(cx, c) == Key(candidates_[y], c);
      if (same) candidates_[y].state = 3;
    }
  }
}

void Reconstructor::KeepTheViewsOfAnOffCamera(std::span<const std::vector<Vec2d>> points_px) {
  // Another marker's blob on a marker's ray is a one-off; a camera whose views the others disagree
  // with in many candidates of this frame is off itself (it moved: CameraDrift must see its
  // residuals), and its views go back into their candidates as before DropAnotherMarkersView.
  const size_t n = rig_.size();
  // (Counted over the candidates left after RemoveDuplicates: one marker is found from many pairs.)
  std::fill(judged_views_.begin(), judged_views_.end(), 0);
  std::fill(dropped_views_.begin(), dropped_views_.end(), 0);
  bool any_dropped = false;
  for (const Candidate& cx : candidates_) {
    if (cx.state == 3 || cx.num_views + (cx.dropped_camera >= 0 ? 1 : 0) < kPlainViewJudgedFrom) continue;
    for (size_t c = 0; c < n; ++c) judged_views_[c] += Key(cx, c) >= 0 || cx.dropped_camera == static_cast<int32_t>(c);
    if (cx.dropped_camera >= 0) ++dropped_views_[static_cast<size_t>(cx.dropped_camera)];
    any_dropped |= cx.dropped_camera >= 0;
  }
  if (!any_dropped) return;
  bool any_off = false;
  for (size_t c = 0; c < n; ++c) {
    off_camera_[c] = dropped_views_[c] >= kOffCameraDroppedViews && 3 * dropped_views_[c] >= judged_views_[c];
    any_off |= off_camera_[c] != 0;
  }
  if (!any_off) return;
  for (uint32_t x = 0; x < candidates_.size(); ++x) {
    Candidate& cx = candidates_[x];
    if (cx.state == 3 || cx.dropped_camera < 0 || !off_camera_[static_cast<size_t>(cx.dropped_camera)]) continue;
    const size_t c = static_cast<size_t>(cx.dropped_camera);
    const Candidate without = cx;
    keys_[cx.key_offset + c] = cx.dropped_key;
    if (!TriangulateCandidate(cx, points_px)) {
      keys_[cx.key_offset + c] = -1;
      cx = without;
      continue;
    }
    users_[point_offset_[c] + static_cast<uint32_t>(cx.dropped_key)].push_back(x);
    cx.dropped_camera = cx.dropped_key = -1;
  }
  RemoveDuplicates();  // (a view back may make two candidates the same)
}

void Reconstructor::RemoveWithTheDroppedView() {
  // The view DropAnotherMarkersView took out of a candidate is free again and makes candidates with
  // two or more of that candidate's views (three cameras: nothing tells those which view is wrong,
  // so they would stay its rivals, and both be reported kAmbiguous). They are that marker with the
  // view that is not its own.
  const size_t n = rig_.size();
  for (const Candidate& cx : candidates_) {
    if (cx.state == 3 || cx.dropped_camera < 0) continue;
    const size_t dropped = static_cast<size_t>(cx.dropped_camera);
    for (uint32_t y : users_[point_offset_[dropped] + static_cast<uint32_t>(cx.dropped_key)]) {
      Candidate& cy = candidates_[y];
      if (cy.state == 3 || &cy == &cx || Key(cy, dropped) != cx.dropped_key) continue;
      int shared = 0;
      for (size_t c = 0; c < n; ++c) shared += c != dropped && Key(cy, c) >= 0 && Key(cy, c) == Key(cx, c);
      if (shared >= 2) cy.state = 3;
    }
  }
}

void Reconstructor::MarkTwoViewDoubts(size_t first, std::span<const std::vector<Vec2d>> points_px,
                                      std::span<const std::vector<Vec3d>> merged_px) {
  const size_t n = rig_.size();
  if (!merged_px.empty()) MarkDoubtful(first, points_px, merged_px);
  if (!width_px_.empty()) {  // a sliver's centroid in one of two views: where the marker is, nothing tells
    for (size_t x = first; x < candidates_.size(); ++x) {
      Candidate& c = candidates_[x];
      if (c.state != 3 && c.num_views == 2 && !c.doubtful && HasASliverView(c)) c.doubtful = true;
    }
  }
  if (!recentred_.empty()) {  // a merged blob taken for one cut disc at its centroid: its depth unchecked
    for (size_t x = first; x < candidates_.size(); ++x) {
      Candidate& c = candidates_[x];
      // (Unless its centre was placed on its axis with the side beyond doubt: PlaceCentresOnTheirAxes.)
      if (c.state != 3 && c.num_views == 2 && !c.doubtful && !c.centre_placed && HasACentreUnknownView(c)) c.doubtful = true;
    }
  }
  if (!uncertainty_px_.empty()) {
    // A two-view candidate is doubtful, too, when one of its points is a centre the detector
    // estimated (a split, a cut disc) and the other view disagrees with it beyond 3 sigma of its
    // stated uncertainty: two estimated centres can meet on a wrong point (a cut disc and a wrong
    // split of the same marker's sliver, 1.1 px off). Left open, it is reported kAmbiguous.
    for (size_t x = first; x < candidates_.size(); ++x) {
      Candidate& c = candidates_[x];
      if (c.state == 3 || c.num_views != 2 || c.doubtful) continue;
      for (size_t cam = 0; cam < n; ++cam) {
        const int32_t k = Key(c, cam);
        if (k < 0 || UncertaintyOf(cam, k) <= 0.0) continue;
        if (c.centre_placed && IsCentreUnknown(cam, k)) continue;  // (its centre is not its centroid: placed on the line)
        const double sigma = std::hypot(kCentroidSigmaPx, UncertaintyOf(cam, k));
        if (ReprojectionError(rig_[cam], c.point, points_px[cam][static_cast<size_t>(k)]) > 3.0 * sigma) c.doubtful = true;
      }
    }
  }
}

void Reconstructor::MarkDoubtful(size_t first, std::span<const std::vector<Vec2d>> points_px,
                                 std::span<const std::vector<Vec3d>> merged_px) {
  // A two-view candidate is doubtful when a merged blob in one of its cameras lies on the
  // epipolar line of its point in the other: that blob may hold the point's true partner.
  const size_t n = rig_.size();
  for (size_t index = first; index < candidates_.size(); ++index) {
    Candidate& c = candidates_[index];
    c.doubtful = false;
    if (c.state == 3 || c.num_views != 2) continue;
    size_t cams[2], k = 0;
    for (size_t cam = 0; cam < n && k < 2; ++cam)
      if (Key(c, cam) >= 0) cams[k++] = cam;
    for (int side = 0; side < 2 && !c.doubtful; ++side) {
      const size_t from = cams[side], to = cams[1 - side];
      const Vec2d& x = points_px[from][static_cast<size_t>(Key(c, from))];
      const Vec3d line = fundamental_[from * n + to] * Vec3d(x, 1.0);
      const double norm = std::sqrt(line.x * line.x + line.y * line.y);
      const Vec2d& own = points_px[to][static_cast<size_t>(Key(c, to))];
      for (const Vec3d& blob : merged_px[to]) {
        // (A view of unknown centre is a merged blob too: of a candidate whose centre was placed on its
        // axis, that blob is its own view, not another marker's.)
        if (c.centre_placed && blob.x == own.x && blob.y == own.y) continue;
        const double distance = std::abs(line.x * blob.x + line.y * blob.y + line.z) / norm;
        if (distance <= options_.epipolar_tolerance_px + blob.z) {
          c.doubtful = true;
          break;
        }
      }
    }
  }
}

void Reconstructor::ResolveBestFirst(std::span<const std::vector<Vec2d>> points_px) {
  // "Each 2D point is used once": best candidates first (more views, then lower error). One
  // whose points no other open candidate uses is confirmed; one that shares a point with a
  // confirmed candidate is ruled out; one beats its rivals with >= 3 views against fewer, or
  // when every rival's error exceeds its own by more than ghost_margin_px. Until nothing changes.
  const size_t n = rig_.size();
  // (Sorted as keys side by side, not through the candidates: the same strict order, so the same
  // result.)
  sort_keys_.clear();
  for (uint32_t x = 0; x < candidates_.size(); ++x) {
    if (candidates_[x].state != 3) sort_keys_.push_back({candidates_[x].num_views, x, candidates_[x].error_px});
  }
  std::sort(sort_keys_.begin(), sort_keys_.end(), [](const SortKey& a, const SortKey& b) {
    if (a.num_views != b.num_views) return a.num_views > b.num_views;
    if (a.error_px != b.error_px) return a.error_px < b.error_px;
    return a.index < b.index;  // deterministic
  });
  order_.clear();
  for (const SortKey& key : sort_keys_) order_.push_back(key.index);
  bool changed = true;
  while (changed) {
    changed = false;
    for (uint32_t x : order_) {
      Candidate& cx = candidates_[x];
      if (cx.state != 0) continue;
      bool point_taken = false, has_rival = false, beats_all = true;
      for (size_t c = 0; c < n && !point_taken; ++c) {
        const int32_t k = Key(cx, c);
        if (k < 0) continue;
        for (uint32_t y : users_[point_offset_[c] + static_cast<uint32_t>(k)]) {
          if (y == x) continue;
          Candidate& cy = candidates_[y];
          if (Key(cy, c) != k) continue;  // (it gave this view up: KeepFreeViews)
          if (cy.state == 1) {
            point_taken = true;
            break;
          }
          if (cy.state != 0) continue;
          // A view of unknown centre (a merged blob that may be one cut disc, or two touching
          // markers') makes no rivals: the first confirmed takes it, the other keeps its other views
          // (KeepFreeViews). (Else two markers each seen whole by six cameras of eight and merged
          // in one stayed ambiguous.)
          if (IsCentreUnknown(c, k)) continue;
          has_rival = true;
          const bool more_views = cx.num_views >= 3 && cx.num_views > cy.num_views;
          const bool clearly_better = cy.num_views <= cx.num_views && cy.error_px > cx.error_px + options_.ghost_margin_px;
          // Two views of a marker hidden behind a confirmed one's blob in a third camera (KeepFreeViews:
          // three rays met) beat a rival of two views whose point no other camera's blob covers while
          // one of them sees that place (a ghost's pair: its point seldom falls on a blob).
          const bool hidden_against_absent = !more_views && !clearly_better && cx.behind_its_taker &&
                                             cy.num_views == 2 && !cy.behind_its_taker && SeenNowhereElse(cy, points_px);
          if (!more_views && !clearly_better && !hidden_against_absent) beats_all = false;
        }
      }
      if (point_taken) {
        if (!KeepFreeViews(x, points_px)) {
          cx.state = 2;
          ++stats_.ruled_out;
        }
        changed = true;
      } else if ((!has_rival || beats_all) && !cx.doubtful) {  // (doubtful: of two views, or three with one unknown centre)
        cx.state = 1;
        changed = true;
      }
    }
  }
}

bool Reconstructor::KeepFreeViews(uint32_t x, std::span<const std::vector<Vec2d>> points_px) {
  // One blob can be the image of two markers: where one hides the other in a camera (a head
  // marker behind another, seen edge-on), both project onto it within the tolerance. A candidate
  // of >= kPlainViewJudgedFrom views (four rays meeting: a ghost seldom does) whose points a
  // confirmed marker took in some cameras keeps its other views when two or more are left, and
  // stays open on them; with two, it is doubtful (reported kAmbiguous, never confirmed on its own).
  // So does a candidate of three views whose only taken views are blobs the detector recentred as
  // one cut disc: such a blob may be two touching markers' (a cut disc's centre is uncertain
  // enough to join both markers' candidates), and the two views left are what the marker had
  // without it (the pair of them was never made: the three-view candidate took it); of two plain
  // views left it is judged as any two-view candidate (a sliver's is doubtful). And so does one of
  // three views whose taken view is plain: the marker may hide behind the one that took it (a head
  // marker behind another in one camera, turned away from a third: the pair of its two views was never
  // made either). Judged as any two-view candidate, it is marked behind_its_taker: against a rival of
  // two views that no other camera's blob covers (a ghost's pair, ResolveBestFirst) it wins.
  // False: ruled out as before.
  Candidate& cx = candidates_[x];
  if (cx.num_views < 3) return false;
  const size_t n = rig_.size();
  taken_.assign(n, 0);
  int free_views = 0;
  bool only_recentred_taken = true;
  for (size_t c = 0; c < n; ++c) {
    const int32_t k = Key(cx, c);
    if (k < 0) continue;
    for (uint32_t y : users_[point_offset_[c] + static_cast<uint32_t>(k)])
      if (y != x && candidates_[y].state == 1 && Key(candidates_[y], c) == k) taken_[c] = 1;
    free_views += taken_[c] ? 0 : 1;
    if (taken_[c] && !IsRecentred(c, k)) only_recentred_taken = false;
  }
  const bool three_views = cx.num_views < kPlainViewJudgedFrom;
  const bool hidden_behind_the_taker = three_views && !only_recentred_taken;
  if (free_views < 2) return false;
  const Candidate with_all = cx;
  saved_keys_.assign(keys_.begin() + cx.key_offset, keys_.begin() + cx.key_offset + n);
  for (size_t c = 0; c < n; ++c)
    if (taken_[c]) keys_[cx.key_offset + c] = -1;
  // The same views as another candidate's: that one stands for them.
  size_t first = 0;
  while (Key(cx, first) < 0) ++first;
  bool duplicate = false;
  for (uint32_t y : users_[point_offset_[first] + static_cast<uint32_t>(Key(cx, first))]) {
    if (y == x || candidates_[y].state == 3) continue;
    bool same = true;
    for (size_t c = 0; c < n && same; ++c) same = Key(cx, c) == Key(candidates_[y], c);
    duplicate |= same;
  }
  if (duplicate || !TriangulateCandidate(cx, points_px)) {
    std::copy(saved_keys_.begin(), saved_keys_.end(), keys_.begin() + cx.key_offset);
    cx = with_all;
    return false;
  }
  if (cx.num_views == 2)
    cx.doubtful = !three_views || HasACentreUnknownView(cx) || (!width_px_.empty() && HasASliverView(cx));
  cx.behind_its_taker = hidden_behind_the_taker;
  return true;
}

void Reconstructor::GroupAmbiguous() {
  // Open candidates that share 2D points, directly or through others, form one group of rivals.
  const size_t n = rig_.size();
  if (group_of_.capacity() < candidates_.size()) group_of_.reserve(2 * candidates_.size());  // (assign alone grows to fit exactly)
  group_of_.assign(candidates_.size(), -1);
  int32_t next_group = 0;
  for (uint32_t x : order_) {
    if (candidates_[x].state != 0 || group_of_[x] >= 0) continue;
    group_of_[x] = next_group;
    // Closure: repeat until no new rival joins (groups are small; no allocation).
    bool grew = true;
    while (grew) {
      grew = false;
      for (uint32_t y : order_) {
        if (candidates_[y].state != 0 || group_of_[y] != next_group) continue;
        for (size_t c = 0; c < n; ++c) {
          const int32_t k = Key(candidates_[y], c);
          if (k < 0) continue;
          for (uint32_t z : users_[point_offset_[c] + static_cast<uint32_t>(k)]) {
            if (candidates_[z].state == 0 && group_of_[z] < 0) {
              group_of_[z] = next_group;
              grew = true;
            }
          }
        }
      }
    }
    ++next_group;
  }
}

void Reconstructor::WriteOutput(std::span<const std::vector<Vec2d>> points_px,
                                std::span<const std::vector<uint32_t>> index_of, Reconstruction* out) {
  // Confirmed markers first, then the ambiguous ones with their group ids.
  const size_t n = rig_.size();
  for (int pass = 0; pass < 2; ++pass) {
    for (uint32_t x : order_) {
      const Candidate& cx = candidates_[x];
      const bool wanted = pass == 0 ? cx.state == 1 : cx.state == 0;
      if (!wanted) continue;
      Marker3D marker;
      marker.position = cx.point;
      marker.reprojection_error_px = cx.error_px;
      marker.first_view = static_cast<uint32_t>(out->views.size());
      marker.num_views = static_cast<uint16_t>(cx.num_views);
      marker.status = pass == 0 ? MarkerStatus::kConfirmed : MarkerStatus::kAmbiguous;
      marker.group = pass == 0 ? -1 : group_of_[x];
      for (size_t c = 0; c < n; ++c) {
        const int32_t k = Key(cx, c);
        if (k < 0) continue;
        MarkerView view;
        view.camera = static_cast<uint16_t>(c);
        view.index = index_of.empty() ? static_cast<uint32_t>(k) : index_of[c][static_cast<size_t>(k)];
        view.residual_px = ReprojectionError(rig_[c], cx.point, points_px[c][static_cast<size_t>(k)]);
        out->views.push_back(view);
      }
      out->markers.push_back(marker);
      if (pass == 0) ++stats_.confirmed; else ++stats_.ambiguous;
    }
  }
}

}  // namespace irmocap
