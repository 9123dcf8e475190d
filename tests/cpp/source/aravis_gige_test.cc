// Two Aravis fake GigE Vision cameras (arv-fake-gv-camera-0.8, separate processes) on
// 127.0.0.1 and 127.0.0.2, grabbed through the real GigE Vision protocol (GVCP control, GVSP
// stream over UDP) inside a private network namespace (run_in_netns.sh sets it up; without it
// the tests skip). Checks synchronized sets for 10 s (counts, timestamps, the fake's test
// pattern in every pixel), then a killed camera: the loss event, the session going on without
// it or stopping as configured, and the camera coming back when restarted.
#include <gmock/gmock.h>
#include <gtest/gtest-spi.h>
#include <gtest/gtest.h>
#include <execinfo.h>
#include <fcntl.h>
#include <glib-object.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "irmocap/source/aravis_source.h"
#include "irmocap/util/clock.h"
#include "../test_temp.h"

extern char** environ;

namespace irmocap {
namespace {

using ::testing::HasSubstr;
using namespace std::chrono_literals;

constexpr const char* kFakeCamera = "arv-fake-gv-camera-0.8";

// A GLib critical (a GObject used after it was finalized, say) or a crash in this process is a
// defect, however rare: seen once in CI (a critical, then a segfault, under a loaded parallel
// ctest) and not since. Both print the stack where they happen, so that the next occurrence
// says whose call it was; a critical also fails the running test.
void PrintStack() {
  void* frames[64];
  const int n = backtrace(frames, 64);
  backtrace_symbols_fd(frames, n, 2);
}

GLogWriterOutput WriteGLibLog(GLogLevelFlags level, const GLogField* fields, gsize n_fields, gpointer /*data*/) {
  if (level & (G_LOG_LEVEL_CRITICAL | G_LOG_LEVEL_ERROR)) {
    for (gsize i = 0; i < n_fields; ++i)
      if (std::string(fields[i].key) == "MESSAGE")
        std::fprintf(stderr, "GLib critical in the test process: %s\n", static_cast<const char*>(fields[i].value));
    PrintStack();
    ADD_FAILURE() << "a GLib critical (its message and stack are above)";
  }
  return g_log_writer_default(level, fields, n_fields, nullptr);
}

void PrintStackAndDie(int signal_number) {
  std::fprintf(stderr, "signal %d in the test process:\n", signal_number);
  PrintStack();
  std::signal(signal_number, SIG_DFL);
  std::raise(signal_number);
}

[[maybe_unused]] const bool kTrapsInstalled = [] {
  g_log_set_writer_func(WriteGLibLog, nullptr, nullptr);
  std::signal(SIGSEGV, PrintStackAndDie);
  std::signal(SIGABRT, PrintStackAndDie);
  return true;
}();

std::string SkipReason() {
  if (const char* reason = std::getenv("IRMOCAP_NETNS_SKIP")) return reason;
  if (!std::getenv("IRMOCAP_NETNS")) return "not in a private network namespace: run through run_in_netns.sh (ctest does)";
  for (const char* dir : {"/usr/bin", "/usr/local/bin", "/bin"}) {
    if (std::filesystem::exists(std::filesystem::path(dir) / kFakeCamera)) return "";
  }
  return std::string(kFakeCamera) + " not found (Debian package aravis-tools)";
}

// One fake camera process.
class FakeCamera {
 public:
  FakeCamera(std::string address, std::string serial) : address_(std::move(address)), serial_(std::move(serial)) {}
  ~FakeCamera() { Kill(); }
  // Each start logs to a file of its own, with the fake's controller and stream events
  // (ARV_DEBUG), so that a failure can show what the camera did (PrintLog).
  void Start() {
    log_ = TestTempPath("fake-" + serial_ + "-" + std::to_string(++starts_) + ".log").string();
    const std::string& log = log_;
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&actions, 1, 2);
    // Real-time priority where allowed (chrt): a camera's clock and sensor are not starved by
    // a busy host, so the fake's frame timing should not be either (it stamps a frame when its
    // process wakes for it).
    std::string chrt = "chrt", fifo = "-f", priority = "20";
    std::string program = kFakeCamera;
    std::string i = "-i", s = "-s";
    char* with_chrt[] = {chrt.data(), fifo.data(), priority.data(), program.data(), i.data(), address_.data(), s.data(),
                         serial_.data(), nullptr};
    char* plain[] = {program.data(), i.data(), address_.data(), s.data(), serial_.data(), nullptr};
    const bool realtime = std::system("chrt -f 20 true >/dev/null 2>&1") == 0;
    std::vector<std::string> env_strings;
    for (char** e = environ; *e; ++e)
      if (std::string(*e).rfind("ARV_DEBUG=", 0) != 0) env_strings.emplace_back(*e);
    env_strings.emplace_back("ARV_DEBUG=device:3,stream-thread:3");
    std::vector<char*> env;
    for (std::string& e : env_strings) env.push_back(e.data());
    env.push_back(nullptr);
    ASSERT_EQ(posix_spawnp(&pid_, realtime ? "chrt" : kFakeCamera, &actions, nullptr, realtime ? with_chrt : plain, env.data()), 0)
        << "cannot start " << kFakeCamera;
    posix_spawn_file_actions_destroy(&actions);
  }
  // SIGKILL: the camera vanishes without a word, like a pulled cable.
  void Kill() {
    if (pid_ <= 0) return;
    kill(pid_, SIGKILL);
    waitpid(pid_, nullptr, 0);
    pid_ = -1;
  }
  // The last start's log without the per-packet lines (register reads, packets received): who
  // took and left control, heartbeat timeouts, ignored writes, streams started and stopped, and
  // the last frames sent.
  void PrintLog() const {
    std::ifstream in(log_);
    std::string line;
    std::vector<std::string> frames;
    std::printf("--- %s (the fake camera %s) ---\n", log_.c_str(), serial_.c_str());
    while (std::getline(in, line)) {
      if (line.find("Read register") != std::string::npos || line.find("Read memory") != std::string::npos ||
          line.find("Control packet received") != std::string::npos)
        continue;
      if (line.find("Send frame") != std::string::npos) {
        frames.push_back(line);
        continue;
      }
      if (!frames.empty()) std::printf("  (%zu frames sent, the last: %s)\n", frames.size(), frames.back().c_str());
      frames.clear();
      std::printf("  %s\n", line.c_str());
    }
    if (!frames.empty()) std::printf("  (%zu frames sent, the last: %s)\n", frames.size(), frames.back().c_str());
  }

 private:
  std::string address_, serial_, log_;
  int starts_ = 0;
  pid_t pid_ = -1;
};

bool WaitForCameras(const std::vector<std::string>& serials, std::chrono::seconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    size_t found = 0;
    for (const CameraDeviceInfo& info : ListAravisCameras())
      for (const auto& serial : serials) found += info.serial == serial;
    if (found == serials.size()) return true;
    std::this_thread::sleep_for(100ms);
  }
  return false;
}

// Every pixel is the fake's pattern for this frame: (x + y + frame id) % 255 (gain 0, 10 ms exposure).
bool HasTestPattern(const Frame& frame, std::string* why) {
  for (int y = 0; y < frame.image.height; ++y) {
    for (int x = 0; x < frame.image.width; ++x) {
      const auto want = static_cast<uint8_t>((static_cast<uint64_t>(x + y) + frame.device_frame_id) % 255);
      if (frame.image.At(x, y) != want) {
        *why = "pixel " + std::to_string(x) + "," + std::to_string(y) + " of frame " + std::to_string(frame.device_frame_id) +
               " is " + std::to_string(frame.image.At(x, y)) + ", pattern says " + std::to_string(want);
        return false;
      }
    }
  }
  return true;
}

class AravisGigE : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string reason = SkipReason();
    if (!reason.empty()) GTEST_SKIP() << reason;
    cam1_.Start();
    cam2_.Start();
    ASSERT_TRUE(WaitForCameras({"CAM1", "CAM2"}, 10s)) << "the two fake cameras were not discovered within 10 s";
  }
  FakeCamera cam1_{"127.0.0.1", "CAM1"};
  FakeCamera cam2_{"127.0.0.2", "CAM2"};
};

// The trap above: a critical fails the test that caused it (needs no camera).
TEST(GLibCriticalTrap, FailsTheRunningTest) {
  EXPECT_NONFATAL_FAILURE(g_object_ref(static_cast<GObject*>(nullptr)), "a GLib critical");
}

TEST_F(AravisGigE, GrabsSynchronizedFrameSetsForTenSeconds) {
  // The fake cameras stamp a frame when their process wakes for it: on a busy shared 2-core
  // machine that can be ~10 ms late (even at real-time priority), so the rate is low enough
  // (25 frames/s, 40 ms apart) for a tolerance that such a frame still meets (12 < 20 ms).
  constexpr double kFps = 25.0;
  AravisSource source(ParseAravisSpec("cam0=CAM1,cam1=127.0.0.2?fps=25&region=0,0,256,256&clock=shared&tolerance_ms=12&max_wait_ms=100"));
  source.Open();
  ASSERT_EQ(source.Cameras().size(), 2u);
  EXPECT_EQ(source.Cameras()[1].width, 256);
  EXPECT_EQ(source.Cameras()[1].height, 256);
  EXPECT_THAT(source.Describe(), HasSubstr("cam0 (127.0.0.1), cam1 (127.0.0.2)"));
  source.Start();
  const int64_t start_ns = SteadyNowNs();
  size_t sets = 0, complete = 0, pattern_checked = 0;
  int64_t last_t[2] = {0, 0};
  int64_t max_spread_ns = 0;
  std::string why;
  while (SteadyNowNs() - start_ns < 10'000'000'000) {
    auto set = source.WaitForFrameSet(2s);
    ASSERT_NE(set, nullptr) << "no frame set for 2 s";
    ++sets;
    const Frame& a = set->frames[0];
    const Frame& b = set->frames[1];
    for (int c = 0; c < 2; ++c) {
      const Frame& f = set->frames[c];
      if (!f.valid) continue;
      EXPECT_GT(f.timestamp_ns, last_t[c]) << "camera " << c << " timestamps must increase";
      last_t[c] = f.timestamp_ns;
      // Every tenth set: every pixel; the others: one row (a whole check of each costs ~1 ms).
      if (sets % 10 == 0) {
        ASSERT_TRUE(HasTestPattern(f, &why)) << why;
        ++pattern_checked;
      } else {
        const auto want = static_cast<uint8_t>((100 + f.device_frame_id) % 255);
        ASSERT_EQ(f.image.At(100, 0), want) << "frame " << f.device_frame_id;
      }
      // The set's time is now: mid-exposure within a frame of the host receiving it.
      EXPECT_LT(std::abs(f.host_timestamp_ns - f.timestamp_ns), 200'000'000);
    }
    if (std::getenv("IRMOCAP_DEBUG") && sets < 80)
      std::printf("set %zu: %d %d  ids %llu %llu  t %lld %lld  diff %.3f ms  host %.3f\n", sets, a.valid, b.valid,
                  (unsigned long long)a.device_frame_id, (unsigned long long)b.device_frame_id, (long long)a.timestamp_ns,
                  (long long)b.timestamp_ns, (a.timestamp_ns - b.timestamp_ns) / 1e6, (a.host_timestamp_ns - a.timestamp_ns) / 1e6);
    if (a.valid && b.valid) {
      ++complete;
      max_spread_ns = std::max(max_spread_ns, std::abs(a.timestamp_ns - b.timestamp_ns));
      EXPECT_LE(std::abs(a.timestamp_ns - b.timestamp_ns), 12'000'000) << "a set mixes instants";
    }
  }
  source.Stop();
  const SourceStats stats = source.Stats();
  std::printf("sets %zu complete %zu (%.1f/s) max spread %.3f ms, dropped %llu incomplete %llu late %llu\n", sets,
              complete, static_cast<double>(sets) / 10.0, static_cast<double>(max_spread_ns) / 1e6,
              static_cast<unsigned long long>(stats.dropped), static_cast<unsigned long long>(stats.incomplete_sets),
              static_cast<unsigned long long>(stats.late_frames));
  // 10 s at 25 frames/s = 250 instants; a loaded machine may lose some, never most. An instant
  // split in two (a frame stamped later than the tolerance) adds a set: rare, but possible.
  EXPECT_GT(sets, 10 * kFps * 0.6);
  EXPECT_LE(sets, 10 * kFps * 1.1 + 5);
  EXPECT_GT(complete, sets * 3 / 4);
  EXPECT_GT(pattern_checked, 20u);
  EXPECT_EQ(stats.failed_buffers, 0u);
  EXPECT_EQ(stats.cameras_lost, 0u);
  for (const auto& camera : source.CameraStats()) EXPECT_GT(camera.stats.frames, 10 * kFps * 0.6) << camera.name;
}

// Waits (consuming sets) for an event of `kind`; returns it, or one with camera -1 on timeout.
SourceEvent WaitForEvent(AravisSource& source, SourceEventKind kind, std::chrono::seconds timeout,
                         size_t* sets_without_cam1 = nullptr) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    auto set = source.WaitForFrameSet(100ms);
    if (set && sets_without_cam1 && set->frames[0].valid && !set->frames[1].valid) {
      EXPECT_TRUE(set->frames[1].image.empty()) << "a missing camera has no image";
      ++*sets_without_cam1;
    }
    for (SourceEvent& event : source.TakeEvents()) {
      if (event.kind == kind) return event;
      if (event.kind == SourceEventKind::kCameraLost || event.kind == SourceEventKind::kCameraRecovered)
        std::printf("while waiting: %s\n", event.message.c_str());  // for a failure's reader
    }
  }
  return SourceEvent{kind, -1, "", 0, "timed out"};
}

// On a failure (also one that returns early), what the killed and restarted camera did.
struct PrintLogOnFailure {
  const FakeCamera& camera;
  ~PrintLogOnFailure() {
    if (::testing::Test::HasFailure()) camera.PrintLog();
  }
};

TEST_F(AravisGigE, GoesOnWithoutALostCameraAndTakesItBack) {
  const PrintLogOnFailure print_log_on_failure{cam2_};
  AravisSource source(ParseAravisSpec("cam0=CAM1,cam1=CAM2?fps=25&region=0,0,256,256&clock=shared&tolerance_ms=12&on_loss=continue&loss_timeout_ms=150&reconnect_ms=200"));
  source.Open();
  source.Start();
  for (int i = 0; i < 20; ++i) ASSERT_NE(source.WaitForFrameSet(2s), nullptr);
  source.TakeEvents();

  const int64_t killed_ns = SteadyNowNs();
  cam2_.Kill();
  size_t without_cam1 = 0;
  const SourceEvent lost = WaitForEvent(source, SourceEventKind::kCameraLost, 5s, &without_cam1);
  ASSERT_EQ(lost.camera, 1) << lost.message;
  EXPECT_EQ(lost.camera_name, "cam1");
  EXPECT_THAT(lost.message, HasSubstr("camera cam1 (127.0.0.2) lost: no frame for 150 ms"));
  EXPECT_THAT(lost.message, HasSubstr("going on without it"));
  EXPECT_THAT(lost.message, testing::MatchesRegex(".*\\(last frame [0-9]+ ms ago; [0-9]+ frames since capture started\\).*"));
  const double detect_ms = static_cast<double>(lost.host_time_ns - killed_ns) / 1e6;
  std::printf("camera loss reported %.0f ms after the kill\n", detect_ms);
  EXPECT_LT(detect_ms, 1000.0);  // by design 150 ms + one 20 ms poll; generous on a loaded machine

  // The sets go on with camera 0 only.
  for (int i = 0; i < 15; ++i) {
    auto set = source.WaitForFrameSet(2s);
    ASSERT_NE(set, nullptr) << "the source stopped with one camera lost";
    if (set->frames[0].valid && !set->frames[1].valid) ++without_cam1;
  }
  EXPECT_GE(without_cam1, 12u);

  cam2_.Start();
  const SourceEvent back = WaitForEvent(source, SourceEventKind::kCameraRecovered, 20s);
  ASSERT_EQ(back.camera, 1) << "camera 1 did not come back within 20 s of its restart";
  EXPECT_THAT(back.message, HasSubstr("camera cam1 (127.0.0.2) is back"));
  // Whole sets again, with the restarted camera's pattern.
  size_t complete = 0;
  std::string why;
  for (int i = 0; i < 40 && complete < 10; ++i) {
    auto set = source.WaitForFrameSet(2s);
    ASSERT_NE(set, nullptr);
    if (!set->frames[0].valid || !set->frames[1].valid) continue;
    ++complete;
    ASSERT_TRUE(HasTestPattern(set->frames[1], &why)) << why;
    EXPECT_LE(std::abs(set->frames[0].timestamp_ns - set->frames[1].timestamp_ns), 12'000'000);
  }
  EXPECT_EQ(complete, 10u);
  for (const SourceEvent& event : source.TakeEvents())
    EXPECT_NE(event.kind, SourceEventKind::kCameraLost) << "lost again after it came back: " << event.message;
  source.Stop();
  const SourceStats stats = source.Stats();
  // Lost once by the kill, back once. The restarted camera used to be counted lost a second time
  // in CI: the dead connection's late "leave control" (from the same address) took control from
  // the new connection; the camera is now re-opened only once the dead connection is released.
  EXPECT_EQ(stats.cameras_lost, 1u);
  EXPECT_EQ(stats.cameras_recovered, 1u);
  const auto cameras = source.CameraStats();
  EXPECT_EQ(cameras[1].stats.lost, 1u);
  EXPECT_EQ(cameras[1].stats.recovered, 1u);
  EXPECT_TRUE(cameras[1].stats.connected);
}

TEST_F(AravisGigE, StopsWithAnErrorNamingTheLostCamera) {
  AravisSource source(ParseAravisSpec("cam0=CAM1,cam1=CAM2?fps=25&region=0,0,256,256&on_loss=stop"));
  source.Open();
  source.Start();
  for (int i = 0; i < 10; ++i) ASSERT_NE(source.WaitForFrameSet(2s), nullptr);
  const int64_t killed_ns = SteadyNowNs();
  cam2_.Kill();
  std::string error;
  const auto deadline = std::chrono::steady_clock::now() + 5s;
  while (error.empty() && std::chrono::steady_clock::now() < deadline) {
    try {
      source.WaitForFrameSet(100ms);
    } catch (const CameraLostError& e) {
      error = e.what();
      std::printf("error after %.0f ms\n", (SteadyNowNs() - killed_ns) / 1e6);
    }
  }
  EXPECT_THAT(error, HasSubstr("camera cam1 (127.0.0.2) lost"));
  EXPECT_THAT(error, HasSubstr("stopping (on_loss = stop)"));
  EXPECT_THAT(error, HasSubstr("or use on_loss = continue"));
  // After the error the source has ended: no more sets, and Stop() returns.
  EXPECT_EQ(source.WaitForFrameSet(200ms), nullptr);
  source.Stop();
  bool reported = false;
  for (const SourceEvent& event : source.TakeEvents()) reported = reported || event.kind == SourceEventKind::kCameraLost;
  EXPECT_TRUE(reported);
}

}  // namespace
}  // namespace irmocap
