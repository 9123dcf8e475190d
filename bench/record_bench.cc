// irmocap_bench_record: recording while tracking (issue 6). A live-like source serves frames
// rendered beforehand by the simulator (24 distinct frame sets of 40 markers, looped), paced at
// 120 frames/s with a live source's drop policy, into a Session that runs detection and
// reconstruction; a RecordModule records every frame set into a session folder on the temp disk.
// The simulator cannot render 4 x 1280x1024 at 120 frames/s on this machine, hence the
// pre-rendered loop: the camera side costs one memcpy per image, like a V4L2 driver's copy.
//
// Configurations: 2 x VGA and 4 x 1280x1024, both Mono8 at 120 frames/s. Storage variants:
//   png adaptive  libdeflate level 1, stored (level 0) while a writer is behind (the default)
//   png level 1   libdeflate level 1 always
//   png stored    level 0 always (uncompressed PNG)
//   ffv1          OpenCV/FFmpeg FFV1 in MKV, one video per camera
// Reported per run: frame sets offered / recorded / dropped by the recorder, source drops,
// frames the pipeline processed, CPU seconds of each writer thread divided by its cameras and
// the wall time (CPU % per camera), the process's total CPU, bytes written and the ratio.
// Before that: the encoders alone on one rendered image (OpenCV PNG level 1, RLE strategy, our
// libdeflate writer) and the MJPEG decode cost of the V4L2 backend.
// --quick: shorter runs. --out DIR: where the recordings go (default: the temp folder).
#include <sys/resource.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "bench_common.h"
#include "irmocap/engine/record_module.h"
#include "irmocap/engine/session.h"
#include "irmocap/source/image_checksum.h"
#include "irmocap/source/png_writer.h"
#include "irmocap/source/synthetic.h"
#include "irmocap/source/v4l2_source.h"
#include "irmocap/util/clock.h"

namespace irmocap::bench {
namespace {

// Pre-rendered frame sets in a loop at `fps`, like a live camera (drops when the pool is empty).
class LoopSource : public FrameSource {
 public:
  LoopSource(const Rig& rig, const std::vector<std::vector<FrameBuffer>>* frames, double fps, uint64_t count,
             SourceOptions options)
      : FrameSource(options), rig_(rig), frames_(frames), fps_(fps), count_(count) {}
  ~LoopSource() override { Close(); }
  std::optional<uint64_t> FrameCount() const override { return count_; }
  double NominalFps() const override { return fps_; }
  std::string Describe() const override { return "pre-rendered loop"; }

 protected:
  void OpenImpl() override {
    cameras_.clear();
    for (const Camera& c : rig_.cameras()) cameras_.push_back({c.name, c.model.width, c.model.height});
  }
  bool ProduceNext(uint64_t index, FrameSet& set, std::vector<std::shared_ptr<FrameBuffer>>& buffers) override {
    if (index >= count_) return false;
    if (index == 0 || start_ns_ == 0) start_ns_ = SteadyNowNs();
    const int64_t t_ns = static_cast<int64_t>(static_cast<double>(index) * 1e9 / fps_);
    SleepUntilSteadyNs(start_ns_ + t_ns);
    const auto& images = (*frames_)[index % frames_->size()];
    for (size_t c = 0; c < buffers.size(); ++c)
      std::memcpy(buffers[c]->data(), images[c].pixels.data(), images[c].pixels.size());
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
  uint64_t count_;
  int64_t start_ns_ = 0;
};

double ProcessCpuSeconds() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<double>(usage.ru_utime.tv_sec + usage.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
}

uint64_t FolderBytes(const std::filesystem::path& folder) {
  uint64_t bytes = 0;
  for (const auto& entry : std::filesystem::recursive_directory_iterator(folder))
    if (entry.is_regular_file()) bytes += entry.file_size();
  return bytes;
}

struct Variant {
  const char* name;
  ImageStorage storage;
  int level;
  bool adaptive;
};

void RunConfig(const char* title, int cameras, int width, int height, double fps, uint64_t frames,
               const std::filesystem::path& out_root, const std::vector<Variant>& variants) {
  ThesisRigOptions rig_options;
  rig_options.width = width;
  rig_options.height = height;
  rig_options.focal_px = 620.0 * width / 640.0;
  const Rig rig = ThesisRig(cameras, rig_options);
  SyntheticRenderer renderer(rig, SyntheticOptions{});
  std::vector<std::vector<FrameBuffer>> rendered(24);
  for (size_t f = 0; f < rendered.size(); ++f) {
    std::vector<FrameBuffer*> targets;
    for (const Camera& c : rig.cameras()) rendered[f].emplace_back(c.model.width, c.model.height);
    for (auto& b : rendered[f]) targets.push_back(&b);
    renderer.Render(f, RandomMarkers(40, 7000 + f), {}, targets, nullptr);
  }
  const double mpix_s = cameras * static_cast<double>(width) * height * fps * 1e-6;
  std::printf("\n### %s: %d x %dx%d Mono8 at %.0f frames/s (%.0f Mpixel/s), %llu frame sets per run\n\n", title, cameras,
              width, height, fps, mpix_s, static_cast<unsigned long long>(frames));
  std::printf("| storage | offered | recorded | dropped (recorder) | source drops | pipeline frames | writer CPU %% per "
              "camera | process CPU %% | MB written | ratio | stored uncompressed |\n");
  std::printf("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  for (const Variant& v : variants) {
    const auto folder = out_root / (std::string("rec_") + std::to_string(cameras) + "_" + v.name);
    std::filesystem::remove_all(folder);
    RecorderOptions recorder;
    recorder.storage = v.storage;
    recorder.png_level = v.level;
    recorder.adaptive_png = v.adaptive;
    recorder.queue_frames = 24;
    SourceOptions source_options;
    source_options.queue_size = 4;
    source_options.pool_size = Recorder::RecommendedPoolSize(source_options.queue_size, recorder.queue_frames);
    source_options.queue_policy = QueueFullPolicy::kDropOldest;  // live: never waits
    SessionOptions session_options;
    session_options.source_options = source_options;
    auto session = std::make_unique<Session>(
        std::make_unique<LoopSource>(rig, &rendered, fps, frames, source_options), rig, session_options);
    auto record = std::make_shared<RecordModule>(folder, recorder);
    session->AddModule(record);
    const double cpu0 = ProcessCpuSeconds();
    const int64_t t0 = NowNs();
    session->Start();
    session->Wait();
    const RecorderStatus status = record->Finish();
    const double wall_s = static_cast<double>(NowNs() - t0) * 1e-9;
    const double cpu_s = ProcessCpuSeconds() - cpu0;
    const SessionStats stats = session->Stats();
    session.reset();
    double worst_per_camera = 0.0, sum = 0.0;
    for (size_t t = 0; t < status.writer_cpu_s.size(); ++t) {
      const double per_camera = status.writer_cpu_s[t] / static_cast<double>(status.writer_cameras[t].size());
      worst_per_camera = std::max(worst_per_camera, per_camera);
      sum += status.writer_cpu_s[t];
    }
    const uint64_t bytes = FolderBytes(folder);
    const double raw = static_cast<double>(status.written) * cameras * width * height;
    std::printf("| %s | %llu | %llu | %llu | %llu | %llu | %.0f (mean %.0f) | %.0f | %.0f | %.2f | %llu |\n", v.name,
                static_cast<unsigned long long>(status.offered), static_cast<unsigned long long>(status.written),
                static_cast<unsigned long long>(status.dropped), static_cast<unsigned long long>(stats.source.dropped),
                static_cast<unsigned long long>(stats.frames_processed), 100.0 * worst_per_camera / wall_s,
                100.0 * sum / cameras / wall_s, 100.0 * cpu_s / wall_s, static_cast<double>(bytes) * 1e-6,
                bytes ? raw / static_cast<double>(bytes) : 0.0,
                static_cast<unsigned long long>(status.stored_uncompressed));
    if (!status.error.empty()) std::printf("|   error: %s |\n", status.error.c_str());
    std::fflush(stdout);
    std::filesystem::remove_all(folder);
  }
}

void EncoderMicro() {
  ThesisRigOptions o;
  o.width = 1280;
  o.height = 1024;
  o.focal_px = 1240.0;
  const Rig rig = ThesisRig(1, o);
  SyntheticRenderer renderer(rig, SyntheticOptions{});
  FrameBuffer image(1280, 1024);
  std::vector<FrameBuffer*> targets{&image};
  renderer.Render(0, RandomMarkers(40, 3), {}, targets, nullptr);
  const cv::Mat mat(1024, 1280, CV_8UC1, image.data());
  const double mpix = 1280.0 * 1024.0 * 1e-6;
  std::printf("Encoders alone, one rendered 1280x1024 image (dark, read noise 1.5 grey levels, 40 markers), median "
              "of repeated encodes to memory:\n\n| encoder | ms per image | Mpixel/s | ratio |\n|---|---:|---:|---:|\n");
  auto row = [&](const char* name, auto&& encode) {
    size_t size = 0;
    const Summary s = Summarize(TimeCalls([&] { size = encode(); }, 2, 10, 0.5, 200));
    std::printf("| %s | %.2f | %.0f | %.2f |\n", name, s.median * 1e-3, mpix / (s.median * 1e-6),
                1280.0 * 1024.0 / static_cast<double>(size));
  };
  std::vector<uint8_t> buffer;
  row("OpenCV PNG, IMWRITE_PNG_COMPRESSION=1", [&] {
    cv::imencode(".png", mat, buffer, {cv::IMWRITE_PNG_COMPRESSION, 1});
    return buffer.size();
  });
  row("OpenCV PNG, compression 1 + IMWRITE_PNG_STRATEGY_RLE", [&] {
    cv::imencode(".png", mat, buffer, {cv::IMWRITE_PNG_COMPRESSION, 1, cv::IMWRITE_PNG_STRATEGY, cv::IMWRITE_PNG_STRATEGY_RLE});
    return buffer.size();
  });
  PngWriter writer;
  for (int level : {1, 0}) {
    const std::string name = "irmocap PngWriter (libdeflate) level " + std::to_string(level);
    row(name.c_str(), [&] { return writer.Encode(image.View(), level).size(); });
  }
  // The checksum every recorded image gets (frames.csv) and every replayed one is checked
  // against: its cost beside the encoders', in the same run.
  const Summary checksum = Summarize(TimeCalls([&] { DoNotOptimize(ImageCrc32(image.View())); }, 2, 10, 0.5, 500));
  std::printf("| ImageCrc32 (libdeflate CRC-32, frames.csv's checksum; no output) | %.3f | %.0f | - |\n",
              checksum.median * 1e-3, mpix / (checksum.median * 1e-6));
  // The V4L2 backend's MJPEG path: decode a VGA frame to grey.
  cv::Mat vga;
  cv::resize(mat, vga, cv::Size(640, 480));
  std::vector<uint8_t> jpeg;
  cv::imencode(".jpg", vga, jpeg, {cv::IMWRITE_JPEG_QUALITY, 90});
  V4l2NegotiatedFormat format;
  format.pixel_format = kPixelMjpeg;
  format.width = 640;
  format.height = 480;
  FrameBuffer grey(640, 480);
  const Summary mjpeg = Summarize(TimeCalls([&] { ConvertToGrey(format, jpeg.data(), jpeg.size(), grey); }, 2, 20, 0.5, 500));
  std::printf("\nV4L2 MJPEG to grey (ConvertToGrey, OpenCV imdecode IMREAD_GRAYSCALE), one 640x480 frame: %.2f ms "
              "median (%.0f frames/s on one core).\n",
              mjpeg.median * 1e-3, 1e6 / mjpeg.median);
}

}  // namespace
}  // namespace irmocap::bench

int main(int argc, char** argv) {
  using namespace irmocap;
  using namespace irmocap::bench;
  const bool quick = HasFlag(argc, argv, "--quick");
  const std::filesystem::path out_root =
      std::filesystem::path(FlagValue(argc, argv, "--out", std::filesystem::temp_directory_path().c_str())) /
      ("irmocap_bench_record_" + std::to_string(::getpid()));
  std::filesystem::create_directories(out_root);
  EncoderMicro();
  const std::vector<Variant> variants = {{"png adaptive", ImageStorage::kPng, 1, true},
                                         {"png level 1", ImageStorage::kPng, 1, false},
                                         {"png stored", ImageStorage::kPng, 0, false},
                                         {"ffv1", ImageStorage::kFfv1, 0, false}};
  const std::vector<Variant> large_variants = {{"png adaptive", ImageStorage::kPng, 1, true},
                                               {"png level 1", ImageStorage::kPng, 1, false},
                                               {"png stored", ImageStorage::kPng, 0, false},
                                               {"ffv1", ImageStorage::kFfv1, 0, false}};
  RunConfig("2 x VGA", 2, 640, 480, 120.0, quick ? 240 : 1200, out_root, variants);
  RunConfig("4 x 1280x1024", 4, 1280, 1024, 120.0, quick ? 120 : 600, out_root, large_variants);
  std::printf("\nRecordings written to %s (removed after each run). Target: 0 frames dropped by the recorder or the "
              "source with tracking running.\n",
              out_root.string().c_str());
  std::filesystem::remove_all(out_root);
  return 0;
}
