#include "irmocap/reconstruct/triangulate.h"

#include <cmath>
#include <type_traits>

namespace irmocap {
namespace {

bool Solve3(const Mat3d& a, const Vec3d& b, Vec3d* x) {
  const double det = glm::determinant(a);
  if (!(std::abs(det) > 1e-18)) return false;
  *x = glm::inverse(a) * b;
  return true;
}

}  // namespace

double ReprojectionError(const Camera& camera, const Vec3d& point_in_world, const Vec2d& undistorted_px) {
  const Vec3d q = camera.cam_from_world * point_in_world;
  if (q.z <= 0.0) return INFINITY;
  const Vec2d p = camera.model.IdealPixelFromNormalized({q.x / q.z, q.y / q.z});
  return glm::length(p - undistorted_px);
}

RayTerms RayTermsOf(const Camera& camera, const Vec2d& undistorted_px) {
  const CameraModel& m = camera.model;
  const Vec3d ray_in_cam((undistorted_px.x - m.cx) / m.fx, (undistorted_px.y - m.cy) / m.fy, 1.0);
  const Mat3d world_from_cam_rotation = glm::transpose(camera.cam_from_world.rotation);
  const Vec3d d = glm::normalize(world_from_cam_rotation * ray_in_cam);
  const Vec3d c = camera.CenterInWorld();
  RayTerms terms;
  terms.projector = Mat3d(1.0) - glm::outerProduct(d, d);
  terms.projector_times_center = terms.projector * c;
  return terms;
}

namespace {

// Triangulate's body; kViews > 0: exactly that many observations (the loops unrolled: two views are
// most of the reconstruction's calls, its ghosts), 0: any number. The same operations in the same
// order either way.
template <size_t kViews>
TriangulationResult TriangulateViews(std::span<const Observation> all_observations, int refine_iterations) {
  using Views = std::conditional_t<kViews == 0, std::span<const Observation>, std::span<const Observation, kViews>>;
  const Views observations(all_observations.data(), kViews == 0 ? all_observations.size() : kViews);
  TriangulationResult result;
  // Point closest to all rays: sum (I - d d^T) (X - c) = 0.
  Mat3d a(0.0);
  Vec3d b(0.0);
  for (const Observation& o : observations) {
    if (o.ray != nullptr) {
      a += o.ray->projector;
      b += o.ray->projector_times_center;
    } else {
      const RayTerms terms = RayTermsOf(*o.camera, o.undistorted_px);
      a += terms.projector;
      b += terms.projector_times_center;
    }
  }
  Vec3d x;
  if (!Solve3(a, b, &x)) return result;
  // Each view's weight, once (not once per iteration); a rig has at most 64 cameras.
  constexpr size_t kMaxWeights = 64;
  double weights[kMaxWeights];
  const auto weight_of = [](const Observation& o) {
    return kCentroidSigmaPx * kCentroidSigmaPx / (kCentroidSigmaPx * kCentroidSigmaPx + o.uncertainty_px * o.uncertainty_px);
  };
  const bool weights_kept = observations.size() <= kMaxWeights;
  if (weights_kept)
    for (size_t v = 0; v < observations.size(); ++v) weights[v] = weight_of(observations[v]);
  // Gauss-Newton on pixel residuals.
  for (int iteration = 0; iteration < refine_iterations; ++iteration) {
    // J^T J is symmetric: its upper triangle, element by element (each the same product and sum
    // as the whole matrix's), mirrored below.
    double jtj_00 = 0.0, jtj_01 = 0.0, jtj_02 = 0.0, jtj_11 = 0.0, jtj_12 = 0.0, jtj_22 = 0.0;
    Vec3d jtr(0.0);
    for (size_t v = 0; v < observations.size(); ++v) {
      const Observation& o = observations[v];
      const CameraModel& m = o.camera->model;
      const Mat3d& r = o.camera->cam_from_world.rotation;
      const Vec3d q = o.camera->cam_from_world * x;
      if (q.z <= 0.0) return result;
      const double iz = 1.0 / q.z;
      const Vec2d residual(m.fx * q.x * iz + m.cx - o.undistorted_px.x, m.fy * q.y * iz + m.cy - o.undistorted_px.y);
      // d(residual)/dq = (du_x, 0, du_z) and (0, dv_y, dv_z), then chained with dq/dx = R: the
      // rows of J as vectors, R^T times them (the products with the zeros left out).
      const double du_x = m.fx * iz, du_z = -m.fx * q.x * iz * iz;
      const double dv_y = m.fy * iz, dv_z = -m.fy * q.y * iz * iz;
      const Vec3d ju(r[0][0] * du_x + r[0][2] * du_z, r[1][0] * du_x + r[1][2] * du_z, r[2][0] * du_x + r[2][2] * du_z);
      const Vec3d jv(r[0][1] * dv_y + r[0][2] * dv_z, r[1][1] * dv_y + r[1][2] * dv_z, r[2][1] * dv_y + r[2][2] * dv_z);
      const double weight = weights_kept ? weights[v] : weight_of(o);
      jtj_00 += weight * (ju.x * ju.x + jv.x * jv.x);
      jtj_01 += weight * (ju.y * ju.x + jv.y * jv.x);
      jtj_02 += weight * (ju.z * ju.x + jv.z * jv.x);
      jtj_11 += weight * (ju.y * ju.y + jv.y * jv.y);
      jtj_12 += weight * (ju.z * ju.y + jv.z * jv.y);
      jtj_22 += weight * (ju.z * ju.z + jv.z * jv.z);
      jtr += weight * (ju * residual.x + jv * residual.y);
    }
    Mat3d jtj;
    jtj[0] = Vec3d(jtj_00, jtj_01, jtj_02);
    jtj[1] = Vec3d(jtj_01, jtj_11, jtj_12);
    jtj[2] = Vec3d(jtj_02, jtj_12, jtj_22);
    Vec3d step;
    if (!Solve3(jtj, jtr, &step)) break;
    x -= step;
    if (glm::length(step) < 1e-9) break;
  }
  double sum_sq = 0.0;
  for (const Observation& o : observations) {
    // (DepthOf and ReprojectionError, from one transform of the point.)
    const Vec3d q = o.camera->cam_from_world * x;
    if (q.z <= 0.0) return result;
    const Vec2d p = o.camera->model.IdealPixelFromNormalized({q.x / q.z, q.y / q.z});
    const double e = glm::length(p - o.undistorted_px);
    sum_sq += e * e;
  }
  result.point = x;
  result.rms_error_px = std::sqrt(sum_sq / static_cast<double>(observations.size()));
  result.ok = std::isfinite(result.rms_error_px);
  return result;
}

}  // namespace

TriangulationResult Triangulate(std::span<const Observation> observations, int refine_iterations) {
  if (observations.size() < 2) return {};
  if (observations.size() == 2) return TriangulateViews<2>(observations, refine_iterations);
  return TriangulateViews<0>(observations, refine_iterations);
}

}  // namespace irmocap
