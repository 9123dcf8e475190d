#include "irmocap/engine/session.h"

#include <gtest/gtest.h>

#include <fstream>
#include <thread>

#include "alloc_counter.h"
#include "irmocap/source/session_writer.h"
#include "irmocap/source/synthetic.h"
#include "irmocap/util/check.h"
#include "test_scenes.h"

namespace irmocap {
namespace {

using namespace std::chrono_literals;

class SessionTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    folder_ = new std::filesystem::path(testing::TempFolder("session"));
    SyntheticScene scene;
    scene.fps = 100.0;
    for (int f = 0; f < 30; ++f) scene.markers_in_world.push_back(testing::RandomMarkers(15, 300 + f));
    WriteSyntheticSession(*folder_ / "rec", testing::ThesisRig(2), scene, SyntheticOptions{});
  }
  static void TearDownTestSuite() {
    std::filesystem::remove_all(*folder_);
    delete folder_;
  }
  static std::string Source() { return "replay:" + (*folder_ / "rec").string(); }
  static std::filesystem::path* folder_;
};
std::filesystem::path* SessionTest::folder_ = nullptr;

class OrderModule : public Module {
 public:
  std::string Name() const override { return "order"; }
  void Process(FrameContext& frame) override {
    indices.push_back(frame.index);
    saw_markers += !frame.reconstruction.markers.empty();
  }
  std::vector<uint64_t> indices;
  int saw_markers = 0;
};

class ThrowingModule : public Module {
 public:
  std::string Name() const override { return "thrower"; }
  void Process(FrameContext& frame) override {
    if (frame.index == 3) throw std::runtime_error("boom");
  }
};

TEST_F(SessionTest, ModulesSeeEveryFrameInOrderAfterTheBuiltInStages) {
  Session session(SessionOptions{.source = Source()});
  auto order = std::make_shared<OrderModule>();
  session.AddModule(order);
  session.Start();
  session.Wait();
  ASSERT_EQ(order->indices.size(), 30u);
  for (size_t i = 0; i < 30; ++i) EXPECT_EQ(order->indices[i], i);
  EXPECT_EQ(order->saw_markers, 30);
  EXPECT_EQ(session.pipeline().ModuleNames(), (std::vector<std::string>{"detect", "reconstruct", "drift", "order"}));
}

// Polls `done` for up to 10 s (generous: the machine is shared); structural, not timed.
template <typename Predicate>
bool Eventually(Predicate done) {
  for (int i = 0; i < 1000 && !done(); ++i) std::this_thread::sleep_for(10ms);
  return done();
}

TEST_F(SessionTest, PausedTakesNoFrameButStepsAndResumesInOrder) {
  Session session(SessionOptions{.source = Source()});
  auto order = std::make_shared<OrderModule>();
  session.AddModule(order);
  session.SetPaused(true);
  session.Start();
  std::this_thread::sleep_for(100ms);
  EXPECT_EQ(session.Stats().frames_processed, 0u) << "a paused pipeline took a frame";
  session.Step(3);
  ASSERT_TRUE(Eventually([&] { return session.Stats().frames_processed >= 3; }));
  std::this_thread::sleep_for(100ms);
  EXPECT_EQ(session.Stats().frames_processed, 3u) << "a step of 3 let more frames through";
  EXPECT_FALSE(session.Finished());
  session.SetPaused(false);
  session.Wait();
  EXPECT_TRUE(session.Finished());
  ASSERT_EQ(order->indices.size(), 30u);
  for (size_t i = 0; i < 30; ++i) EXPECT_EQ(order->indices[i], i);
}

TEST_F(SessionTest, PacingChangesWhileRunningAndRejectsABadSpeed) {
  Session session(SessionOptions{.source = Source(), .paced = true, .speed = 0.05});  // 5 frames/s
  auto order = std::make_shared<OrderModule>();
  session.AddModule(order);
  session.Start();
  session.SetPacing(false, 1.0);  // the rest as fast as possible: 30 frames would take 6 s paced
  EXPECT_FALSE(session.source().Paced());
  EXPECT_THROW(session.SetPacing(true, 0.0), std::invalid_argument);
  session.Wait();
  EXPECT_EQ(order->indices.size(), 30u);
}

TEST_F(SessionTest, IterationIsLosslessAndCarriesTimingsAndMarkers) {
  Session session(SessionOptions{.source = Source()});
  session.EnableIteration();
  session.Start();
  uint64_t expected = 0;
  while (auto fc = session.Next()) {
    EXPECT_EQ(fc->index, expected++);
    EXPECT_EQ(fc->module_ns.size(), 3u);  // detect, reconstruct, drift
    EXPECT_GT(fc->module_ns[0], 0);
    EXPECT_EQ(fc->timestamps_ns[0], static_cast<int64_t>(fc->index) * 10'000'000);
    EXPECT_GE(fc->reconstruction.markers.size(), 10u);
    EXPECT_EQ(fc->Image(1).width, 640);
  }
  EXPECT_EQ(expected, 30u);
}

TEST_F(SessionTest, ReplayIsBitIdenticalAcrossRuns) {
  auto run = [&] {
    std::vector<double> out;
    Session session(SessionOptions{.source = Source()});
    session.EnableIteration();
    session.Start();
    while (auto fc = session.Next()) {
      for (const Marker3D& m : fc->reconstruction.markers) {
        out.insert(out.end(), {m.position.x, m.position.y, m.position.z, m.reprojection_error_px});
      }
    }
    return out;
  };
  const auto a = run(), b = run();
  ASSERT_FALSE(a.empty());
  EXPECT_EQ(a, b);  // exact, not approximate
}

TEST_F(SessionTest, ASlowCallbackDoesNotSlowThePipelineAndItsDropsAreCounted) {
  SessionOptions options{.source = Source()};
  options.callback_queue = 2;
  Session session(options);
  std::vector<uint64_t> seen;
  session.OnFrame([&](const FrameContext& fc) {
    seen.push_back(fc.index);
    std::this_thread::sleep_for(30ms);
  });
  auto order = std::make_shared<OrderModule>();
  session.AddModule(order);
  const auto start = std::chrono::steady_clock::now();
  session.Start();
  while (order->indices.size() < 30 && std::chrono::steady_clock::now() - start < 10s) std::this_thread::sleep_for(1ms);
  const auto pipeline_time = std::chrono::steady_clock::now() - start;
  session.Wait();
  const SessionStats stats = session.Stats();
  EXPECT_EQ(stats.frames_processed, 30u);
  EXPECT_LT(pipeline_time, 30 * 30ms / 2) << "the pipeline finished long before the callback could have";
  EXPECT_GT(stats.callback_dropped, 0u);
  EXPECT_EQ(stats.callback_delivered + stats.callback_dropped, 30u);
  EXPECT_TRUE(std::is_sorted(seen.begin(), seen.end()));
  EXPECT_EQ(seen.back(), 29u) << "drop-oldest: the newest frame is always delivered";
}

TEST_F(SessionTest, AThrowingModuleBecomesAnEventNotACrash) {
  Session session(SessionOptions{.source = Source()});
  session.AddModule(std::make_shared<ThrowingModule>());
  session.EnableIteration();
  session.Start();
  int events = 0;
  while (auto fc = session.Next()) {
    for (const Event& e : fc->events) {
      EXPECT_EQ(e.kind, EventKind::kModuleError);
      EXPECT_NE(e.message.find("thrower: boom"), std::string::npos);
      ++events;
    }
  }
  EXPECT_EQ(events, 1);
}

TEST_F(SessionTest, ARigThatDoesNotMatchTheSessionIsNamed) {
  const auto rig_path = *folder_ / "other_rig.toml";
  Rig other = testing::ThesisRig(2);
  other[1].name = "side";
  other.Save(rig_path);
  try {
    Session session(SessionOptions{.rig = rig_path.string(), .source = Source()});
    FAIL();
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find("has no camera 'cam1'"), std::string::npos) << e.what();
  }
  EXPECT_THROW(Session(SessionOptions{.source = "gige:foo"}), std::invalid_argument);
}

TEST_F(SessionTest, ACorruptImageSurfacesFromWaitWithTheFileName) {
  const auto broken = *folder_ / "broken";
  std::filesystem::copy(*folder_ / "rec", broken, std::filesystem::copy_options::recursive);
  std::ofstream(broken / "cam0" / "000010.png", std::ios::trunc) << "garbage";
  Session session(SessionOptions{.source = "replay:" + broken.string()});
  session.Start();
  try {
    session.Wait();
    FAIL();
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find("cam0/000010.png"), std::string::npos) << e.what();
  }
}

TEST_F(SessionTest, SyntheticSourceRunsWithoutFiles) {
  SyntheticScene scene;
  for (int f = 0; f < 5; ++f) scene.markers_in_world.push_back(testing::RandomMarkers(10, f));
  const Rig rig = testing::ThesisRig(4);
  Session session(std::make_unique<SyntheticSource>(rig, scene, SyntheticOptions{}), rig);
  session.EnableIteration();
  session.Start();
  int frames = 0;
  while (auto fc = session.Next()) {
    ++frames;
    EXPECT_GE(fc->reconstruction.markers.size(), 9u);
  }
  EXPECT_EQ(frames, 5);
}

}  // namespace
}  // namespace irmocap

namespace irmocap {
namespace {

TEST_F(SessionTest, NoAllocationPerFrameAfterWarmUpFromSourceToConsumer) {
  // The simulator source, detection, reconstruction, pools and queues: once buffers have grown
  // to the scene's size (the first pass over 20 distinct frames), a frame costs no heap
  // allocation anywhere in the process.
  SyntheticScene scene;
  for (int f = 0; f < 60; ++f) scene.markers_in_world.push_back(testing::RandomMarkers(30, 700 + f % 20));
  const Rig rig = testing::ThesisRig(3);
  Session session(std::make_unique<SyntheticSource>(rig, scene, SyntheticOptions{}), rig);
  session.EnableIteration();
  session.Start();
  long at_warm = 0, at_end = 0;
  while (auto fc = session.Next()) {
    if (fc->index == 25) at_warm = testing::g_allocations.load();
    if (fc->index == 55) at_end = testing::g_allocations.load();
  }
  EXPECT_GT(at_warm, 0);
  EXPECT_EQ(at_end - at_warm, 0) << "allocations during 30 frames";
}

}  // namespace
}  // namespace irmocap
