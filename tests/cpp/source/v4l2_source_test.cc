// The V4L2 backend against a fake driver (fake_v4l2_driver.h): format negotiation, buffer
// handling and failures; the kernel path for a missing device; a v4l2loopback device if present.
#include "irmocap/source/v4l2_source.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "source/fake_v4l2_driver.h"

namespace irmocap {
namespace {

using testing::FakeFrame;
using testing::FakeV4l2Driver;

std::string MessageOf(const std::function<void()>& fn) {
  try {
    fn();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "(no exception)";
}

// A grey frame where pixel (x, y) = (x + 3 y + seed) mod 256, laid out with the driver's stride.
FakeFrame GreyFrame(const FakeV4l2Driver& driver, int seed, int64_t t_ns) {
  FakeFrame frame;
  const int stride = driver.BytesPerLine();
  frame.bytes.assign(static_cast<size_t>(stride) * driver.height, 0xEE);  // padding bytes are 0xEE
  for (int y = 0; y < driver.height; ++y)
    for (int x = 0; x < driver.width; ++x)
      frame.bytes[static_cast<size_t>(y) * stride + x] = static_cast<uint8_t>(x + 3 * y + seed);
  frame.timestamp_ns = t_ns;
  return frame;
}

uint8_t Expected(int x, int y, int seed) { return static_cast<uint8_t>(x + 3 * y + seed); }

V4l2SourceOptions OneCamera(double fps = 100.0) {
  V4l2SourceOptions options;
  options.devices = {"/dev/video0"};
  options.fps = fps;
  options.frame_timeout_ms = 60;
  options.skip_to_latest = false;
  return options;
}

// The next set whose frames are all valid (a live source also delivers timed-out sets).
std::shared_ptr<const FrameSet> NextValid(FrameSource& source, int attempts = 100) {
  for (int i = 0; i < attempts; ++i) {
    auto set = source.WaitForFrameSet(std::chrono::milliseconds(100));
    if (!set) continue;
    bool valid = true;
    for (const Frame& f : set->frames) valid &= f.valid;
    if (valid) return set;
  }
  return nullptr;
}

TEST(V4l2Spec, ParsesDevicesAndKeys) {
  const auto o = ParseV4l2Spec("/dev/video0,/dev/video2?format=yuyv&width=640&height=480&fps=120&buffers=6&names=l,r");
  ASSERT_EQ(o.devices.size(), 2u);
  EXPECT_EQ(o.devices[1], "/dev/video2");
  EXPECT_EQ(o.pixel_format, kPixelYuyv);
  EXPECT_EQ(o.width, 640);
  EXPECT_EQ(o.height, 480);
  EXPECT_DOUBLE_EQ(o.fps, 120.0);
  EXPECT_EQ(o.buffers, 6u);
  EXPECT_EQ(o.names, (std::vector<std::string>{"l", "r"}));
  EXPECT_NE(MessageOf([] { ParseV4l2Spec("/dev/video0?colour=red"); }).find("unknown key 'colour'"), std::string::npos);
  EXPECT_NE(MessageOf([] { ParseV4l2Spec("/dev/video0?format=RGB3"); }).find("use GREY, YUYV, MJPG or auto"),
            std::string::npos);
  EXPECT_NE(MessageOf([] { ParseV4l2Spec("/dev/video0?width=-4"); }).find("width=-4"), std::string::npos);
  EXPECT_NE(MessageOf([] { ParseV4l2Spec(""); }).find("no device"), std::string::npos);
  EXPECT_NE(MessageOf([] { ParseV4l2Spec("/dev/video0,/dev/video1?names=a"); }).find("1 names for 2 devices"),
            std::string::npos);
}

TEST(V4l2Device, DriverAdjustsSizeAndRate) {
  auto driver = std::make_shared<FakeV4l2Driver>();
  driver->formats = {{V4L2_PIX_FMT_YUYV, "YUYV 4:2:2"}, {V4L2_PIX_FMT_GREY, "8-bit Greyscale"}};
  driver->size_step = 16;
  driver->max_fps = 60.0;
  V4l2Device device(driver, "/dev/video0");
  device.Open();
  EXPECT_EQ(device.card(), "Fake IR camera");
  const V4l2NegotiatedFormat f = device.Negotiate({0, 650, 490, 90.0});
  EXPECT_EQ(f.pixel_format, kPixelGrey);  // auto prefers GREY over YUYV
  EXPECT_EQ(driver->pixel_format(), V4L2_PIX_FMT_GREY);
  EXPECT_EQ(f.width, 640);
  EXPECT_EQ(f.height, 480);
  EXPECT_TRUE(f.size_adjusted);
  EXPECT_DOUBLE_EQ(f.fps, 60.0);
  EXPECT_TRUE(f.fps_adjusted);
  EXPECT_EQ(f.bytes_per_line, 640);
}

TEST(V4l2Device, AutoFallsBackToYuyvThenMjpeg) {
  auto driver = std::make_shared<FakeV4l2Driver>();
  driver->formats = {{V4L2_PIX_FMT_MJPEG, "Motion-JPEG"}, {V4L2_PIX_FMT_YUYV, "YUYV 4:2:2"}};
  V4l2Device device(driver, "/dev/video0");
  device.Open();
  EXPECT_EQ(device.Negotiate({}).pixel_format, kPixelYuyv);
  driver->formats = {{V4L2_PIX_FMT_MJPEG, "Motion-JPEG"}};
  EXPECT_EQ(device.Negotiate({}).pixel_format, kPixelMjpeg);
}

TEST(V4l2Device, UnsupportedFormatIsRefusedWithWhatTheDeviceOffers) {
  auto driver = std::make_shared<FakeV4l2Driver>();
  driver->formats = {{V4L2_PIX_FMT_YUYV, "YUYV 4:2:2"}, {V4L2_PIX_FMT_MJPEG, "Motion-JPEG"}};
  V4l2Device device(driver, "/dev/video0");
  device.Open();
  const std::string message = MessageOf([&] { device.Negotiate({kPixelGrey, 640, 480, 0.0}); });
  EXPECT_NE(message.find("/dev/video0 does not offer pixel format GREY; it offers: YUYV (YUYV 4:2:2), MJPG "
                         "(Motion-JPEG)"),
            std::string::npos)
      << message;
  EXPECT_NE(message.find("format=auto"), std::string::npos) << message;

  driver->formats = {{V4L2_PIX_FMT_RGB24, "24-bit RGB"}};
  const std::string none = MessageOf([&] { device.Negotiate({}); });
  EXPECT_NE(none.find("offers no pixel format irmocap can read (GREY, YUYV or MJPG); it offers: RGB3 (24-bit RGB)"),
            std::string::npos)
      << none;
}

TEST(V4l2Device, NotACaptureDeviceIsExplained) {
  auto driver = std::make_shared<FakeV4l2Driver>();
  driver->capabilities = V4L2_CAP_VIDEO_OUTPUT | V4L2_CAP_STREAMING;
  V4l2Device device(driver, "/dev/video0");
  const std::string message = MessageOf([&] { device.Open(); });
  EXPECT_NE(message.find("is not a single-plane video capture device"), std::string::npos) << message;
  EXPECT_NE(message.find("v4l2-ctl --list-devices"), std::string::npos) << message;
  driver->capabilities = V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_READWRITE;
  EXPECT_NE(MessageOf([&] { device.Open(); }).find("does not support streaming I/O"), std::string::npos);
}

TEST(V4l2Device, BuffersAreQueuedAndDequeuedInOrderAndUnmappedAtTheEnd) {
  auto driver = std::make_shared<FakeV4l2Driver>();
  V4l2Device device(driver, "/dev/video0");
  device.Open();
  device.Negotiate({kPixelGrey, 64, 48, 100.0});
  device.StartStreaming(3);
  EXPECT_EQ(device.BufferCount(), 3u);
  EXPECT_EQ(driver->mapped(), 3u);
  EXPECT_TRUE(driver->streaming());
  EXPECT_EQ(driver->queued_order(), (std::vector<uint32_t>{0, 1, 2}));
  for (int i = 0; i < 5; ++i) driver->Deliver(GreyFrame(*driver, i, 1000 + i));
  std::vector<int> seeds;
  for (int i = 0; i < 5; ++i) {
    V4l2Capture capture;
    ASSERT_EQ(device.Dequeue(100, &capture), DequeueStatus::kFrame);
    EXPECT_EQ(capture.sequence, static_cast<uint32_t>(i));
    EXPECT_TRUE(capture.monotonic_timestamp);
    EXPECT_TRUE(capture.start_of_exposure);
    EXPECT_EQ(capture.timestamp_ns, (1000 + i) / 1000 * 1000);  // microsecond resolution
    seeds.push_back(capture.data[0]);
    ASSERT_TRUE(device.Requeue(capture));
  }
  EXPECT_EQ(seeds, (std::vector<int>{0, 1, 2, 3, 4}));
  // The driver fills the oldest queued buffer first: 0 1 2, then the requeued 0 and 1.
  EXPECT_EQ(driver->dequeued_order(), (std::vector<uint32_t>{0, 1, 2, 0, 1}));
  EXPECT_EQ(driver->queued_order(), (std::vector<uint32_t>{0, 1, 2, 0, 1, 2, 0, 1}));
  V4l2Capture none;
  EXPECT_EQ(device.Dequeue(10, &none), DequeueStatus::kTimeout);
  device.Close();
  EXPECT_FALSE(driver->streaming());
  EXPECT_EQ(driver->mapped(), 0u);
}

TEST(V4l2Source, DeliversGreyWithoutTheStridePaddingAndMidExposureTimes) {
  auto driver = std::make_shared<FakeV4l2Driver>();
  driver->width = 64;
  driver->height = 48;
  driver->stride_padding = 16;
  driver->exposure_100us = 20;  // 2 ms
  V4l2SourceOptions options = OneCamera();
  options.width = 64;
  options.height = 48;
  V4l2Source source(options, {}, driver);
  source.Open();
  ASSERT_EQ(source.Cameras().size(), 1u);
  EXPECT_EQ(source.Cameras()[0].name, "cam0");
  EXPECT_EQ(source.Cameras()[0].width, 64);
  EXPECT_DOUBLE_EQ(source.NominalFps(), 100.0);
  driver->Deliver(GreyFrame(*driver, 7, 5'000'000'000));
  source.Start();
  auto set = NextValid(source);
  ASSERT_NE(set, nullptr);
  const ImageView image = set->frames[0].image;
  ASSERT_EQ(image.width, 64);
  bool same = true;
  for (int y = 0; y < 48; ++y)
    for (int x = 0; x < 64; ++x) same &= image.At(x, y) == Expected(x, y, 7);
  EXPECT_TRUE(same);
  // Start of exposure + half the 2 ms exposure.
  EXPECT_EQ(set->frames[0].timestamp_ns, 5'000'000'000 + 1'000'000);
  source.Stop();
  EXPECT_EQ(source.CameraStats()[0].captured, 1u);
}

TEST(V4l2Source, YuyvBecomesItsLumaAndEndOfFrameTimesGoBackHalfAnExposure) {
  auto driver = std::make_shared<FakeV4l2Driver>();
  driver->formats = {{V4L2_PIX_FMT_YUYV, "YUYV 4:2:2"}};
  driver->width = 32;
  driver->height = 16;
  driver->timestamp_flags = V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC | V4L2_BUF_FLAG_TSTAMP_SRC_EOF;
  V4l2SourceOptions options = OneCamera(100.0);  // no exposure control: one frame period, 10 ms
  V4l2Source source(options, {}, driver);
  source.Open();
  FakeFrame frame;
  frame.bytes.resize(32 * 2 * 16);
  for (int y = 0; y < 16; ++y)
    for (int x = 0; x < 32; ++x) {
      frame.bytes[static_cast<size_t>(y * 64 + 2 * x)] = Expected(x, y, 1);  // Y
      frame.bytes[static_cast<size_t>(y * 64 + 2 * x + 1)] = 128;           // U or V
    }
  frame.timestamp_ns = 2'000'000'000;
  driver->Deliver(frame);
  source.Start();
  auto set = NextValid(source);
  ASSERT_NE(set, nullptr);
  bool same = true;
  for (int y = 0; y < 16; ++y)
    for (int x = 0; x < 32; ++x) same &= set->frames[0].image.At(x, y) == Expected(x, y, 1);
  EXPECT_TRUE(same);
  EXPECT_EQ(set->frames[0].timestamp_ns, 2'000'000'000 - 5'000'000);
}

TEST(V4l2Source, MjpegIsDecodedAndGarbageCountsAsIncomplete) {
  auto driver = std::make_shared<FakeV4l2Driver>();
  driver->formats = {{V4L2_PIX_FMT_MJPEG, "Motion-JPEG"}};
  driver->width = 64;
  driver->height = 48;
  V4l2Source source(OneCamera(), {}, driver);
  source.Open();
  cv::Mat grey(48, 64, CV_8UC1, cv::Scalar(0));
  cv::circle(grey, {20, 20}, 6, cv::Scalar(230), -1);
  std::vector<uint8_t> jpeg;
  ASSERT_TRUE(cv::imencode(".jpg", grey, jpeg, {cv::IMWRITE_JPEG_QUALITY, 95}));
  FakeFrame garbage;
  garbage.bytes.assign(jpeg.begin(), jpeg.begin() + static_cast<ptrdiff_t>(jpeg.size() / 2));  // truncated
  driver->Deliver(garbage);
  FakeFrame good;
  good.bytes = jpeg;
  driver->Deliver(good);
  source.Start();
  auto set = NextValid(source);
  ASSERT_NE(set, nullptr);
  const ImageView image = set->frames[0].image;
  EXPECT_GT(image.At(20, 20), 200);  // JPEG is lossy: the blob is there, the background dark
  EXPECT_LT(image.At(50, 40), 20);
  source.Stop();
  EXPECT_EQ(source.CameraStats()[0].incomplete_buffers, 1u);
  EXPECT_EQ(source.CameraStats()[0].captured, 1u);
}

TEST(V4l2Source, ErrorFlaggedAndShortBuffersAreCountedAndSkipped) {
  auto driver = std::make_shared<FakeV4l2Driver>();
  driver->width = 32;
  driver->height = 8;
  V4l2Source source(OneCamera(), {}, driver);
  source.Open();
  FakeFrame corrupt = GreyFrame(*driver, 1, 1000);
  corrupt.error_flag = true;
  FakeFrame short_frame = GreyFrame(*driver, 2, 2000);
  short_frame.bytes_used = 32 * 4;  // half the image
  driver->Deliver(corrupt);
  driver->Deliver(short_frame);
  driver->Deliver(GreyFrame(*driver, 3, 3000));
  source.Start();
  auto set = NextValid(source);
  ASSERT_NE(set, nullptr);
  EXPECT_EQ(set->frames[0].image.At(0, 0), 3);  // the first good frame
  source.Stop();
  const V4l2CameraStats stats = source.CameraStats()[0];
  EXPECT_EQ(stats.failed_buffers, 1u);
  EXPECT_EQ(stats.incomplete_buffers, 1u);
  EXPECT_EQ(stats.captured, 1u);
}

TEST(V4l2Source, SpuriousWakeupsAndTimeouts) {
  auto driver = std::make_shared<FakeV4l2Driver>();
  driver->width = 16;
  driver->height = 4;
  V4l2Source source(OneCamera(), {}, driver);
  source.Open();
  driver->SpuriousWakeups(3);  // poll says ready, DQBUF says EAGAIN
  driver->Deliver(GreyFrame(*driver, 9, 1000));
  source.Start();
  auto set = NextValid(source);
  ASSERT_NE(set, nullptr);
  EXPECT_EQ(set->frames[0].image.At(0, 0), 9);
  // Nothing more comes: sets with an invalid frame (no image), counted as timeouts.
  std::shared_ptr<const FrameSet> empty;
  for (int i = 0; i < 50 && !empty; ++i) {
    auto next = source.WaitForFrameSet(std::chrono::milliseconds(200));
    if (next && !next->frames[0].valid) empty = next;
  }
  ASSERT_NE(empty, nullptr);
  EXPECT_TRUE(empty->frames[0].image.empty());
  source.Stop();
  EXPECT_GE(source.CameraStats()[0].timeouts, 1u);
}

TEST(V4l2Source, SkipsToTheNewestQueuedFrame) {
  auto driver = std::make_shared<FakeV4l2Driver>();
  driver->width = 16;
  driver->height = 4;
  V4l2SourceOptions options = OneCamera();
  options.skip_to_latest = true;
  V4l2Source source(options, {}, driver);
  source.Open();
  for (int i = 0; i < 3; ++i) driver->Deliver(GreyFrame(*driver, 10 + i, 1000 * (i + 1)));
  source.Start();
  auto set = NextValid(source);
  ASSERT_NE(set, nullptr);
  EXPECT_EQ(set->frames[0].image.At(0, 0), 12);
  source.Stop();
  EXPECT_EQ(source.CameraStats()[0].stale_skipped, 2u);
}

TEST(V4l2Source, AVanishedDeviceEndsTheStreamWithAClearError) {
  auto driver = std::make_shared<FakeV4l2Driver>();
  driver->width = 16;
  driver->height = 4;
  V4l2Source source(OneCamera(), {}, driver);
  source.Open();
  source.Start();
  driver->Vanish();
  std::string message;
  for (int i = 0; i < 100 && message.empty(); ++i) {
    try {
      source.WaitForFrameSet(std::chrono::milliseconds(100));
    } catch (const DeviceError& e) {
      message = e.what();
    }
  }
  EXPECT_NE(message.find("camera 'cam0' (/dev/video0) vanished while streaming (unplugged"), std::string::npos)
      << message;
  source.Close();
}

TEST(V4l2Source, TwoCamerasMakeOneSet) {
  auto left = std::make_shared<FakeV4l2Driver>();
  left->width = 16;
  left->height = 4;
  left->path = "/dev/video0";
  // Both devices behind one V4l2Io: a small multiplexer on the path.
  struct TwoDevices : V4l2Io {
    std::shared_ptr<FakeV4l2Driver> a, b;
    V4l2Io& Of(int fd) { return fd == 1 ? static_cast<V4l2Io&>(*a) : *b; }
    int Open(const std::string& p) override { return p == "/dev/video0" ? (a->Open(p) >= 0 ? 1 : -ENOENT) : (b->Open(p) >= 0 ? 2 : -ENOENT); }
    void Close(int) override {}
    int Ioctl(int fd, unsigned long r, void* arg) override { return Of(fd).Ioctl(fd, r, arg); }
    void* Mmap(int fd, size_t l, off_t o) override { return Of(fd).Mmap(fd, l, o); }
    void Munmap(void* p, size_t l) override { a->Munmap(p, l); }
    int Poll(int fd, int t) override { return Of(fd).Poll(fd, t); }
  };
  auto right = std::make_shared<FakeV4l2Driver>();
  right->width = 16;
  right->height = 4;
  right->path = "/dev/video2";
  auto io = std::make_shared<TwoDevices>();
  io->a = left;
  io->b = right;
  V4l2SourceOptions options = OneCamera();
  options.devices = {"/dev/video0", "/dev/video2"};
  V4l2Source source(options, {}, io);
  source.Open();
  EXPECT_EQ(source.Cameras()[1].name, "cam1");
  left->Deliver(GreyFrame(*left, 1, 1000));
  right->Deliver(GreyFrame(*right, 2, 2000));
  source.Start();
  auto set = NextValid(source);
  ASSERT_NE(set, nullptr);
  EXPECT_EQ(set->frames[0].image.At(0, 0), 1);
  EXPECT_EQ(set->frames[1].image.At(0, 0), 2);
}

TEST(V4l2Source, AMissingDeviceSaysSo) {
  V4l2SourceOptions options;
  options.devices = {"/dev/video_irmocap_test_missing"};
  V4l2Source source(options);  // the kernel's system calls
  const std::string message = MessageOf([&] { source.Open(); });
  EXPECT_NE(message.find("no V4L2 device /dev/video_irmocap_test_missing: No such file or directory (ls /dev/video*; "
                         "is the camera plugged in / the driver loaded?)"),
            std::string::npos)
      << message;
  EXPECT_FALSE(source.IsOpen());
}

TEST(V4l2Source, NotAV4l2NodeSaysSo) {
  V4l2SourceOptions options;
  options.devices = {"/dev/null"};
  V4l2Source source(options);
  const std::string message = MessageOf([&] { source.Open(); });
  EXPECT_NE(message.find("/dev/null is not a V4L2 device"), std::string::npos) << message;
}

// A real kernel capture through v4l2loopback, when the machine has such a device (it needs the
// v4l2loopback module and a writer feeding it; neither can be set up from a test).
TEST(V4l2Source, CapturesFromALoopbackDeviceIfOneExists) {
  std::string device;
  const std::filesystem::path sys = "/sys/class/video4linux";
  if (std::filesystem::exists(sys)) {
    for (const auto& entry : std::filesystem::directory_iterator(sys)) {
      std::ifstream name_file(entry.path() / "name");
      std::string name;
      std::getline(name_file, name);
      if (name.find("Dummy") != std::string::npos || name.find("loopback") != std::string::npos) {
        device = "/dev/" + entry.path().filename().string();
      }
    }
  }
  if (device.empty()) {
    GTEST_SKIP() << "no v4l2loopback device (/sys/class/video4linux has none; this machine has no kernel modules "
                    "to load one): the kernel path is covered only by the missing-device tests here";
  }
  V4l2SourceOptions options;
  options.devices = {device};
  options.frame_timeout_ms = 2000;
  V4l2Source source(options);
  source.Open();
  source.Start();
  auto set = NextValid(source, 20);
  if (!set) GTEST_SKIP() << device << " delivers no frames (nothing writes into the loopback device)";
  EXPECT_GT(set->frames[0].image.width, 0);
}

}  // namespace
}  // namespace irmocap
