#include "irmocap/skeleton/mocap_config.h"

#include <gtest/gtest.h>

#include <limits>
#include <unistd.h>

#include <fstream>

#include "irmocap/skeleton/mocap_parameters.h"
#include "irmocap/util/check.h"
#include "../test_temp.h"

namespace irmocap {
namespace {

std::filesystem::path Temp(const std::string& name) {
  return TestTempPath(name);
}

std::string LoadError(const std::string& text) {
  const auto path = Temp("bad.mocap");
  std::ofstream(path) << text;
  try {
    MocapConfig::Load(path);
  } catch (const FileError& e) {
    return e.what();
  }
  return "";
}

TEST(MocapConfig, DefaultsAreValidAndRoundTripExactly) {
  MocapConfig config;
  EXPECT_FALSE(config.Validate().has_value());
  config.actor = "anna";
  config.left.elbow_wrist_mm = 243.25;
  config.right.hip_knee_mm = 431.5;
  config.head_rotation_deg = Vec3d(5, -10, 2.5);
  config.history_depth = 0;
  config.ik_enabled = false;
  config.max_step.wrist_mm = 175.0;
  config.spine_curve_mm = -12.0;
  const auto path = Temp("anna.mocap");
  config.Save(path);
  const MocapConfig back = MocapConfig::Load(path);
  EXPECT_EQ(back.ToToml(), config.ToToml());
  EXPECT_EQ(back.actor, "anna");
  EXPECT_EQ(back.left.elbow_wrist_mm, 243.25);
  EXPECT_EQ(back.right.hip_knee_mm, 431.5);
  EXPECT_EQ(back.head_rotation_deg, Vec3d(5, -10, 2.5));
  EXPECT_EQ(back.history_depth, 0);
  EXPECT_FALSE(back.ik_enabled);
  EXPECT_EQ(back.max_step.wrist_mm, 175.0);
}

TEST(MocapConfig, AFileMaySetAnySubsetTheRestAreDefaults) {
  const auto path = Temp("partial.mocap");
  std::ofstream(path) << "format = \"irmocap.mocap/1\"\n[tolerance_mm]\narm = 30\n";
  const MocapConfig config = MocapConfig::Load(path);
  EXPECT_EQ(config.arm_accuracy_mm, 30.0);
  EXPECT_EQ(config.leg_accuracy_mm, MocapConfig{}.leg_accuracy_mm);
  EXPECT_EQ(config.left.shoulder_elbow_mm, MocapConfig{}.left.shoulder_elbow_mm);
}

TEST(MocapConfig, LimbModelsRoundTripAndAreValidated) {
  MocapConfig config;
  config.limb_models.push_back(LimbModel{"l_wrist", "l_hand", Vec3d(1.5, -20, 33)});
  // A cluster's place of the joint above (taught from a labelled static) round-trips; unset stays unset.
  config.limb_models.push_back(LimbModel{"r_ankle", "r_shank", Vec3d(0, -310, 5), Vec3d(-2, 95, 0.25)});
  const auto path = Temp("limbs.mocap");
  config.Save(path);
  const MocapConfig loaded = MocapConfig::Load(path);
  ASSERT_EQ(loaded.limb_models.size(), 2u);
  EXPECT_EQ(loaded.limb_models[0].joint, "l_wrist");
  EXPECT_EQ(loaded.limb_models[0].model, "l_hand");
  EXPECT_EQ(loaded.limb_models[0].joint_in_model_mm, Vec3d(1.5, -20, 33));
  EXPECT_FALSE(loaded.limb_models[0].parent_in_model_mm.has_value());
  ASSERT_TRUE(loaded.limb_models[1].parent_in_model_mm.has_value());
  EXPECT_EQ(*loaded.limb_models[1].parent_in_model_mm, Vec3d(-2, 95, 0.25));
  {
    MocapConfig infinite = config;
    infinite.limb_models[1].parent_in_model_mm = Vec3d(0, std::numeric_limits<double>::infinity(), 0);
    EXPECT_NE(infinite.Validate()->find("parent_in_model_mm must be finite"), std::string::npos);
  }
  config.limb_models.pop_back();
  EXPECT_NE(config.Listing().find("limb_model.l_wrist"), std::string::npos);
  MocapConfig bad = config;
  bad.limb_models[0].joint = "vc7";
  EXPECT_NE(bad.Validate()->find("not a limb joint"), std::string::npos);
  bad = config;
  bad.limb_models.push_back(config.limb_models[0]);
  EXPECT_NE(bad.Validate()->find("two models give joint 'l_wrist'"), std::string::npos);
}

TEST(MocapConfig, SegmentTolerancesOverrideTheArmAndLegAccuracy) {
  const auto path = Temp("segments.mocap");
  std::ofstream(path) << "format = \"irmocap.mocap/1\"\n[tolerance_mm]\narm = 40\nleg = 45\n"
                      << "[tolerance_mm.segments]\nknee_ankle = 25\nelbow_wrist = 30\n";
  const MocapConfig config = MocapConfig::Load(path);
  EXPECT_EQ(config.ArmTolerances(), (std::array<double, 2>{40.0, 30.0}));
  EXPECT_EQ(config.LegTolerances(), (std::array<double, 3>{45.0, 25.0, 45.0}));
  // Round trip through the file keeps them.
  config.Save(path);
  EXPECT_EQ(MocapConfig::Load(path).LegTolerances(), config.LegTolerances());
}

TEST(MocapConfig, BadValuesNameTheKey) {
  const std::string header = "format = \"irmocap.mocap/1\"\n";
  std::string e = LoadError(header + "[distances_mm.left]\nelbow_wrist = -5\n");
  EXPECT_NE(e.find("distances_mm.left.elbow_wrist = -5"), std::string::npos) << e;
  EXPECT_NE(e.find("must be positive"), std::string::npos) << e;
  e = LoadError(header + "[tolerance_mm]\nleg = 200\n[distances_mm.right]\nankle_foot = 150\n");
  EXPECT_NE(e.find("ankle_foot tolerance (200 mm, tolerance_mm.leg or .segments) is not smaller than the left "
                   "ankle_foot distance (150 mm)"),
            std::string::npos)
      << e;
  e = LoadError(header + "[tolerance_mm.segments]\nelbow_wrist = 260\n");
  EXPECT_NE(e.find("elbow_wrist tolerance (260 mm"), std::string::npos) << e;
  e = LoadError(header + "[tolerance_mm.segments]\nknee_ankle = -1\n");
  EXPECT_NE(e.find("tolerance_mm.segments.knee_ankle: must not be negative"), std::string::npos) << e;
  e = LoadError(header + "[spine]\nvt10_fraction = 0.8\n");
  EXPECT_NE(e.find("vt10_fraction < vl15_fraction"), std::string::npos) << e;
  e = LoadError(header + "[ik]\nenabled = 3\n");
  EXPECT_NE(e.find("[ik]: key 'enabled' must be true or false"), std::string::npos) << e;
  e = LoadError("format = \"irmocap.rig/1\"\n");
  EXPECT_NE(e.find("irmocap.mocap/1"), std::string::npos) << e;
  MocapConfig bad;
  bad.arm_accuracy_mm = 500;
  EXPECT_THROW(bad.Save(Temp("never.mocap")), std::invalid_argument);
  EXPECT_FALSE(std::filesystem::exists(Temp("never.mocap")));
}

TEST(MocapConfig, UnknownKeysWarnWithTheirName) {
  const auto path = Temp("typo.mocap");
  std::ofstream(path) << "format = \"irmocap.mocap/1\"\n[tolerance_mm]\narn = 30\n";
  ::testing::internal::CaptureStderr();
  const MocapConfig config = MocapConfig::Load(path);
  const std::string warnings = ::testing::internal::GetCapturedStderr();
  EXPECT_NE(warnings.find("[tolerance_mm]: unknown key 'arn'"), std::string::npos) << warnings;
  EXPECT_EQ(config.arm_accuracy_mm, MocapConfig{}.arm_accuracy_mm);
}

TEST(MocapConfig, ListingShowsEveryParameter) {
  const std::string listing = MocapConfig{}.Listing();
  for (const char* key : {"head.offset_mm", "head.rotation_deg", "spine.root_offset_mm", "distances_mm.left.shoulder_elbow",
                          "distances_mm.right.ankle_foot", "tolerance_mm.arm", "tolerance_mm.leg", "filter.vest_radius_mm",
                          "history.depth", "history.factor", "history.max_step_mm.foot", "ik.enabled", "body.tilt_max_deg"}) {
    EXPECT_NE(listing.find(key), std::string::npos) << key;
  }
}

// The parameter list drives the reader, the writer, the listing and the range checks: every
// entry round-trips with a changed value, shows in the listing, and is refused out of range
// with its name.
TEST(MocapParameters, EveryParameterRoundTripsIsListedAndRangeChecked) {
  ASSERT_GE(MocapParameters().size(), 50u);
  for (const MocapParameter& p : MocapParameters()) {
    SCOPED_TRACE(p.name);
    EXPECT_EQ(FindMocapParameter(p.name), &p);
    EXPECT_EQ(FindMocapParameter(p.attribute), &p);
    EXPECT_NE(MocapConfig{}.Listing().find(p.section().empty() ? "actor '" : p.name), std::string::npos);
    MocapConfig changed;
    const MocapParameterRef ref = p.field(changed);
    if (auto* d = std::get_if<double*>(&ref)) {
      **d = std::min(**d * 1.01 + 0.001, p.max);
    } else if (auto* i = std::get_if<int*>(&ref)) {
      **i += 1;
    } else if (auto* b = std::get_if<bool*>(&ref)) {
      **b = !**b;
    } else if (auto* v = std::get_if<Vec3d*>(&ref)) {
      **v += Vec3d(0.0, 0.5, 0.0);
    } else if (p.name != std::string("models.head") && p.name != std::string("models.body")) {
      **std::get_if<std::string*>(&ref) = std::string(p.key()) + "_x";
    }
    if (changed.chest_model.empty() != changed.pelvis_model.empty()) continue;  // one torso role alone is invalid
    ASSERT_EQ(changed.Validate(), std::nullopt);
    const auto path = Temp("every.mocap");
    changed.Save(path);
    const MocapConfig back = MocapConfig::Load(path);
    EXPECT_EQ(p.ValueText(back), p.ValueText(changed));
    EXPECT_EQ(back.ToToml(), changed.ToToml());
    // Out of range (numbers and integers): refused, naming the parameter.
    if (std::holds_alternative<double*>(ref) || std::holds_alternative<int*>(ref)) {
      MocapConfig bad;
      const MocapParameterRef r = p.field(bad);
      if (auto* d = std::get_if<double*>(&r)) **d = p.max + 1.0;
      if (auto* i = std::get_if<int*>(&r)) **i = static_cast<int>(p.max) + 1;
      ASSERT_TRUE(bad.Validate().has_value());
      EXPECT_EQ(bad.Validate()->rfind(p.name, 0), 0u) << *bad.Validate();
    }
  }
}

}  // namespace
}  // namespace irmocap
