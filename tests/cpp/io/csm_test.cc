// CSM: what we write reads back (DROPOUT for a missing sample), and bad files name the line.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "irmocap/io/csm.h"
#include "irmocap/util/check.h"
#include "../test_temp.h"

namespace irmocap {
namespace {

std::filesystem::path TempDir() {
  return FreshTestFolder("csm");
}

TEST(Csm, RoundTripsWithDropouts) {
  const auto dir = TempDir();
  MarkerTrajectories data;
  data.rate_hz = 120.0;
  data.first_frame = 5;
  data.labels = {"LFHD", "RFHD"};
  data.num_frames = 3;
  for (int i = 0; i < 6; ++i) data.positions_mm.push_back(Vec3d(i + 0.25, -i * 2.5, 1000.125));
  data.positions_mm[3] = Vec3d(NAN);
  WriteCsm(dir / "a.csm", data);
  const MarkerTrajectories back = ReadCsm(dir / "a.csm");
  EXPECT_EQ(back.labels, data.labels);
  EXPECT_EQ(back.rate_hz, 120.0);
  EXPECT_EQ(back.first_frame, 5u);
  ASSERT_EQ(back.num_frames, 3u);
  for (size_t i = 0; i < 6; ++i) {
    if (i == 3) {
      EXPECT_TRUE(std::isnan(back.positions_mm[i].x));
      continue;
    }
    EXPECT_NEAR(back.positions_mm[i].x, data.positions_mm[i].x, 1e-6);
    EXPECT_NEAR(back.positions_mm[i].z, data.positions_mm[i].z, 1e-6);
  }
  EXPECT_THROW(WriteCsm(dir / "a.csm", data), FileError);
  data.labels[0] = "L FHD";
  EXPECT_THROW(WriteCsm(dir / "b.csm", data), std::invalid_argument);
  std::filesystem::remove_all(dir);
}

TEST(Csm, MalformedFilesNameTheLine) {
  const auto dir = TempDir();
  std::ofstream(dir / "short.csm") << "$Rate 60\n$Order\nA B\n$Points\n1 0 0 0\n";
  try {
    ReadCsm(dir / "short.csm");
    FAIL() << "a frame with one of two markers was accepted";
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find("short.csm:5"), std::string::npos) << e.what();
  }
  std::ofstream(dir / "text.csm") << "$Rate 60\n$Order\nA\n$Points\n1 zero 0 0\n";
  EXPECT_THROW(ReadCsm(dir / "text.csm"), FileError);
  EXPECT_THROW(ReadCsm(dir / "missing.csm"), FileError);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace irmocap
