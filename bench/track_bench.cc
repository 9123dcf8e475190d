// irmocap_bench_track: ModelRecognizer::Recognize per frame, the thesis' cap (4 markers) and
// vest (7 markers) among 40 markers (the 11 model markers + 29 free limb/suit markers) and 10
// ghost points, 0.3 mm noise. Target (issue 3): <= 20 us per frame. Two cases side by side:
//   cold:    a random pose every frame, no tracking: the full distance search every time;
//   tracked: the models move smoothly (walking, 100 Hz) and the recognizer tracks them, as in a
//            capture: the prediction finds them and the search is skipped.
// Also reports how often both models were found with the right markers.
#include <algorithm>
#include <cmath>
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
  constexpr int kFrames = 64, kFree = 29, kGhosts = 10;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::normal_distribution<double> noise(0.0, 0.3);
  struct Frame {
    std::vector<Vec3d> points;
    std::vector<int32_t> cap, vest;  // true point of each model marker
  };
  // One frame with the vest at `world_from_vest`; the free markers and ghosts are random.
  auto make_frame = [&](const Rigid3& world_from_vest) {
    const Rigid3 world_from_cap{world_from_vest.rotation, world_from_vest * Vec3d(0, 600, 80)};
    std::vector<std::pair<Vec3d, int>> tagged;
    for (size_t m = 0; m < vest.markers_mm.size(); ++m)
      tagged.push_back({world_from_vest * vest.markers_mm[m] + Vec3d(noise(rng), noise(rng), noise(rng)), static_cast<int>(m)});
    for (size_t m = 0; m < cap.markers_mm.size(); ++m)
      tagged.push_back({world_from_cap * cap.markers_mm[m] + Vec3d(noise(rng), noise(rng), noise(rng)), 100 + static_cast<int>(m)});
    for (int k = 0; k < kFree + kGhosts; ++k)  // limb markers around the body, ghosts anywhere
      tagged.push_back({world_from_vest.translation + Vec3d(700 * u(rng), 700 * u(rng), 900 * u(rng)), -1});
    std::shuffle(tagged.begin(), tagged.end(), rng);
    Frame frame;
    frame.cap.assign(cap.markers_mm.size(), -1);
    frame.vest.assign(vest.markers_mm.size(), -1);
    for (size_t i = 0; i < tagged.size(); ++i) {
      frame.points.push_back(tagged[i].first);
      if (tagged[i].second >= 100) frame.cap[static_cast<size_t>(tagged[i].second - 100)] = static_cast<int32_t>(i);
      else if (tagged[i].second >= 0) frame.vest[static_cast<size_t>(tagged[i].second)] = static_cast<int32_t>(i);
    }
    return frame;
  };
  std::vector<Frame> random_frames, walk_frames;
  for (int f = 0; f < kFrames; ++f) {
    random_frames.push_back(make_frame({Rigid3::RotationFromAxisAngle(Vec3d(0.3 * u(rng), 0.3 * u(rng), 3.0 * u(rng))),
                                        Vec3d(500 * u(rng), 500 * u(rng), 1100)}));
  }
  // Walking at 1.2 m/s towards +X at 100 Hz, turning slowly and swaying; 4 s, played forth and back.
  constexpr int kWalkFrames = 400;
  for (int f = 0; f < kWalkFrames; ++f) {
    const double t = f / 100.0;
    walk_frames.push_back(make_frame({Rigid3::RotationFromAxisAngle(Vec3d(0.05 * std::sin(6.0 * t), 0.0, 0.2 * t)),
                                      Vec3d(-2400 + 1200 * t, 30 * std::sin(3.0 * t), 1100 + 10 * std::cos(12.0 * t))}));
  }
  auto right = [&](const std::vector<ModelMatch>& matches, const Frame& frame) {
    return matches[0].found && matches[1].found && matches[0].point_of_marker == frame.cap &&
           matches[1].point_of_marker == frame.vest;
  };
  struct Row {
    const char* name;
    Summary time;
    int correct = 0, frames = 0;
    uint64_t tracked_hits = 0;
  };
  std::vector<Row> rows;
  {
    ModelRecognizerOptions options;
    options.track = false;
    ModelRecognizer recognizer({cap, vest}, options);
    std::vector<ModelMatch> matches;
    Row row{"cold: random pose every frame, no tracking", {}};
    for (const Frame& frame : random_frames) {
      recognizer.Recognize(frame.points, &matches);
      row.correct += right(matches, frame);
      ++row.frames;
    }
    size_t next = 0;
    row.time = Summarize(TimeCalls(
        [&] {
          recognizer.Recognize(random_frames[next++ % random_frames.size()].points, &matches);
          DoNotOptimize(matches[0].rms_mm);
        },
        100, 500, quick ? 0.2 : 1.5));
    rows.push_back(row);
  }
  {
    ModelRecognizer recognizer({cap, vest});
    std::vector<ModelMatch> matches;
    Row row{"tracked: walking at 100 Hz", {}};
    for (const Frame& frame : walk_frames) {
      recognizer.Recognize(frame.points, &matches);
      row.correct += right(matches, frame);
      ++row.frames;
    }
    // Timed over the walk played forth and back, so every frame follows its neighbour.
    recognizer.ResetTracking();
    const uint64_t hits_before = recognizer.tracked_hits();
    size_t step = 0;
    const auto samples = TimeCalls(
        [&] {
          const size_t cycle = step++ % (2 * kWalkFrames);
          const size_t f = cycle < kWalkFrames ? cycle : 2 * kWalkFrames - 1 - cycle;
          recognizer.Recognize(walk_frames[f].points, &matches);
          DoNotOptimize(matches[0].rms_mm);
        },
        100, 2000, quick ? 0.2 : 1.5);
    row.time = Summarize(samples);
    row.tracked_hits = recognizer.tracked_hits() - hits_before;
    rows.push_back(row);
  }
  std::printf("Model recognition: cap (4 markers) + vest (7) among %d markers + %d ghosts (%d points), noise 0.3 mm.\n\n",
              11 + kFree, kGhosts, 11 + kFree + kGhosts);
  std::printf("| case | Recognize median / p90 (us/frame) | target (issue 3) | both models right |\n");
  std::printf("|---|---:|---:|---:|\n");
  for (const Row& row : rows) {
    std::printf("| %s | %.1f / %.1f | <= 20 | %d / %d frames |\n", row.name, row.time.median, row.time.p90, row.correct,
                row.frames);
  }
  std::printf("\nTracked: the prediction alone found every marker of a model in %.1f %% of the model-frames timed "
              "(the rest needed the full search).\n",
              100.0 * static_cast<double>(rows[1].tracked_hits) / (2.0 * static_cast<double>(rows[1].time.n + 100)));
  return 0;
}
