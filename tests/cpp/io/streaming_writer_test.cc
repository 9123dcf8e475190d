// Streaming export: rows go to the .partial file as they come; the complete file exists only after
// Finish(); an unfinished export keeps its rows in the .partial file.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "irmocap/io/csm.h"
#include "irmocap/io/streaming_writer.h"
#include "irmocap/io/trc.h"
#include "irmocap/util/check.h"
#include "../test_temp.h"

namespace irmocap {
namespace {

std::filesystem::path TempDir() {
  return FreshTestFolder("streaming_writer");
}

MarkerTrajectories Meta() {
  MarkerTrajectories meta;
  meta.rate_hz = 200.0;
  meta.labels = {"A", "B"};
  return meta;
}

TEST(StreamingWriter, WritesTheCompleteFileOnlyAtFinish) {
  const auto dir = TempDir();
  for (TrajectoryFormat format : {TrajectoryFormat::kTrc, TrajectoryFormat::kCsm}) {
    const auto path = dir / (std::string("take.") + ToString(format));
    StreamingTrajectoryWriter writer(path, format, Meta());
    for (int f = 0; f < 1000; ++f) {
      const Vec3d frame[2] = {Vec3d(f, 2.0 * f, 0.5), f == 7 ? Vec3d(NAN) : Vec3d(-f, 1.0, 2.0)};
      writer.Append(frame);
    }
    EXPECT_FALSE(std::filesystem::exists(path));
    EXPECT_GT(std::filesystem::file_size(writer.partial_path()), 10000u);
    writer.Finish();
    EXPECT_FALSE(std::filesystem::exists(writer.partial_path()));
    const MarkerTrajectories back = format == TrajectoryFormat::kTrc ? ReadTrc(path) : ReadCsm(path);
    ASSERT_EQ(back.num_frames, 1000u);
    EXPECT_EQ(back.positions_mm[2 * 999], Vec3d(999, 1998, 0.5));
    EXPECT_TRUE(std::isnan(back.positions_mm[2 * 7 + 1].x));
    EXPECT_THROW(writer.Finish(), std::invalid_argument);
    EXPECT_THROW(StreamingTrajectoryWriter(path, format, Meta()), FileError);  // exists now
  }
  std::filesystem::remove_all(dir);
}

TEST(StreamingWriter, AnUnfinishedExportKeepsItsRows) {
  const auto dir = TempDir();
  std::filesystem::path partial;
  {
    StreamingTrajectoryWriter writer(dir / "take.trc", TrajectoryFormat::kTrc, Meta());
    const Vec3d frame[2] = {Vec3d(1.0), Vec3d(2.0)};
    writer.Append(frame);
    const Vec3d short_frame[1] = {Vec3d(1.0)};
    EXPECT_THROW(writer.Append(short_frame), std::invalid_argument);
    partial = writer.partial_path();
  }
  EXPECT_TRUE(std::filesystem::exists(partial));
  EXPECT_GT(std::filesystem::file_size(partial), 0u);
  EXPECT_FALSE(std::filesystem::exists(dir / "take.trc"));
  EXPECT_THROW(StreamingTrajectoryWriter(dir / "missing" / "take.trc", TrajectoryFormat::kTrc, Meta()), FileError);
  EXPECT_THROW(TrajectoryFormatFromName("bvh"), std::invalid_argument);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace irmocap
