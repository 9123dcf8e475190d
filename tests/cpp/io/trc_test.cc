#include "irmocap/io/trc.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "irmocap/util/check.h"
#include "../test_temp.h"

namespace irmocap {
namespace {

std::filesystem::path Temp(const std::string& name) {
  return TestTempPath(name);
}

// The header of a hand-written TRC file: its rate, frame and marker counts and its label rows.
std::string TrcHeader(const std::string& rate_frames_markers, const std::string& label_rows) {
  return "PathFileType\t4\t(X/Y/Z)\tx.trc\nDataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\n" +
         rate_frames_markers + "\tmm\n" + label_rows;
}

// ../shared/data/real beside the checkout (CI has it there).
std::filesystem::path RealData(const std::string& name) {
  return std::filesystem::path(__FILE__).parent_path() / "../../../../shared/data/real" / name;
}

TEST(Trc, WriteThenReadGivesEverySampleBack) {
  TrcData data;
  data.rate_hz = 60.0;
  data.labels = {"LWRA", "RWRA", "C7"};
  data.num_frames = 4;
  for (size_t f = 0; f < 4; ++f)
    for (size_t m = 0; m < 3; ++m) data.positions_mm.push_back(Vec3d(1000.125 * m + f, -25.5 * f, 1234.56789));
  data.positions_mm[4] = Vec3d(std::nan(""));
  const auto path = Temp("roundtrip.trc");
  std::filesystem::remove(path);
  WriteTrc(path, data);
  const TrcData read = ReadTrc(path);
  EXPECT_EQ(read.labels, data.labels);
  EXPECT_EQ(read.num_frames, 4u);
  EXPECT_EQ(read.rate_hz, 60.0);
  for (size_t i = 0; i < data.positions_mm.size(); ++i) {
    if (i == 4) {
      EXPECT_TRUE(std::isnan(read.positions_mm[i].x));
      continue;
    }
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(read.positions_mm[i][k], data.positions_mm[i][k], 5e-6);
  }
  EXPECT_THROW(WriteTrc(path, data), FileError) << "refuses to overwrite";
  WriteTrc(path, data, /*overwrite=*/true);
  std::filesystem::remove(path);
}

TEST(Trc, ReadsTheRealMotekFiles) {
  if (!std::filesystem::exists(RealData("T.trc"))) GTEST_SKIP() << "../shared/data/real not present";
  const TrcData t = ReadTrc(RealData("T.trc"));
  EXPECT_EQ(t.labels.size(), 41u);
  EXPECT_EQ(t.labels.front(), "RFHD");
  EXPECT_EQ(t.labels.back(), "LFHD");
  EXPECT_EQ(t.num_frames, 89u);
  EXPECT_EQ(t.rate_hz, 30.0);
  EXPECT_NEAR(t.positions_mm[0].x, -336.42437, 1e-9);
  EXPECT_NEAR(t.positions_mm[0].y, 1639.63722, 1e-9);
  EXPECT_NEAR(t.positions_mm[1].z, 76.41232, 1e-9);  // LBHD, frame 1
  const TrcData ballet = ReadTrc(RealData("ballet_reduced.trc"));
  EXPECT_EQ(ballet.labels.size(), 41u);
  EXPECT_GT(ballet.num_frames, 10u);
}

// OpenSim-era exporters write a marker that was not seen as 0 0 0 (the Hamner 2010 running trial
// of opensim-models: R.Elbow in every frame); it is a gap, as in C3D, not a point at the origin.
TEST(Trc, ASampleAtTheOriginIsAGap) {
  const auto path = Temp("zeros.trc");
  std::ofstream(path) << TrcHeader("60\t60\t2\t2", "Frame#\tTime\tR.Elbow\t\t\tSternum\t\t\t\n\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n\n")
                      << "1\t0.000\t0.000000\t0.000000\t0.000000\t0.000000\t0.000000\t5.5\t\n"
                      << "2\t0.017\t-0.0\t0\t0.0\t1.0\t0.0\t0.0\t\n";
  const TrcData read = ReadTrc(path);
  ASSERT_EQ(read.positions_mm.size(), 4u);
  EXPECT_TRUE(std::isnan(read.positions_mm[0].x));  // 0 0 0: not seen
  EXPECT_EQ(read.positions_mm[1], Vec3d(0.0, 0.0, 5.5));  // one zero coordinate is a position
  EXPECT_TRUE(std::isnan(read.positions_mm[2].x));
  EXPECT_EQ(read.positions_mm[3], Vec3d(1.0, 0.0, 0.0));
  std::filesystem::remove(path);
}

TEST(Trc, BadFilesNameTheLine) {
  const auto path = Temp("bad.trc");
  std::ofstream(path) << TrcHeader("100\t100\t3\t1", "Frame#\tTime\tA\t\t\n\t\tX1\tY1\tZ1\n\n")
                      << "1\t0.00\t1\t2\t3\n"
                      << "2\t0.01\t1\tabc\t3\n";
  try {
    ReadTrc(path);
    FAIL();
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find(":8: field 4 is not a number"), std::string::npos) << e.what();
  }
  std::ofstream(path) << TrcHeader("100\t100\t3\t1", "Frame#\tTime\tA\t\t\n\t\tX1\tY1\tZ1\n\n")
                      << "1\t0.00\t1\t2\t3\n";
  try {
    ReadTrc(path);
    FAIL();
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find("truncated"), std::string::npos) << e.what();
  }
  std::ofstream(path) << "hello\n";
  EXPECT_THROW(ReadTrc(path), FileError);
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace irmocap
