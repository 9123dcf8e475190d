#include "irmocap/geometry/sphere_shell.h"

#include <gtest/gtest.h>

namespace irmocap {
namespace {

TEST(SphereShell, ContainsTheShellButNotTheInnerBallNorOutside) {
  // An upper arm of 300 mm with 20 mm tolerance around a shoulder at (10, 20, 30).
  const Vec3d shoulder(10, 20, 30);
  const SphereShell shell(shoulder, 280.0, 320.0);
  EXPECT_TRUE(shell.Contains(shoulder + Vec3d(300, 0, 0)));
  EXPECT_FALSE(shell.Contains(shoulder + Vec3d(0, 100, 0))) << "strictly inside the inner sphere";
  EXPECT_FALSE(shell.Contains(shoulder)) << "the centre";
  EXPECT_FALSE(shell.Contains(shoulder + Vec3d(0, 0, 321))) << "outside both";
}

TEST(SphereShell, BothSurfacesCountAsInside) {
  const SphereShell shell(Vec3d(0), 2.0, 4.0);  // exact in binary floating point
  EXPECT_TRUE(shell.Contains(Vec3d(2, 0, 0))) << "inner surface";
  EXPECT_TRUE(shell.Contains(Vec3d(0, -4, 0))) << "outer surface";
  EXPECT_TRUE(shell.IsOnEdge(Vec3d(2, 0, 0)));
  EXPECT_TRUE(shell.IsOnEdge(Vec3d(0, 0, 4)));
  EXPECT_FALSE(shell.IsOnEdge(Vec3d(3, 0, 0))) << "inside the shell, on no surface";
  EXPECT_FALSE(shell.IsOnEdge(Vec3d(1, 0, 0)));
  EXPECT_TRUE(shell.IsOnEdge(Vec3d(4.05, 0, 0), 0.1));
}

TEST(SphereShell, RadiiInAnyOrder) {
  const SphereShell a(Vec3d(0), 320.0, 280.0), b(Vec3d(0), 280.0, 320.0);
  EXPECT_EQ(a.inner_radius_mm(), 280.0);
  EXPECT_EQ(a.outer_radius_mm(), 320.0);
  for (double r : {270.0, 280.0, 300.0, 320.0, 330.0})
    EXPECT_EQ(a.Contains(Vec3d(r, 0, 0)), b.Contains(Vec3d(r, 0, 0))) << r;
  EXPECT_THROW(SphereShell(Vec3d(0), -1.0, 2.0), std::invalid_argument);
}

}  // namespace
}  // namespace irmocap
