#include "irmocap/source/replay_source.h"

#include <gtest/gtest.h>

#include <fstream>
#include <thread>
#include <opencv2/imgcodecs.hpp>

#include "irmocap/source/session_writer.h"
#include "irmocap/util/check.h"
#include "test_scenes.h"

namespace irmocap {
namespace {

using namespace std::chrono_literals;

SyntheticScene Scene(int frames) {
  SyntheticScene scene;
  scene.fps = 50.0;
  for (int f = 0; f < frames; ++f) scene.markers_in_world.push_back(testing::RandomMarkers(12, 100 + f));
  return scene;
}

std::vector<std::vector<uint8_t>> ReplayAll(const std::filesystem::path& folder, SourceOptions options = {},
                                            ReplayOptions replay = {}) {
  ReplaySource source(folder, options, replay);
  source.Open();
  source.Start();
  std::vector<std::vector<uint8_t>> images;
  while (auto set = source.WaitForFrameSet(5s)) {
    EXPECT_EQ(set->index, images.size() / 2);
    for (const Frame& frame : set->frames) images.push_back(frame.buffer->pixels);
  }
  EXPECT_TRUE(source.Finished());
  EXPECT_EQ(source.Stats().dropped, 0u);
  return images;
}

std::string ReplayError(const std::filesystem::path& folder) {
  try {
    ReplaySource source(folder);
    source.Open();
    source.Start();
    while (source.WaitForFrameSet(5s)) {
    }
  } catch (const FileError& e) {
    return e.what();
  }
  return "";
}

class ReplayTest : public ::testing::Test {
 protected:
  void SetUp() override {
    folder_ = testing::TempFolder("replay");
    rig_ = testing::ThesisRig(2);
  }
  void TearDown() override { std::filesystem::remove_all(folder_); }
  std::filesystem::path Write(const std::string& name, ImageStorage storage, int frames = 6) {
    const auto path = folder_ / name;
    WriteSyntheticSession(path, rig_, Scene(frames), SyntheticOptions{}, {storage, false});
    return path;
  }
  std::filesystem::path folder_;
  Rig rig_;
};

TEST_F(ReplayTest, PngAndFfv1ReplayTheSamePixelsEveryRun) {
  const auto png = Write("png", ImageStorage::kPng);
  const auto mkv = Write("mkv", ImageStorage::kFfv1);
  EXPECT_FALSE(std::filesystem::exists(folder_ / "png.partial"));
  const auto a = ReplayAll(png), b = ReplayAll(png), c = ReplayAll(mkv);
  ASSERT_EQ(a.size(), 12u);
  EXPECT_EQ(a, b);
  EXPECT_EQ(a, c) << "FFV1 must be lossless";
  // Pixels equal what the simulator rendered.
  SyntheticRenderer renderer(rig_, SyntheticOptions{});
  std::vector<FrameBuffer> images(2, FrameBuffer(640, 480));
  renderer.Render(3, Scene(6).markers_in_world[3], {}, {&images[0], &images[1]}, nullptr);
  EXPECT_EQ(a[6], images[0].pixels);
  EXPECT_TRUE(std::filesystem::exists(png / "truth" / "blobs.csv"));
}

TEST_F(ReplayTest, TimestampsComeFromFramesCsvAndSeekWorks) {
  const auto path = Write("seek", ImageStorage::kFfv1, 10);
  ReplaySource source(path);
  source.Open();
  EXPECT_EQ(source.FrameCount(), 10u);
  source.Start();
  auto first = source.WaitForFrameSet(5s);
  ASSERT_TRUE(first);
  EXPECT_EQ(first->frames[1].timestamp_ns, 0);
  source.Seek(7);
  auto seven = source.WaitForFrameSet(5s);
  ASSERT_TRUE(seven);
  EXPECT_EQ(seven->index, 7u);
  EXPECT_EQ(seven->frames[0].timestamp_ns, 140'000'000);
  const auto all = ReplayAll(path);
  EXPECT_EQ(seven->frames[0].buffer->pixels, all[14]);
  EXPECT_THROW(source.Seek(10), std::invalid_argument);
}

TEST_F(ReplayTest, PacedReplayTakesTheRecordedTime) {
  const auto path = Write("paced", ImageStorage::kPng, 6);
  SourceOptions options;
  options.paced = true;
  const auto start = std::chrono::steady_clock::now();
  ReplayAll(path, options);
  const auto elapsed = std::chrono::steady_clock::now() - start;
  EXPECT_GE(elapsed, 100ms) << "6 frames at 50 fps span 100 ms";
}

TEST_F(ReplayTest, MissingImageNamesTheFile) {
  const auto path = Write("missing", ImageStorage::kPng);
  std::filesystem::remove(path / "cam1" / "000004.png");
  const std::string error = ReplayError(path);
  EXPECT_NE(error.find("cam1/000004.png"), std::string::npos) << error;
  EXPECT_NE(error.find("missing"), std::string::npos) << error;
}

TEST_F(ReplayTest, CorruptImageNamesTheFile) {
  const auto path = Write("corrupt", ImageStorage::kPng);
  std::ofstream(path / "cam0" / "000002.png", std::ios::trunc) << "not a png";
  const std::string error = ReplayError(path);
  EXPECT_NE(error.find("cam0/000002.png"), std::string::npos) << error;
  EXPECT_NE(error.find("corrupt"), std::string::npos) << error;
}

// PNG's CRC-32 of `size` bytes, to rewrite a chunk's CRC after changing its data.
uint32_t Crc32(const uint8_t* data, size_t size) {
  uint32_t crc = 0xFFFFFFFFu;
  for (size_t i = 0; i < size; ++i) {
    crc ^= data[i];
    for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
  }
  return ~crc;
}

std::vector<uint8_t> ReadBytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<uint8_t>((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

void WriteBytes(const std::filesystem::path& path, const std::vector<uint8_t>& bytes) {
  std::ofstream(path, std::ios::binary | std::ios::trunc)
      .write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
}

// A broken PNG is our one error naming the file and the frame, and libpng prints nothing (OpenCV's
// decoder let it print "libpng error: ..." to stderr first).
TEST_F(ReplayTest, TruncatedOrCorruptPngIsOneErrorAndNothingOnStderr) {
  const auto path = Write("broken_png", ImageStorage::kPng);
  const auto image = path / "cam1" / "000004.png";
  const std::vector<uint8_t> whole = ReadBytes(image);
  // Cut in half; then the deflate data broken under a valid CRC (only a faulty writer does this,
  // so a check of the chunks alone would pass it on to libpng).
  std::vector<uint8_t> broken = whole;
  const size_t idat = 8 + 25;  // signature, IHDR chunk
  ASSERT_EQ(std::string(broken.begin() + idat + 4, broken.begin() + idat + 8), "IDAT");
  size_t idat_length = 0;
  for (int k = 0; k < 4; ++k) idat_length = idat_length << 8 | broken[idat + k];
  for (size_t i = idat + 8 + 2; i < idat + 8 + idat_length; i += 7) broken[i] ^= 0x5A;
  const uint32_t crc = Crc32(broken.data() + idat + 4, 4 + idat_length);
  for (int k = 0; k < 4; ++k) broken[idat + 8 + idat_length + k] = static_cast<uint8_t>(crc >> (24 - 8 * k));
  for (const auto& [bytes, reason] : {std::pair{std::vector<uint8_t>(whole.begin(), whole.begin() + whole.size() / 2),
                                                std::string("truncated")},
                                      std::pair{broken, std::string("")}}) {
    WriteBytes(image, bytes);
    ::testing::internal::CaptureStderr();
    const std::string error = ReplayError(path);
    const std::string printed = ::testing::internal::GetCapturedStderr();
    EXPECT_EQ(printed, "");
    EXPECT_NE(error.find("cam1/000004.png: not a readable PNG image ("), std::string::npos) << error;
    EXPECT_NE(error.find("frame 4 of camera 'cam1'"), std::string::npos) << error;
    EXPECT_NE(error.find(reason), std::string::npos) << error;
  }
  WriteBytes(image, whole);
  EXPECT_EQ(ReplayAll(path).size(), 12u);  // the same file whole replays
}

TEST_F(ReplayTest, WrongImageSizeOrTypeNamesTheFile) {
  const auto path = Write("size", ImageStorage::kPng);
  cv::imwrite((path / "cam0" / "000001.png").string(), cv::Mat(100, 100, CV_8UC3, cv::Scalar(1, 2, 3)));
  const std::string error = ReplayError(path);
  EXPECT_NE(error.find("000001.png: image is 100x100 8-bit colour"), std::string::npos) << error;
  cv::imwrite((path / "cam0" / "000001.png").string(),
              cv::Mat(rig_[0].model.height, rig_[0].model.width, CV_16UC1, cv::Scalar(1000)));
  const std::string deep = ReplayError(path);
  const std::string size = std::to_string(rig_[0].model.width) + "x" + std::to_string(rig_[0].model.height);
  const std::string expected = "000001.png: image is " + size + " 16-bit grey but rig camera 'cam0' needs " + size;
  EXPECT_NE(deep.find(expected + " 8-bit grey"), std::string::npos) << deep;
}

TEST_F(ReplayTest, TruncatedVideoNamesTheFile) {
  const auto path = Write("truncated", ImageStorage::kFfv1, 8);
  const auto video = path / "cam1.mkv";
  const auto size = std::filesystem::file_size(video);
  std::filesystem::resize_file(video, size / 2);
  const std::string error = ReplayError(path);
  EXPECT_NE(error.find("cam1.mkv"), std::string::npos) << error;
  EXPECT_NE(error.find("truncated"), std::string::npos) << error;
}

TEST_F(ReplayTest, CamerasNotInTheRigAreNamed) {
  const auto path = Write("rigmismatch", ImageStorage::kPng);
  Rig other({rig_[0]});
  other.Save(path / "rig.toml");
  const std::string error = ReplayError(path);
  EXPECT_NE(error.find("camera 'cam1' is not in the rig"), std::string::npos) << error;
}

TEST_F(ReplayTest, BrokenSessionFilesAreNamed) {
  const auto path = Write("broken", ImageStorage::kPng);
  {
    std::ofstream csv(path / "frames.csv", std::ios::app);
    csv << "6,1,2,00000000,00000000\n";  // a row with both timestamps and checksums
  }
  EXPECT_NE(ReplayError(path).find("frames.csv: has 7 frame rows but session.toml says frame_count = 6"),
            std::string::npos);
  std::ofstream(path / "session.toml", std::ios::trunc) << "format = \"irmocap.session/1\"\ncameras = [\"cam0\"]\n";
  EXPECT_NE(ReplayError(path).find("missing required key 'fps'"), std::string::npos);
  EXPECT_NE(ReplayError(folder_ / "nothing").find("not a session folder"), std::string::npos);
}

TEST_F(ReplayTest, WriterRefusesToOverwriteAndCleansUpWhenAbandoned) {
  const auto path = Write("exists", ImageStorage::kPng);
  EXPECT_THROW(SessionWriter(path, rig_, 50.0), FileError);
  {
    SessionWriter abandoned(folder_ / "abandoned", rig_, 50.0);
    std::vector<FrameBuffer> images(2, FrameBuffer(640, 480));
    abandoned.Write({images[0].View(), images[1].View()}, {0, 0});
  }
  EXPECT_FALSE(std::filesystem::exists(folder_ / "abandoned"));
  EXPECT_FALSE(std::filesystem::exists(folder_ / "abandoned.partial"));
}

// preload_mb: the whole take decoded at Open(); frames then come from memory, the same pixels,
// timestamps and seeks as decoded frame by frame.
TEST_F(ReplayTest, PreloadedTakeGivesTheSameFramesAsDecodedOneByOne) {
  for (const ImageStorage storage : {ImageStorage::kPng, ImageStorage::kFfv1}) {
    const auto path = Write(storage == ImageStorage::kPng ? "preload_png" : "preload_mkv", storage, 8);
    ReplayOptions preload;
    preload.preload_max_mb = 100;
    const auto streamed = ReplayAll(path);
    EXPECT_EQ(ReplayAll(path, {}, preload), streamed);
    ReplaySource source(path, {}, preload);
    source.Open();
    EXPECT_EQ(source.PreloadedBytes(), 8u * 2u * 640u * 480u);
    // Every frame is in memory before the clock starts: deleting the files changes nothing.
    for (const char* file : {"cam0", "cam1", "cam0.mkv", "cam1.mkv"}) std::filesystem::remove_all(path / file);
    source.Start();
    auto first = source.WaitForFrameSet(5s);
    ASSERT_TRUE(first);
    EXPECT_EQ(first->frames[0].buffer->pixels, streamed[0]);
    source.Seek(5);
    auto five = source.WaitForFrameSet(5s);
    ASSERT_TRUE(five);
    EXPECT_EQ(five->index, 5u);
    EXPECT_EQ(five->frames[0].timestamp_ns, 100'000'000);
    EXPECT_EQ(five->frames[1].buffer->pixels, streamed[11]);
    EXPECT_TRUE(five->frames[0].valid && five->frames[1].valid);
  }
}

TEST_F(ReplayTest, PreloadRefusesATakeBeyondItsLimitAndABrokenFileAtOpen) {
  const auto path = Write("preload_big", ImageStorage::kPng, 6);  // 6 x 2 x 640 x 480: 3.7 MB
  ReplayOptions preload;
  preload.preload_max_mb = 3;
  ReplaySource big(path, {}, preload);
  try {
    big.Open();
    ADD_FAILURE() << "a take of 4 MB preloaded within 3 MB";
  } catch (const std::invalid_argument& e) {
    const std::string error = e.what();
    EXPECT_NE(error.find("does not fit in preload_mb=3: its 6 frames of 2 camera(s) are 3.7 MB of pixels"),
              std::string::npos)
        << error;
    EXPECT_NE(error.find("raise preload_mb"), std::string::npos) << error;
  }
  preload.preload_max_mb = 4;
  ReplaySource fits(path, {}, preload);
  EXPECT_NO_THROW(fits.Open());
  fits.Close();
  // A broken image is the streamed replay's error, at Open() instead of mid-take.
  std::ofstream(path / "cam0" / "000002.png", std::ios::trunc) << "not a png";
  ReplaySource broken(path, {}, preload);
  try {
    broken.Open();
    ADD_FAILURE() << "a broken PNG was preloaded";
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find("cam0/000002.png: not a PNG file"), std::string::npos) << e.what();
  }
}

TEST(ReplaySpec, PreloadIsAnOptionOfTheFolder) {
  EXPECT_EQ(ParseReplaySpec("takes/walk").folder, "takes/walk");
  EXPECT_EQ(ParseReplaySpec("takes/walk").options.preload_max_mb, 0u);
  const ReplaySpec spec = ParseReplaySpec("takes/walk?preload_mb=4000");
  EXPECT_EQ(spec.folder, "takes/walk");
  EXPECT_EQ(spec.options.preload_max_mb, 4000u);
  for (const char* bad : {"takes/walk?preload_mb=0", "takes/walk?preload_mb=-1", "takes/walk?preload_mb=2GB",
                          "takes/walk?preload_mb="}) {
    try {
      ParseReplaySpec(bad);
      ADD_FAILURE() << bad;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("is not a whole number of MB > 0"), std::string::npos) << e.what();
    }
  }
  try {
    ParseReplaySpec("takes/walk?preload=1");
    ADD_FAILURE();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("unknown option 'preload=1' (options: preload_mb=N"), std::string::npos)
        << e.what();
  }
  // A folder whose name has a '?' is a folder.
  const auto odd = testing::TempFolder("replay_spec") / "what?preload_mb=1";
  std::filesystem::create_directories(odd);
  EXPECT_EQ(ParseReplaySpec(odd.string()).folder, odd);
  EXPECT_EQ(ParseReplaySpec(odd.string()).options.preload_max_mb, 0u);
  std::filesystem::remove_all(odd.parent_path());
}

TEST_F(ReplayTest, PoolSizeBoundsTheFramesInFlight) {
  const auto path = Write("pool", ImageStorage::kPng, 8);
  SourceOptions options;
  options.pool_size = 3;
  options.queue_size = 2;
  ReplaySource source(path, options);
  source.Open();
  source.Start();
  std::vector<std::shared_ptr<const FrameSet>> held;
  for (int i = 0; i < 3; ++i) held.push_back(source.WaitForFrameSet(5s));
  EXPECT_TRUE(held[2] != nullptr);
  EXPECT_EQ(source.WaitForFrameSet(100ms), nullptr) << "all 3 sets are held: the producer must wait";
  EXPECT_GT(source.Stats().pool_underruns, 0u);
  held.clear();
  int rest = 0;
  while (source.WaitForFrameSet(5s)) ++rest;
  EXPECT_EQ(rest, 5) << "replay waits for buffers and loses nothing";
  EXPECT_EQ(source.Stats().dropped, 0u);
}

}  // namespace
}  // namespace irmocap

namespace irmocap {
namespace {

TEST(LiveStyleSource, DropOldestCountsWhatASlowConsumerMisses) {
  // A live camera cannot wait: with the drop-oldest policy a slow consumer loses frames,
  // and the source counts every one of them.
  SyntheticScene scene;
  for (int f = 0; f < 40; ++f) scene.markers_in_world.push_back(testing::RandomMarkers(5, f));
  SourceOptions options;
  options.queue_policy = QueueFullPolicy::kDropOldest;
  options.queue_size = 2;
  options.pool_size = 4;
  SyntheticSource source(testing::ThesisRig(2), scene, SyntheticOptions{}, options);
  source.Open();
  source.Start();
  // Slow from the start: the consumer takes nothing until the source has had to drop (a fixed
  // sleep per frame was not slow enough on a loaded machine or under the sanitizers).
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (source.Stats().dropped == 0 && std::chrono::steady_clock::now() < give_up) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  uint64_t received = 0, last = 0;
  while (auto set = source.WaitForFrameSet(std::chrono::seconds(5))) {
    EXPECT_TRUE(received == 0 || set->index > last) << "frames stay in order";
    last = set->index;
    ++received;
    std::this_thread::sleep_for(std::chrono::milliseconds(15));
  }
  const SourceStats stats = source.Stats();
  EXPECT_EQ(last, 39u) << "the newest frame always arrives";
  EXPECT_GT(stats.dropped, 0u);
  EXPECT_EQ(received + stats.dropped, 40u);
  EXPECT_EQ(stats.delivered, received);
}

}  // namespace
}  // namespace irmocap
