#include "irmocap/io/c3d.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>

#include "irmocap/geometry/rigid3.h"
#include "irmocap/io/point_kinds.h"
#include "irmocap/util/check.h"
#include "../test_temp.h"

namespace irmocap {
namespace {

std::filesystem::path Temp(const std::string& name) {
  return TestTempPath(name);
}

C3dPoints Sample(size_t frames, size_t points) {
  C3dPoints c;
  c.rate_hz = 120.0;
  for (size_t p = 0; p < points; ++p) c.labels.push_back("M" + std::to_string(p));
  c.num_frames = frames;
  for (size_t f = 0; f < frames; ++f)
    for (size_t p = 0; p < points; ++p) {
      c.positions_mm.push_back(Vec3d(100.25 * p + f, -3.5 * f, 1000.0 + 0.125 * p));
      c.residuals_mm.push_back(0.1f * static_cast<float>((f + p) % 20));
      c.camera_masks.push_back(static_cast<uint8_t>((1 << (p % 7)) | 1));
    }
  c.positions_mm[3] = Vec3d(std::nan(""));  // frame 0, point 3: not seen
  return c;
}

TEST(C3d, WriteThenReadGivesEverySampleBack) {
  const C3dPoints written = Sample(30, 7);
  const auto path = Temp("roundtrip.c3d");
  std::filesystem::remove(path);
  WriteC3d(path, written);
  const C3dPoints read = ReadC3d(path);
  EXPECT_EQ(read.labels, written.labels);
  EXPECT_EQ(read.num_frames, 30u);
  EXPECT_EQ(read.rate_hz, 120.0);
  EXPECT_EQ(read.units, "mm");
  for (size_t i = 0; i < written.positions_mm.size(); ++i) {
    if (i == 3) {
      EXPECT_TRUE(std::isnan(read.positions_mm[i].x));
      EXPECT_EQ(read.residuals_mm[i], -1.0f);
      continue;
    }
    for (int k = 0; k < 3; ++k) EXPECT_EQ(read.positions_mm[i][k], static_cast<float>(written.positions_mm[i][k]));
    EXPECT_NEAR(read.residuals_mm[i], written.residuals_mm[i], 0.051);
    EXPECT_EQ(read.camera_masks[i], written.camera_masks[i]);
  }
  std::filesystem::remove(path);
}

TEST(C3d, ManyLabelsSpillIntoLabels2) {
  const C3dPoints written = Sample(2, 300);
  const auto path = Temp("many.c3d");
  std::filesystem::remove(path);
  WriteC3d(path, written);
  const C3dPoints read = ReadC3d(path);
  EXPECT_EQ(read.labels, written.labels);
  EXPECT_EQ(read.At(1, 299), Vec3d(static_cast<float>(100.25 * 299 + 1), -3.5, static_cast<float>(1000.0 + 0.125 * 299)));
  std::filesystem::remove(path);
}

TEST(C3d, RefusesToOverwriteAndNamesBadFiles) {
  const auto path = Temp("exists.c3d");
  std::filesystem::remove(path);
  WriteC3d(path, Sample(1, 3));
  try {
    WriteC3d(path, Sample(1, 3));
    FAIL();
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find("exists"), std::string::npos);
  }
  WriteC3d(path, Sample(2, 3), C3dWriteOptions{.overwrite = true});
  EXPECT_EQ(ReadC3d(path).num_frames, 2u);
  // Truncated: the data section is cut.
  std::filesystem::resize_file(path, std::filesystem::file_size(path) - 20);
  try {
    ReadC3d(path);
    FAIL();
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find("truncated"), std::string::npos) << e.what();
  }
  std::ofstream(path, std::ios::binary | std::ios::trunc) << std::string(2000, 'x');
  EXPECT_THROW(ReadC3d(path), FileError);
  EXPECT_THROW(ReadC3d(Temp("missing.c3d")), FileError);
  std::filesystem::remove(path);
}

// Model outputs stored as points: the file's own lists (POINT:ANGLES, ...) say which, and where it
// lists nothing, Plug-in-Gait's names do.
TEST(C3d, ModelOutputsAreToldFromMarkersByTheFilesListsAndByName) {
  C3dPoints written = Sample(3, 8);
  written.labels = {"LASI", "LKNE", "Knee flexion", "Ground force", "LFEO", "CentreOfMass", "Reed:LHipAngles", "LTOE"};
  written.point_kinds = {"marker", "marker", "angle", "force", "segment", "centre of mass", "marker", "marker"};
  const auto path = Temp("kinds.c3d");
  std::filesystem::remove(path);
  WriteC3d(path, written);
  const C3dPoints read = ReadC3d(path);
  // "Knee flexion" and "Ground force" are named by no rule: only POINT:ANGLES and POINT:FORCES tell.
  // "Reed:LHipAngles", written as a marker, is an output by its name.
  EXPECT_EQ(read.point_kinds, (std::vector<std::string>{"marker", "marker", "angle", "force", "segment",
                                                         "centre of mass", "angle", "marker"}));
  written.point_kinds = {"marker", "angle"};
  EXPECT_THROW(WriteC3d(path, written, C3dWriteOptions{.overwrite = true}), std::invalid_argument);
  written.point_kinds.assign(8, "bone");
  EXPECT_THROW(WriteC3d(path, written, C3dWriteOptions{.overwrite = true}), std::invalid_argument);
  std::filesystem::remove(path);
}

TEST(C3d, PlugInGaitOutputNames) {
  for (const char* marker : {"LASI", "RTOE", "LFHD", "C7", "T10", "LTIB", "LTOE", "RFIN", "Stick 1", "Puck", "LHEE",
                             "SACR", "LFOF0", "Reed:LELB", "PELVIS", "LJC"})
    EXPECT_EQ(PlugInGaitPointKind(marker), "marker") << marker;
  EXPECT_EQ(PlugInGaitPointKind("LKneeAngles"), "angle");
  EXPECT_EQ(PlugInGaitPointKind("LAbsAnkleAngle"), "angle");
  EXPECT_EQ(PlugInGaitPointKind("RGroundReactionForce"), "force");
  EXPECT_EQ(PlugInGaitPointKind("LNormalisedGRF"), "force");
  EXPECT_EQ(PlugInGaitPointKind("Subject:RHipMoment"), "moment");
  EXPECT_EQ(PlugInGaitPointKind("LAnklePower"), "power");
  EXPECT_EQ(PlugInGaitPointKind("CentreOfMassFloor"), "centre of mass");
  for (const char* segment : {"HEDO", "PELA", "LFEL", "RTOP", "TRXO"})
    EXPECT_EQ(PlugInGaitPointKind(segment), "segment") << segment;
  EXPECT_EQ(PlugInGaitPointKind("LHJC"), "joint centre");
  EXPECT_EQ(PlugInGaitPointKind("RAJC"), "joint centre");
}

// Beyond Plug-in-Gait's names, the Oxford Foot Model's outputs in children's gait files: a
// segment's origin and axis points (LFOF0..LFOF3: 50 mm at right angles in every frame) and a
// value stored as a point (LArchHeight: 0, 0, 23 mm). Four markers named alike but not a frame
// ("Marker0".."Marker3") stay markers, and so does a marker with one coordinate 0.
TEST(C3d, TheOxfordFootModelsOutputsAreToldByTheirShape) {
  const std::vector<std::string> labels = {"LHLX", "LFOF0", "LFOF1", "LFOF2", "LFOF3", "LArchHeight",
                                           "Marker0", "Marker1", "Marker2", "Marker3", "Floor"};
  const size_t n = labels.size(), frames = 5;
  std::vector<Vec3d> positions(frames * n);
  for (size_t f = 0; f < frames; ++f) {
    const double t = 0.1 * static_cast<double>(f);
    const Rigid3 foot{Rigid3::RotationFromAxisAngle(Vec3d(0.3 * t, 0.2, -0.1 * t)), Vec3d(100 + 20 * t, 40, 60)};
    Vec3d* row = &positions[f * n];
    row[0] = foot * Vec3d(30, 10, 5);
    row[1] = foot * Vec3d(0, 0, 0);
    row[2] = foot * Vec3d(50, 0, 0);
    row[3] = foot * Vec3d(0, 50, 0);
    row[4] = foot * Vec3d(0, 0, 50);
    row[5] = Vec3d(0, 0, 23.0 + t);
    for (size_t k = 0; k < 4; ++k) row[6 + k] = foot * Vec3d(20.0 * static_cast<double>(k), 7.0 * static_cast<double>(k * k), 3.0);
    row[10] = Vec3d(0.0, 100.0 + t, 5.0);  // on the plane x = 0 all take: one coordinate is no value
  }
  positions[2 * n + 3] = Vec3d(std::numeric_limits<double>::quiet_NaN());  // a gap does not matter
  std::vector<std::string> kinds(n, "marker");
  MarkModelOutputsByShape(labels, positions, &kinds);
  EXPECT_EQ(kinds, (std::vector<std::string>{"marker", "segment", "segment", "segment", "segment", "scalar", "marker",
                                             "marker", "marker", "marker", "marker"}));
  // Read from a file too.
  const auto path = TestTempPath("ofm_kinds.c3d");
  C3dPoints written;
  written.labels = labels;
  written.num_frames = frames;
  written.rate_hz = 100.0;
  written.positions_mm = positions;
  WriteC3d(path, written, C3dWriteOptions{.overwrite = true});
  EXPECT_EQ(ReadC3d(path).point_kinds, kinds);
  std::filesystem::remove(path);
}

TEST(C3d, DecFloatsConvert) {
  const uint8_t one[4] = {0x80, 0x40, 0x00, 0x00};  // 1.0 in VAX F
  EXPECT_EQ(DecToIeee(one), 1.0f);
  const uint8_t minus_two[4] = {0x00, 0xC1, 0x00, 0x00};  // -2.0
  EXPECT_EQ(DecToIeee(minus_two), -2.0f);
  const uint8_t zero[4] = {0, 0, 0, 0};
  EXPECT_EQ(DecToIeee(zero), 0.0f);
}

}  // namespace
}  // namespace irmocap
