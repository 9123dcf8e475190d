// FrameSetSynchronizer: grouping by timestamp within the tolerance and by frame id, waiting for
// a missing camera, late and out-of-order frames, lost cameras, and never a set of two instants.
#include "irmocap/source/frame_set_synchronizer.h"

#include <gtest/gtest.h>

#include <random>

namespace irmocap {
namespace {

constexpr int64_t kMs = 1'000'000;

SyncFrame FrameAt(int64_t t_ns, uint64_t id = 0, int64_t arrival_ns = -1) {
  SyncFrame frame;
  frame.timestamp_ns = t_ns;
  frame.frame_id = id;
  frame.arrival_ns = arrival_ns < 0 ? t_ns : arrival_ns;
  frame.image = std::make_shared<FrameBuffer>(1, 1);
  return frame;
}

SynchronizerOptions TimestampOptions() {
  SynchronizerOptions o;
  o.tolerance_ns = 2 * kMs;
  o.max_wait_ns = 30 * kMs;
  o.period_ns = 10 * kMs;
  return o;
}

std::vector<SyncEvent> Events(FrameSetSynchronizer& sync) {
  std::vector<SyncEvent> events;
  sync.TakeEvents(&events);
  return events;
}

TEST(FrameSetSynchronizer, GroupsFramesWithinTheTolerance) {
  FrameSetSynchronizer sync(3, TimestampOptions());
  SyncedSet set;
  // Instant 0 (jitter up to 1.5 ms between cameras), then instant 10 ms.
  EXPECT_TRUE(sync.Add(0, FrameAt(0)));
  EXPECT_FALSE(sync.Pop(0, &set));  // cameras 1 and 2 may still come
  EXPECT_TRUE(sync.Add(2, FrameAt(1'500'000)));
  EXPECT_FALSE(sync.Pop(1 * kMs, &set));
  EXPECT_TRUE(sync.Add(1, FrameAt(700'000)));
  ASSERT_TRUE(sync.Pop(2 * kMs, &set));
  EXPECT_EQ(set.num_present, 3u);
  EXPECT_EQ(set.key, 0);
  EXPECT_EQ(set.frames[1].timestamp_ns, 700'000);
  EXPECT_EQ(set.frames[2].timestamp_ns, 1'500'000);
  for (const SyncFrame& f : set.frames) EXPECT_NE(f.image, nullptr);
  EXPECT_FALSE(sync.Pop(2 * kMs, &set));
  EXPECT_TRUE(Events(sync).empty());
  EXPECT_EQ(sync.Stats().complete_sets, 1u);
}

TEST(FrameSetSynchronizer, AFrameBeyondTheToleranceStartsTheNextSet) {
  FrameSetSynchronizer sync(2, TimestampOptions());
  SyncedSet set;
  sync.Add(0, FrameAt(0));
  sync.Add(1, FrameAt(3 * kMs));  // 3 ms after: another instant, camera 1 has none for t = 0
  // Camera 1's oldest frame is already later, so its frame for t = 0 was lost: no waiting.
  ASSERT_TRUE(sync.Pop(3 * kMs, &set));
  EXPECT_EQ(set.key, 0);
  EXPECT_EQ(set.present[0], 1);
  EXPECT_EQ(set.present[1], 0);
  EXPECT_EQ(set.frames[1].image, nullptr);
  auto events = Events(sync);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0].kind, SyncEventKind::kMissingFrame);
  EXPECT_EQ(events[0].camera, 1);
  EXPECT_EQ(sync.Stats().incomplete_sets, 1u);
  // The 3 ms frame waits for camera 0's next frame (13 ms is another instant again).
  EXPECT_FALSE(sync.Pop(4 * kMs, &set));
  sync.Add(0, FrameAt(13 * kMs));
  ASSERT_TRUE(sync.Pop(13 * kMs, &set));
  EXPECT_EQ(set.key, 3 * kMs);
  EXPECT_EQ(set.present[0], 0);
  EXPECT_EQ(set.present[1], 1);
}

TEST(FrameSetSynchronizer, WaitsForAMissingCameraAtMostMaxWait) {
  FrameSetSynchronizer sync(2, TimestampOptions());
  SyncedSet set;
  sync.Add(0, FrameAt(100 * kMs, 0, 100 * kMs));
  EXPECT_FALSE(sync.Pop(100 * kMs, &set));
  EXPECT_EQ(sync.NextDeadlineNs(), 130 * kMs);
  EXPECT_FALSE(sync.Pop(129 * kMs, &set));
  ASSERT_TRUE(sync.Pop(130 * kMs, &set));
  EXPECT_EQ(set.num_present, 1u);
  EXPECT_EQ(set.present[1], 0);
  auto events = Events(sync);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0].kind, SyncEventKind::kMissingFrame);
  EXPECT_EQ(events[0].key, 100 * kMs);
  EXPECT_EQ(sync.NextDeadlineNs(), std::numeric_limits<int64_t>::max());
}

TEST(FrameSetSynchronizer, ALateFrameIsDiscardedAndReported) {
  FrameSetSynchronizer sync(2, TimestampOptions());
  SyncedSet set;
  sync.Add(0, FrameAt(0, 0, 0));
  ASSERT_TRUE(sync.Pop(40 * kMs, &set));  // camera 1 never came in time
  Events(sync);
  auto late = FrameAt(1 * kMs, 0, 41 * kMs);
  std::weak_ptr<FrameBuffer> image = late.image;
  EXPECT_FALSE(sync.Add(1, std::move(late)));
  EXPECT_TRUE(image.expired());  // its buffer is released, not kept
  auto events = Events(sync);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0].kind, SyncEventKind::kLateFrame);
  EXPECT_EQ(events[0].camera, 1);
  EXPECT_EQ(sync.Stats().late_frames, 1u);
  EXPECT_EQ(sync.PendingFrames(1), 0u);
  // Out of order within one camera is refused too.
  EXPECT_TRUE(sync.Add(0, FrameAt(20 * kMs)));
  EXPECT_FALSE(sync.Add(0, FrameAt(15 * kMs)));
  EXPECT_EQ(sync.Stats().late_frames, 2u);
}

TEST(FrameSetSynchronizer, IncompleteSetsCanBeDropped) {
  SynchronizerOptions o = TimestampOptions();
  o.deliver_incomplete = false;
  FrameSetSynchronizer sync(2, o);
  SyncedSet set;
  sync.Add(0, FrameAt(0));
  sync.Add(0, FrameAt(10 * kMs));
  sync.Add(1, FrameAt(10 * kMs + 500'000));
  ASSERT_TRUE(sync.Pop(11 * kMs, &set));  // the t = 0 set is dropped, t = 10 ms comes out
  EXPECT_EQ(set.key, 10 * kMs);
  EXPECT_EQ(set.num_present, 2u);
  EXPECT_EQ(sync.Stats().dropped_sets, 1u);
  EXPECT_EQ(sync.Stats().complete_sets, 1u);
}

TEST(FrameSetSynchronizer, AnInactiveCameraIsNotWaitedForNorReported) {
  FrameSetSynchronizer sync(2, TimestampOptions());
  SyncedSet set;
  sync.SetActive(1, false);
  sync.Add(0, FrameAt(0));
  ASSERT_TRUE(sync.Pop(0, &set));  // immediately: camera 1 is lost
  EXPECT_EQ(set.present[1], 0);
  EXPECT_TRUE(Events(sync).empty());
  EXPECT_EQ(sync.Stats().complete_sets, 1u);
  sync.SetActive(1, true);
  sync.Add(0, FrameAt(10 * kMs));
  EXPECT_FALSE(sync.Pop(10 * kMs, &set));  // waited for again
  sync.Add(1, FrameAt(10 * kMs + 100'000));
  ASSERT_TRUE(sync.Pop(10 * kMs, &set));
  EXPECT_EQ(set.num_present, 2u);
}

TEST(FrameSetSynchronizer, GroupsByFrameIdCountedFromEachCamerasFirstFrame) {
  SynchronizerOptions o;
  o.key = SyncKey::kFrameId;
  o.max_wait_ns = 30 * kMs;
  o.period_ns = 10 * kMs;
  FrameSetSynchronizer sync(2, o);
  SyncedSet set;
  // Camera 0 counts from 500, camera 1 from 65000; the timestamps disagree by 4 ms (ids rule).
  for (int k = 0; k < 3; ++k) {
    sync.Add(0, FrameAt(k * 10 * kMs, 500 + k));
    sync.Add(1, FrameAt(k * 10 * kMs + 4 * kMs, 65000 + k));
  }
  for (int k = 0; k < 3; ++k) {
    ASSERT_TRUE(sync.Pop(30 * kMs, &set)) << k;
    EXPECT_EQ(set.key, k);
    EXPECT_EQ(set.num_present, 2u);
    EXPECT_EQ(set.frames[0].frame_id, 500u + k);
    EXPECT_EQ(set.frames[1].frame_id, 65000u + k);
  }
  // Camera 1 skips id 65003 (a lost frame): set 3 goes out without it, set 4 is whole again.
  sync.Add(0, FrameAt(30 * kMs, 503));
  sync.Add(0, FrameAt(40 * kMs, 504));
  sync.Add(1, FrameAt(44 * kMs, 65004));
  ASSERT_TRUE(sync.Pop(45 * kMs, &set));
  EXPECT_EQ(set.key, 3);
  EXPECT_EQ(set.present[1], 0);
  ASSERT_TRUE(sync.Pop(45 * kMs, &set));
  EXPECT_EQ(set.key, 4);
  EXPECT_EQ(set.num_present, 2u);
  // Camera 1 restarts (counter from 7): re-aligned by its timestamp, 2 periods after set 4.
  sync.SetActive(1, false);
  sync.SetActive(1, true);
  sync.Add(0, FrameAt(50 * kMs, 505));
  sync.Add(0, FrameAt(60 * kMs, 506));
  sync.Add(1, FrameAt(60 * kMs + 300'000, 7));
  ASSERT_TRUE(sync.Pop(61 * kMs, &set));
  EXPECT_EQ(set.key, 5);
  EXPECT_EQ(set.present[1], 0);
  ASSERT_TRUE(sync.Pop(61 * kMs, &set));
  EXPECT_EQ(set.key, 6);
  EXPECT_EQ(set.num_present, 2u);
  EXPECT_EQ(set.frames[1].frame_id, 7u);
}

TEST(FrameSetSynchronizer, AFullRingDropsItsOldestFrame) {
  SynchronizerOptions o = TimestampOptions();
  o.max_pending = 3;
  o.max_wait_ns = 1'000 * kMs;
  FrameSetSynchronizer sync(2, o);
  for (int k = 0; k < 4; ++k) sync.Add(0, FrameAt(k * 10 * kMs));
  EXPECT_EQ(sync.PendingFrames(0), 3u);
  auto events = Events(sync);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0].kind, SyncEventKind::kOverflow);
  EXPECT_EQ(events[0].key, 0);
}

// Random jitter, drops and delays: every delivered set spans at most the tolerance, keys
// increase, and every frame is delivered once or reported (missing, late, overflow).
TEST(FrameSetSynchronizer, NeverMixesInstantsUnderJitterDropsAndDelays) {
  SynchronizerOptions o = TimestampOptions();
  const size_t cameras = 4;
  FrameSetSynchronizer sync(cameras, o);
  std::mt19937 rng(7);
  std::uniform_int_distribution<int64_t> jitter(-900'000, 900'000);   // camera clocks: +-0.9 ms
  std::uniform_int_distribution<int64_t> delay(0, 45 * kMs);          // delivery delay up to 45 ms
  std::uniform_real_distribution<double> u(0.0, 1.0);
  struct Pending {
    int64_t arrival;
    size_t camera;
    SyncFrame frame;
  };
  std::vector<Pending> in_flight;
  size_t added = 0, refused = 0, delivered = 0;
  SyncedSet set;
  int64_t last_key = std::numeric_limits<int64_t>::min();
  std::vector<int64_t> last_arrival(cameras, 0);
  auto drain = [&](int64_t now) {
    while (sync.Pop(now, &set)) {
      EXPECT_GT(set.key, last_key);
      last_key = set.key;
      int64_t lo = std::numeric_limits<int64_t>::max(), hi = std::numeric_limits<int64_t>::min();
      for (size_t c = 0; c < cameras; ++c) {
        if (!set.present[c]) continue;
        ++delivered;
        lo = std::min(lo, set.frames[c].timestamp_ns);
        hi = std::max(hi, set.frames[c].timestamp_ns);
      }
      ASSERT_GT(set.num_present, 0u);
      EXPECT_LE(hi - lo, o.tolerance_ns) << "a set mixes two instants";
      EXPECT_EQ(lo, set.key);
    }
  };
  for (int k = 0; k < 2000; ++k) {
    const int64_t t = k * 10 * kMs;
    for (size_t c = 0; c < cameras; ++c) {
      if (u(rng) < 0.05) continue;  // dropped by the camera
      // Frames of one camera arrive in order: never before the camera's previous one.
      const int64_t arrival = std::max(t + delay(rng), last_arrival[c]);
      last_arrival[c] = arrival;
      in_flight.push_back({arrival, c, FrameAt(t + jitter(rng), 0, arrival)});
    }
    std::stable_sort(in_flight.begin(), in_flight.end(), [](const Pending& a, const Pending& b) { return a.arrival < b.arrival; });
    size_t i = 0;
    for (; i < in_flight.size() && in_flight[i].arrival <= t; ++i) {
      drain(in_flight[i].arrival);
      ++added;
      if (!sync.Add(in_flight[i].camera, std::move(in_flight[i].frame))) ++refused;
    }
    in_flight.erase(in_flight.begin(), in_flight.begin() + static_cast<ptrdiff_t>(i));
    drain(t);
  }
  drain(std::numeric_limits<int64_t>::max() / 2);
  const SyncStats& s = sync.Stats();
  EXPECT_EQ(refused, s.late_frames);
  size_t pending = 0;
  for (size_t c = 0; c < cameras; ++c) pending += sync.PendingFrames(c);
  EXPECT_EQ(pending, 0u);
  EXPECT_EQ(added, delivered + s.late_frames + s.overflow_frames);
  EXPECT_GT(s.complete_sets, 1000u);  // most instants come out whole despite the delays
  EXPECT_GT(s.late_frames, 0u);       // delays beyond max_wait do happen here
}

TEST(FrameSetSynchronizer, RejectsAToleranceOfHalfAPeriodOrMore) {
  SynchronizerOptions o = TimestampOptions();
  o.tolerance_ns = 5 * kMs;
  EXPECT_THROW(FrameSetSynchronizer(2, o), std::invalid_argument);
  o.tolerance_ns = -1;
  o.period_ns = 0;
  EXPECT_THROW(FrameSetSynchronizer(2, o), std::invalid_argument);
}

}  // namespace
}  // namespace irmocap
