#include "irmocap/source/frame_set_synchronizer.h"

#include <algorithm>
#include <cmath>

#include "irmocap/util/check.h"

namespace irmocap {
namespace {
constexpr size_t kEventCapacity = 1024;
}  // namespace

void SynchronizerOptions::Check() const {
  IRMOCAP_THROW_CHECK(tolerance_ns >= 0) << "SynchronizerOptions.tolerance_ns must not be negative, got " << tolerance_ns;
  IRMOCAP_THROW_CHECK(max_wait_ns >= 0) << "SynchronizerOptions.max_wait_ns must not be negative, got " << max_wait_ns;
  IRMOCAP_THROW_CHECK(max_pending >= 2) << "SynchronizerOptions.max_pending must be at least 2, got " << max_pending;
  IRMOCAP_THROW_CHECK(period_ns >= 0) << "SynchronizerOptions.period_ns must not be negative";
  IRMOCAP_THROW_CHECK(key != SyncKey::kTimestamp || period_ns == 0 || 2 * tolerance_ns < period_ns)
      << "SynchronizerOptions.tolerance_ns (" << tolerance_ns << ") must be less than half the frame period ("
      << period_ns << " ns), or one set could hold frames of two instants";
}

FrameSetSynchronizer::FrameSetSynchronizer(size_t num_cameras, SynchronizerOptions options) : options_(options) {
  options_.Check();
  IRMOCAP_THROW_CHECK(num_cameras >= 1) << "FrameSetSynchronizer needs at least one camera";
  cameras_.resize(num_cameras);
  for (Camera& camera : cameras_) {
    camera.ring.resize(options_.max_pending);
    camera.realign = true;  // kFrameId: ids count from each camera's first frame
  }
  head_keys_.resize(num_cameras);
  events_.reserve(kEventCapacity);
}

int64_t FrameSetSynchronizer::KeyOf(const Camera& camera, const SyncFrame& frame) const {
  return options_.key == SyncKey::kTimestamp ? frame.timestamp_ns : static_cast<int64_t>(frame.frame_id) + camera.id_offset;
}

void FrameSetSynchronizer::Emit(SyncEventKind kind, int camera, int64_t key) {
  if (events_.size() < kEventCapacity) {
    events_.push_back({kind, camera, key});
  } else {
    ++events_lost_;
  }
}

bool FrameSetSynchronizer::Add(size_t c, SyncFrame frame) {
  IRMOCAP_CHECK(c < cameras_.size()) << "no camera " << c;
  Camera& camera = cameras_[c];
  if (options_.key == SyncKey::kFrameId && camera.realign) {
    // First frame (or first after a restart): put this camera's ids on the common count.
    int64_t expected = 0;
    if (have_last_set_ && options_.period_ns > 0) {
      const double periods = static_cast<double>(frame.timestamp_ns - last_set_timestamp_ns_) /
                             static_cast<double>(options_.period_ns);
      expected = last_set_key_ + std::llround(periods);
    } else if (have_last_set_) {
      expected = last_set_key_ + 1;
    }
    camera.id_offset = expected - static_cast<int64_t>(frame.frame_id);
    camera.realign = false;
    camera.have_last = false;
  }
  const int64_t key = KeyOf(camera, frame);
  const bool out_of_order = camera.have_last && key <= camera.last_key;
  const bool late = have_last_set_ && key <= last_set_key_ + Tolerance();
  if (out_of_order || late) {
    ++stats_.late_frames;
    Emit(SyncEventKind::kLateFrame, static_cast<int>(c), key);
    return false;
  }
  camera.have_last = true;
  camera.last_key = key;
  if (camera.count == camera.ring.size()) {
    ++stats_.overflow_frames;
    Emit(SyncEventKind::kOverflow, static_cast<int>(c), KeyOf(camera, camera.Head()));
    camera.PopHead();
  }
  camera.ring[(camera.head + camera.count) % camera.ring.size()] = std::move(frame);
  ++camera.count;
  return true;
}

bool FrameSetSynchronizer::Pop(int64_t now_ns, SyncedSet* out) {
  IRMOCAP_CHECK(out != nullptr);
  const size_t n = cameras_.size();
  const int64_t tolerance = Tolerance();
  while (true) {
    bool any = false;
    int64_t anchor = std::numeric_limits<int64_t>::max();
    for (size_t c = 0; c < n; ++c) {
      if (cameras_[c].count == 0) continue;
      head_keys_[c] = KeyOf(cameras_[c], cameras_[c].Head());
      anchor = std::min(anchor, head_keys_[c]);
      any = true;
    }
    if (!any) return false;
    bool undecided = false;
    int64_t first_arrival_ns = std::numeric_limits<int64_t>::max();
    for (size_t c = 0; c < n; ++c) {
      const Camera& camera = cameras_[c];
      if (camera.count == 0) {
        undecided = undecided || camera.active;
      } else if (head_keys_[c] - anchor <= tolerance) {
        first_arrival_ns = std::min(first_arrival_ns, camera.Head().arrival_ns);
      }
    }
    if (undecided && now_ns - first_arrival_ns < options_.max_wait_ns) return false;

    out->frames.resize(n);
    out->present.assign(n, 0);
    out->num_present = 0;
    out->key = anchor;
    size_t missing_active = 0;
    int64_t earliest_ns = std::numeric_limits<int64_t>::max();
    for (size_t c = 0; c < n; ++c) {
      Camera& camera = cameras_[c];
      if (camera.count > 0 && head_keys_[c] - anchor <= tolerance) {
        out->frames[c] = std::move(camera.Head());
        camera.PopHead();
        out->present[c] = 1;
        ++out->num_present;
        earliest_ns = std::min(earliest_ns, out->frames[c].timestamp_ns);
      } else {
        out->frames[c].image.reset();
        out->frames[c].markers2d.reset();
        if (camera.active) {
          ++missing_active;
          Emit(SyncEventKind::kMissingFrame, static_cast<int>(c), anchor);
        }
      }
    }
    have_last_set_ = true;
    last_set_key_ = anchor;
    last_set_timestamp_ns_ = earliest_ns;
    stats_.missing_frames += missing_active;
    if (missing_active == 0) {
      ++stats_.complete_sets;
      return true;
    }
    ++stats_.incomplete_sets;
    if (options_.deliver_incomplete) return true;
    ++stats_.dropped_sets;
    for (SyncFrame& frame : out->frames) {
      frame.image.reset();
      frame.markers2d.reset();
    }
  }
}

int64_t FrameSetSynchronizer::NextDeadlineNs() const {
  int64_t anchor = std::numeric_limits<int64_t>::max();
  for (const Camera& camera : cameras_)
    if (camera.count > 0) anchor = std::min(anchor, KeyOf(camera, camera.Head()));
  if (anchor == std::numeric_limits<int64_t>::max()) return anchor;
  int64_t first_arrival_ns = std::numeric_limits<int64_t>::max();
  for (const Camera& camera : cameras_) {
    if (camera.count > 0 && KeyOf(camera, camera.Head()) - anchor <= Tolerance())
      first_arrival_ns = std::min(first_arrival_ns, camera.Head().arrival_ns);
  }
  return first_arrival_ns + options_.max_wait_ns;
}

void FrameSetSynchronizer::SetActive(size_t c, bool active) {
  Camera& camera = cameras_.at(c);
  if (active && !camera.active) camera.realign = true;
  camera.active = active;
}

void FrameSetSynchronizer::TakeEvents(std::vector<SyncEvent>* out) {
  out->insert(out->end(), events_.begin(), events_.end());
  events_.clear();
}

void FrameSetSynchronizer::Clear() {
  for (Camera& camera : cameras_) {
    while (camera.count > 0) camera.PopHead();
    camera.head = 0;
    camera.have_last = false;
    camera.realign = true;
  }
  have_last_set_ = false;
  events_.clear();
}

}  // namespace irmocap
