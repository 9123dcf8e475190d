// The Recorder: lossless round trip through the replay source, drops and their notes, the PNG
// writer's files, no allocation per frame after warm-up, and the refusals.
#include "irmocap/source/recorder.h"

#include <gtest/gtest.h>

#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <thread>

#include "alloc_counter.h"
#include "irmocap/source/png_writer.h"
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

std::string ReadText(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

void WriteText(const std::filesystem::path& path, const std::string& text) { std::ofstream(path) << text; }

template <typename Action>
void ExpectFileError(Action action, const std::string& part) {
  try {
    action();
    ADD_FAILURE() << "no FileError (expected one saying '" << part << "')";
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
  }
}

Rig SmallRig(int cameras, int width = 160, int height = 120) {
  ThesisRigOptions o;
  o.width = width;
  o.height = height;
  o.focal_px = 620.0 * width / 640.0;
  return ThesisRig(cameras, o);
}

SyntheticScene Scene(int frames) {
  SyntheticScene scene;
  scene.fps = 120.0;
  for (int f = 0; f < frames; ++f) scene.markers_in_world.push_back(testing::RandomMarkers(30, 100 + f));
  return scene;
}

// Every frame set of a source: pixel hashes [frame][camera] and timestamps.
struct Capture {
  std::vector<std::vector<uint64_t>> hashes;
  std::vector<std::vector<int64_t>> t_ns;
};

TEST(PngWriter, WritesStandardPngThatOpenCvReadsBack) {
  FrameBuffer image(37, 11);
  for (size_t i = 0; i < image.pixels.size(); ++i) image.pixels[i] = static_cast<uint8_t>(i * 7);
  PngWriter writer;
  const auto folder = testing::TempFolder("png_writer");
  for (int level : {0, 1, 6}) {
    const std::string path = (folder / ("l" + std::to_string(level) + ".png")).string();
    const size_t bytes = writer.Write(path.c_str(), image.View(), level);
    EXPECT_EQ(bytes, std::filesystem::file_size(path));
    const cv::Mat back = cv::imread(path, cv::IMREAD_UNCHANGED);
    ASSERT_EQ(back.type(), CV_8UC1) << path;
    ASSERT_EQ(back.cols, 37);
    ASSERT_EQ(back.rows, 11);
    EXPECT_EQ(0, std::memcmp(back.data, image.pixels.data(), image.pixels.size())) << path;
  }
  // Unwritable place: the message names the file and the reason.
  try {
    writer.Write("/nonexistent_irmocap_dir/x.png", image.View(), 1);
    FAIL() << "no error";
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent_irmocap_dir/x.png: cannot create the image file: No such file"),
              std::string::npos)
        << e.what();
  }
  std::filesystem::remove_all(folder);
}

Capture Drain(FrameSource& source) {
  Capture capture;
  source.Open();
  source.Start();
  while (auto set = source.WaitForFrameSet(std::chrono::seconds(20))) {
    capture.hashes.emplace_back();
    capture.t_ns.emplace_back();
    for (const Frame& f : set->frames) {
      capture.hashes.back().push_back(Hash(f.image));
      capture.t_ns.back().push_back(f.timestamp_ns);
    }
  }
  source.Stop();
  return capture;
}

void RoundTrip(ImageStorage storage) {
  const Rig rig = SmallRig(2);
  const SyntheticScene scene = Scene(25);
  const auto root = testing::TempFolder(storage == ImageStorage::kPng ? "recorder_png" : "recorder_ffv1");
  const auto folder = root / "take";
  Capture captured;
  {
    SyntheticSource source(rig, scene, SyntheticOptions{});
    source.Open();
    RecorderOptions options;
    options.storage = storage;
    options.wait_when_full = true;  // an offline source: record everything
    options.queue_frames = 4;
    Recorder recorder(folder, rig, scene.fps, options);
    source.Start();
    while (auto set = source.WaitForFrameSet(std::chrono::seconds(20))) {
      captured.hashes.emplace_back();
      captured.t_ns.emplace_back();
      for (const Frame& f : set->frames) {
        captured.hashes.back().push_back(Hash(f.image));
        captured.t_ns.back().push_back(f.timestamp_ns);
      }
      EXPECT_TRUE(recorder.Offer(set));
    }
    const RecorderStatus status = recorder.Finish();
    EXPECT_TRUE(status.finished);
    EXPECT_FALSE(status.stopped_early) << status.error;
    EXPECT_EQ(status.written, 25u);
    EXPECT_EQ(status.dropped, 0u);
    EXPECT_EQ(status.writer_cpu_s.size(), 2u);  // one writer per camera on 2+ cores
  }
  EXPECT_FALSE(std::filesystem::exists(folder.string() + ".partial"));
  EXPECT_FALSE(std::filesystem::exists(folder / ".reserve"));
  EXPECT_FALSE(std::filesystem::exists(folder / "dropped.csv"));
  ReplaySource replay(folder);
  const Capture replayed = Drain(replay);
  EXPECT_EQ(replay.Info().frame_count, 25u);
  EXPECT_TRUE(replay.Info().stopped.empty());
  ASSERT_EQ(replayed.hashes.size(), captured.hashes.size());
  EXPECT_EQ(replayed.hashes, captured.hashes);  // bit for bit
  EXPECT_EQ(replayed.t_ns, captured.t_ns);
  std::filesystem::remove_all(root);
}

TEST(Recorder, PngRecordingReplaysBitForBit) { RoundTrip(ImageStorage::kPng); }
TEST(Recorder, Ffv1RecordingReplaysBitForBit) { RoundTrip(ImageStorage::kFfv1); }

// Frame sets made by hand (index, validity), on one shared buffer per camera.
std::vector<std::shared_ptr<FrameSet>> HandSets(const Rig& rig, const std::vector<uint64_t>& indices,
                                                std::vector<std::shared_ptr<FrameBuffer>>* buffers) {
  for (const Camera& c : rig.cameras()) {
    auto buffer = std::make_shared<FrameBuffer>(c.model.width, c.model.height);
    for (size_t i = 0; i < buffer->pixels.size(); ++i) buffer->pixels[i] = static_cast<uint8_t>(i % 13);
    buffers->push_back(buffer);
  }
  std::vector<std::shared_ptr<FrameSet>> sets;
  for (uint64_t index : indices) {
    auto set = std::make_shared<FrameSet>();
    set->index = index;
    for (size_t c = 0; c < rig.size(); ++c) {
      Frame f;
      f.index = index;
      f.timestamp_ns = static_cast<int64_t>(index) * 1000 + static_cast<int64_t>(c);
      f.valid = true;
      f.buffer = (*buffers)[c];
      f.image = (*buffers)[c]->View();
      set->frames.push_back(f);
    }
    sets.push_back(set);
  }
  return sets;
}

TEST(Recorder, SourceGapsAndMissingImagesAreNotedInDroppedCsv) {
  const Rig rig = SmallRig(2, 32, 16);
  const auto root = testing::TempFolder("recorder_notes");
  std::vector<std::shared_ptr<FrameBuffer>> buffers;
  auto sets = HandSets(rig, {0, 1, 4, 5}, &buffers);  // the source lost 2 and 3
  sets[3]->frames[1].valid = false;                   // cam1 delivered nothing for index 5:
  sets[3]->frames[1].image = {};                      // a live source leaves no image
  sets[3]->frames[1].buffer.reset();
  RecorderOptions options;
  options.wait_when_full = true;
  {
    Recorder recorder(root / "take", rig, 100.0, options);
    for (auto& set : sets) EXPECT_TRUE(recorder.Offer(set));
    const RecorderStatus status = recorder.Finish();
    EXPECT_EQ(status.written, 4u);
    EXPECT_EQ(status.source_lost, 2u);
    EXPECT_EQ(status.blank_images, 1u);
  }
  EXPECT_EQ(ReadText(root / "take" / "dropped.csv"),
            "recorded_frame,source_frame,camera,reason\n2,2,*,source_lost\n2,3,*,source_lost\n3,5," + rig[1].name +
                ",no_image\n");
  const SessionInfo info = SessionInfo::Load(root / "take");
  EXPECT_EQ(info.dropped_frames, 3u);
  EXPECT_EQ(info.dropped_file, "dropped.csv");
  EXPECT_EQ(info.frame_count, 4u);
  EXPECT_EQ(info.timestamps_ns[2][1], 4001);  // source index 4, camera 1
  EXPECT_EQ(info.blank_images, (std::vector<std::pair<uint64_t, size_t>>{{3, 1}}));

  // The missing image was stored black and comes back missing: the replay is the live input again.
  const cv::Mat black = cv::imread((root / "take" / rig[1].name / "000003.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(black.type(), CV_8UC1);
  EXPECT_EQ(cv::countNonZero(black), 0);
  ReplaySource replay(root / "take");
  replay.Open();
  replay.Start();
  std::vector<std::vector<bool>> present;
  while (auto set = replay.WaitForFrameSet(std::chrono::seconds(20))) {
    present.emplace_back();
    for (const Frame& f : set->frames) {
      present.back().push_back(f.valid);
      EXPECT_EQ(f.valid, !f.image.empty());
    }
  }
  replay.Stop();
  EXPECT_EQ(present, (std::vector<std::vector<bool>>{{true, true}, {true, true}, {true, true}, {true, false}}));

  // A damaged dropped.csv is named with its line; a missing one says what to do.
  WriteText(root / "take" / "dropped.csv", "recorded_frame,source_frame,camera,reason\n3,5,nosuchcam,no_image\n");
  ExpectFileError([&] { SessionInfo::Load(root / "take"); }, "dropped.csv:2: camera 'nosuchcam' is not in");
  WriteText(root / "take" / "dropped.csv", "recorded_frame,source_frame,camera,reason\n9,5," + rig[1].name + ",no_image\n");
  ExpectFileError([&] { SessionInfo::Load(root / "take"); }, "dropped.csv:2: recorded_frame '9' is not a frame");
  std::filesystem::remove(root / "take" / "dropped.csv");
  ExpectFileError([&] { SessionInfo::Load(root / "take"); }, "names this file but it is missing");
  std::filesystem::remove_all(root);
}

TEST(Recorder, AFullQueueDropsForTheRecordingAndNotesEveryDrop) {
  // Large images at the slowest deflate level and a one-frame queue: the writers cannot keep up
  // with sets offered in a tight loop, so Offer must drop rather than wait.
  const Rig rig = SmallRig(1, 1280, 1024);
  const auto root = testing::TempFolder("recorder_full_queue");
  std::vector<std::shared_ptr<FrameBuffer>> buffers;
  std::vector<uint64_t> indices;
  for (uint64_t i = 0; i < 40; ++i) indices.push_back(i);
  auto sets = HandSets(rig, indices, &buffers);
  for (size_t i = 0; i < buffers[0]->pixels.size(); ++i) buffers[0]->pixels[i] = static_cast<uint8_t>((i * 2654435761u) >> 24);
  RecorderOptions options;
  options.queue_frames = 1;
  options.png_level = 12;
  options.adaptive_png = false;
  uint64_t accepted = 0;
  RecorderStatus status;
  {
    Recorder recorder(root / "take", rig, 100.0, options);
    for (auto& set : sets) accepted += recorder.Offer(set);
    status = recorder.Finish();
  }
  EXPECT_EQ(status.offered, 40u);
  EXPECT_EQ(status.accepted, accepted);
  EXPECT_GT(status.dropped, 0u);
  EXPECT_EQ(status.accepted + status.dropped, 40u);
  EXPECT_EQ(status.written, accepted);
  const SessionInfo info = SessionInfo::Load(root / "take");
  EXPECT_EQ(info.frame_count, accepted);
  EXPECT_EQ(info.dropped_frames, status.dropped);
  const std::string csv = ReadText(root / "take" / "dropped.csv");
  EXPECT_EQ(static_cast<uint64_t>(std::count(csv.begin(), csv.end(), '\n')), status.dropped + 1);
  EXPECT_NE(csv.find(",*,queue_full\n"), std::string::npos);
  std::filesystem::remove_all(root);
}

TEST(Recorder, MaxFramesEndsTheRecordingWithoutDrops) {
  const Rig rig = SmallRig(2, 32, 16);
  const auto root = testing::TempFolder("recorder_max");
  std::vector<std::shared_ptr<FrameBuffer>> buffers;
  auto sets = HandSets(rig, {0, 1, 2, 3, 4, 5}, &buffers);
  RecorderOptions options;
  options.wait_when_full = true;
  options.max_frames = 4;
  Recorder recorder(root / "take", rig, 100.0, options);
  for (size_t i = 0; i < sets.size(); ++i) EXPECT_EQ(recorder.Offer(sets[i]), i < 4);
  EXPECT_TRUE(recorder.Done());
  const RecorderStatus status = recorder.Finish();
  EXPECT_EQ(status.written, 4u);
  EXPECT_EQ(status.dropped, 0u);
  EXPECT_EQ(SessionInfo::Load(root / "take").frame_count, 4u);
  std::filesystem::remove_all(root);
}

TEST(Recorder, NoAllocationPerFrameAfterWarmUp) {
  const Rig rig = SmallRig(2, 64, 48);
  const auto root = testing::TempFolder("recorder_alloc");
  std::vector<std::shared_ptr<FrameBuffer>> buffers;
  std::vector<uint64_t> indices;
  for (uint64_t i = 0; i < 40; ++i) indices.push_back(i);
  auto sets = HandSets(rig, indices, &buffers);
  RecorderOptions options;
  options.wait_when_full = true;
  options.queue_frames = 4;
  Recorder recorder(root / "take", rig, 100.0, options);
  auto wait_written = [&](uint64_t n) {
    for (int i = 0; i < 20000 && recorder.Status().written < n; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  };
  for (size_t i = 0; i < 5; ++i) recorder.Offer(sets[i]);
  wait_written(5);
  const long before = testing::g_allocations.load();
  for (size_t i = 5; i < sets.size(); ++i) recorder.Offer(sets[i]);
  // Status() copies vectors: wait without it.
  for (int i = 0; i < 200; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  const long after = testing::g_allocations.load();
  EXPECT_EQ(after - before, 0);
  EXPECT_EQ(recorder.Finish().written, 40u);
  std::filesystem::remove_all(root);
}

TEST(Recorder, AnExistingFolderIsRefusedUnlessOverwriting) {
  const Rig rig = SmallRig(1, 32, 16);
  const auto root = testing::TempFolder("recorder_exists");
  std::filesystem::create_directories(root / "take");
  try {
    Recorder recorder(root / "take", rig, 100.0);
    FAIL() << "no error";
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find("already exists; choose another folder or allow overwrite"), std::string::npos)
        << e.what();
  }
  RecorderOptions options;
  options.overwrite = true;
  { Recorder recorder(root / "take", rig, 100.0, options); }
  EXPECT_EQ(SessionInfo::Load(root / "take").frame_count, 0u);
  RecorderOptions bad;
  bad.png_level = 13;
  EXPECT_THROW(bad.Check(), std::invalid_argument);
  std::filesystem::remove_all(root);
}

}  // namespace
}  // namespace irmocap
