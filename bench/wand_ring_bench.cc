// How well a wand wave round a ring of 12 cameras, each sharing the wand only with its two
// neighbours, can determine the rig when the intrinsics are estimated too (issue 19): for several
// draws of the centroid noise on the same wave, the bundle adjustment started at the truth (the
// maximum-likelihood estimate the data allow, with every wand end paired by the truth), the worst
// camera centre and rotation after the rigid fit of the centres, and the expected errors the
// adjustment reports (EstimatePoseUncertainty); with --pipeline also the whole calibration from the
// lens' nominal intrinsics (calibrate_wand), to see that it reaches the same solution.
//
//   irmocap_bench_wand_ring [--frames 3600] [--seeds 10] [--pipeline]
//   irmocap_bench_wand_ring --sixteen    (the cost of EstimatePoseUncertainty at 16 cameras x 1000 frames)
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "../tests/cpp/calibrate/ring_wave.h"
#include "bench_common.h"
#include "irmocap/calibrate/bundle_adjustment.h"
#include "irmocap/calibrate/reference_frame.h"
#include "irmocap/calibrate/wand_calibration.h"
#include "irmocap/calibrate/wand_simulation.h"
#include "irmocap/camera/ring_rig.h"
#include "irmocap/geometry/rigid_fit.h"

namespace irmocap {
namespace {

constexpr double kDegPerRad = 180.0 / std::numbers::pi;

struct WorstError {
  double centre_mm = 0.0, rotation_deg = 0.0;
};

double RotationAngleDeg(const Mat3d& a, const Mat3d& b) {
  const Mat3d d = glm::transpose(a) * b;
  return std::acos(std::clamp((d[0][0] + d[1][1] + d[2][2] - 1.0) / 2.0, -1.0, 1.0)) * kDegPerRad;
}

// As wand_ring_test compares: after the rigid motion that best maps the centres onto the truth's.
WorstError Compare(const Rig& truth, const Rig& estimate) {
  std::vector<Vec3d> estimated, expected;
  for (size_t c = 0; c < truth.size(); ++c) {
    estimated.push_back(estimate[c].CenterInWorld());
    expected.push_back(truth[c].CenterInWorld());
  }
  const Rig aligned = TransformRig(estimate, FitRigid(estimated, expected)->target_from_source);
  WorstError e;
  for (size_t c = 0; c < truth.size(); ++c) {
    e.centre_mm = std::max(e.centre_mm, glm::length(aligned[c].CenterInWorld() - truth[c].CenterInWorld()));
    e.rotation_deg = std::max(e.rotation_deg, RotationAngleDeg(aligned[c].cam_from_world.rotation,
                                                               truth[c].cam_from_world.rotation));
  }
  return e;
}

// The adjustment of the wave started at the truth: true poses, intrinsics and wand ends, every
// blob paired with the end whose true projection is nearer; frames two cameras saw whole.
BundleProblem ProblemFromTruth(const Rig& truth, const SimulatedWandSession& session) {
  BundleProblem p;
  p.cameras = truth.cameras();
  for (size_t f = 0; f < session.recording.frames.size(); ++f) {
    const WandFrame& frame = session.recording.frames[f];
    int whole = 0;
    for (size_t c = 0; c < truth.size(); ++c) whole += frame.blobs_px[c].size() == 2;
    if (whole < 2) continue;
    const uint32_t first = static_cast<uint32_t>(p.points.size());
    for (int end = 0; end < 2; ++end) p.points.push_back(session.markers_in_world[f][end]);
    for (size_t c = 0; c < truth.size(); ++c) {
      if (frame.blobs_px[c].size() != 2) continue;
      const Vec2d end0 = truth[c].ProjectWorld(session.markers_in_world[f][0]);
      const bool swap = glm::length(frame.blobs_px[c][0] - end0) > glm::length(frame.blobs_px[c][1] - end0);
      for (int end = 0; end < 2; ++end)
        p.observations.push_back({static_cast<uint32_t>(c), first + end, frame.blobs_px[c][swap ? 1 - end : end]});
    }
    p.lengths.push_back({first, first + 1, session.recording.wand_length_mm});
  }
  return p;
}

// The cost of EstimatePoseUncertainty at the size of the speed target (section 7's rig:
// 16 cameras that all see the middle, 1000 frames), against the adjustment it follows.
int TimeSixteenCameras() {
  RingRigOptions ring;
  ring.focal_px = 1000.0;
  ring.radius_mm = 1800.0;
  ring.height_mm = 1600.0;
  const Rig truth = RingRig(16, ring);
  WandSimulationOptions wave;
  wave.num_frames = 1000;
  wave.volume_half_size_mm = Vec3d(500.0, 500.0, 400.0);
  const SimulatedWandSession session = SimulateWandSession(truth, wave);
  BundleProblem problem = ProblemFromTruth(truth, session);
  BundleAdjustmentOptions options;
  options.refine_intrinsics = true;
  const int64_t t0 = bench::NowNs();
  BundleAdjust(problem, options);
  const int64_t t1 = bench::NowNs();
  const std::vector<PoseUncertainty> u = EstimatePoseUncertainty(problem, options);
  const int64_t t2 = bench::NowNs();
  double worst = 0.0;
  for (const PoseUncertainty& p : u) worst = std::max(worst, p.centre_sd_mm);
  std::printf("16 cameras x 1000 frames, %zu observations: adjustment from the truth %.3f s, "
              "EstimatePoseUncertainty %.3f s (worst expected centre error %.3f mm)\n",
              problem.observations.size(), 1e-9 * static_cast<double>(t1 - t0), 1e-9 * static_cast<double>(t2 - t1),
              worst);
  return 0;
}

int Run(int frames, int seeds, bool pipeline) {
  const Rig truth = testing::Ring(600.0);
  std::printf("12-camera ring (600 px VGA, k1 -0.18), the wand seen by at most 3 neighbours, %d frames, noise 0.1 px\n\n",
              frames);
  std::printf("| noise seed | from the truth: centres max (mm) | rotations max (deg) | expected error RMS over "
              "cameras: centre (mm) | rotation (deg) |%s\n",
              pipeline ? " calibrate_wand from nominal: centres max (mm) | rotations max (deg) | s |" : "");
  std::printf("|---:|---:|---:|---:|---:|%s\n", pipeline ? "---:|---:|---:|" : "");
  int within = 0;
  for (int seed = 1; seed <= seeds; ++seed) {
    const SimulatedWandSession session = testing::RingWave(truth, frames, 1.48, static_cast<uint64_t>(seed));
    BundleProblem problem = ProblemFromTruth(truth, session);
    BundleAdjustmentOptions options;
    options.fixed_camera = 0;
    options.refine_intrinsics = true;
    const int64_t adjust_start_ns = bench::NowNs();
    BundleAdjust(problem, options);
    const int64_t adjust_end_ns = bench::NowNs();
    const WorstError e = Compare(truth, Rig(problem.cameras));
    const std::vector<PoseUncertainty> u = EstimatePoseUncertainty(problem, options);
    if (seed == 1)
      std::fprintf(stderr, "adjustment from the truth %.2f s, EstimatePoseUncertainty %.2f s\n",
                   1e-9 * static_cast<double>(adjust_end_ns - adjust_start_ns),
                   1e-9 * static_cast<double>(bench::NowNs() - adjust_end_ns));
    double centre_sq = 0.0, rotation_sq = 0.0;
    for (const PoseUncertainty& p : u) {
      centre_sq += p.centre_sd_mm * p.centre_sd_mm / static_cast<double>(u.size());
      rotation_sq += p.rotation_sd_deg * p.rotation_sd_deg / static_cast<double>(u.size());
    }
    within += e.centre_mm <= 1.0 && e.rotation_deg <= 0.05;
    std::printf("| %d | %.3f | %.4f | %.3f | %.4f |", seed, e.centre_mm, e.rotation_deg, std::sqrt(centre_sq),
                std::sqrt(rotation_sq));
    if (pipeline) {
      WandCalibrationOptions calibration;
      calibration.intrinsics = IntrinsicsMode::kRefine;
      const WandCalibrationResult result = CalibrateWand(testing::WithNominalIntrinsics(session.recording), calibration);
      const WorstError p = result.ok ? Compare(truth, result.rig) : WorstError{-1.0, -1.0};
      std::printf(" %.3f | %.4f | %.1f |", p.centre_mm, p.rotation_deg, result.report.time_s);
    }
    std::printf("\n");
    std::fflush(stdout);
  }
  std::printf("\nwithin 1 mm and 0.05 degrees (from the truth): %d of %d noise draws\n", within, seeds);
  return 0;
}

}  // namespace
}  // namespace irmocap

int main(int argc, char** argv) {
  int frames = 3600, seeds = 10;
  bool pipeline = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--frames" && i + 1 < argc) {
      frames = std::atoi(argv[++i]);
    } else if (a == "--seeds" && i + 1 < argc) {
      seeds = std::atoi(argv[++i]);
    } else if (a == "--pipeline") {
      pipeline = true;
    } else if (a == "--sixteen") {
      return irmocap::TimeSixteenCameras();
    } else {
      std::fprintf(stderr, "usage: %s [--frames N] [--seeds K] [--pipeline] | --sixteen\n", argv[0]);
      return 2;
    }
  }
  if (frames < 100 || seeds < 1) {
    std::fprintf(stderr, "--frames must be >= 100 and --seeds >= 1\n");
    return 2;
  }
  return irmocap::Run(frames, seeds, pipeline);
}
