// irmocap_bench_skeleton: SkeletonFitter per frame on the synthetic actor (thesis suit: cap, vest,
// 10 limb markers) walking at 100 Hz, plus 8 extra suit markers near the limbs and 10 ghosts
// around the body (40 points), 0.3 mm noise. Target (issue 3): skeleton fit <= 30 us per frame
// (the fit alone, models already recognized), one core. Also the whole frame (recognition + fit)
// and how many frames came out complete with every limb joint on its marker.
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "bench_common.h"
#include "irmocap/skeleton/skeleton_fitter.h"
#include "irmocap/skeleton/synthetic_actor.h"

int main(int argc, char** argv) {
  using namespace irmocap;
  using namespace irmocap::bench;
  const bool quick = HasFlag(argc, argv, "--quick");
  const SyntheticActor actor;
  constexpr int kFrames = 300, kExtra = 8, kGhosts = 10;
  std::mt19937_64 rng(5);
  std::normal_distribution<double> noise(0.0, 0.3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  struct Frame {
    std::vector<Vec3d> points;
    std::vector<std::string> labels;
  };
  std::vector<Frame> frames;
  ActorFrame pose;
  for (int f = 0; f < kFrames; ++f) {
    actor.Pose(ActorMotion::kWalking, f / 100.0, &pose);
    Frame frame{pose.markers_mm, pose.labels};
    for (Vec3d& p : frame.points) p += Vec3d(noise(rng), noise(rng), noise(rng));
    // Extra suit markers half-way along the limbs (upper arm, forearm, thigh, shin), both sides.
    const Joint parents[4] = {Joint::kLShoulder, Joint::kLElbow, Joint::kLHip, Joint::kLKnee};
    const Joint children[4] = {Joint::kLElbow, Joint::kLWrist, Joint::kLKnee, Joint::kLAnkle};
    for (int side = 0; side < 2; ++side)
      for (int k = 0; k < kExtra / 2; ++k) {
        const auto parent = static_cast<Joint>(static_cast<int>(parents[k]) + side);
        const auto child = static_cast<Joint>(static_cast<int>(children[k]) + side);
        frame.points.push_back(0.5 * (*pose.truth.Get(parent) + *pose.truth.Get(child)) + Vec3d(0, 0, 40));
        frame.labels.push_back("extra");
      }
    const Vec3d centre = pose.world_from_vest.translation;
    for (int g = 0; g < kGhosts; ++g) {
      frame.points.push_back(centre + Vec3d(600 * u(rng), 600 * u(rng), 900 * u(rng)));
      frame.labels.push_back("ghost");
    }
    frames.push_back(std::move(frame));
  }
  const Joint limbs[] = {Joint::kLElbow, Joint::kRElbow, Joint::kLWrist, Joint::kRWrist, Joint::kLKnee,
                         Joint::kRKnee,  Joint::kLAnkle, Joint::kRAnkle, Joint::kLMetatarsal, Joint::kRMetatarsal};
  // Correctness pass, and the matches for timing the fit alone.
  SkeletonFitter fitter(actor.Models(), actor.Config());
  std::vector<std::vector<ModelMatch>> matches;
  int complete = 0;
  for (int f = 0; f < kFrames; ++f) {
    const Frame& frame = frames[static_cast<size_t>(f)];
    const SkeletonFit& fit = fitter.Fit(frame.points, static_cast<uint64_t>(f));
    matches.push_back(fitter.matches());
    bool right = fit.skeleton.IsComplete();
    for (Joint j : limbs) {
      const int32_t p = fit.point_of_joint[static_cast<size_t>(j)];
      right &= p >= 0 && frame.labels[static_cast<size_t>(p)] == JointName(j);
    }
    complete += right;
  }
  // Time over the walk played forth and back (each frame follows a neighbour).
  auto frame_at = [&](size_t step) {
    const size_t cycle = step % (2 * kFrames);
    return cycle < kFrames ? cycle : 2 * kFrames - 1 - cycle;
  };
  SkeletonFitter timed(actor.Models(), actor.Config());
  size_t step = 0;
  const Summary whole = Summarize(TimeCalls(
      [&] {
        const SkeletonFit& fit = timed.Fit(frames[frame_at(step)].points, step);
        ++step;
        DoNotOptimize(fit.history_dropped);
      },
      100, 2000, quick ? 0.2 : 1.5));
  SkeletonFitter fit_only(actor.Models(), actor.Config());
  step = 0;
  const Summary fit = Summarize(TimeCalls(
      [&] {
        const size_t f = frame_at(step);
        const SkeletonFit& result = fit_only.FitRecognized(frames[f].points, matches[f], step);
        ++step;
        DoNotOptimize(result.history_dropped);
      },
      100, 2000, quick ? 0.2 : 1.5));
  std::printf("Skeleton fitting: the synthetic actor walking at 100 Hz, %zu points per frame (%zu suit markers, %d "
              "extra suit markers, %d ghosts), noise 0.3 mm, %d frames.\n\n",
              frames[0].points.size(), pose.markers_mm.size(), kExtra, kGhosts, kFrames);
  std::printf("| step | median / p90 (us/frame) | target (issue 3) |\n|---|---:|---:|\n");
  std::printf("| SkeletonFitter::FitRecognized (steps 1-11, models given) | %.1f / %.1f | <= 30 |\n", fit.median, fit.p90);
  std::printf("| SkeletonFitter::Fit (recognition + fit) | %.1f / %.1f | — |\n", whole.median, whole.p90);
  std::printf("\nComplete skeletons with every limb joint on its own marker: %d / %d frames.\n", complete, kFrames);
  return 0;
}
