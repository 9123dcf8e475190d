// irmocap_bench_pipeline: frames per second of the whole pipeline (Session: detect +
// reconstruct) for 2, 4 and 8 VGA cameras, ~100 frames of ~40 markers.
//
// Per camera count, one session folder is written with WriteSyntheticSession (PNG storage) into
// a temporary folder, then timed (iteration, unpaced, best of --runs passes for frames/s):
//   replay      Session("replay:<folder>"): PNG decoding on the source thread, pipeline on its own
//   memory      Session(MemorySource): the same decoded pixels served from RAM (a memcpy per
//               image), i.e. the pipeline without decoding
//   synthetic   Session(SyntheticSource): frames rendered on the fly (no decoding, but rendering
//               costs the source thread time)
//   decode only ReplaySource drained without a pipeline: the PNG decoding rate alone
// Per-module medians come from FrameContext::module_ns (names: FrameContext::module_names); "drift"
// is the camera drift watch (camera_drift.h).
// Baseline: the thesis' measured pipeline, 7.3-9.0 ms per frame, 20.5-21.1 frames/s in a
// session with 2 cameras (SYSTEM.md §9). Prints markdown tables. --quick: fewer frames/passes.
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "bench_common.h"
#include "irmocap/engine/session.h"
#include "irmocap/source/replay_source.h"
#include "irmocap/source/session_writer.h"
#include "irmocap/source/synthetic.h"

namespace irmocap::bench {
namespace {

// Serves frames decoded beforehand from memory (one memcpy per image): no decoding cost.
class MemorySource : public FrameSource {
 public:
  MemorySource(const Rig& rig, const std::vector<std::vector<FrameBuffer>>* frames, double fps)
      : FrameSource(SourceOptions{}), rig_(rig), frames_(frames), fps_(fps) {}
  ~MemorySource() override { Close(); }
  std::optional<uint64_t> FrameCount() const override { return frames_->size(); }
  double NominalFps() const override { return fps_; }
  std::string Describe() const override { return "memory source"; }

 protected:
  void OpenImpl() override {
    cameras_.clear();
    for (const Camera& c : rig_.cameras()) cameras_.push_back({c.name, c.model.width, c.model.height});
  }
  bool ProduceNext(uint64_t index, FrameSet& set, std::vector<std::shared_ptr<FrameBuffer>>& buffers) override {
    if (index >= frames_->size()) return false;
    const auto& images = (*frames_)[index];
    for (size_t c = 0; c < buffers.size(); ++c)
      std::memcpy(buffers[c]->data(), images[c].pixels.data(), images[c].pixels.size());
    const auto t_ns = static_cast<int64_t>(static_cast<double>(index) * 1e9 / fps_);
    for (Frame& frame : set.frames) {
      frame.timestamp_ns = t_ns;
      frame.valid = true;
    }
    return true;
  }

 private:
  Rig rig_;
  const std::vector<std::vector<FrameBuffer>>* frames_;
  double fps_;
};

struct RunResult {
  double fps = 0.0;                           // best pass, end to end (Start .. last frame)
  std::vector<std::string> module_names;
  std::vector<std::vector<double>> module_ms;  // [module][frame], all passes
  std::vector<double> pipeline_ms;
  double markers3d = 0.0;   // confirmed 3D markers per frame (mean)
  double markers2d = 0.0;   // 2D markers per camera and frame (mean)
  uint64_t frames = 0;      // per pass
};

template <class MakeSession>
RunResult TimeSession(MakeSession make, int passes) {
  RunResult r;
  for (int pass = 0; pass < passes; ++pass) {
    std::unique_ptr<Session> session = make();
    session->EnableIteration();
    uint64_t frames = 0;
    double confirmed = 0.0, points2d = 0.0;
    const int64_t t0 = NowNs();
    session->Start();
    while (auto fc = session->Next()) {
      ++frames;
      if (r.module_names.empty() && fc->module_names) r.module_names = *fc->module_names;
      r.module_ms.resize(fc->module_ns.size());
      for (size_t m = 0; m < fc->module_ns.size(); ++m) r.module_ms[m].push_back(static_cast<double>(fc->module_ns[m]) * 1e-6);
      r.pipeline_ms.push_back(static_cast<double>(fc->pipeline_ns) * 1e-6);
      for (const Marker3D& m : fc->reconstruction.markers) confirmed += m.status == MarkerStatus::kConfirmed;
      for (const auto& cam : fc->markers2d) points2d += static_cast<double>(cam.size());
    }
    const int64_t t1 = NowNs();
    r.fps = std::max(r.fps, static_cast<double>(frames) / (static_cast<double>(t1 - t0) * 1e-9));
    r.frames = frames;
    r.markers3d = confirmed / static_cast<double>(std::max<uint64_t>(frames, 1));
    r.markers2d = points2d / static_cast<double>(std::max<uint64_t>(frames * session->rig().size(), 1));
  }
  return r;
}

double MedianOf(const std::vector<double>& v) { return Summarize(v).median; }

}  // namespace
}  // namespace irmocap::bench

int main(int argc, char** argv) {
  using namespace irmocap;
  using namespace irmocap::bench;
  const bool quick = HasFlag(argc, argv, "--quick");
  const int frames = quick ? 30 : 100;
  const int markers = 40;
  const int passes = quick ? 1 : 2;
  const auto root = std::filesystem::temp_directory_path() / ("irmocap_bench_pipeline_" + std::to_string(::getpid()));
  std::filesystem::remove_all(root);
  std::filesystem::create_directories(root);

  std::printf("Pipeline: %d frames, %d random markers per frame (1.4 m box), VGA cameras f = 620 px on a 3.5 m arc, "
              "default options, unpaced; frames/s = best of %d passes (Start() to the last frame), module times = "
              "medians over all frames of all passes.\n\n",
              frames, markers, passes);
  std::printf("| cameras | source | frames/s end to end | pipeline ms/frame median / p90 | detect ms | reconstruct ms "
              "| drift ms | 2D markers/camera | confirmed 3D markers | vs thesis (7.3-9.0 ms, 20.5-21.1 fps, 2 cameras) |\n");
  std::printf("|---:|---|---:|---:|---:|---:|---:|---:|---:|---|\n");
  std::vector<std::string> notes;

  for (int n : {2, 4, 8}) {
    const Rig rig = ArcRig(n);
    SyntheticScene scene;
    scene.fps = 100.0;
    for (int f = 0; f < frames; ++f) scene.markers_in_world.push_back(RandomMarkers(markers, 5000 + static_cast<uint64_t>(f)));
    const auto folder = root / ("rec_" + std::to_string(n));
    const int64_t w0 = NowNs();
    WriteSyntheticSession(folder, rig, scene, SyntheticOptions{}, {ImageStorage::kPng, true});
    const double write_s = static_cast<double>(NowNs() - w0) * 1e-9;

    // Decoding alone, and the decoded pixels for the memory source.
    std::vector<std::vector<FrameBuffer>> decoded;
    double decode_fps = 0.0;
    for (int pass = 0; pass < passes; ++pass) {
      ReplaySource source(folder);
      source.Open();
      const bool keep = decoded.empty();
      const int64_t t0 = NowNs();
      source.Start();
      uint64_t count = 0;
      while (auto set = source.WaitForFrameSet(std::chrono::seconds(10))) {
        ++count;
        if (keep) {
          decoded.emplace_back();
          for (const Frame& fr : set->frames) decoded.back().push_back(*fr.buffer);
        }
      }
      const int64_t t1 = NowNs();
      source.Stop();
      if (!keep) decode_fps = std::max(decode_fps, static_cast<double>(count) / (static_cast<double>(t1 - t0) * 1e-9));
      if (passes == 1) decode_fps = static_cast<double>(count) / (static_cast<double>(t1 - t0) * 1e-9);
    }

    struct Variant {
      const char* name;
      std::function<std::unique_ptr<Session>()> make;
    };
    const std::string spec = "replay:" + folder.string();
    const Variant variants[] = {
        {"replay (PNG)",
         [&] {
           SessionOptions options;
           options.source = spec;
           return std::make_unique<Session>(options);
         }},
        {"memory (no decoding)",
         [&] { return std::make_unique<Session>(std::make_unique<MemorySource>(rig, &decoded, scene.fps), rig); }},
        {"synthetic (rendered)",
         [&] {
           return std::make_unique<Session>(std::make_unique<SyntheticSource>(rig, scene, SyntheticOptions{}), rig);
         }},
    };
    for (const Variant& v : variants) {
      const RunResult r = TimeSession(v.make, passes);
      auto module = [&](const char* name) {
        for (size_t m = 0; m < r.module_names.size(); ++m)
          if (r.module_names[m] == name) return MedianOf(r.module_ms[m]);
        return static_cast<double>(NAN);
      };
      const Summary p = Summarize(r.pipeline_ms);
      char vs[96] = "";
      if (n == 2) std::snprintf(vs, sizeof vs, "%.0f-%.0fx faster per frame", 7.3 / p.median, 9.0 / p.median);
      std::printf("| %d | %s | %.1f | %.3f / %.3f | %.3f | %.3f | %.4f | %.1f | %.1f | %s |\n", n, v.name, r.fps,
                  p.median, p.p90, module("detect"), module("reconstruct"), module("drift"), r.markers2d, r.markers3d,
                  vs);
      std::fflush(stdout);
    }
    std::printf("| %d | decode only (ReplaySource, no pipeline) | %.1f | | | | | | | |\n", n, decode_fps);
    std::fflush(stdout);
    char note[160];
    std::snprintf(note, sizeof note, "%d cameras: writing the %d-frame PNG session took %.1f s", n, frames, write_s);
    notes.push_back(note);
  }
  std::printf("\nThesis baseline (SYSTEM.md §9): pipeline 7.3-9.0 ms per frame; 20.5-21.1 frames/s in a session "
              "(2 cameras).\n");
  for (const auto& note : notes) std::printf("- %s\n", note.c_str());
  std::filesystem::remove_all(root);
  return 0;
}
