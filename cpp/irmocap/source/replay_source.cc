#include "irmocap/source/replay_source.h"

#include <algorithm>
#include <condition_variable>
#include <fstream>
#include <iomanip>
#include <mutex>
#include <sstream>
#include <thread>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "irmocap/util/check.h"
#include "irmocap/source/image_checksum.h"
#include "irmocap/source/png_reader.h"
#include "irmocap/util/clock.h"
#include "irmocap/util/regular_file.h"

namespace irmocap {

struct ReplaySource::Decoders {
  struct Camera {
    std::unique_ptr<cv::VideoCapture> video;  // null: PNG sequence
    std::filesystem::path video_path;
    uint64_t next_video_frame = 0;
    cv::Mat decoded;                  // reused between frames (video decode target)
    std::vector<uint8_t> file_bytes;  // reused PNG read buffer
    std::exception_ptr error;         // of the current frame
    uint32_t crc32 = 0;               // of the current frame's decoded pixels (when the session has checksums)
  };
  std::vector<Camera> cameras;

  // Cameras of one frame are decoded in parallel: the producer thread and `workers` claim
  // cameras one at a time. Each camera has its own decoder state, so the result does not
  // depend on who decoded what.
  std::vector<std::jthread> workers;
  std::mutex mutex;
  std::condition_variable work_ready, work_done;
  uint64_t generation = 0;  // bumped per frame
  size_t next_camera = 0;   // next camera to claim
  size_t unfinished = 0;    // cameras not decoded yet
  ReplaySource* owner = nullptr;  // the current frame: owner->DecodeCamera(c, frame, buffers[c])
  uint64_t frame = 0;
  std::vector<std::shared_ptr<FrameBuffer>>* buffers = nullptr;
  bool quit = false;

  // Claims and decodes cameras of the current frame until none is left.
  void Drain() {
    std::unique_lock lock(mutex);
    while (next_camera < cameras.size()) {
      const size_t c = next_camera++;
      lock.unlock();
      try {
        owner->DecodeCamera(c, frame, *(*buffers)[c]);
        if (!owner->info_.image_crc32.empty()) cameras[c].crc32 = ImageCrc32((*buffers)[c]->View());
      } catch (...) {
        cameras[c].error = std::current_exception();
      }
      lock.lock();
      if (--unfinished == 0) work_done.notify_all();
    }
  }
  void WorkerLoop() {
    uint64_t seen = 0;
    while (true) {
      {
        std::unique_lock lock(mutex);
        work_ready.wait(lock, [&] { return quit || generation != seen; });
        if (quit) return;
        seen = generation;
      }
      Drain();
    }
  }
  ~Decoders() {
    {
      std::lock_guard lock(mutex);
      quit = true;
    }
    work_ready.notify_all();
    workers.clear();  // joins
  }
};

ReplaySource::ReplaySource(std::filesystem::path folder, SourceOptions options, ReplayOptions replay)
    : FrameSource(options), folder_(std::move(folder)), replay_(replay) {}

ReplaySpec ParseReplaySpec(const std::string& text) {
  ReplaySpec spec;
  const size_t query = text.rfind('?');
  std::error_code error;
  if (query == std::string::npos || std::filesystem::is_directory(text, error)) {
    spec.folder = text;
    return spec;
  }
  spec.folder = text.substr(0, query);
  std::istringstream options(text.substr(query + 1));
  for (std::string pair; std::getline(options, pair, '&');) {
    if (pair.empty()) continue;
    const size_t eq = pair.find('=');
    const std::string key = pair.substr(0, eq), value = eq == std::string::npos ? "" : pair.substr(eq + 1);
    IRMOCAP_THROW_CHECK(key == "preload_mb")
        << "replay source: unknown option '" << pair << "' (options: preload_mb=N, hold the take in memory)";
    size_t used = 0;
    long long mb = -1;
    try {
      mb = std::stoll(value, &used);
    } catch (...) {
      used = 0;
    }
    IRMOCAP_THROW_CHECK(used == value.size() && !value.empty() && mb > 0 && mb <= (1ll << 30))
        << "replay source: preload_mb=" << value
        << " is not a whole number of MB > 0 (the most memory the take's images may take, e.g. preload_mb=4000)";
    spec.options.preload_max_mb = static_cast<uint64_t>(mb);
  }
  return spec;
}

ReplaySource::~ReplaySource() { Close(); }

namespace {

// A camera image file beyond this is no frame of ours (a 16-bit 8k x 8k PNG is 128 MB raw).
constexpr uint64_t kMaxImageFileBytes = 256ull << 20;

const char* DescribeType(int type) {
  switch (type) {
    case CV_8UC1: return "8-bit grey";
    case CV_8UC3: return "8-bit colour";
    case CV_8UC4: return "8-bit colour with alpha";
    case CV_16UC1: return "16-bit grey";
    case CV_16UC3: return "16-bit colour";
    default: return "an unsupported pixel type";
  }
}

}  // namespace

void ReplaySource::OpenImpl() {
  info_ = SessionInfo::Load(folder_);
  const Rig full_rig = info_.LoadRig();
  std::vector<Camera> ordered;
  for (const auto& name : info_.cameras) ordered.push_back(full_rig[*full_rig.IndexOf(name)]);
  rig_ = Rig(std::move(ordered));

  decoders_ = std::make_unique<Decoders>();
  cameras_.clear();
  for (size_t c = 0; c < info_.cameras.size(); ++c) {
    const Camera& camera = rig_[c];
    cameras_.push_back({camera.name, camera.model.width, camera.model.height});
    Decoders::Camera decoder;
    auto video = info_.video.find(camera.name);
    if (video != info_.video.end()) {
      decoder.video_path = folder_ / video->second;
      if (!std::filesystem::exists(decoder.video_path)) {
        IRMOCAP_THROW(FileError) << decoder.video_path.string() << ": video file for camera '" << camera.name
                                 << "' not found";
      }
      decoder.video = std::make_unique<cv::VideoCapture>(decoder.video_path.string(), cv::CAP_FFMPEG);
      if (!decoder.video->isOpened()) {
        IRMOCAP_THROW(FileError) << decoder.video_path.string() << ": cannot open the video (corrupt or an unknown codec)";
      }
      const int w = static_cast<int>(decoder.video->get(cv::CAP_PROP_FRAME_WIDTH));
      const int h = static_cast<int>(decoder.video->get(cv::CAP_PROP_FRAME_HEIGHT));
      if (w != camera.model.width || h != camera.model.height) {
        IRMOCAP_THROW(FileError) << decoder.video_path.string() << ": video is " << w << "x" << h << " but rig camera '"
                                 << camera.name << "' is " << camera.model.width << "x" << camera.model.height;
      }
    } else if (!std::filesystem::is_directory(folder_ / camera.name)) {
      IRMOCAP_THROW(FileError) << (folder_ / camera.name).string() << ": image folder for camera '" << camera.name
                               << "' not found (and session.toml names no video for it)";
    }
    decoders_->cameras.push_back(std::move(decoder));
  }
  // Helpers beside the producer thread: one per extra camera, at most one per extra core.
  const size_t cores = std::max(1u, std::thread::hardware_concurrency());
  const size_t helpers = std::min(decoders_->cameras.size(), cores) - 1;
  for (size_t i = 0; i < helpers; ++i) {
    decoders_->workers.emplace_back([d = decoders_.get()] { d->WorkerLoop(); });
  }
  crc32_.assign(cameras_.size(), 0);
  if (replay_.preload_max_mb > 0) Preload();
}

void ReplaySource::Preload() {
  uint64_t bytes_per_frame = 0;
  for (const CameraStream& camera : cameras_)
    bytes_per_frame += static_cast<uint64_t>(camera.width) * static_cast<uint64_t>(camera.height);
  const uint64_t limit_bytes = replay_.preload_max_mb * 1'000'000ull;
  const uint64_t frames = info_.frame_count;
  IRMOCAP_THROW_CHECK(bytes_per_frame == 0 || frames <= limit_bytes / bytes_per_frame)
      << "replay of " << folder_.string() << ": the take does not fit in preload_mb=" << replay_.preload_max_mb << ": its "
      << frames << " frames of " << cameras_.size() << " camera(s) are "
      << StrCat(std::fixed, std::setprecision(1), static_cast<double>(frames * bytes_per_frame) * 1e-6)
      << " MB of pixels; raise preload_mb if the machine has the memory, or replay it without preload_mb (decoded "
         "frame by frame)";
  preloaded_.assign(frames, {});
  preloaded_crc32_.assign(frames, {});
  for (uint64_t index = 0; index < frames; ++index) {
    std::vector<std::shared_ptr<FrameBuffer>>& buffers = preloaded_[index];
    for (const CameraStream& camera : cameras_) buffers.push_back(std::make_shared<FrameBuffer>(camera.width, camera.height));
    DecodeFrame(index, buffers, crc32_);
    preloaded_crc32_[index] = crc32_;
  }
  preloaded_bytes_ = frames * bytes_per_frame;
}

void ReplaySource::CloseImpl() {
  decoders_.reset();
  preloaded_.clear();
  preloaded_crc32_.clear();
  preloaded_bytes_ = 0;
}

void ReplaySource::SeekImpl(uint64_t frame_index) {
  if (!decoders_) return;
  for (auto& decoder : decoders_->cameras) {
    if (!decoder.video) continue;
    decoder.video->set(cv::CAP_PROP_POS_FRAMES, static_cast<double>(frame_index));
    decoder.next_video_frame = frame_index;
  }
}

bool ReplaySource::ProduceNext(uint64_t index, FrameSet& set, std::vector<std::shared_ptr<FrameBuffer>>& buffers) {
  if (index >= info_.frame_count) return false;
  if (!preloaded_.empty()) {
    // The image from memory: the set holds the preloaded buffer (Frame::buffer), the pool's goes back.
    for (size_t c = 0; c < cameras_.size(); ++c) buffers[c] = preloaded_[index][c];
    crc32_ = preloaded_crc32_[index];
  } else {
    DecodeFrame(index, buffers, crc32_);
  }
  for (size_t c = 0; c < cameras_.size(); ++c) {
    set.frames[c].timestamp_ns = info_.timestamps_ns[index][c];
    // A camera that delivered nothing when recorded (stored black) is missing again on replay.
    set.frames[c].valid = !info_.IsBlank(index, c);
    // An image whose pixels are not the recorded ones (a damaged file: FFV1 decodes flipped bits
    // into wrong pixels without a word) is missing too, and said so: never wrong pixels.
    if (!info_.image_crc32.empty() && crc32_[c] != info_.image_crc32[index][c]) {
      set.frames[c].valid = false;
      char detail[96];
      std::snprintf(detail, sizeof(detail), " (recorded checksum %08x, read %08x)", info_.image_crc32[index][c],
                    crc32_[c]);
      SourceEvent event{SourceEventKind::kFrameCorrupt, static_cast<int>(c), cameras_[c].name, SteadyNowNs(),
                        StrCat("frame ", index, " of camera '", cameras_[c].name, "' is damaged in ",
                               DescribeStorage(c), detail, ": delivered as missing; restore the file from a copy")};
      std::lock_guard lock(events_mutex_);
      if (events_.size() < kMaxPendingEvents) events_.push_back(std::move(event));
      ++corrupt_images_;
    }
  }
  return true;
}

void ReplaySource::DecodeFrame(uint64_t index, std::vector<std::shared_ptr<FrameBuffer>>& buffers,
                               std::vector<uint32_t>& crc32) {
  Decoders& d = *decoders_;
  {
    std::lock_guard lock(d.mutex);
    d.owner = this;
    d.frame = index;
    d.buffers = &buffers;
    d.next_camera = 0;
    d.unfinished = d.cameras.size();
    for (auto& camera : d.cameras) camera.error = nullptr;
    ++d.generation;
  }
  d.work_ready.notify_all();
  d.Drain();
  {
    std::unique_lock lock(d.mutex);
    d.work_done.wait(lock, [&] { return d.unfinished == 0; });
  }
  for (size_t c = 0; c < cameras_.size(); ++c) {
    if (d.cameras[c].error) std::rethrow_exception(d.cameras[c].error);  // lowest camera first: deterministic
    crc32[c] = d.cameras[c].crc32;
  }
}

std::string ReplaySource::DescribeStorage(size_t c) const {
  const auto video = info_.video.find(cameras_[c].name);
  return video != info_.video.end() ? (folder_ / video->second).string() : "its PNG file";
}

std::vector<SourceEvent> ReplaySource::TakeEvents() {
  std::lock_guard lock(events_mutex_);
  std::vector<SourceEvent> out;
  out.swap(events_);
  return out;
}

void ReplaySource::DecodeCamera(size_t c, uint64_t index, FrameBuffer& buffer) {
  {
    auto& decoder = decoders_->cameras[c];
    cv::Mat target(buffer.height, buffer.width, CV_8UC1, buffer.data());
    if (decoder.video) {
      if (decoder.next_video_frame != index) {
        decoder.video->set(cv::CAP_PROP_POS_FRAMES, static_cast<double>(index));
        decoder.next_video_frame = index;
      }
      if (!decoder.video->read(decoder.decoded) || decoder.decoded.empty()) {
        IRMOCAP_THROW(FileError) << decoder.video_path.string() << ": video ends at frame " << index
                                 << " but the session has " << info_.frame_count
                                 << " frames (file truncated or corrupt; re-record or fix frame_count)";
      }
      ++decoder.next_video_frame;
      if (decoder.decoded.type() == CV_8UC3) {
        cv::cvtColor(decoder.decoded, target, cv::COLOR_BGR2GRAY);
      } else if (decoder.decoded.type() == CV_8UC1) {
        decoder.decoded.copyTo(target);
      } else {
        IRMOCAP_THROW(FileError) << decoder.video_path.string() << ": frame " << index << " is "
                                 << DescribeType(decoder.decoded.type()) << "; expected 8-bit grey";
      }
      IRMOCAP_CHECK(target.data == buffer.data());
    } else {
      const std::filesystem::path path = info_.ImagePath(c, index);
      std::error_code missing;
      if (std::filesystem::exists(path, missing)) RequireRegularFile(path, kMaxImageFileBytes, "PNG image");
      std::ifstream file(path, std::ios::binary | std::ios::ate);
      if (!file) {
        IRMOCAP_THROW(FileError) << path.string() << ": image missing (frame " << index << " of camera '"
                                 << cameras_[c].name << "')";
      }
      const auto size = static_cast<size_t>(file.tellg());
      decoder.file_bytes.resize(size);
      file.seekg(0);
      file.read(reinterpret_cast<char*>(decoder.file_bytes.data()), static_cast<std::streamsize>(size));
      if (size == 0 || !file) {
        IRMOCAP_THROW(FileError) << path.string() << ": cannot read the image file";
      }
      static constexpr uint8_t kPngSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
      if (size < 8 || !std::equal(kPngSignature, kPngSignature + 8, decoder.file_bytes.data())) {
        IRMOCAP_THROW(FileError) << path.string() << ": not a PNG file (corrupt, or written in another format)";
      }
      // libpng through our handlers: a broken file is this one error, and nothing on stderr.
      const PngDecodeResult png = DecodeGreyPng(decoder.file_bytes, static_cast<uint32_t>(buffer.width),
                                                static_cast<uint32_t>(buffer.height), buffer.data(),
                                                static_cast<size_t>(buffer.width));
      if (png.status == PngDecodeResult::Status::kUnreadable) {
        IRMOCAP_THROW(FileError) << path.string() << ": not a readable PNG image (" << png.problem << "): frame "
                                 << index << " of camera '" << cameras_[c].name
                                 << "'; replace the file or re-record the take";
      }
      if (png.status == PngDecodeResult::Status::kOtherImage) {
        IRMOCAP_THROW(FileError) << path.string() << ": image is " << png.header.width << "x" << png.header.height
                                 << " " << png.header.Describe() << " but rig camera '" << cameras_[c].name
                                 << "' needs " << buffer.width << "x" << buffer.height << " 8-bit grey (frame "
                                 << index << ")";
      }
    }
  }
}

}  // namespace irmocap
