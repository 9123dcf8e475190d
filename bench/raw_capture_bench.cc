// irmocap_bench_raw_capture: the thesis' RAW capture while the pipeline runs. The synthetic actor
// walks in front of the thesis' two VGA cameras (rendered on the fly, SyntheticSource); the session
// runs detection, reconstruction, model recognition and the MoCap module. Run A: no capture
// (the baseline). Run B: the same frames with a RawCaptureModule capturing N records (10 000 by
// default) and writing them on its own thread while the pipeline goes on. Reported: the
// pipeline's per-frame time (FrameContext::pipeline_ns, all modules) over the whole run and over
// the frames processed while the file was written. Target (issue 5): no frame-time spike above
// 1 ms caused by the export: B's worst frame during the write within 1 ms of A's worst frame.
#include <cstdio>
#include <filesystem>
#include <memory>

#include "bench_common.h"
#include "irmocap/engine/raw_capture.h"
#include "irmocap/engine/session.h"
#include "irmocap/skeleton/synthetic_actor.h"
#include "irmocap/source/synthetic.h"

namespace {

using namespace irmocap;

struct Run {
  std::vector<double> all_ms, writing_ms;
  uint64_t frames = 0;
  double write_s = 0.0;
  std::string state;
};

Run RunSession(const Rig& rig, const SyntheticScene& scene, const SyntheticActor& actor, size_t records,
               const std::filesystem::path& out) {
  SessionOptions options;
  options.rigid_models = actor.Models();
  options.mocap_config = actor.Config();
  Session session(std::make_unique<SyntheticSource>(rig, scene, SyntheticOptions{}), rig, options);
  std::shared_ptr<RawCaptureModule> capture;
  if (records > 0) {
    capture = std::make_shared<RawCaptureModule>();
    session.AddModule(capture);
  }
  session.EnableIteration();
  if (capture) capture->Start(out, records, RawWriteOptions{true, scene.fps});
  session.Start();
  Run run;
  while (auto fc = session.Next()) {
    const double ms = static_cast<double>(fc->pipeline_ns) * 1e-6;
    run.all_ms.push_back(ms);
    if (capture && capture->Status().state == CaptureState::kWriting) run.writing_ms.push_back(ms);
    ++run.frames;
  }
  if (capture) {
    capture->WaitUntilDone(60.0);
    const CaptureStatus status = capture->Status();
    run.write_s = status.write_time_s;
    run.state = ToString(status.state);
  }
  return run;
}

double Max(const std::vector<double>& v) { return v.empty() ? 0.0 : *std::max_element(v.begin(), v.end()); }
double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size())))];
}

}  // namespace

int main(int argc, char** argv) {
  using namespace irmocap::bench;
  const bool quick = HasFlag(argc, argv, "--quick");
  const size_t records = quick ? 2000 : 10000;
  const int frames = static_cast<int>(records) + (quick ? 500 : 2500);  // the write happens while these run
  const SyntheticActor actor;
  SyntheticScene scene;
  scene.fps = 100.0;
  ActorFrame pose;
  for (int f = 0; f < frames; ++f) {
    actor.Pose(ActorMotion::kWalking, std::fmod(f / scene.fps, 4.0), &pose);  // walk for 4 s, again and again
    scene.markers_in_world.push_back(pose.markers_mm);
  }
  const Rig rig = ThesisRig(2);
  const auto out = std::filesystem::temp_directory_path() / "irmocap_bench_raw_capture.raw";
  const Run a = RunSession(rig, scene, actor, 0, out);
  const Run b = RunSession(rig, scene, actor, records, out);
  const auto bytes = std::filesystem::exists(out) ? std::filesystem::file_size(out) : 0;
  std::filesystem::remove(out);

  std::printf("2 VGA cameras, synthetic actor walking (rendered on the fly), %d frames per run; run B captures %zu "
              "records (%.1f MB RAW file, written in %.3f s on the capture thread, state: %s).\n\n",
              frames, records, static_cast<double>(bytes) / 1e6, b.write_s, b.state.c_str());
  std::printf("| run | frames | pipeline ms per frame: median | p99 | p99.9 | max |\n|---|---:|---:|---:|---:|---:|\n");
  auto row = [](const char* name, const std::vector<double>& v) {
    std::printf("| %s | %zu | %.3f | %.3f | %.3f | %.3f |\n", name, v.size(), Quantile(v, 0.5), Quantile(v, 0.99),
                Quantile(v, 0.999), Max(v));
  };
  row("A: no capture", a.all_ms);
  row("B: capture, all frames", b.all_ms);
  row("B: frames while the file was written", b.writing_ms);
  const double spike = Max(b.writing_ms) - Max(a.all_ms);
  std::printf("\nWorst frame while writing minus the baseline's worst frame: %+.3f ms (target: <= 1 ms): %s.\n",
              spike, spike <= 1.0 && !b.writing_ms.empty() ? "met" : (b.writing_ms.empty() ? "NOT MEASURED (no frame "
                                                                                              "overlapped the write)"
                                                                                            : "NOT met"));
  return 0;
}
