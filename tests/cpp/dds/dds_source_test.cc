// The dds: source's spec, and a camera node and the source in one process (two DDS participants on
// a private domain, loopback only): the blobs arrive as the node's detector found them.
#include "irmocap/dds/dds_source.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <thread>

#include "irmocap/dds/camera_node.h"
#include "irmocap/detect/marker2d.h"
#include "irmocap/skeleton/synthetic_actor.h"
#include "irmocap/source/synthetic.h"
#include "test_scenes.h"

namespace irmocap {
namespace {

using namespace std::chrono_literals;

std::string MessageOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

TEST(DdsSpec, ParsesKeysAndSaysWhatIsWrong) {
  const DdsSourceOptions o = ParseDdsSpec("domain=7?cameras=cam0,cam1&loss_ms=150&sync=frame_id&wait_ms=20&fps=240");
  EXPECT_EQ(o.domain, 7);
  EXPECT_EQ(o.cameras, (std::vector<std::string>{"cam0", "cam1"}));
  EXPECT_EQ(o.loss_timeout_ns, 150'000'000);
  EXPECT_EQ(o.sync.key, SyncKey::kFrameId);
  EXPECT_EQ(o.sync.max_wait_ns, 20'000'000);
  EXPECT_EQ(o.fps, 240.0);
  EXPECT_NE(MessageOf([] { ParseDdsSpec("cameras=cam0"); }).find("name the domain"), std::string::npos);
  EXPECT_NE(MessageOf([] { ParseDdsSpec("domain=3"); }).find("name the cameras"), std::string::npos);
  EXPECT_NE(MessageOf([] { ParseDdsSpec("domain=3?cameras=a,a"); }).find("named twice"), std::string::npos);
  EXPECT_NE(MessageOf([] { ParseDdsSpec("domain=300?cameras=a"); }).find("0..232"), std::string::npos);
  EXPECT_NE(MessageOf([] { ParseDdsSpec("domain=3?cameras=a&colour=1"); }).find("unknown key 'colour'"),
            std::string::npos);
  EXPECT_NE(MessageOf([] { ParseDdsSpec("domain=3?cameras=a&sync=when"); }).find("timestamp or frame_id"),
            std::string::npos);
}

// How late a node's sets went out, as percentiles of 10 us bins (the bench's node columns).
TEST(CameraNodeStats, PercentilesOfHowLateTheSetsWentOut) {
  CameraNodeStats stats;
  EXPECT_EQ(stats.BehindPercentileNs(0.5), 0);  // no sets
  stats.behind_histogram.assign(10'001, 0);
  stats.behind_histogram[0] = 50;      // 0..10 us
  stats.behind_histogram[3] = 49;      // 30..40 us
  stats.behind_histogram[10'000] = 1;  // beyond 100 ms
  EXPECT_EQ(stats.BehindPercentileNs(0.0), 10'000);
  EXPECT_EQ(stats.BehindPercentileNs(0.50), 10'000);
  EXPECT_EQ(stats.BehindPercentileNs(0.51), 40'000);
  EXPECT_EQ(stats.BehindPercentileNs(0.99), 40'000);
  EXPECT_EQ(stats.BehindPercentileNs(1.0), 100'010'000);
}

TEST(DdsSource, DeliversTheBlobsANodeDetected) {
  // Loopback only, unicast discovery (tests/python/dds_helpers.py has the same configuration).
  ::setenv("CYCLONEDDS_URI",
           "<CycloneDDS><Domain id='any'><General><Interfaces><NetworkInterface name='lo'/></Interfaces>"
           "<AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto</ParticipantIndex>"
           "<MaxAutoParticipantIndex>40</MaxAutoParticipantIndex><Peers><Peer address='127.0.0.1'/></Peers>"
           "</Discovery></Domain></CycloneDDS>",
           1);
  const int domain = 100 + static_cast<int>(::getpid() % 120);
  const Rig rig = testing::ThesisRig(2);
  SyntheticScene scene;
  scene.fps = 100.0;
  for (int f = 0; f < 20; ++f) scene.markers_in_world.push_back(testing::RandomMarkers(12, 40 + f));
  // What the node's detector finds, for comparison: the same frames through a local detector.
  std::vector<std::vector<std::vector<Marker2D>>> expected;
  {
    SyntheticSource local(rig, scene, SyntheticOptions{});
    local.Open();
    local.Start();
    BlobDetector detector;
    while (auto set = local.WaitForFrameSet(1s)) {
      expected.emplace_back(2);
      for (size_t c = 0; c < 2; ++c) detector.Detect(set->frames[c].image, &rig[c].model, &expected.back()[c]);
    }
  }
  ASSERT_EQ(expected.size(), 20u);

  DdsSourceOptions options = ParseDdsSpec("domain=" + std::to_string(domain) + "?cameras=cam0,cam1&start_ms=20000");
  DdsSource source(options, SourceOptions{});
  source.Open();
  source.Start();
  std::thread node_thread([&] {
    CameraNodeOptions node_options;
    node_options.domain = domain;
    node_options.wait_for_solver_s = 20.0;
    CameraNode node(std::make_unique<SyntheticSource>(rig, scene, SyntheticOptions{}), rig, node_options);
    node.Run(nullptr);
  });
  size_t sets = 0;
  while (true) {
    auto set = source.WaitForFrameSet(100ms);
    if (!set) {
      if (source.Finished()) break;
      continue;
    }
    ASSERT_LT(sets, expected.size());
    for (size_t c = 0; c < 2; ++c) {
      ASSERT_TRUE(set->frames[c].valid && set->frames[c].markers2d != nullptr && set->frames[c].image.empty());
      const auto& got = *set->frames[c].markers2d;
      ASSERT_EQ(got.size(), expected[sets][c].size()) << "set " << sets << " camera " << c;
      for (size_t i = 0; i < got.size(); ++i) {
        const Marker2D& want = expected[sets][c][i];
        EXPECT_EQ(got[i].pixel, want.pixel);
        EXPECT_EQ(got[i].area_px, want.area_px);
        EXPECT_EQ(got[i].flux, want.flux);
        EXPECT_EQ(got[i].roundness, want.roundness);
        EXPECT_EQ(got[i].merged, want.merged);
        EXPECT_EQ(got[i].uncertainty_px, want.uncertainty_px);
      }
      EXPECT_EQ(set->frames[c].timestamp_ns, static_cast<int64_t>(sets) * 10'000'000);
    }
    ++sets;
  }
  node_thread.join();
  EXPECT_EQ(sets, expected.size());
  EXPECT_EQ(source.Stats().late_frames, 0u);
  EXPECT_EQ(source.Stats().incomplete_sets, 0u);
}

}  // namespace
}  // namespace irmocap
