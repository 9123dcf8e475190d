#include "irmocap/skeleton/marker_set.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <string>

#include "irmocap/skeleton/labelled_static.h"
#include "irmocap/skeleton/skeleton_fitter.h"
#include "irmocap/skeleton/synthetic_actor.h"
#include "irmocap/track/model_teaching.h"
#include "irmocap/util/check.h"
#include "../test_temp.h"

namespace irmocap {
namespace {

// A small valid set (the thesis' suit with short labels); tests break one thing at a time.
const char* const kGoodSet = R"(format = "irmocap.markerset/1"
name = "small"
markers = ["H1", "H2", "H3", "H4", "S", "LH", "RH", "LS", "RS", "ST", "LE", "RE", "LW", "RW", "LK", "RK",
           "LA", "RA", "LT", "RT", "LFIN"]
[models.cap]
role = "head"
markers = ["H1", "H2", "H3", "H4"]
origin = ["H1", "H2", "H3", "H4"]
left = ["H1", "H3"]
right = ["H2", "H4"]
[models.vest]
role = "body"
markers = ["S", "LH", "RH", "LS", "RS", "ST"]
origin = "S"
left = "LH"
right = "RH"
[joints]
l_shoulder = "LS"
r_shoulder = "RS"
l_hip = "LH"
r_hip = "RH"
l_elbow = "LE"
r_elbow = "RE"
l_wrist = "LW"
r_wrist = "RW"
l_knee = "LK"
r_knee = "RK"
l_ankle = "LA"
r_ankle = "RA"
l_metatarsal = "LT"
r_metatarsal = "RT"
)";

std::string Replace(std::string text, const std::string& from, const std::string& to) {
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return text.replace(at, from.size(), to);
}

// The FileError's message for `text`, or "" when it parses.
std::string ErrorOf(const std::string& text) {
  try {
    MarkerSet::Parse(text, "lab.toml");
  } catch (const FileError& e) {
    return e.what();
  }
  return "";
}

TEST(MarkerSet, ASmallSetParses) {
  const MarkerSet set = MarkerSet::Parse(kGoodSet, "lab.toml");
  EXPECT_EQ(set.name, "small");
  ASSERT_EQ(set.models.size(), 2u);
  EXPECT_EQ(set.models[0].name, "cap");  // in the file's order
  EXPECT_EQ(set.ModelWithRole(ModelRole::kBody)->name, "vest");
  EXPECT_EQ(set.JointMarkers(Joint::kLWrist), std::vector<std::string>{"LW"});
  EXPECT_EQ(set.OtherMarkers(), std::vector<std::string>{"LFIN"});
  EXPECT_EQ(set.RequiredLabels().size(), 20u);
}

TEST(MarkerSet, ABadSetIsRefusedWithTheFileAndTheLine) {
  struct Case {
    std::string from, to, expected;
  };
  const Case cases[] = {
      // An unknown label, on the line that names it.
      {"l_elbow = \"LE\"", "l_elbow = \"LEB\"", "lab.toml:22: joints.l_elbow: unknown label 'LEB'"},
      // A model with fewer than 3 markers.
      {"markers = [\"H1\", \"H2\", \"H3\", \"H4\"]", "markers = [\"H1\", \"H2\"]", "lab.toml:7: models.cap has 2 markers"},
      // A joint named twice: TOML itself refuses the second key.
      {"l_knee = \"LK\"", "l_knee = \"LK\"\nl_knee = \"RK\"", "lab.toml:27:"},
      // One marker for two joints.
      {"r_knee = \"RK\"", "r_knee = \"LK\"", "lab.toml:27: joints.r_knee: 'LK' is already the marker of l_knee"},
      // Not a limb joint.
      {"l_ankle = \"LA\"", "l_ankel = \"LA\"", "lab.toml:28: joints.l_ankel: not a limb joint"},
      // A shoulder that is not a torso marker, a limb joint on a model.
      {"l_shoulder = \"LS\"", "l_shoulder = \"LFIN\"", "lab.toml:18: joints.l_shoulder must be one marker of model 'vest'"},
      {"l_elbow = \"LE\"", "l_elbow = \"ST\"", "lab.toml:22: joints.l_elbow: 'ST' is a marker of model 'vest'"},
      // A label in two models, a frame marker outside its model, a wrong format.
      {"markers = [\"S\", \"LH\",", "markers = [\"H1\", \"LH\",", "models.vest: 'H1' is already a marker of model 'cap'"},
      {"origin = \"S\"", "origin = \"LE\"", "lab.toml:14: models.vest.origin: 'LE' is not one of the model's markers"},
      {"irmocap.markerset/1", "irmocap.markerset/2", "lab.toml:1: format is \"irmocap.markerset/2\""},
      {"role = \"body\"", "role = \"torso\"", "lab.toml:12: models.vest.role = \"torso\""},
      {"r_metatarsal = \"RT\"\n", "", "joints: r_metatarsal is missing"},
      // Hip joint centres: a known method, on the pelvis only.
      {"right = \"RH\"\n", "right = \"RH\"\nhip_centres = \"davis\"\n", "lab.toml:17: models.vest.hip_centres = \"davis\""},
      {"right = \"RH\"\n", "right = \"RH\"\nhip_centres = \"harrington\"\n",
       "lab.toml:17: models.vest.hip_centres: only the pelvis model"},
  };
  for (const Case& c : cases) {
    const std::string message = ErrorOf(Replace(kGoodSet, c.from, c.to));
    EXPECT_NE(message.find(c.expected), std::string::npos) << "expected '" << c.expected << "' in: " << message;
  }
  EXPECT_EQ(ErrorOf(kGoodSet), "");
}

TEST(MarkerSet, EveryBuiltInParsesAndPlugInGaitChoosesItsVariantByTheLabels) {
  for (const std::string& name : BuiltinMarkerSetNames()) {
    const MarkerSet set = BuiltinMarkerSet(name);
    EXPECT_EQ(set.name, name);
    EXPECT_EQ(set.source, "built-in " + name);
  }
  MarkerSet pig = BuiltinMarkerSet("plug-in-gait");
  std::vector<std::string> labels = pig.RequiredLabels();
  EXPECT_EQ(ChooseMarkerSet("plug-in-gait", labels).name, "plug-in-gait");
  // The children's set: one SACR marker instead of LPSI/RPSI.
  std::erase(labels, "LPSI");
  std::erase(labels, "RPSI");
  labels.push_back("SACR");
  EXPECT_EQ(ChooseMarkerSet("plug-in-gait", labels).name, "plug-in-gait-sacr");
  std::erase(labels, "SACR");
  try {
    ChooseMarkerSet("plug-in-gait", labels);
    FAIL() << "a pelvis without back markers fits no variant";
  } catch (const std::invalid_argument& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("plug-in-gait lacks LPSI, RPSI"), std::string::npos) << message;
    EXPECT_NE(message.find("plug-in-gait-sacr lacks SACR"), std::string::npos) << message;
  }
  EXPECT_THROW(ChooseMarkerSet("no-such-set", labels), std::invalid_argument);
}

// The thesis' suit taught from a labelled T-pose gives the actor's own distances, and the
// taught models fit its walk.
TEST(LabelledStatic, TheThesisSuitTeachesTheActorItWasBuiltAs) {
  const SyntheticActor actor(SyntheticActorOptions{.heading_deg = 35.0});
  ActorFrame frame;
  actor.Pose(ActorMotion::kTPose, 0.0, &frame);
  const TaughtActor taught = TeachFromLabelledStatic(BuiltinMarkerSet("thesis-suit"), frame.labels, frame.markers_mm);
  const MocapConfig truth = actor.Config();
  EXPECT_NEAR(taught.config.left.shoulder_elbow_mm, truth.left.shoulder_elbow_mm, 0.5);
  EXPECT_NEAR(taught.config.right.hip_knee_mm, truth.right.hip_knee_mm, 0.5);
  EXPECT_NEAR(taught.config.left.ankle_foot_mm, truth.left.ankle_foot_mm, 0.5);
  EXPECT_EQ(taught.config.body_model, "vest");
  EXPECT_EQ(taught.config.left_hip_marker, "vest/l_hip");
  ASSERT_EQ(taught.models.size(), 2u);
  // The vest's frame is H-Anim's: the left hip at +X, below the origin's Y + 0 (the sacrum is the origin).
  const RigidModel& vest = taught.models[1];
  const Vec3d l_hip = vest.markers_mm[static_cast<size_t>(vest.MarkerIndex("vest/l_hip"))];
  EXPECT_GT(l_hip.x, 100.0);
  EXPECT_NEAR(l_hip.y, -70.0, 1.0);

  SkeletonFitter fitter(taught.models, taught.config);
  int fitted = 0, right = 0, asked = 0;
  for (int i = 0; i < 100; ++i) {
    actor.Pose(ActorMotion::kWalking, i / 60.0, &frame);
    const SkeletonFit& fit = fitter.Fit(frame.markers_mm, static_cast<uint64_t>(i + 1));
    fitted += fit.status == FitStatus::kFitted;
    for (Joint joint : {Joint::kLElbow, Joint::kRWrist, Joint::kLKnee, Joint::kRAnkle, Joint::kLMetatarsal}) {
      const auto truth_joint = frame.truth.Get(joint);
      const auto got = fit.skeleton.Get(joint);
      ++asked;
      right += got && truth_joint && glm::length(*got - *truth_joint) < 1.0;
    }
  }
  EXPECT_EQ(fitted, 100);
  EXPECT_GE(right, asked * 99 / 100);
}

// A Y-up lab (MotionBuilder's TRC files): the static says where up is, and the tilt rule and
// the models' tilt limits measure against it, so the walk is fitted in the file's own axes.
TEST(LabelledStatic, AYUpLabsStaticTeachesItsUp) {
  const SyntheticActor actor(SyntheticActorOptions{.heading_deg = -20.0});
  auto y_up = [](Vec3d v) { return Vec3d(v.x, v.z, -v.y); };  // Z up -> Y up (a right-handed turn)
  ActorFrame frame;
  actor.Pose(ActorMotion::kTPose, 0.0, &frame);
  for (Vec3d& v : frame.markers_mm) v = y_up(v);
  const TaughtActor taught = TeachFromLabelledStatic(BuiltinMarkerSet("thesis-suit"), frame.labels, frame.markers_mm);
  EXPECT_EQ(taught.config.world_up, Vec3d(0.0, 1.0, 0.0));
  EXPECT_TRUE(std::any_of(taught.notes.begin(), taught.notes.end(),
                          [](const std::string& n) { return n.find("along +Y") != std::string::npos; }));
  SkeletonFitter fitter(taught.models, taught.config);
  int fitted = 0;
  for (int i = 0; i < 60; ++i) {
    actor.Pose(ActorMotion::kWalking, i / 60.0, &frame);
    for (Vec3d& v : frame.markers_mm) v = y_up(v);
    const SkeletonFit& fit = fitter.Fit(frame.markers_mm, static_cast<uint64_t>(i + 1));
    fitted += fit.status == FitStatus::kFitted && fit.skeleton.IsSet(Joint::kLAnkle);
  }
  EXPECT_EQ(fitted, 60);
  // Told Z up, the same data is a subject lying down: nothing fits.
  LabelledStaticOptions z_up;
  z_up.up = Vec3d(0.0, 0.0, 1.0);
  actor.Pose(ActorMotion::kTPose, 0.0, &frame);
  for (Vec3d& v : frame.markers_mm) v = y_up(v);
  const TaughtActor wrong = TeachFromLabelledStatic(BuiltinMarkerSet("thesis-suit"), frame.labels, frame.markers_mm, z_up);
  EXPECT_EQ(wrong.config.world_up, Vec3d(0.0, 0.0, 1.0));
  SkeletonFitter lying(wrong.models, wrong.config);
  actor.Pose(ActorMotion::kWalking, 0.5, &frame);
  for (Vec3d& v : frame.markers_mm) v = y_up(v);
  EXPECT_NE(lying.Fit(frame.markers_mm, 1).status, FitStatus::kFitted);
}

// A Plug-in-Gait subject standing, facing +Y (its left is -X), world Z up: ASIS 240 mm apart at
// 1000 mm height, PSIS 160 mm behind them and 40 mm higher; the rest somewhere plausible.
std::map<std::string, Vec3d> StandingPlugInGait() {
  std::map<std::string, Vec3d> at;
  at["LASI"] = {-120, 0, 1000};
  at["RASI"] = {120, 0, 1000};
  at["LPSI"] = {-45, -160, 1040};
  at["RPSI"] = {45, -160, 1040};
  const char* const kOthers[] = {"LFHD", "RFHD", "LBHD", "RBHD", "C7", "T10", "CLAV", "STRN", "RBAK", "LSHO", "RSHO",
                                 "LELB", "RELB", "LWRA", "LWRB", "RWRA", "RWRB", "LKNE", "RKNE", "LANK", "RANK", "LTOE", "RTOE"};
  int i = 0;
  for (const char* label : kOthers) {
    const double side = label[0] == 'L' ? -1.0 : label[0] == 'R' ? 1.0 : 0.0;
    at[label] = Vec3d(side * (150.0 + 7.0 * i), 30.0 * (i % 3), 1900.0 - 70.0 * i);
    ++i;
  }
  at["LFHD"] = {-60, 80, 1750}; at["RFHD"] = {60, 80, 1750}; at["LBHD"] = {-60, -80, 1760}; at["RBHD"] = {60, -80, 1765};
  at["LKNE"] = {-130, 10, 520}; at["RKNE"] = {130, 10, 520};
  at["LANK"] = {-130, -20, 90}; at["RANK"] = {130, -20, 90};
  at["LTOE"] = {-120, 120, 40}; at["RTOE"] = {120, 120, 40};
  return at;
}

void Flatten(const std::map<std::string, Vec3d>& at, std::vector<std::string>* labels, std::vector<Vec3d>* points) {
  for (const auto& [label, p] : at) {
    labels->push_back(label);
    points->push_back(p);
  }
}

// Harrington et al. 2007 from a pelvis with known width and depth: the centres lie where the
// regression puts them, in the pelvis model's frame, and the legs' chains start there.
TEST(LabelledStatic, HipJointCentresByHarringtonStartTheLegs) {
  MarkerSet set = BuiltinMarkerSet("plug-in-gait");
  ASSERT_EQ(set.ModelWithRole(ModelRole::kPelvis)->hip_centres, "harrington");
  std::map<std::string, Vec3d> at = StandingPlugInGait();
  std::vector<std::string> labels;
  std::vector<Vec3d> points;
  Flatten(at, &labels, &points);
  const TaughtActor taught = TeachFromLabelledStatic(set, labels, points);
  ASSERT_TRUE(taught.config.hip_centres);
  const double width = 240.0, depth = std::sqrt(160.0 * 160.0 + 40.0 * 40.0);
  // The pelvis frame: forward is +Y tilted by the PSIS' height; Harrington's axes follow it.
  const Vec3d forward = glm::normalize(Vec3d(0.0, 160.0, -40.0)), left(-1.0, 0.0, 0.0);
  const Vec3d up = glm::cross(forward, left);
  const Vec3d expected_left = Vec3d(0, 0, 1000) - (0.24 * depth + 9.9) * forward - (0.30 * width + 10.9) * up +
                              (0.33 * width + 7.3) * left;
  const RigidModel& pelvis = taught.models[2];
  ASSERT_EQ(pelvis.name, "pelvis");
  // The model's frame at the static: from its taught markers' positions back to the world's.
  const Vec3d lasi_local = pelvis.markers_mm[static_cast<size_t>(pelvis.MarkerIndex("LASI"))];
  const Vec3d rasi_local = pelvis.markers_mm[static_cast<size_t>(pelvis.MarkerIndex("RASI"))];
  // The centre sits relative to the ASIS as Harrington says (the frame's origin is the PSIS' centre).
  const Vec3d hjc_from_lasi = taught.config.left_hip_centre_mm - lasi_local;
  EXPECT_NEAR(glm::length(hjc_from_lasi), glm::length(expected_left - at["LASI"]), 1e-6);
  EXPECT_NEAR(glm::length(taught.config.right_hip_centre_mm - rasi_local), glm::length(expected_left - at["LASI"]), 1e-6);
  // The thigh is measured from the centre (this also pins the centre's side, height and depth).
  EXPECT_NEAR(taught.config.left.hip_knee_mm, glm::length(at["LKNE"] - expected_left), 1e-6);
  EXPECT_EQ(taught.config.segment_tolerance.hip_knee_mm, taught.config.segment_tolerance.knee_ankle_mm);
}

TEST(LabelledStatic, MissingOrInvalidMarkersAreNamed) {
  const SyntheticActor actor;
  ActorFrame frame;
  actor.Pose(ActorMotion::kTPose, 0.0, &frame);
  const MarkerSet set = BuiltinMarkerSet("thesis-suit");
  std::vector<std::string> labels = frame.labels;
  std::vector<Vec3d> points = frame.markers_mm;
  const size_t knee = static_cast<size_t>(std::find(labels.begin(), labels.end(), "l_knee") - labels.begin());
  points[knee] = Vec3d(std::nan(""), 0.0, 0.0);
  try {
    TeachFromLabelledStatic(set, labels, points);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("no valid position for l_knee"), std::string::npos) << e.what();
  }
  labels[knee] = "something";
  try {
    TeachFromLabelledStatic(set, labels, points);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("lacks thesis-suit markers l_knee"), std::string::npos) << e.what();
  }
}

// The set's extras on the trunk ride on the nearest torso model as loose markers (the limb search
// then never takes T12 for an elbow); extras on the limbs (finger, thigh) stay extras.
TEST(LabelledStatic, TrunkExtrasRideOnTheTorsoAndLimbExtrasStayExtras) {
  std::map<std::string, Vec3d> at = StandingPlugInGait();
  at["T12"] = at["T10"] + Vec3d(0, 0, -70);
  at["LFIN"] = at["LWRA"] + Vec3d(0, 0, -80);
  at["LTHI"] = {-140, 10, 640};
  at["SACR"] = 0.5 * (at["LPSI"] + at["RPSI"]);  // the paediatric set: one sacrum marker, T12 known
  at.erase("LPSI");
  at.erase("RPSI");
  std::vector<std::string> labels;
  std::vector<Vec3d> points;
  Flatten(at, &labels, &points);
  const TaughtActor taught = TeachFromLabelledStatic(BuiltinMarkerSet("plug-in-gait-sacr"), labels, points);
  const RigidModel& chest = taught.models[1];
  ASSERT_EQ(chest.name, "chest");
  const int t12 = chest.MarkerIndex("T12");
  ASSERT_GE(t12, 0);
  EXPECT_FALSE(chest.IsRigid(static_cast<size_t>(t12)));
  EXPECT_GT(chest.marker_slack_mm[static_cast<size_t>(t12)], 0.0);
  EXPECT_LE(chest.marker_slack_mm[static_cast<size_t>(t12)], 60.0);
  for (const RigidModel& model : taught.models) {
    EXPECT_LT(model.MarkerIndex("LFIN"), 0) << model.name;
    EXPECT_LT(model.MarkerIndex("LTHI"), 0) << model.name;
  }
  bool noted = false;
  for (const std::string& note : taught.notes) noted |= note.find("T12 on chest") != std::string::npos;
  EXPECT_TRUE(noted);
}


// --- Joints as points of limb clusters (a "segment" model of >= 3 markers on a thigh or shank) ---

// The thesis' suit with a cluster of three markers on each thigh and shank; the knees and ankles
// are points of the clusters, their markers calibration markers.
std::string ClusterSuitText() {
  std::string text(BuiltinMarkerSetText("thesis-suit"));
  text = Replace(text, "  \"l_metatarsal\", \"r_metatarsal\",\n",
                 "  \"l_metatarsal\", \"r_metatarsal\",\n"
                 "  \"lt1\", \"lt2\", \"lt3\", \"rt1\", \"rt2\", \"rt3\", \"ls1\", \"ls2\", \"ls3\", \"rs1\", \"rs2\", \"rs3\",\n");
  text = Replace(text, "[joints]\n",
                 "[models.l_thigh]\nrole = \"segment\"\nmarkers = [\"lt1\", \"lt2\", \"lt3\"]\n"
                 "[models.r_thigh]\nrole = \"segment\"\nmarkers = [\"rt1\", \"rt2\", \"rt3\"]\n"
                 "[models.l_shank]\nrole = \"segment\"\nmarkers = [\"ls1\", \"ls2\", \"ls3\"]\n"
                 "[models.r_shank]\nrole = \"segment\"\nmarkers = [\"rs1\", \"rs2\", \"rs3\"]\n"
                 "[joints]\n");
  text = Replace(text, "l_knee = \"l_knee\"", "l_knee = { cluster = \"l_thigh\", at = \"l_knee\" }");
  text = Replace(text, "r_knee = \"r_knee\"", "r_knee = { cluster = \"r_thigh\", at = \"r_knee\" }");
  text = Replace(text, "l_ankle = \"l_ankle\"", "l_ankle = { cluster = \"l_shank\", at = \"l_ankle\" }");
  text = Replace(text, "r_ankle = \"r_ankle\"", "r_ankle = { cluster = \"r_shank\", at = \"r_ankle\" }");
  return text;
}

// The synthetic actor's frame with the clusters' markers added (rigid on the thigh, hip -> knee,
// and the shank, knee -> ankle; each cluster its own shape, as a lab's hand-placed plates are) and,
// unless `with_calibration_markers`, without its knee and ankle markers.
void AddClusters(ActorFrame* frame, bool with_calibration_markers) {
  const Vec3d left = frame->world_from_vest.rotation[0];  // H-Anim X: the actor's left
  const char* const kSide[2] = {"l", "r"};
  const Joint kKnee[2] = {Joint::kLKnee, Joint::kRKnee}, kAnkle[2] = {Joint::kLAnkle, Joint::kRAnkle};
  const Joint kHip[2] = {Joint::kLHip, Joint::kRHip};
  // Per cluster: three markers in the segment's frame (X from its lower joint towards its upper
  // one, Y outwards, Z = X x Y), mm.
  const Vec3d kShape[4][3] = {{{150, 70, 10}, {240, 60, 70}, {200, 75, -60}},
                              {{140, -72, 15}, {255, -58, 60}, {190, -80, -75}},
                              {{120, 65, 40}, {210, 60, -20}, {160, 72, -90}},
                              {{110, -60, 35}, {230, -66, -30}, {175, -75, -70}}};
  for (size_t side = 0; side < 2; ++side) {
    const Vec3d hip = *frame->truth.Get(kHip[side]), knee = *frame->truth.Get(kKnee[side]);
    const Vec3d ankle = *frame->truth.Get(kAnkle[side]);
    const Vec3d outwards = side == 0 ? left : -left;
    const Rigid3 thigh = FrameFromMarkers(knee, hip, knee + outwards);
    const Rigid3 shank = FrameFromMarkers(ankle, knee, ankle + outwards);
    for (size_t k = 0; k < 3; ++k) {
      frame->labels.push_back(StrCat(kSide[side], "t", k + 1));
      frame->markers_mm.push_back(thigh * kShape[side][k]);
      frame->labels.push_back(StrCat(kSide[side], "s", k + 1));
      frame->markers_mm.push_back(shank * kShape[2 + side][k]);
    }
  }
  if (with_calibration_markers) return;
  for (size_t i = frame->labels.size(); i-- > 0;) {
    if (frame->labels[i].ends_with("_knee") || frame->labels[i].ends_with("_ankle")) {
      frame->labels.erase(frame->labels.begin() + static_cast<std::ptrdiff_t>(i));
      frame->markers_mm.erase(frame->markers_mm.begin() + static_cast<std::ptrdiff_t>(i));
    }
  }
}

TEST(MarkerSet, AJointAsAPointOfALimbClusterParses) {
  const MarkerSet set = MarkerSet::Parse(ClusterSuitText(), "lab.toml");
  EXPECT_EQ(set.JointCluster(Joint::kLKnee), "l_thigh");
  EXPECT_EQ(set.JointCluster(Joint::kRAnkle), "r_shank");
  EXPECT_EQ(set.JointCluster(Joint::kLElbow), "");
  EXPECT_EQ(set.JointMarkers(Joint::kLKnee), std::vector<std::string>{"l_knee"});
  ASSERT_EQ(set.models.size(), 6u);
  EXPECT_EQ(set.models[2].role, ModelRole::kSegment);
  // The calibration markers are the static's to show.
  const std::vector<std::string> required = set.RequiredLabels();
  EXPECT_NE(std::find(required.begin(), required.end(), "l_ankle"), required.end());
  EXPECT_NE(std::find(required.begin(), required.end(), "rs3"), required.end());
}

TEST(MarkerSet, ABadLimbClusterIsRefusedWithTheFileAndTheLine) {
  struct Case {
    std::string from, to, expected;
  };
  const Case cases[] = {
      // A cluster of two markers.
      {"markers = [\"lt1\", \"lt2\", \"lt3\"]", "markers = [\"lt1\", \"lt2\"]",
       "lab.toml:32: models.l_thigh has 2 markers; a rigid model needs at least 3"},
      // A joint naming an unknown cluster, and one naming a torso model.
      {"cluster = \"l_thigh\"", "cluster = \"l_thihg\"",
       "lab.toml:51: joints.l_knee.cluster = \"l_thihg\": no model of that name; the set's limb clusters (role = "
       "\"segment\") are 'l_thigh', 'r_thigh', 'l_shank', 'r_shank'"},
      {"cluster = \"l_thigh\"", "cluster = \"vest\"", "lab.toml:51: joints.l_knee.cluster = \"vest\": model 'vest' has role = \"body\""},
      // A cluster no joint uses.
      {"l_knee = { cluster = \"l_thigh\", at = \"l_knee\" }", "l_knee = \"l_knee\"",
       "lab.toml:30: models.l_thigh is a limb cluster (role = \"segment\") but no joint is a point of it"},
      // A cluster with a frame of its own, a hip as a cluster's point, an unknown calibration marker.
      {"markers = [\"rt1\", \"rt2\", \"rt3\"]", "markers = [\"rt1\", \"rt2\", \"rt3\"]\norigin = \"rt1\"",
       "lab.toml:36: models.r_thigh.origin: a limb cluster (role = \"segment\") takes its frame from its markers"},
      {"l_hip = \"vest/l_hip\"", "l_hip = { cluster = \"l_thigh\", at = \"vest/l_hip\" }",
       "lab.toml:45: joints.l_hip: shoulders and hips are markers of the torso models"},
      {"at = \"l_ankle\"", "at = \"l_ankel\"", "lab.toml:53: joints.l_ankle.at: unknown label 'l_ankel'"},
      {"at = \"l_ankle\"", "at = [\"l_ankle\", \"r_ankle\", \"l_knee\"]",
       "lab.toml:53: joints.l_ankle: one marker, or the two whose centre is the joint"},
  };
  for (const Case& c : cases) {
    const std::string message = ErrorOf(Replace(ClusterSuitText(), c.from, c.to));
    EXPECT_NE(message.find(c.expected), std::string::npos) << "expected '" << c.expected << "' in: " << message;
  }
  EXPECT_EQ(ErrorOf(ClusterSuitText()), "");
}

// Taught from a static that shows the knee and ankle markers, the clusters carry the knees and
// ankles through a walk that has none: the .mocap's [[limb_model]] tables, the clusters' models.
TEST(LabelledStatic, LimbClustersCarryTheKneesAndAnklesTheMotionLacks) {
  const SyntheticActor actor(SyntheticActorOptions{.heading_deg = 25.0});
  const MarkerSet set = MarkerSet::Parse(ClusterSuitText(), "lab.toml");
  ActorFrame frame;
  actor.Pose(ActorMotion::kTPose, 0.0, &frame);
  AddClusters(&frame, true);
  const TaughtActor taught = TeachFromLabelledStatic(set, frame.labels, frame.markers_mm);
  ASSERT_EQ(taught.models.size(), 6u);
  ASSERT_EQ(taught.config.limb_models.size(), 4u);
  EXPECT_EQ(taught.config.limb_models[0].joint, "l_knee");
  EXPECT_EQ(taught.config.limb_models[0].model, "l_thigh");
  // The thigh and shank lengths run from the clusters' points (the actor's own lengths).
  EXPECT_NEAR(taught.config.left.knee_ankle_mm, actor.Config().left.knee_ankle_mm, 0.5);
  EXPECT_NEAR(taught.config.right.ankle_foot_mm, actor.Config().right.ankle_foot_mm, 0.5);
  // The .mocap keeps them.
  const MocapConfig again = [&] {
    const std::filesystem::path path = TestTempPath("cluster_test.mocap");
    taught.config.Save(path);
    MocapConfig loaded = MocapConfig::Load(path);
    std::filesystem::remove(path);
    return loaded;
  }();
  ASSERT_EQ(again.limb_models.size(), 4u);
  EXPECT_LT(glm::length(again.limb_models[3].joint_in_model_mm - taught.config.limb_models[3].joint_in_model_mm), 1e-3);  // written to 1 um

  SkeletonFitter fitter(taught.models, again);
  int right = 0, asked = 0, toes_right = 0, toes_asked = 0;
  for (int i = 0; i < 100; ++i) {
    actor.Pose(ActorMotion::kWalking, i / 60.0, &frame);
    AddClusters(&frame, false);
    // The toe markers hidden for 30 frames (longer than any prediction): the knees and ankles the
    // clusters give do not hang on them.
    const bool toes_hidden = i >= 40 && i < 70;
    if (toes_hidden) {
      for (size_t k = frame.labels.size(); k-- > 0;) {
        if (!frame.labels[k].ends_with("_metatarsal")) continue;
        frame.labels.erase(frame.labels.begin() + static_cast<std::ptrdiff_t>(k));
        frame.markers_mm.erase(frame.markers_mm.begin() + static_cast<std::ptrdiff_t>(k));
      }
    }
    const SkeletonFit& fit = fitter.Fit(frame.markers_mm, static_cast<uint64_t>(i + 1));
    for (Joint joint : {Joint::kLKnee, Joint::kRKnee, Joint::kLAnkle, Joint::kRAnkle}) {
      const auto got = fit.skeleton.Get(joint);
      ++asked;
      right += got && glm::length(*got - *frame.truth.Get(joint)) < 1.0;
    }
    for (Joint joint : {Joint::kLMetatarsal, Joint::kRMetatarsal}) {
      if (toes_hidden) continue;
      const auto got = fit.skeleton.Get(joint);
      ++toes_asked;
      toes_right += got && glm::length(*got - *frame.truth.Get(joint)) < 1.0;
    }
  }
  EXPECT_GE(right, asked * 99 / 100);
  EXPECT_GE(toes_right, toes_asked * 99 / 100);
  // The thesis' suit on the same walk finds no knee: it has no marker.
  actor.Pose(ActorMotion::kTPose, 0.0, &frame);
  const TaughtActor suit = TeachFromLabelledStatic(BuiltinMarkerSet("thesis-suit"), frame.labels, frame.markers_mm);
  SkeletonFitter without(suit.models, suit.config);
  actor.Pose(ActorMotion::kWalking, 0.2, &frame);
  AddClusters(&frame, false);
  EXPECT_FALSE(without.Fit(frame.markers_mm, 1).skeleton.IsSet(Joint::kLKnee));
}

}  // namespace
}  // namespace irmocap
