#include "irmocap/camera/rig.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <fstream>

#include "irmocap/util/check.h"
#include "../test_temp.h"

namespace irmocap {
namespace {

std::filesystem::path Folder() {
  return TestTempFolder();
}

Rig TwoCameras() {
  Camera a{"left", CameraModel{640, 480, 800.0, 801.0, 319.5, 239.5, {-0.1, 0.01, 0.001, 0.0, 0.0}}, {}};
  Camera b = a;
  b.name = "right";
  b.cam_from_world = Rigid3{Rigid3::RotationFromAxisAngle(Vec3d(0.01, -0.2, 0.003)), Vec3d(-1000.0, 5.0, 20.0)};
  return Rig({a, b});
}

void WriteText(const std::filesystem::path& path, const std::string& text) { std::ofstream(path) << text; }

std::string ErrorOf(const std::filesystem::path& path) {
  try {
    Rig::Load(path);
  } catch (const FileError& e) {
    return e.what();
  }
  return "";
}

const char* kCamera = R"([[camera]]
name = "cam0"
width = 640
height = 480
fx = 800.0
fy = 800.0
cx = 319.5
cy = 239.5
distortion = [0.0, 0.0, 0.0, 0.0, 0.0]
rotation = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
translation = [0.0, 0.0, 0.0]
)";

TEST(Rig, SaveLoadRoundTripIsExact) {
  const auto path = Folder() / "rig.toml";
  const Rig rig = TwoCameras();
  rig.Save(path);
  const Rig back = Rig::Load(path);
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back[1].name, "right");
  EXPECT_EQ(back[1].model.fy, 801.0);
  EXPECT_EQ(back[1].model.distortion, rig[1].model.distortion);
  for (int c = 0; c < 3; ++c)
    for (int r = 0; r < 3; ++r) EXPECT_EQ(back[1].cam_from_world.rotation[c][r], rig[1].cam_from_world.rotation[c][r]);
  EXPECT_EQ(back[1].cam_from_world.translation, rig[1].cam_from_world.translation);
  EXPECT_EQ(back.IndexOf("right"), 1u);
}

TEST(Rig, WhereTheIntrinsicsCameFromTravelsWithTheRigAndOldFilesStillLoad) {
  const auto folder = Folder();
  // An older file (no intrinsics_from): not recorded, and written back without the key.
  WriteText(folder / "old.toml", std::string("format = \"irmocap.rig/1\"\n") + kCamera);
  const Rig old = Rig::Load(folder / "old.toml");
  EXPECT_EQ(old[0].intrinsics_source, IntrinsicsSource::kUnknown);
  EXPECT_EQ(old.ToToml().find("intrinsics_from"), std::string::npos);
  Rig rig = TwoCameras();
  rig[0].intrinsics_source = IntrinsicsSource::kBoard;
  rig[1].intrinsics_source = IntrinsicsSource::kWand;
  rig.Save(folder / "sources.toml");
  const Rig back = Rig::Load(folder / "sources.toml");
  EXPECT_EQ(back[0].intrinsics_source, IntrinsicsSource::kBoard);
  EXPECT_EQ(back[1].intrinsics_source, IntrinsicsSource::kWand);
  WriteText(folder / "bad_source.toml",
            std::string("format = \"irmocap.rig/1\"\n") + kCamera + "intrinsics_from = \"guess\"\n");
  const std::string error = ErrorOf(folder / "bad_source.toml");
  EXPECT_NE(error.find("camera 'cam0': key 'intrinsics_from' is 'guess'"), std::string::npos) << error;
}

TEST(Rig, TheMaskOfStaticReflectionsTravelsWithTheRig) {
  const auto path = Folder() / "masked.toml";
  Rig rig = TwoCameras();
  rig[1].mask = ImageMask({{10, 20, 30, 25}, {600, 0, 639, 479}});
  rig.Save(path);
  const Rig back = Rig::Load(path);
  EXPECT_TRUE(back[0].mask.empty());
  ASSERT_EQ(back[1].mask.size(), 2u);
  EXPECT_EQ(back[1].mask.rects()[1].x0, 600);
  EXPECT_EQ(back[1].mask.rects()[1].y1, 479);
  EXPECT_EQ(back[1].mask.MaskedPixels(640, 480), 21 * 6 + 40 * 480);

  Rig outside = TwoCameras();
  outside[0].mask = ImageMask({{0, 0, 640, 10}});  // one column beyond the image
  EXPECT_THROW(Rig(outside.cameras()), std::invalid_argument);
}

TEST(Rig, RejectsBadMasksNamingTheCameraAndRectangle) {
  const auto folder = Folder();
  const std::string head = std::string("format = \"irmocap.rig/1\"\n") + kCamera;
  WriteText(folder / "outside.toml", head + "mask = [[0, 0, 9, 9], [630, 470, 640, 479]]\n");
  const std::string outside = ErrorOf(folder / "outside.toml");
  EXPECT_NE(outside.find("camera 'cam0'"), std::string::npos) << outside;
  EXPECT_NE(outside.find("mask rectangle #1"), std::string::npos) << outside;
  WriteText(folder / "three.toml", head + "mask = [[0, 0, 9]]\n");
  EXPECT_NE(ErrorOf(folder / "three.toml").find("4 integer pixel coordinates"), std::string::npos);
  WriteText(folder / "negative.toml", head + "mask = [[-1, 0, 9, 9]]\n");
  EXPECT_NE(ErrorOf(folder / "negative.toml").find("mask rectangle #0"), std::string::npos);
  WriteText(folder / "flat.toml", head + "mask = 3\n");
  EXPECT_NE(ErrorOf(folder / "flat.toml").find("'mask' must be an array"), std::string::npos);
  std::string many = head + "mask = [";
  for (int i = 0; i < 5000; ++i) many += "[0, 0, 1, 1],";
  WriteText(folder / "many.toml", many + "]\n");
  EXPECT_NE(ErrorOf(folder / "many.toml").find("at most 4096"), std::string::npos);
}

TEST(Rig, ReadsTheArchitectureExample) {
  const auto path = Folder() / "example.toml";
  WriteText(path, std::string("format = \"irmocap.rig/1\"\n") + kCamera);
  const Rig rig = Rig::Load(path);
  EXPECT_EQ(rig[0].name, "cam0");
  EXPECT_EQ(rig[0].model.cx, 319.5);
}

TEST(Rig, MissingKeyNamesKeyCameraAndFile) {
  const auto path = Folder() / "missing.toml";
  std::string text = std::string("format = \"irmocap.rig/1\"\n") + kCamera;
  text.replace(text.find("fy = 800.0\n"), 11, "");
  WriteText(path, text);
  const std::string error = ErrorOf(path);
  EXPECT_NE(error.find("'fy'"), std::string::npos) << error;
  EXPECT_NE(error.find("cam0"), std::string::npos) << error;
  EXPECT_NE(error.find(path.string()), std::string::npos) << error;
}

TEST(Rig, RejectsBadFilesWithClearErrors) {
  const auto folder = Folder();
  WriteText(folder / "syntax.toml", "format = \"irmocap.rig/1\"\n[[camera]\n");
  EXPECT_NE(ErrorOf(folder / "syntax.toml").find("not valid TOML"), std::string::npos);
  WriteText(folder / "format.toml", std::string("format = \"irmocap.rig/2\"\n") + kCamera);
  EXPECT_NE(ErrorOf(folder / "format.toml").find("irmocap.rig/1"), std::string::npos);
  std::string rotation = std::string("format = \"irmocap.rig/1\"\n") + kCamera;
  rotation.replace(rotation.find("[[1.0, 0.0, 0.0]"), 16, "[[2.0, 0.0, 0.0]");
  WriteText(folder / "rotation.toml", rotation);
  EXPECT_NE(ErrorOf(folder / "rotation.toml").find("'rotation'"), std::string::npos);
  std::string type = std::string("format = \"irmocap.rig/1\"\n") + kCamera;
  type.replace(type.find("width = 640"), 11, "width = \"a\"");
  WriteText(folder / "type.toml", type);
  EXPECT_NE(ErrorOf(folder / "type.toml").find("'width' must be an integer"), std::string::npos);
  WriteText(folder / "twice.toml", std::string("format = \"irmocap.rig/1\"\n") + kCamera + kCamera);
  EXPECT_NE(ErrorOf(folder / "twice.toml").find("used twice"), std::string::npos);
  EXPECT_NE(ErrorOf(folder / "absent.toml").find("file not found"), std::string::npos);
}

}  // namespace
}  // namespace irmocap
