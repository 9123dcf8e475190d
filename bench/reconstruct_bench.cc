// irmocap_bench_reconstruct: Reconstructor::Reconstruct alone, on the frames of
// irmocap_bench_pipeline (ArcRig, VGA, f = 620 px, 40 random markers a frame, the same seeds).
//
// The frames are rendered and detected once through a Session (SyntheticSource), and the
// reconstruction's inputs built from them as ReconstructModule builds them; then every frame is
// reconstructed --reps times. Printed: the median, p10 and p90 of all calls (us) and the mean over
// frames of each frame's fastest call (the figure least moved by other work on the machine).
// --dump FILE writes every output of the first pass (each marker's position, error, status, group,
// views with their residuals) as raw bytes: two builds that give the same file gave the same
// reconstruction, bit for bit.
//
// --rig ring --width 1280 --height 1024 --markers 100: issue 18's DDS benchmark's case instead (the
// ring rig of bench/dds_nodes.py, f = 620 px x width / 640, markers in its 1.2 m box).
// --evict-mb N: before each call (untimed), every cache line of an N MB buffer is read and written,
// as a camera node's pixels go through the caches between two sets (8 x 1280x1024: ~10 MB): the
// reconstruction's data come from memory, as in the DDS solver, not from the cache of the last call.
//
//   irmocap_bench_reconstruct [--cameras 8] [--frames 30] [--reps 30] [--markers 40] [--rig arc|ring]
//                             [--width 640] [--height 480] [--dump FILE] [--evict-mb 0]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "bench_common.h"
#include "irmocap/camera/ring_rig.h"
#include "irmocap/engine/session.h"
#include "irmocap/reconstruct/reconstructor.h"
#include "irmocap/source/synthetic.h"

namespace irmocap::bench {
namespace {

struct FrameInput {  // one frame's Reconstruct arguments
  std::vector<std::vector<Vec2d>> points;
  std::vector<std::vector<uint32_t>> index_of;
  std::vector<std::vector<Vec3d>> merged;
  std::vector<std::vector<double>> uncertainty, width, flux;
  std::vector<std::vector<uint8_t>> recentred;
};

std::vector<FrameInput> DetectFrames(const Rig& rig, int frames, int markers, double half_size_mm) {
  SyntheticScene scene;
  scene.fps = 100.0;
  for (int f = 0; f < frames; ++f)
    scene.markers_in_world.push_back(RandomMarkers(markers, 5000 + static_cast<uint64_t>(f), half_size_mm));
  std::vector<FrameInput> inputs;
  Session session(std::make_unique<SyntheticSource>(rig, scene, SyntheticOptions{}), rig);
  session.EnableIteration();
  session.Start();
  const size_t n = rig.size();
  while (auto fc = session.Next()) {
    FrameInput in;
    in.points.resize(n);
    in.index_of.resize(n);
    in.merged.resize(n);
    in.uncertainty.resize(n);
    in.width.resize(n);
    in.flux.resize(n);
    in.recentred.resize(n);
    for (size_t c = 0; c < n && c < fc->markers2d.size(); ++c) {
      const auto& markers = fc->markers2d[c];
      for (size_t i = 0; i < markers.size(); ++i) {  // as ReconstructModule::Process
        if (markers[i].merged) {
          in.merged[c].emplace_back(markers[i].undistorted, std::sqrt(markers[i].area_px / 3.14159265358979));
          continue;
        }
        in.points[c].push_back(markers[i].undistorted);
        in.index_of[c].push_back(static_cast<uint32_t>(i));
        in.uncertainty[c].push_back(markers[i].uncertainty_px);
        in.width[c].push_back(BlobWidthPx(markers[i].area_px, markers[i].roundness));
        in.flux[c].push_back(markers[i].flux);
        in.recentred[c].push_back(markers[i].truncated && !markers[i].split ? 1 : 0);
      }
    }
    inputs.push_back(std::move(in));
  }
  return inputs;
}

void DumpReconstruction(const Reconstruction& out, FILE* file) {
  for (const Marker3D& m : out.markers) {
    std::fwrite(&m.position, sizeof m.position, 1, file);
    std::fwrite(&m.reprojection_error_px, sizeof m.reprojection_error_px, 1, file);
    std::fwrite(&m.status, sizeof m.status, 1, file);
    std::fwrite(&m.group, sizeof m.group, 1, file);
    std::fwrite(&m.num_views, sizeof m.num_views, 1, file);
    for (const MarkerView& v : out.ViewsOf(m)) {
      std::fwrite(&v.camera, sizeof v.camera, 1, file);
      std::fwrite(&v.index, sizeof v.index, 1, file);
      std::fwrite(&v.residual_px, sizeof v.residual_px, 1, file);
    }
  }
}

}  // namespace
}  // namespace irmocap::bench

int main(int argc, char** argv) {
  using namespace irmocap;
  using namespace irmocap::bench;
  const int cameras = std::atoi(FlagValue(argc, argv, "--cameras", "8"));
  const int frames = std::atoi(FlagValue(argc, argv, "--frames", "30"));
  const int reps = std::max(1, std::atoi(FlagValue(argc, argv, "--reps", "30")));
  const int markers = std::atoi(FlagValue(argc, argv, "--markers", "40"));
  const std::string rig_kind = FlagValue(argc, argv, "--rig", "arc");
  const int width = std::atoi(FlagValue(argc, argv, "--width", "640"));
  const int height = std::atoi(FlagValue(argc, argv, "--height", "480"));
  const std::string dump = FlagValue(argc, argv, "--dump", "");
  const int evict_mb = std::max(0, std::atoi(FlagValue(argc, argv, "--evict-mb", "0")));
  std::vector<unsigned char> evict(static_cast<size_t>(evict_mb) << 20);
  if (rig_kind != "arc" && rig_kind != "ring") {
    std::fprintf(stderr, "--rig must be arc or ring\n");
    return 2;
  }
  const double focal_px = 620.0 * width / 640.0;
  RingRigOptions ring;
  ring.focal_px = focal_px;
  ring.width = width;
  ring.height = height;
  const Rig rig = rig_kind == "arc" ? ArcRig(cameras, focal_px, width, height) : RingRig(cameras, ring);
  const std::vector<FrameInput> inputs = DetectFrames(rig, frames, markers, rig_kind == "arc" ? 700.0 : 600.0);
  if (inputs.empty()) {
    std::fprintf(stderr, "no frames\n");
    return 1;
  }
  FILE* file = nullptr;
  if (!dump.empty() && (file = std::fopen(dump.c_str(), "wb")) == nullptr) {
    std::fprintf(stderr, "cannot write %s\n", dump.c_str());
    return 1;
  }
  Reconstructor reconstructor(rig);
  Reconstruction out;
  std::vector<double> all_us, fastest_us(inputs.size(), INFINITY);
  for (int rep = 0; rep < reps; ++rep) {
    for (size_t f = 0; f < inputs.size(); ++f) {
      const FrameInput& in = inputs[f];
      volatile unsigned char* lines = evict.data();  // (volatile: the stores are not left out)
      for (size_t i = 0; i < evict.size(); i += 64) lines[i] = static_cast<unsigned char>(lines[i] + 1);
      const int64_t t0 = NowNs();
      reconstructor.Reconstruct(in.points, &out, in.index_of, in.merged, in.uncertainty, in.width, in.flux, in.recentred);
      const double us = static_cast<double>(NowNs() - t0) * 1e-3;
      all_us.push_back(us);
      fastest_us[f] = std::min(fastest_us[f], us);
      if (file != nullptr && rep == 0) DumpReconstruction(out, file);
    }
  }
  if (file != nullptr) std::fclose(file);
  const Summary s = Summarize(all_us);
  double fastest_mean = 0.0;
  for (double us : fastest_us) fastest_mean += us / static_cast<double>(fastest_us.size());
  std::sort(all_us.begin(), all_us.end());
  std::printf("%s rig, %dx%d, %d markers%s: ", rig_kind.c_str(), width, height, markers,
              evict_mb > 0 ? (", caches evicted (" + std::to_string(evict_mb) + " MB) before each call").c_str() : "");
  std::printf("%d cameras, %zu frames x %d: Reconstruct median %.1f us, p10 %.1f, p90 %.1f; each frame's fastest, "
              "mean %.1f us; candidates %.1f, confirmed %.1f a frame\n",
              cameras, inputs.size(), reps, s.median, all_us[all_us.size() / 10], s.p90, fastest_mean,
              static_cast<double>(reconstructor.stats().candidates) / static_cast<double>(reconstructor.stats().frames),
              static_cast<double>(reconstructor.stats().confirmed) / static_cast<double>(reconstructor.stats().frames));
  return 0;
}
