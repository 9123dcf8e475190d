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

// Whatever the layout (3 to 8 markers, flat ones, nearly collinear ones that take the Jacobi SVD
// path, well spread ones that take the closed form): no small turn of the fitted rotation about
// any axis fits the points better. A wrong branch of the closed form (a reflection, a swapped
// singular vector) would be off by far more than the turns tried.
TEST(FitRigid, NoSmallTurnFitsBetterForAnyLayout) {
  std::mt19937 rng(3);
  std::normal_distribution<double> unit(0.0, 1.0);
  auto sum_sq = [](const Rigid3& pose, const std::vector<Vec3d>& source, const std::vector<Vec3d>& target) {
    Vec3d mean_s(0.0), mean_t(0.0);
    for (size_t i = 0; i < source.size(); ++i) mean_s += source[i], mean_t += target[i];
    mean_s /= static_cast<double>(source.size());
    mean_t /= static_cast<double>(source.size());
    double sum = 0.0;
    for (size_t i = 0; i < source.size(); ++i) {
      const Vec3d e = pose.rotation * (source[i] - mean_s) - (target[i] - mean_t);
      sum += glm::dot(e, e);
    }
    return sum;
  };
  for (int trial = 0; trial < 600; ++trial) {
    const size_t n = 3 + static_cast<size_t>(trial % 6);
    const int layout = trial % 3;  // 0: spread, 1: flat, 2: nearly collinear (2 mm off a 300 mm line)
    const Rigid3 truth{Rigid3::RotationFromAxisAngle(Vec3d(unit(rng), unit(rng), unit(rng))), Vec3d(0, 0, 1000)};
    std::vector<Vec3d> source, target;
    for (size_t i = 0; i < n; ++i) {
      Vec3d p(100 * unit(rng), 100 * unit(rng), 100 * unit(rng));
      if (layout == 1) p.z = 0.0;
      if (layout == 2) p = Vec3d(300.0 * static_cast<double>(i) / static_cast<double>(n), 2.0 * unit(rng), 2.0 * unit(rng));
      source.push_back(p);
      target.push_back(truth * p + Vec3d(unit(rng), unit(rng), unit(rng)));
    }
    const auto fit = FitRigid(source, target);
    ASSERT_TRUE(fit.has_value()) << trial;
    const double best = sum_sq(fit->target_from_source, source, target);
    for (int axis = 0; axis < 3; ++axis) {
      for (double angle : {-1e-3, 1e-3}) {
        Vec3d turn(0.0);
        turn[axis] = angle;
        Rigid3 turned = fit->target_from_source;
        turned.rotation = Rigid3::RotationFromAxisAngle(turn) * turned.rotation;
        EXPECT_GE(sum_sq(turned, source, target), best * (1.0 - 1e-12)) << "trial " << trial << " layout " << layout;
      }
    }
    EXPECT_NEAR(glm::determinant(fit->target_from_source.rotation), 1.0, 1e-12) << trial;
  }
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
