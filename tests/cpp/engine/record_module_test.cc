// Recording while tracking: a Session with a RecordModule records what the pipeline processed;
// the replayed folder gives the same pixels and the same tracking input. Source specs.
#include "irmocap/engine/record_module.h"

#include <gtest/gtest.h>

#include "irmocap/engine/session.h"
#include "irmocap/source/replay_source.h"
#include "irmocap/source/synthetic.h"
#include "test_scenes.h"

namespace irmocap {
namespace {

uint64_t Hash(const ImageView& image) {
  uint64_t h = 1469598103934665603ULL;
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x) h = (h ^ image.At(x, y)) * 1099511628211ULL;
  return h;
}

std::string MessageOf(const std::function<void()>& fn) {
  try {
    fn();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "(no exception)";
}

TEST(RecordModule, RecordsWhileTrackingAndReplaysTheSameFrames) {
  const auto root = testing::TempFolder("record_module");
  SessionOptions options;
  options.source = "synthetic:cameras=2,width=320,height=240,fps=120,frames=40";
  Session session(options);
  RecorderOptions recorder;
  recorder.wait_when_full = true;  // synthetic: offline, record everything
  auto record = std::make_shared<RecordModule>(root / "take", recorder);
  session.AddModule(record);
  session.EnableIteration();
  session.Start();
  std::vector<std::vector<uint64_t>> live;
  std::vector<size_t> live_markers;
  while (auto fc = session.Next()) {
    live.emplace_back();
    for (size_t c = 0; c < fc->NumCameras(); ++c) live.back().push_back(Hash(fc->Image(c)));
    live_markers.push_back(fc->reconstruction.markers.size());
  }
  const RecorderStatus status = record->Finish();
  EXPECT_EQ(status.written, 40u);
  EXPECT_EQ(status.dropped, 0u);
  EXPECT_GT(live_markers[10], 0u);  // the pipeline really tracked markers

  SessionOptions replay_options;
  replay_options.source = "replay:" + (root / "take").string();
  Session replay(replay_options);
  EXPECT_EQ(replay.rig().Names(), session.rig().Names());
  replay.EnableIteration();
  replay.Start();
  std::vector<std::vector<uint64_t>> replayed;
  std::vector<size_t> replayed_markers;
  while (auto fc = replay.Next()) {
    replayed.emplace_back();
    for (size_t c = 0; c < fc->NumCameras(); ++c) replayed.back().push_back(Hash(fc->Image(c)));
    replayed_markers.push_back(fc->reconstruction.markers.size());
  }
  EXPECT_EQ(replayed, live);
  EXPECT_EQ(replayed_markers, live_markers);
  std::filesystem::remove_all(root);
}

TEST(RecordModule, AnExistingFolderFailsWhenTheModuleIsAdded) {
  const auto root = testing::TempFolder("record_module_exists");
  SessionOptions options;
  options.source = "synthetic:cameras=1,width=64,height=48,frames=2";
  Session session(options);
  const std::string message = MessageOf([&] { session.AddModule(std::make_shared<RecordModule>(root)); });
  EXPECT_NE(message.find("already exists; choose another folder or allow overwrite"), std::string::npos) << message;
  std::filesystem::remove_all(root);
}

TEST(OpenSource, NamesTheSchemesAndTheirErrors) {
  const std::string unknown = MessageOf([] { OpenSource("rtsp://cam", {}); });
  for (const char* scheme : {"\"replay:<session folder>\"", "\"aravis:<id>,<id>\"", "\"v4l2:/dev/video0", "\"synthetic\""})
    EXPECT_NE(unknown.find(scheme), std::string::npos) << unknown;
  EXPECT_NE(MessageOf([] { OpenSource("synthetic:cameras=two", {}); }).find("'cameras=two' is not key=positive number"),
            std::string::npos);
  EXPECT_NE(MessageOf([] { OpenSource("synthetic:colour=1", {}); }).find("unknown key 'colour'"), std::string::npos);
  EXPECT_NE(MessageOf([] { OpenSource("v4l2:", {}); }).find("no device"), std::string::npos);
  SessionOptions options;
  options.source = "v4l2:/dev/video_irmocap_test_missing";
  EXPECT_NE(MessageOf([&] { Session session(options); })
                .find("no V4L2 device /dev/video_irmocap_test_missing: No such file or directory (ls /dev/video*; is "
                      "the camera plugged in / the driver loaded?)"),
            std::string::npos);
}

}  // namespace
}  // namespace irmocap
