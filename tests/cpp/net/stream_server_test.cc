// The streaming base: Publish never waits for a slow sender; the oldest unsent frames are dropped
// and counted; the newest frame is always delivered; the UDP socket binds loopback by default.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>

#include "irmocap/net/stream_server.h"
#include "irmocap/net/udp_socket.h"

namespace irmocap {
namespace {

// A server whose client hangs: Send blocks until the test releases it.
class HangingServer : public StreamServer {
 public:
  HangingServer() : StreamServer(StreamDescription{{"cap", "vest"}, {}, "actor"}, 4) {}
  ~HangingServer() override {
    Release();
    Stop();
  }
  std::string Name() const override { return "hanging"; }
  void Release() {
    {
      std::lock_guard<std::mutex> lock(mutex);
      released = true;
    }
    changed.notify_all();
  }
  std::atomic<uint64_t> last_frame{0};
  std::atomic<int> sends{0};

 protected:
  void Open() override {}
  void Close() override {}
  void Send(const StreamFrame& frame) override {
    std::unique_lock<std::mutex> lock(mutex);
    changed.wait(lock, [this] { return released; });
    last_frame = frame.frame_number;
    ++sends;
  }

 private:
  std::mutex mutex;
  std::condition_variable changed;
  bool released = false;
};

TEST(StreamServer, AHangingSenderNeverStallsPublish) {
  HangingServer server;
  server.Start();
  StreamFrame frame;
  frame.rigid_bodies.resize(2);
  for (uint64_t f = 1; f <= 200; ++f) {
    frame.frame_number = f;
    server.Publish(frame);  // would never return if it waited for the hanging sender
  }
  StreamServerStats stats = server.Stats();
  EXPECT_EQ(stats.published, 200u);
  EXPECT_EQ(server.sends.load(), 0);
  EXPECT_GE(stats.dropped, 200u - 4u - 1u);  // the ring holds 4; one frame may be in the sender's hands
  server.Release();
  for (int i = 0; i < 200 && server.last_frame.load() != 200u; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  EXPECT_EQ(server.last_frame.load(), 200u) << "the newest frame is always sent";
  stats = server.Stats();
  EXPECT_EQ(stats.sent + stats.dropped, 200u);
}

TEST(UdpSocket, BindsLoopbackByDefaultAndNamesAPortInUse) {
  UdpSocket a;
  a.Bind(UdpEndpoint{});  // 127.0.0.1, any port
  ASSERT_GT(a.LocalPort(), 0);
  UdpSocket b;
  try {
    b.Bind(UdpEndpoint{"127.0.0.1", a.LocalPort()});
    FAIL() << "a port in use was bound twice";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("another program uses the port"), std::string::npos) << e.what();
  }
  EXPECT_THROW(b.Bind(UdpEndpoint{"localhost", 0}), std::invalid_argument);  // numeric addresses only
  // A datagram to ourselves.
  const uint8_t hello[] = {1, 2, 3};
  ASSERT_TRUE(a.SendTo(ToSockaddr("127.0.0.1", a.LocalPort()), hello));
  uint8_t buffer[16];
  sockaddr_in from{};
  std::optional<size_t> n;
  for (int i = 0; i < 100 && !n; ++i) {
    n = a.ReceiveFrom(buffer, &from);
    if (!n) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  ASSERT_TRUE(n);
  EXPECT_EQ(*n, 3u);
}

}  // namespace
}  // namespace irmocap
