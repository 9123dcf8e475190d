// irmocap_bench_track: ModelRecognizer::Recognize per frame, the thesis' cap (4 markers) and
// vest (7 markers) among 40 markers (the 11 model markers + 29 free limb/suit markers) and 10
// ghost points, 0.3 mm noise, random poses per frame. Target (issue 3): <= 20 us per frame.
// Also reports how often both models were found with the right markers.
#include <algorithm>
#include <cstdio>
#include <random>
#include <vector>

#include "bench_common.h"
#include "irmocap/track/model_recognizer.h"

int main(int argc, char** argv) {
  using namespace irmocap;
  using namespace irmocap::bench;
  const bool quick = HasFlag(argc, argv, "--quick");
  const RigidModel cap{"cap", {{0, 0, 0}, {70, 10, 0}, {-60, 25, 5}, {15, 90, 30}}, 3.0, -1};
  const RigidModel vest{"vest",
                        {{0, 0, 0}, {-130, 40, 5}, {120, 55, 10}, {-160, 390, 20}, {150, 380, 15}, {10, 300, 60}, {-20, 170, 70}},
                        3.0, 0};
  ModelRecognizer recognizer({cap, vest});
  constexpr int kFrames = 64, kFree = 29, kGhosts = 10;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::normal_distribution<double> noise(0.0, 0.3);
  std::vector<std::vector<Vec3d>> frames;
  std::vector<std::vector<int32_t>> truth_cap, truth_vest;
  for (int f = 0; f < kFrames; ++f) {
    const Rigid3 world_from_vest{Rigid3::RotationFromAxisAngle(Vec3d(0.3 * u(rng), 0.3 * u(rng), 3.0 * u(rng))),
                                 Vec3d(500 * u(rng), 500 * u(rng), 1100)};
    const Rigid3 world_from_cap{world_from_vest.rotation, world_from_vest * Vec3d(0, 600, 80)};
    std::vector<std::pair<Vec3d, int>> tagged;
    for (size_t m = 0; m < vest.markers_mm.size(); ++m)
      tagged.push_back({world_from_vest * vest.markers_mm[m] + Vec3d(noise(rng), noise(rng), noise(rng)), static_cast<int>(m)});
    for (size_t m = 0; m < cap.markers_mm.size(); ++m)
      tagged.push_back({world_from_cap * cap.markers_mm[m] + Vec3d(noise(rng), noise(rng), noise(rng)), 100 + static_cast<int>(m)});
    for (int k = 0; k < kFree + kGhosts; ++k)  // limb markers around the body, ghosts anywhere
      tagged.push_back({world_from_vest.translation + Vec3d(700 * u(rng), 700 * u(rng), 900 * u(rng)), -1});
    std::shuffle(tagged.begin(), tagged.end(), rng);
    std::vector<Vec3d> points;
    std::vector<int32_t> tc(cap.markers_mm.size(), -1), tv(vest.markers_mm.size(), -1);
    for (size_t i = 0; i < tagged.size(); ++i) {
      points.push_back(tagged[i].first);
      if (tagged[i].second >= 100) tc[static_cast<size_t>(tagged[i].second - 100)] = static_cast<int32_t>(i);
      else if (tagged[i].second >= 0) tv[static_cast<size_t>(tagged[i].second)] = static_cast<int32_t>(i);
    }
    frames.push_back(points);
    truth_cap.push_back(tc);
    truth_vest.push_back(tv);
  }
  std::vector<ModelMatch> matches;
  int correct = 0;
  for (int f = 0; f < kFrames; ++f) {
    recognizer.Recognize(frames[static_cast<size_t>(f)], &matches);
    correct += matches[0].found && matches[1].found && matches[0].point_of_marker == truth_cap[static_cast<size_t>(f)] &&
               matches[1].point_of_marker == truth_vest[static_cast<size_t>(f)];
  }
  size_t next = 0;
  const auto samples = TimeCalls(
      [&] {
        recognizer.Recognize(frames[next++ % frames.size()], &matches);
        DoNotOptimize(matches[0].rms_mm);
      },
      100, 500, quick ? 0.2 : 1.5);
  const Summary s = Summarize(samples);
  std::printf("Model recognition: cap (4 markers) + vest (7) among %d markers + %d ghosts (%d points), noise 0.3 mm, "
              "%d random frames cycled.\n\n",
              11 + kFree, kGhosts, 11 + kFree + kGhosts, kFrames);
  std::printf("| models | points | Recognize median / p90 (us/frame) | target (issue 3) | both models right |\n");
  std::printf("|---:|---:|---:|---:|---:|\n");
  std::printf("| 2 | %d | %.1f / %.1f | <= 20 | %d / %d frames |\n", 11 + kFree + kGhosts, s.median, s.p90, correct, kFrames);
  return 0;
}
