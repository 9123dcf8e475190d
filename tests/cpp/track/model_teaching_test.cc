#include "irmocap/track/model_teaching.h"

#include <gtest/gtest.h>

#include <fstream>
#include <numbers>

#include "irmocap/track/model_file.h"
#include "irmocap/track/model_recognizer.h"
#include "irmocap/util/check.h"
#include "../test_temp.h"

namespace irmocap {
namespace {

std::filesystem::path Temp(const std::string& name) {
  return TestTempPath(name);
}

const std::vector<Vec3d> kCapWorld = {{1000, 200, 1700}, {1060, 230, 1705}, {985, 140, 1712}, {1030, 190, 1760}};

TEST(FrameFromMarkers, OriginXTowardsTheSecondMarkerYInThePlaneOfTheThird) {
  const Rigid3 frame = FrameFromMarkers(Vec3d(10, 0, 0), Vec3d(10, 50, 0), Vec3d(0, 0, 0) + Vec3d(10, 3, 7));
  EXPECT_TRUE(IsRotation(frame.rotation));
  EXPECT_NEAR(glm::length(frame.rotation[0] - Vec3d(0, 1, 0)), 0.0, 1e-12);  // X
  EXPECT_NEAR(glm::length(frame.rotation[1] - Vec3d(0, 0, 1)), 0.0, 1e-12);  // Y: the plane point's side
  EXPECT_NEAR(glm::length(frame.translation - Vec3d(10, 0, 0)), 0.0, 1e-12);
  EXPECT_THROW(FrameFromMarkers(Vec3d(0), Vec3d(1, 0, 0), Vec3d(2, 0, 0)), std::invalid_argument);
}

TEST(TeachModel, ATaughtModelIsRecognizedAtThePoseItWasTaughtIn) {
  const Rigid3 world_from_cap = FrameFromMarkers(kCapWorld[0], kCapWorld[1], kCapWorld[2]);
  const RigidModel cap = TeachModel("cap", kCapWorld, world_from_cap, {"a", "b", "c", "d"}, {3.0});
  EXPECT_NEAR(glm::length(cap.markers_mm[0]), 0.0, 1e-9) << "the origin marker sits at the origin";
  EXPECT_NEAR(cap.markers_mm[1].y, 0.0, 1e-9);
  EXPECT_NEAR(cap.markers_mm[1].z, 0.0, 1e-9);
  ModelRecognizer recognizer({cap});
  std::vector<ModelMatch> matches;
  recognizer.Recognize(kCapWorld, &matches);
  ASSERT_TRUE(matches[0].found);
  EXPECT_NEAR(glm::length(matches[0].world_from_model.translation - world_from_cap.translation), 0.0, 1e-6);
  EXPECT_EQ(matches[0].num_matched, 4);
}

TEST(TeachModel, MarkersAreAddedOneAtATime) {
  const Rigid3 pose = FrameFromMarkers(kCapWorld[0], kCapWorld[1], kCapWorld[2]);
  RigidModel cap = TeachModel("cap", std::span(kCapWorld).first(3), pose, {"a", "b", "c"});
  // Recognize the 3-marker model, then add the fourth marker at that pose.
  ModelRecognizer three({cap});
  std::vector<ModelMatch> matches;
  three.Recognize(kCapWorld, &matches);
  ASSERT_TRUE(matches[0].found);
  AddMarker(&cap, matches[0].world_from_model, kCapWorld[3], "d");
  EXPECT_EQ(cap.markers_mm.size(), 4u);
  EXPECT_THROW(AddMarker(&cap, matches[0].world_from_model, kCapWorld[3] + Vec3d(50, 0, 0), "d"), std::invalid_argument)
      << "a duplicate name";
  EXPECT_EQ(cap.markers_mm.size(), 4u) << "a refused marker leaves the model as it was";
  EXPECT_THROW(AddMarker(&cap, matches[0].world_from_model, kCapWorld[3]), std::invalid_argument) << "no name";
  ModelRecognizer four({cap});
  four.Recognize(kCapWorld, &matches);
  EXPECT_EQ(matches[0].num_matched, 4);
}

TEST(CheckDistinct, AnAsymmetricCapIsFine) {
  const RigidModel cap = TeachModel("cap", kCapWorld, FrameFromMarkers(kCapWorld[0], kCapWorld[1], kCapWorld[2]));
  EXPECT_TRUE(CheckDistinct(cap).empty());
}

TEST(CheckDistinct, ASymmetricLayoutIsReportedWithTheMarkersAndDistancesThatCollide) {
  // Four pelvis markers: a left-right symmetric trapezoid is invariant under a half turn.
  const RigidModel pelvis{"pelvis", {{115, 0, 0}, {-115, 0, 0}, {50, 10, -160}, {-50, 10, -160}}, 5.0, -1,
                          {"LASI", "RASI", "LPSI", "RPSI"}};
  const auto problems = CheckDistinct(pelvis);
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_NE(problems[0].find("'pelvis' is symmetric"), std::string::npos) << problems[0];
  EXPECT_NE(problems[0].find("LASI->RASI"), std::string::npos) << problems[0];
  EXPECT_NE(problems[0].find("LASI-LPSI"), std::string::npos) << problems[0];
  // Moving one marker by more than the tolerance breaks it...
  RigidModel broken = pelvis;
  broken.markers_mm[3].x -= 25.0;
  EXPECT_TRUE(CheckDistinct(broken).empty()) << CheckDistinct(broken)[0];
  // ... and a 5-marker model with one marker off the symmetry is still nearly symmetric.
  RigidModel five = pelvis;
  five.markers_mm.push_back({30, 40, -60});
  five.marker_names.push_back("SACR");
  const auto nearly = CheckDistinct(five);
  ASSERT_FALSE(nearly.empty());
  EXPECT_NE(nearly[0].find("nearly symmetric"), std::string::npos) << nearly[0];
}

TEST(CheckDistinct, ModelsSharingATriangleOrOneInsideAnotherAreReported) {
  const RigidModel cap = TeachModel("cap", kCapWorld, FrameFromMarkers(kCapWorld[0], kCapWorld[1], kCapWorld[2]));
  RigidModel tool = cap;
  tool.name = "tool";
  tool.markers_mm.push_back({300, 300, 300});  // the cap plus one marker
  const RigidModel others[] = {tool};
  const auto problems = CheckDistinct(cap, others);
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_NE(problems[0].find("fits entirely inside model 'tool'"), std::string::npos) << problems[0];
  RigidModel three_shared = tool;
  three_shared.markers_mm.erase(three_shared.markers_mm.begin());  // 3 of the cap's markers + one
  const RigidModel others2[] = {three_shared};
  const auto shared = CheckDistinct(cap, others2);
  ASSERT_EQ(shared.size(), 1u);
  EXPECT_NE(shared[0].find("shares 3 markers"), std::string::npos) << shared[0];
}

TEST(ModelsFile, RoundTripKeepsEverything) {
  RigidModel chest{"chest", {{0, 0, 0}, {100, 10, 0}, {-20, 300, 40}, {170, 320, 0}}, 10.0, 2,
                   {"T10", "STRN", "C7", "LSHO"}, 60.0, {0, 0, 0, 40}, 36.0};
  RigidModel cap{"cap", {{0, 0, 0}, {70, 10, 0}, {-60, 25, 5}}, 3.0, -1};
  const auto path = Temp("models.toml");
  SaveModels(path, {chest, cap});
  const std::vector<RigidModel> loaded = LoadModels(path);
  ASSERT_EQ(loaded.size(), 2u);
  EXPECT_EQ(loaded[0].name, "chest");
  EXPECT_EQ(loaded[0].marker_names, chest.marker_names);
  EXPECT_EQ(loaded[0].position_marker, 2);
  EXPECT_EQ(loaded[0].max_tilt_deg, 60.0);
  EXPECT_EQ(loaded[0].marker_slack_mm, chest.marker_slack_mm);
  EXPECT_EQ(loaded[0].skin_drift_mm, 36.0);
  EXPECT_EQ(loaded[1].skin_drift_mm, 0.0);  // a rigid body
  for (size_t i = 0; i < 4; ++i) EXPECT_EQ(loaded[0].markers_mm[i], chest.markers_mm[i]);
  EXPECT_TRUE(loaded[1].marker_names.empty());
  EXPECT_TRUE(loaded[1].marker_slack_mm.empty());
  EXPECT_EQ(loaded[1].position_marker, -1);
  EXPECT_EQ(loaded[1].max_tilt_deg, 180.0);
  std::filesystem::remove(path);
}

std::string LoadError(const std::string& text) {
  const auto path = Temp("bad.toml");
  std::ofstream(path) << text;
  try {
    LoadModels(path);
  } catch (const FileError& e) {
    return e.what();
  }
  return "";
}

TEST(ModelsFile, BadFilesNameTheModelAndTheKey) {
  const std::string head = "format = \"irmocap.models/1\"\n";
  const std::string marker = "[[model.marker]]\nposition_mm = [0, 0, 0]\n[[model.marker]]\nposition_mm = [50, 0, 0]\n"
                             "[[model.marker]]\nposition_mm = [0, 60, 0]\n";
  EXPECT_NE(LoadError(head).find("no [[model]] tables"), std::string::npos);
  EXPECT_NE(LoadError(head + "[[model]]\nname = \"cap\"\n" + marker).find("model 'cap': missing required key 'tolerance_mm'"),
            std::string::npos)
      << LoadError(head + "[[model]]\nname = \"cap\"\n" + marker);
  const std::string two = head + "[[model]]\nname = \"cap\"\ntolerance_mm = 3\n" + marker +
                          "[[model]]\nname = \"cap\"\ntolerance_mm = 3\n" + marker;
  EXPECT_NE(LoadError(two).find("two models are called 'cap'"), std::string::npos) << LoadError(two);
  const std::string position = head + "[[model]]\nname = \"cap\"\ntolerance_mm = 3\nposition = \"nose\"\n" + marker;
  EXPECT_NE(LoadError(position).find("key 'position' = \"nose\" is neither"), std::string::npos) << LoadError(position);
  const std::string collinear = head + "[[model]]\nname = \"cap\"\ntolerance_mm = 3\n" +
                                "[[model.marker]]\nposition_mm = [0, 0, 0]\n[[model.marker]]\nposition_mm = [50, 0, 0]\n"
                                "[[model.marker]]\nposition_mm = [100, 0, 0]\n";
  const std::string drift = head + "[[model]]\nname = \"cap\"\ntolerance_mm = 3\nskin_drift_mm = -2\n" + marker;
  EXPECT_NE(LoadError(drift).find("skin_drift_mm must be 0"), std::string::npos) << LoadError(drift);
  EXPECT_NE(LoadError(collinear).find("collinear"), std::string::npos) << LoadError(collinear);
  EXPECT_NE(LoadError("format = \"irmocap.rig/1\"\n").find("irmocap.models/1"), std::string::npos);
  EXPECT_THROW(SaveModels(Temp("dup.toml"), {RigidModel{"a", {{0, 0, 0}, {50, 0, 0}, {0, 60, 0}}},
                                              RigidModel{"a", {{0, 0, 0}, {50, 0, 0}, {0, 60, 0}}}}),
               std::invalid_argument);
}

}  // namespace
}  // namespace irmocap
