#include "irmocap/track/model_recognizer.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

namespace irmocap {
namespace {

// The thesis' suit: a 4-marker cap and a 7-marker vest (asymmetric on purpose, model frame mm).
RigidModel Cap() {
  return {"cap", {{0, 0, 0}, {70, 10, 0}, {-60, 25, 5}, {15, 90, 30}}, 3.0, -1};
}
RigidModel Vest() {
  return {"vest", {{0, 0, 0}, {-130, 40, 5}, {120, 55, 10}, {-160, 390, 20}, {150, 380, 15}, {10, 300, 60}, {-20, 170, 70}},
          3.0, 0};
}

struct Scene {
  std::vector<Vec3d> points;
  std::vector<int> cap_index, vest_index;  // point index of each model marker (-1 hidden)
  Rigid3 world_from_cap, world_from_vest;
};

Scene MakeScene(uint64_t seed, int distractors, double noise_mm, const std::vector<int>& hidden_vest = {}) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::normal_distribution<double> noise(0.0, noise_mm);
  Scene s;
  s.world_from_vest = {Rigid3::RotationFromAxisAngle(Vec3d(u(rng), u(rng), u(rng))), Vec3d(300 * u(rng), 300 * u(rng), 1100)};
  s.world_from_cap = {Rigid3::RotationFromAxisAngle(Vec3d(u(rng), u(rng), u(rng))), Vec3d(300 * u(rng), 300 * u(rng), 1700)};
  std::vector<std::pair<Vec3d, int>> tagged;  // (point, owner: 0..6 vest, 100.. cap, -1 other)
  const RigidModel vest = Vest(), cap = Cap();
  for (size_t m = 0; m < vest.markers_mm.size(); ++m) {
    if (std::find(hidden_vest.begin(), hidden_vest.end(), static_cast<int>(m)) != hidden_vest.end()) continue;
    tagged.push_back({s.world_from_vest * vest.markers_mm[m] + Vec3d(noise(rng), noise(rng), noise(rng)), static_cast<int>(m)});
  }
  for (size_t m = 0; m < cap.markers_mm.size(); ++m)
    tagged.push_back({s.world_from_cap * cap.markers_mm[m] + Vec3d(noise(rng), noise(rng), noise(rng)), 100 + static_cast<int>(m)});
  for (int d = 0; d < distractors; ++d) tagged.push_back({Vec3d(800 * u(rng), 800 * u(rng), 1000 + 800 * u(rng)), -1});
  std::shuffle(tagged.begin(), tagged.end(), rng);
  s.vest_index.assign(vest.markers_mm.size(), -1);
  s.cap_index.assign(cap.markers_mm.size(), -1);
  for (size_t i = 0; i < tagged.size(); ++i) {
    s.points.push_back(tagged[i].first);
    const int owner = tagged[i].second;
    if (owner >= 100) s.cap_index[static_cast<size_t>(owner - 100)] = static_cast<int>(i);
    else if (owner >= 0) s.vest_index[static_cast<size_t>(owner)] = static_cast<int>(i);
  }
  return s;
}

TEST(ModelRecognizer, FindsCapAndVestAmongGhostsAndFreeMarkers) {
  ModelRecognizer recognizer({Cap(), Vest()});
  for (uint64_t seed = 0; seed < 20; ++seed) {
    const Scene s = MakeScene(seed, 30, 0.3);
    std::vector<ModelMatch> matches;
    recognizer.Recognize(s.points, &matches);
    ASSERT_EQ(matches.size(), 2u);
    ASSERT_TRUE(matches[0].found && matches[1].found) << "seed " << seed;
    EXPECT_EQ(matches[0].point_of_marker, std::vector<int32_t>(s.cap_index.begin(), s.cap_index.end())) << seed;
    EXPECT_EQ(matches[1].point_of_marker, std::vector<int32_t>(s.vest_index.begin(), s.vest_index.end())) << seed;
    EXPECT_LT(glm::length(matches[1].position_mm - s.world_from_vest.translation), 1.0) << "position marker 0";
    EXPECT_LT(matches[1].rms_mm, 1.0);
    EXPECT_EQ(matches[1].num_matched, 7);
  }
}

TEST(ModelRecognizer, FindsAModelFromThreeOfItsMarkersAndPredictsTheHiddenOnes) {
  ModelRecognizer recognizer({Vest()});
  const Scene s = MakeScene(3, 20, 0.2, /*hidden_vest=*/{1, 3, 5, 6});
  std::vector<ModelMatch> matches;
  recognizer.Recognize(s.points, &matches);
  ASSERT_TRUE(matches[0].found);
  EXPECT_EQ(matches[0].num_matched, 3);
  const RigidModel vest = Vest();
  for (int hidden : {1, 3, 5, 6}) {
    EXPECT_EQ(matches[0].point_of_marker[static_cast<size_t>(hidden)], -1);
    const Vec3d truth = s.world_from_vest * vest.markers_mm[static_cast<size_t>(hidden)];
    EXPECT_LT(glm::length(matches[0].marker_in_world[static_cast<size_t>(hidden)] - truth), 3.0);
  }
}

TEST(ModelRecognizer, AbsentModelIsNotFoundAndAPointServesOneModel) {
  ModelRecognizer recognizer({Cap(), Vest()});
  Scene s = MakeScene(5, 25, 0.3);
  // Remove the cap markers: only the vest and distractors remain.
  std::vector<Vec3d> without_cap;
  for (size_t i = 0; i < s.points.size(); ++i)
    if (std::find(s.cap_index.begin(), s.cap_index.end(), static_cast<int>(i)) == s.cap_index.end())
      without_cap.push_back(s.points[i]);
  std::vector<ModelMatch> matches;
  recognizer.Recognize(without_cap, &matches);
  EXPECT_FALSE(matches[0].found);
  EXPECT_TRUE(matches[1].found);
  EXPECT_THROW(ModelRecognizer({RigidModel{"line", {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}}, 0.1, -1}}), std::invalid_argument);
  EXPECT_THROW(ModelRecognizer({RigidModel{"two", {{0, 0, 0}, {1, 0, 0}}, 1.0, -1}}), std::invalid_argument);
}

}  // namespace
}  // namespace irmocap
