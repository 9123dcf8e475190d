// AravisSource against Aravis' in-process fake camera (no network): it grabs the fake's test
// pattern, and every failure path says what is wrong and what to do: no camera for an id, a
// feature or trigger line the camera lacks, a pixel format it lacks or irmocap cannot read,
// and bad trigger or spec options.
#include "irmocap/source/aravis_source.h"

#include "../alloc_counter.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include <chrono>
#include <string>

namespace irmocap {
namespace {

using ::testing::HasSubstr;

class AravisFake : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { EnableAravisFakeInterface(); }

  static AravisSourceOptions OneFake(const std::string& query = "") { return ParseAravisSpec("cam0=Fake_1" + query); }

  // The message of the exception `open` throws (empty if none).
  template <typename Fn>
  static std::string ErrorOf(Fn&& open) {
    try {
      open();
    } catch (const std::exception& e) {
      return e.what();
    }
    return "";
  }
  static std::string OpenError(const std::string& query) {
    return ErrorOf([&] {
      AravisSource source(OneFake(query));
      source.Open();
    });
  }
};

TEST_F(AravisFake, ListsTheFakeCamera) {
  bool found = false;
  for (const CameraDeviceInfo& info : ListAravisCameras()) {
    if (info.device_id != "Fake_1") continue;
    found = true;
    EXPECT_EQ(info.backend, "aravis");
    EXPECT_EQ(info.vendor, "Aravis");
    EXPECT_EQ(info.model, "Fake");
    EXPECT_EQ(info.source_id, info.serial);
  }
  EXPECT_TRUE(found);
}

TEST_F(AravisFake, GrabsTheTestPatternThroughTheSource) {
  AravisSource source(OneFake("?fps=100&region=16,8,64,32&exposure_us=5000"));
  source.Open();
  ASSERT_EQ(source.Cameras().size(), 1u);
  EXPECT_EQ(source.Cameras()[0].name, "cam0");
  EXPECT_EQ(source.Cameras()[0].width, 64);
  EXPECT_EQ(source.Cameras()[0].height, 32);
  EXPECT_NEAR(source.NominalFps(), 100.0, 1e-6);
  source.Start();
  int64_t last_t = 0;
  uint64_t last_id = 0;
  int sets = 0;
  while (sets < 12) {
    auto set = source.WaitForFrameSet(std::chrono::seconds(5));
    ASSERT_NE(set, nullptr) << "no frame set from the fake camera within 5 s";
    const Frame& frame = set->frames[0];
    ASSERT_TRUE(frame.valid);
    EXPECT_GT(frame.timestamp_ns, last_t);
    if (sets > 0) {
      EXPECT_GT(frame.device_frame_id, last_id);
    }
    last_t = frame.timestamp_ns;
    last_id = frame.device_frame_id;
    // The fake's pattern: (x + y + frame id) % 255, scaled by 1 + gain + log10(exposure / 10 ms),
    // here 1 + log10(0.5); the region is where the pattern is generated (it starts at 0,0).
    const double scale = 1.0 + std::log10(0.5);
    for (int y = 0; y < 32; ++y) {
      for (int x = 0; x < 64; ++x) {
        const double v = static_cast<double>((x + y + frame.device_frame_id) % 255) * scale;
        ASSERT_EQ(frame.image.At(x, y), static_cast<uint8_t>(v)) << x << "," << y << " frame " << frame.device_frame_id;
      }
    }
    ++sets;
  }
  source.Stop();
  const SourceStats stats = source.Stats();
  EXPECT_GE(stats.delivered, 12u);
  EXPECT_EQ(stats.failed_buffers, 0u);
  EXPECT_EQ(stats.cameras_lost, 0u);
  const auto cameras = source.CameraStats();
  ASSERT_EQ(cameras.size(), 1u);
  EXPECT_GE(cameras[0].stats.frames, 12u);
  EXPECT_TRUE(cameras[0].stats.connected);
}

// Software trigger mode configures (TriggerMode On, TriggerSource Software, the TriggerSoftware
// command) and streams with the trigger thread running. The in-process fake then runs at its
// own 25 Hz (it does not pace frames by TriggerSoftware), so the rate is not checked here.
TEST_F(AravisFake, SoftwareTriggerModeConfiguresAndStreams) {
  AravisSource source(OneFake("?trigger=software&trigger_hz=40&region=0,0,32,16"));
  source.Open();
  EXPECT_NEAR(source.NominalFps(), 40.0, 1e-9);
  source.Start();
  uint64_t last_id = 0;
  for (int i = 0; i < 8; ++i) {
    auto set = source.WaitForFrameSet(std::chrono::seconds(5));
    ASSERT_NE(set, nullptr) << "no triggered frame within 5 s";
    ASSERT_TRUE(set->frames[0].valid);
    if (i > 0) {
      EXPECT_GT(set->frames[0].device_frame_id, last_id);
    }
    last_id = set->frames[0].device_frame_id;
  }
  source.Stop();
  EXPECT_EQ(source.Stats().cameras_lost, 0u);
}

// Capture thread, synchronizer and producer reuse their buffers: after warm-up, delivering a
// frame set allocates nothing on the C++ heap (Aravis' own GLib allocations are not counted).
// That is the normal path: a set dropped because the consumer fell behind, or a buffer the camera
// failed, is an event with a message (allocated). On a loaded machine such a window of 50 sets is
// measured again (up to 4 windows, at least one without any): CI once saw 3 allocations there.
TEST_F(AravisFake, NoAllocationPerFrameAfterWarmUp) {
  AravisSource source(OneFake("?fps=100&region=0,0,64,32"));
  source.Open();
  source.Start();
  for (int i = 0; i < 30; ++i) ASSERT_NE(source.WaitForFrameSet(std::chrono::seconds(5)), nullptr);  // warm-up
  auto abnormal = [&] {
    const SourceStats s = source.Stats();
    uint64_t camera_underruns = 0;
    for (const auto& camera : source.CameraStats()) camera_underruns += camera.stats.capture_underruns;
    return s.dropped + s.pool_underruns + s.late_frames + s.failed_buffers + s.incomplete_buffers + camera_underruns;
  };
  int clean_windows = 0;
  for (int window = 0; window < 4 && clean_windows == 0; ++window) {
    source.TakeEvents();
    const uint64_t abnormal_before = abnormal();
    const long before = testing::g_allocations.load();
    for (int i = 0; i < 50; ++i) ASSERT_NE(source.WaitForFrameSet(std::chrono::seconds(5)), nullptr);
    const long allocations = testing::g_allocations.load() - before;
    if (abnormal() != abnormal_before) continue;  // a drop or a failed buffer: its event allocates
    ++clean_windows;
    EXPECT_EQ(allocations, 0) << "heap allocations while 50 frame sets went through (none dropped)";
  }
  source.Stop();
  EXPECT_EQ(clean_windows, 1) << "every window of 50 sets had a dropped set or a failed buffer";
}

TEST_F(AravisFake, AnUnknownIdSaysWhichCamerasThereAre) {
  const std::string error = ErrorOf([] {
    AravisSource source(ParseAravisSpec("cam0=NO-SUCH-CAMERA"));
    source.Open();
  });
  EXPECT_THAT(error, HasSubstr("no Aravis camera 'NO-SUCH-CAMERA' found"));
  EXPECT_THAT(error, HasSubstr("Fake_1"));  // what was found instead
  EXPECT_THAT(error, HasSubstr("irmocap cameras"));
}

TEST_F(AravisFake, AMissingFeatureIsNamedWithTheCamera) {
  const std::string error = OpenError("?feature.BlackLevel=4");
  EXPECT_THAT(error, HasSubstr("camera cam0 (0.0.0.0) has no feature 'BlackLevel'"));
  // A feature it has is set (the fake's test register).
  EXPECT_EQ(OpenError("?feature.TestRegister=12"), "");
}

TEST_F(AravisFake, ATriggerLineTheCameraLacksListsItsLines) {
  const std::string error = OpenError("?trigger=Line1");
  EXPECT_THAT(error, HasSubstr("has no 'Line1' for feature 'TriggerSource' (it offers: Line0, Software)"));
  EXPECT_EQ(OpenError("?trigger=Line0"), "");
}

TEST_F(AravisFake, APixelFormatTheCameraLacksListsWhatItOffers) {
  const std::string error = OpenError("?pixel_format=Mono12");
  EXPECT_THAT(error, HasSubstr("has no pixel format 'Mono12'"));
  EXPECT_THAT(error, HasSubstr("of these irmocap reads Mono8, Mono16"));
}

TEST_F(AravisFake, AnUnknownPixelFormatIsRefusedBeforeOpening) {
  const std::string error = ErrorOf([] { ParseAravisSpec("cam0=Fake_1?pixel_format=RGB8"); });
  EXPECT_THAT(error, HasSubstr("unknown pixel format 'RGB8': use one of Mono8, Mono10, Mono12"));
  EXPECT_THAT(error, HasSubstr("colour formats are not supported"));
}

TEST_F(AravisFake, BadTriggerAndSyncOptionsAreRefused) {
  EXPECT_THAT(ErrorOf([] { ParseAravisSpec("a?trigger=software"); }), HasSubstr("set trigger_hz"));
  EXPECT_THAT(ErrorOf([] { ParseAravisSpec("a?trigger=Line1&fps=100"); }), HasSubstr("the trigger sets the frame rate"));
  EXPECT_THAT(ErrorOf([] { ParseAravisSpec("a?trigger=rising"); }), HasSubstr("use free, software, or an input line"));
  EXPECT_THAT(ErrorOf([] { ParseAravisSpec("a?sync=nearest"); }), HasSubstr("use timestamp or frame_id"));
  EXPECT_THAT(ErrorOf([] { ParseAravisSpec("a?on_loss=ignore"); }), HasSubstr("use continue"));
  EXPECT_THAT(ErrorOf([] { ParseAravisSpec("a?fps=fast"); }), HasSubstr("'fps=fast' is not a number"));
  EXPECT_THAT(ErrorOf([] { ParseAravisSpec("a?exposure=3"); }), HasSubstr("unknown option 'exposure' (known: pixel_format"));
  EXPECT_THAT(ErrorOf([] { ParseAravisSpec("a,a"); }), HasSubstr("given twice"));
  EXPECT_THAT(ErrorOf([] { ParseAravisSpec(""); }), HasSubstr("an empty camera id"));
  // A tolerance that lets one set hold two instants (100 frames/s: 10 ms period).
  EXPECT_THAT(OpenError("?fps=100&tolerance_ms=6"), HasSubstr("not below half the frame period"));
  // A frame rate outside the camera's range.
  EXPECT_THAT(OpenError("?fps=0.001"), HasSubstr("cannot run at 0.001 frames/s"));
}

TEST_F(AravisFake, SpecNamesCamerasAndReadsOptions) {
  const AravisSourceOptions o =
      ParseAravisSpec("left=CAM1,127.0.0.2?fps=50&tolerance_ms=1.5&max_wait_ms=40&on_loss=stop&incomplete=drop&sync=frame_id");
  ASSERT_EQ(o.cameras.size(), 2u);
  EXPECT_EQ(o.cameras[0].name, "left");
  EXPECT_EQ(o.cameras[0].id, "CAM1");
  EXPECT_EQ(o.cameras[1].name, "127.0.0.2");
  EXPECT_EQ(o.camera.frame_rate_hz, 50.0);
  EXPECT_EQ(o.sync.tolerance_ns, 1'500'000);
  EXPECT_EQ(o.sync.max_wait_ns, 40'000'000);
  EXPECT_EQ(o.sync.key, SyncKey::kFrameId);
  EXPECT_FALSE(o.sync.deliver_incomplete);
  EXPECT_EQ(o.on_camera_loss, CameraLossPolicy::kStop);
}

}  // namespace
}  // namespace irmocap
