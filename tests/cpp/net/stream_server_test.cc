// The streaming base: Publish never waits for a slow sender; the oldest unsent frames are dropped
// and counted; the newest frame is always delivered; the UDP socket binds loopback by default.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>

#include "irmocap/net/stream_server.h"
#include "irmocap/net/udp_socket.h"
#include "irmocap/util/clock.h"

namespace irmocap {
namespace {

class SlowServer : public StreamServer {
 public:
  SlowServer() : StreamServer(StreamDescription{{"cap", "vest"}, {}, "actor"}, 4) {}
  ~SlowServer() override { Stop(); }
  std::string Name() const override { return "slow"; }
  std::atomic<uint64_t> last_frame{0};
  std::atomic<int> sends{0};

 protected:
  void Open() override {}
  void Close() override {}
  void Send(const StreamFrame& frame) override {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));  // a client that cannot keep up
    last_frame = frame.frame_number;
    ++sends;
  }
};

TEST(StreamServer, ASlowSenderNeverStallsPublish) {
  SlowServer server;
  server.Start();
  StreamFrame frame;
  frame.rigid_bodies.resize(2);
  int64_t worst_ns = 0;
  for (uint64_t f = 1; f <= 200; ++f) {
    frame.frame_number = f;
    const int64_t t0 = SteadyNowNs();
    server.Publish(frame);
    worst_ns = std::max(worst_ns, SteadyNowNs() - t0);
    std::this_thread::sleep_for(std::chrono::microseconds(500));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(150));
  const StreamServerStats stats = server.Stats();
  server.Stop();
  EXPECT_EQ(stats.published, 200u);
  EXPECT_GT(stats.dropped, 100u);  // ~100 ms of sending for ~5 s worth of frames
  EXPECT_EQ(stats.sent + stats.dropped, 200u);
  EXPECT_EQ(server.last_frame.load(), 200u) << "the newest frame is always sent";
  EXPECT_LT(worst_ns, 2'000'000) << "Publish waited for the sender";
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
