#include "irmocap/geometry/rigid_fit.h"

#include <gtest/gtest.h>

#include <random>

namespace irmocap {
namespace {

TEST(FitRigid, RecoversAKnownPoseFromNoisyMarkers) {
  std::mt19937 rng(11);
  std::normal_distribution<double> noise(0.0, 0.3);
  const Rigid3 truth{Rigid3::RotationFromAxisAngle(Vec3d(0.4, -1.1, 2.0)), Vec3d(120, -40, 1500)};
  // A vest-like model: 7 markers in its own frame (mm).
  const std::vector<Vec3d> model{{0, 0, 0},      {-120, 60, 10},  {120, 60, 10}, {-150, 380, 20},
                                 {150, 380, 20}, {0, 300, 60},    {0, 180, 70}};
  std::vector<Vec3d> measured;
  for (const Vec3d& p : model) measured.push_back(truth * p + Vec3d(noise(rng), noise(rng), noise(rng)));
  const auto fit = FitRigid(model, measured);
  ASSERT_TRUE(fit.has_value());
  EXPECT_TRUE(IsRotation(fit->target_from_source.rotation, 1e-9));
  EXPECT_LT(glm::length(fit->target_from_source.translation - truth.translation), 1.0);
  for (const Vec3d& p : model) EXPECT_LT(glm::length(fit->target_from_source * p - truth * p), 1.0);
  EXPECT_NEAR(fit->rms_error_mm, 0.3 * std::sqrt(3.0) * std::sqrt(4.0 / 7.0), 0.25);
}

TEST(FitRigid, ExactForThreePointsAndNeverAReflection) {
  const std::vector<Vec3d> model{{0, 0, 0}, {100, 0, 0}, {0, 50, 0}};
  const Rigid3 truth{Rigid3::RotationFromAxisAngle(Vec3d(0, 0, 3.0)), Vec3d(5, 6, 7)};
  std::vector<Vec3d> measured;
  for (const Vec3d& p : model) measured.push_back(truth * p);
  const auto fit = FitRigid(model, measured);
  ASSERT_TRUE(fit.has_value());
  EXPECT_LT(fit->rms_error_mm, 1e-9);
  // Mirrored measurements: the best proper rotation, det +1, never a reflection.
  std::vector<Vec3d> mirrored;
  for (const Vec3d& p : measured) mirrored.push_back(Vec3d(p.x, p.y, -p.z));
  const std::vector<Vec3d> model3d{{0, 0, 0}, {100, 0, 0}, {0, 50, 0}, {0, 0, 40}};
  std::vector<Vec3d> mirrored3d;
  for (const Vec3d& p : model3d) {
    const Vec3d q = truth * p;
    mirrored3d.push_back(Vec3d(q.x, q.y, -q.z));
  }
  const auto reflected = FitRigid(model3d, mirrored3d);
  ASSERT_TRUE(reflected.has_value());
  EXPECT_NEAR(glm::determinant(reflected->target_from_source.rotation), 1.0, 1e-9);
  EXPECT_GT(reflected->rms_error_mm, 1.0);
}

TEST(FitRigid, WeightsAndDegenerateInput) {
  const std::vector<Vec3d> line{{0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {3, 0, 0}};
  EXPECT_FALSE(FitRigid(line, line).has_value()) << "collinear points leave a rotation free";
  const std::vector<Vec3d> two{{0, 0, 0}, {1, 0, 0}};
  EXPECT_FALSE(FitRigid(two, two).has_value());
  EXPECT_THROW(FitRigid(two, line), std::invalid_argument);
  // An outlier with weight 0 does not move the fit.
  const std::vector<Vec3d> model{{0, 0, 0}, {100, 0, 0}, {0, 100, 0}, {0, 0, 100}};
  std::vector<Vec3d> measured = model;
  measured[3] += Vec3d(50, 50, 0);
  const std::vector<double> weights{1, 1, 1, 0};
  const auto fit = FitRigid(model, measured, weights);
  ASSERT_TRUE(fit.has_value());
  EXPECT_LT(glm::length(fit->target_from_source * model[1] - model[1]), 1e-9);
}

}  // namespace
}  // namespace irmocap
