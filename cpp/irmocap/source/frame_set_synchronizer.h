#pragma once
// FrameSetSynchronizer: groups the frames of N independently delivered camera streams into
// frame sets, one frame per camera and instant. Pure logic (time is passed in), not
// thread-safe: the caller holds a lock around it.
//
// Each frame has a key: its mid-exposure timestamp (kTimestamp) or its frame/trigger id
// (kFrameId, ids counted the same way on every camera, e.g. hardware-triggered cameras whose
// counters started on the same trigger pulse). The oldest pending frame over all cameras is
// the anchor of the next set; a camera's frame belongs to that set when its key is within
// `tolerance_ns` after the anchor (exactly equal for ids). So the members of one set are never
// further apart than the tolerance: a set never mixes two instants (tolerance < half a period).
//
// A set goes out as soon as every active camera has decided: it has a frame for the instant,
// or its oldest pending frame is already later (frames of one camera arrive in order, so the
// frame for this instant was lost). An active camera with nothing pending is waited for at
// most `max_wait_ns` (host time since the set's first frame arrived); then the set goes out
// without it (kMissingFrame event, counted as incomplete), or is dropped when incomplete sets
// are not wanted. A frame that arrives for an instant already delivered is late: discarded
// with a kLateFrame event. Inactive cameras (lost) are not waited for and not reported.
//
// No allocation after construction: pending frames live in fixed rings (`max_pending` per
// camera; a full ring drops its oldest frame, kOverflow), events in a reserved vector.
#include <cstddef>
#include <cstdint>
#include <limits>
#include <memory>
#include <vector>

#include "irmocap/source/frame.h"

namespace irmocap {

enum class SyncKey : uint8_t { kTimestamp = 0, kFrameId = 1 };

struct SynchronizerOptions {
  SyncKey key = SyncKey::kTimestamp;
  int64_t tolerance_ns = 2'000'000;   // kTimestamp: members within this after the set's earliest frame
  int64_t max_wait_ns = 60'000'000;   // host time a set waits for a missing camera
  size_t max_pending = 16;            // frames queued per camera
  bool deliver_incomplete = true;     // false: a set missing an active camera is dropped (counted)
  // kFrameId only: nominal frame period, to re-align the ids of a camera that restarted
  // (its counter starts again) with the others by its timestamps.
  int64_t period_ns = 0;
  void Check() const;  // throws std::invalid_argument
};

struct SyncFrame {
  int64_t timestamp_ns = 0;  // mid-exposure, host clock
  uint64_t frame_id = 0;     // camera frame/trigger id, counted from the same instant on every camera
  int64_t arrival_ns = 0;    // host steady clock when the frame arrived (for the wait deadline)
  std::shared_ptr<FrameBuffer> image;  // the pixels (opaque to the synchronizer)
  std::shared_ptr<const std::vector<Marker2D>> markers2d;  // or a camera node's blobs (opaque too)
  int64_t captured_host_ns = 0;  // opaque: passed through
  uint64_t device_frame_id = 0;  // opaque: the camera's own id, passed through
};

struct SyncedSet {
  int64_t key = 0;               // the anchor: earliest member's timestamp, or the frame id
  std::vector<SyncFrame> frames;  // per camera; only meaningful where present[c]
  std::vector<uint8_t> present;   // per camera: 1 = this camera's frame is in the set
  size_t num_present = 0;
};

enum class SyncEventKind : uint8_t {
  kMissingFrame = 0,  // an active camera had no frame for a delivered (or dropped) set
  kLateFrame = 1,     // a frame came after its instant was delivered, or out of order
  kOverflow = 2,      // a camera's pending ring was full: its oldest frame was dropped
};

struct SyncEvent {
  SyncEventKind kind = SyncEventKind::kMissingFrame;
  int camera = -1;
  int64_t key = 0;  // the set's key (missing) or the frame's key (late, overflow)
};

struct SyncStats {
  uint64_t complete_sets = 0;    // every active camera present
  uint64_t incomplete_sets = 0;  // some active camera missing (delivered or dropped)
  uint64_t dropped_sets = 0;     // incomplete sets not delivered (deliver_incomplete = false)
  uint64_t missing_frames = 0;   // sum over sets of active cameras missing
  uint64_t late_frames = 0;
  uint64_t overflow_frames = 0;
};

class FrameSetSynchronizer {
 public:
  FrameSetSynchronizer(size_t num_cameras, SynchronizerOptions options);

  size_t NumCameras() const { return cameras_.size(); }
  const SynchronizerOptions& options() const { return options_; }

  // Frames of one camera must be added in increasing key order. Returns false if the frame was
  // discarded (late, out of order); its image is released then.
  bool Add(size_t camera, SyncFrame frame);
  // The next set that is ready at host time `now_ns` into `out` (its vectors are reused).
  bool Pop(int64_t now_ns, SyncedSet* out);
  // Host time when the oldest pending set stops waiting (INT64_MAX: nothing pending).
  int64_t NextDeadlineNs() const;

  // A lost camera is not waited for; setting it active again re-aligns its ids (kFrameId).
  void SetActive(size_t camera, bool active);
  bool IsActive(size_t camera) const { return cameras_.at(camera).active; }
  size_t PendingFrames(size_t camera) const { return cameras_.at(camera).count; }

  // Events since the last call, appended to `out`.
  void TakeEvents(std::vector<SyncEvent>* out);
  const SyncStats& Stats() const { return stats_; }
  // Drops every pending frame and forgets the last delivered instant (after a restart).
  void Clear();

 private:
  struct Camera {
    std::vector<SyncFrame> ring;
    size_t head = 0, count = 0;
    bool active = true;
    bool realign = false;       // kFrameId: next frame re-bases the id offset
    int64_t id_offset = 0;      // added to the camera's frame ids
    bool have_last = false;
    int64_t last_key = 0;       // last key added (order check)
    SyncFrame& Head() { return ring[head]; }
    const SyncFrame& Head() const { return ring[head]; }
    void PopHead() {
      ring[head].image.reset();
      ring[head].markers2d.reset();
      head = (head + 1) % ring.size();
      --count;
    }
  };
  int64_t KeyOf(const Camera& camera, const SyncFrame& frame) const;
  int64_t Tolerance() const { return options_.key == SyncKey::kTimestamp ? options_.tolerance_ns : 0; }
  void Emit(SyncEventKind kind, int camera, int64_t key);

  SynchronizerOptions options_;
  std::vector<Camera> cameras_;
  std::vector<int64_t> head_keys_;  // scratch of Pop
  bool have_last_set_ = false;
  int64_t last_set_key_ = 0;
  int64_t last_set_timestamp_ns_ = 0;
  std::vector<SyncEvent> events_;
  size_t events_lost_ = 0;  // beyond the reserved capacity (never grows)
  SyncStats stats_;
};

}  // namespace irmocap
