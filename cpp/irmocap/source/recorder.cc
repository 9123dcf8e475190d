#include "irmocap/source/recorder.h"

#include <fcntl.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <ctime>
#include <sstream>

#include "irmocap/util/check.h"

namespace irmocap {
namespace {

constexpr uint64_t kReserveBaseBytes = 64 * 1024;  // session.toml, rig.toml and slack
constexpr uint64_t kReserveStepBytes = 64 * 1024;  // growth granularity
constexpr uint64_t kCsvBytesPerTimestamp = 21;     // ",<19 digits>" + slack
constexpr uint64_t kCsvBytesPerNote = 96;

double ThreadCpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

const char* ReasonName(int reason) {
  switch (reason) {
    case 0: return "queue_full";
    case 1: return "source_lost";
    case 2: return "no_image";
  }
  return "?";
}

}  // namespace

void RecorderOptions::Check() const {
  IRMOCAP_THROW_CHECK(png_level >= 0 && png_level <= 12) << "RecorderOptions.png_level must be 0..12, got " << png_level;
  IRMOCAP_THROW_CHECK(queue_frames >= 1) << "RecorderOptions.queue_frames must be at least 1";
  IRMOCAP_THROW_CHECK(writer_threads >= 0 && writer_threads <= 64) << "RecorderOptions.writer_threads must be 0..64";
}

Recorder::Recorder(std::filesystem::path folder, Rig rig, double fps, RecorderOptions options)
    : folder_(std::move(folder)), options_(options) {
  options_.Check();
  num_cameras_ = rig.size();
  IRMOCAP_THROW_CHECK(num_cameras_ > 0) << "Recorder: the rig has no cameras";
  size_t largest_image = 0;
  for (const Camera& camera : rig.cameras()) {
    const size_t pixels = static_cast<size_t>(camera.model.width) * static_cast<size_t>(camera.model.height);
    frame_set_bytes_ += static_cast<int64_t>(pixels);
    largest_image = std::max(largest_image, pixels);
    blank_views_.push_back(ImageView{nullptr, camera.model.width, camera.model.height, camera.model.width});
  }
  black_pixels_.assign(largest_image, 0);  // shared by every camera's blank view
  for (ImageView& view : blank_views_) view.data = black_pixels_.data();
  writer_ = std::make_unique<SessionWriter>(folder_, std::move(rig), fps,
                                            SessionWriterOptions{options_.storage, options_.overwrite, options_.png_level});
  min_free_bytes_ = options_.min_free_bytes >= 0 ? options_.min_free_bytes
                    : options_.storage == ImageStorage::kFfv1 ? 4 * frame_set_bytes_ + (int64_t{16} << 20)
                                                              : 0;
  // The metadata reservation (see the header): a file whose blocks are given back at Finish().
  reserve_path_ = writer_->partial_folder() / ".reserve";
  reserve_fd_ = ::open(reserve_path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (reserve_fd_ < 0) {
    IRMOCAP_THROW(FileError) << reserve_path_.string() << ": cannot create (" << std::strerror(errno) << ")";
  }
  const int error = ::posix_fallocate(reserve_fd_, 0, static_cast<off_t>(kReserveBaseBytes));
  if (error != 0) {
    ::close(reserve_fd_);
    reserve_fd_ = -1;
    IRMOCAP_THROW(FileError) << folder_.string() << ": cannot start recording: " << std::strerror(error)
                             << " while reserving " << kReserveBaseBytes / 1024
                             << " KiB for the session files (free some space or record elsewhere)";
  }
  reserved_bytes_ = kReserveBaseBytes;

  const size_t cores = std::max(1u, std::thread::hardware_concurrency());
  size_t threads = options_.writer_threads > 0 ? static_cast<size_t>(options_.writer_threads) : std::min(num_cameras_, cores);
  threads = std::min(threads, num_cameras_);
  cameras_of_thread_.assign(threads, {});
  for (size_t c = 0; c < num_cameras_; ++c) cameras_of_thread_[c % threads].push_back(c);
  slots_.resize(options_.queue_frames);
  next_.assign(threads, 0);
  timestamps_ns_.reserve(4096 * num_cameras_);
  notes_.reserve(1024);
  status_.folder = folder_;
  status_.writer_cpu_s.assign(threads, 0.0);
  status_.writer_cameras = cameras_of_thread_;
  for (size_t t = 0; t < threads; ++t) threads_.emplace_back([this, t] { WriterLoop(t); });
}

Recorder::~Recorder() {
  try {
    Finish();
  } catch (...) {
  }
  if (reserve_fd_ >= 0) ::close(reserve_fd_);
}

uint64_t Recorder::MinNextLocked() const { return *std::min_element(next_.begin(), next_.end()); }

uint64_t Recorder::MetadataBytesNeeded() const {
  return kReserveBaseBytes + status_.accepted * (num_cameras_ * kCsvBytesPerTimestamp + 8) +
         notes_.size() * kCsvBytesPerNote;
}

void Recorder::Fail(const std::string& message) {
  if (status_.stopped_early) return;  // the first failure is the reason
  status_.stopped_early = true;
  status_.error = message;
  stopping_ = true;
  work_.notify_all();
  space_.notify_all();
}

bool Recorder::Offer(std::shared_ptr<const FrameSet> set) {
  IRMOCAP_THROW_CHECK(set != nullptr && set->frames.size() == num_cameras_)
      << "Recorder::Offer: a frame set needs one frame per rig camera (" << num_cameras_ << ")";
  std::unique_lock lock(mutex_);
  ++status_.offered;
  if (stopping_ || (options_.max_frames > 0 && status_.accepted >= options_.max_frames)) return false;
  if (have_last_index_ && set->index > last_index_ + 1) {
    for (uint64_t i = last_index_ + 1; i < set->index; ++i) {
      notes_.push_back({status_.accepted, i, -1, DropReason::kSourceLost});
      ++status_.source_lost;
    }
  }
  have_last_index_ = true;
  last_index_ = set->index;
  const size_t capacity = slots_.size();
  if (status_.accepted - MinNextLocked() >= capacity) {
    if (!options_.wait_when_full) {
      notes_.push_back({status_.accepted, set->index, -1, DropReason::kQueueFull});
      ++status_.dropped;
      return false;
    }
    space_.wait(lock, [&] { return stopping_ || status_.accepted - MinNextLocked() < capacity; });
    if (stopping_) return false;
  }
  const uint64_t frame = status_.accepted;
  Slot& slot = slots_[frame % capacity];
  for (size_t c = 0; c < num_cameras_; ++c) {
    const Frame& f = set->frames[c];
    timestamps_ns_.push_back(f.timestamp_ns);
    if (!f.valid || f.image.empty()) {
      notes_.push_back({frame, set->index, static_cast<int32_t>(c), DropReason::kNoImage});
      ++status_.blank_images;
    }
  }
  slot.set = std::move(set);
  slot.remaining = static_cast<int>(threads_.size());
  ++status_.accepted;
  work_.notify_all();
  return true;
}

bool Recorder::Done() const {
  std::lock_guard lock(mutex_);
  return status_.stopped_early || (options_.max_frames > 0 && status_.accepted >= options_.max_frames);
}

void Recorder::GrowReserve(uint64_t needed_bytes) {
  std::lock_guard reserve_lock(reserve_mutex_);
  if (needed_bytes <= reserved_bytes_ || reserve_fd_ < 0) return;
  // Grow by a quarter (at least a step) so that long recordings call fallocate rarely.
  const uint64_t wanted = needed_bytes + std::max(kReserveStepBytes, needed_bytes / 4);
  const uint64_t target = (wanted / kReserveStepBytes + 1) * kReserveStepBytes;
  const int error = ::posix_fallocate(reserve_fd_, 0, static_cast<off_t>(target));
  if (error != 0) {
    std::lock_guard lock(mutex_);
    Fail(StrCat("the disk is full (", std::strerror(error), " while reserving space for frames.csv in ",
                writer_->partial_folder().string(),
                "): the recording stopped; the frames written so far are kept. Free space or record to another disk"));
    return;
  }
  reserved_bytes_ = target;
}

void Recorder::WriterLoop(size_t t) {
  const std::vector<size_t>& cameras = cameras_of_thread_[t];
  const size_t capacity = slots_.size();
  std::vector<ImageView> images(num_cameras_);  // allocated once
  while (true) {
    uint64_t frame = 0, backlog = 0, needed = 0;
    const FrameSet* set = nullptr;
    {
      std::unique_lock lock(mutex_);
      work_.wait(lock, [&] { return status_.stopped_early || stopping_ || next_[t] < status_.accepted; });
      if (status_.stopped_early) break;
      if (next_[t] >= status_.accepted) break;  // stopping and nothing left
      frame = next_[t];
      backlog = status_.accepted - frame;
      set = slots_[frame % capacity].set.get();
      for (size_t c : cameras) {
        // A camera that delivered nothing is recorded black (Offer() noted it in dropped.csv).
        const Frame& f = set->frames[c];
        images[c] = f.valid && !f.image.empty() ? f.image : blank_views_[c];
      }
      needed = MetadataBytesNeeded();
    }
    const bool behind = options_.adaptive_png && backlog > capacity / 2;
    const int level = behind ? 0 : options_.png_level;
    uint64_t bytes = 0;
    try {
      if (min_free_bytes_ > 0) {
        struct statvfs fs {};
        if (::statvfs(writer_->partial_folder().c_str(), &fs) == 0 &&
            static_cast<int64_t>(fs.f_bavail) * static_cast<int64_t>(fs.f_frsize) < min_free_bytes_) {
          throw FileError(StrCat(writer_->partial_folder().string(), ": the disk is nearly full (less than ",
                                 min_free_bytes_ >> 20, " MiB left)"));
        }
      }
      for (size_t c : cameras) {
        bytes += writer_->WriteCameraImage(frame, c, images[c], level);
      }
    } catch (const std::exception& e) {
      std::lock_guard lock(mutex_);
      Fail(StrCat(e.what(), ": the recording stopped at frame ", frame,
                  "; the frames written before are kept. Free space (or fix the folder's permissions) and record again"));
      status_.writer_cpu_s[t] = ThreadCpuSeconds();
      break;
    }
    GrowReserve(needed);
    {
      std::lock_guard lock(mutex_);
      next_[t] = frame + 1;
      Slot& slot = slots_[frame % capacity];
      if (--slot.remaining == 0) slot.set.reset();  // the buffers go back to the source's pool
      status_.written = MinNextLocked();
      status_.bytes_written += bytes;
      if (options_.storage == ImageStorage::kPng && behind) status_.stored_uncompressed += cameras.size();
      status_.writer_cpu_s[t] = ThreadCpuSeconds();
      space_.notify_all();
    }
  }
  std::lock_guard lock(mutex_);
  status_.writer_cpu_s[t] = ThreadCpuSeconds();
  space_.notify_all();
}

std::string Recorder::DroppedCsv(uint64_t frame_count) const {
  std::ostringstream out;
  out << "recorded_frame,source_frame,camera,reason\n";
  const Rig& rig = writer_->rig();
  for (const DropNote& note : notes_) {
    if (note.recorded_frame > frame_count || (note.reason == DropReason::kNoImage && note.recorded_frame >= frame_count)) {
      continue;  // after the end of what was committed
    }
    out << note.recorded_frame << ',' << note.source_frame << ','
        << (note.camera < 0 ? std::string("*") : rig[static_cast<size_t>(note.camera)].name) << ','
        << ReasonName(static_cast<int>(note.reason)) << '\n';
  }
  return out.str();
}

RecorderStatus Recorder::Finish() {
  {
    std::lock_guard lock(mutex_);
    if (status_.finished) return status_;
    stopping_ = true;
    work_.notify_all();
    space_.notify_all();
  }
  for (auto& thread : threads_)
    if (thread.joinable()) thread.join();
  uint64_t frame_count = 0, upper = 0;
  std::string dropped_csv;
  SessionInfo notes;
  {
    std::lock_guard lock(mutex_);
    frame_count = MinNextLocked();
    upper = *std::max_element(next_.begin(), next_.end()) + 1;
    for (Slot& slot : slots_) slot.set.reset();
    dropped_csv = DroppedCsv(frame_count);
    notes.dropped_frames = static_cast<uint64_t>(std::count(dropped_csv.begin(), dropped_csv.end(), '\n')) - 1;
    if (notes.dropped_frames > 0) notes.dropped_file = "dropped.csv";
    notes.stopped = status_.error;
    status_.written = frame_count;
  }
  // Give the reserved blocks back for the metadata.
  if (reserve_fd_ >= 0) {
    ::close(reserve_fd_);
    reserve_fd_ = -1;
  }
  std::error_code ec;
  std::filesystem::remove(reserve_path_, ec);
  std::vector<std::pair<std::string, std::string>> extra;
  if (notes.dropped_frames > 0) extra.emplace_back("dropped.csv", dropped_csv);
  try {
    writer_->CommitRecording(frame_count, timestamps_ns_, upper, notes, extra);
  } catch (const std::exception& e) {
    std::lock_guard lock(mutex_);
    status_.finished = true;
    status_.stopped_early = true;
    status_.error = status_.error.empty() ? e.what() : status_.error + "; then committing failed: " + e.what();
    throw FileError(status_.error);
  }
  std::lock_guard lock(mutex_);
  status_.finished = true;
  return status_;
}

RecorderStatus Recorder::Status() const {
  std::lock_guard lock(mutex_);
  return status_;
}

}  // namespace irmocap
