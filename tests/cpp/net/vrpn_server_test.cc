// The VRPN tracker server, checked with a client written here from VRPN's documented wire format:
// cookie exchange, sender/type descriptions, Pos_Quat values equal to what was published (metres,
// x y z w), the connection-request call-back of VRPN's default client, garbage refused with a
// counted error while other clients keep being served, and a client that stops reading never
// blocking Publish.
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <map>
#include <optional>
#include <ifaddrs.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <thread>
#include <unistd.h>

#include "irmocap/net/vrpn_messages.h"
#include "irmocap/net/vrpn_server.h"
#include "irmocap/util/clock.h"

namespace irmocap {
namespace {

using namespace std::chrono_literals;

sockaddr_in Loopback(uint16_t port) {
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(port);
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  return a;
}

// Waits (up to 3 s) for `condition`.
template <typename F>
bool WaitFor(F condition) {
  const int64_t deadline = SteadyNowNs() + 3'000'000'000;
  while (SteadyNowNs() < deadline) {
    if (condition()) return true;
    std::this_thread::sleep_for(2ms);
  }
  return condition();
}

struct Message {
  vrpn::MessageHeader header;
  std::vector<uint8_t> payload;
};

// A minimal VRPN client over one TCP socket (blocking reads with a timeout).
class TestClient {
 public:
  explicit TestClient(int fd) : fd_(fd) {
    timeval tv{2, 0};
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
  }
  ~TestClient() {
    if (fd_ >= 0) ::close(fd_);
  }
  static std::unique_ptr<TestClient> Connect(uint16_t port, int receive_buffer = 0) {
    const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    if (receive_buffer > 0) ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &receive_buffer, sizeof(receive_buffer));
    const sockaddr_in a = Loopback(port);
    if (::connect(fd, reinterpret_cast<const sockaddr*>(&a), sizeof(a)) != 0) {
      ::close(fd);
      return nullptr;
    }
    return std::make_unique<TestClient>(fd);
  }
  int fd() const { return fd_; }

  bool ReadExactly(uint8_t* data, size_t n) {
    size_t got = 0;
    while (got < n) {
      const ssize_t r = ::recv(fd_, data + got, n - got, 0);
      if (r <= 0) return false;
      got += static_cast<size_t>(r);
    }
    return true;
  }
  void Write(const void* data, size_t n) { ASSERT_EQ(::send(fd_, data, n, MSG_NOSIGNAL), static_cast<ssize_t>(n)); }

  // Reads the server's cookie, checks it and answers with ours.
  void Handshake() {
    std::array<uint8_t, vrpn::kCookieSize> cookie{};
    ASSERT_TRUE(ReadExactly(cookie.data(), cookie.size())) << "no cookie from the server";
    EXPECT_EQ(std::string(reinterpret_cast<const char*>(cookie.data())), "vrpn: ver. 07.35  0");
    EXPECT_EQ(vrpn::CheckCookie(cookie), "");
    Write(cookie.data(), cookie.size());
  }

  std::optional<Message> Read() {
    std::array<uint8_t, vrpn::kHeaderSize> h{};
    if (!ReadExactly(h.data(), h.size())) return std::nullopt;
    std::string error;
    const auto header = vrpn::ParseHeader(h, &error);
    EXPECT_TRUE(header) << error;
    if (!header) return std::nullopt;
    Message m{*header, std::vector<uint8_t>(vrpn::Padded(header->PayloadBytes()))};
    if (!ReadExactly(m.payload.data(), m.payload.size())) return std::nullopt;
    m.payload.resize(header->PayloadBytes());
    if (header->type == vrpn::kSenderDescription) senders[header->sender] = *vrpn::ParseDescription(m.payload);
    if (header->type == vrpn::kTypeDescription) types[header->sender] = *vrpn::ParseDescription(m.payload);
    return m;
  }
  std::string TypeName(const Message& m) { return types.count(m.header.type) ? types[m.header.type] : ""; }
  std::string SenderName(const Message& m) { return senders.count(m.header.sender) ? senders[m.header.sender] : ""; }

  // True when the server closed the connection (within the read timeout).
  bool ClosedByServer() {
    uint8_t b[256];
    while (true) {
      const ssize_t r = ::recv(fd_, b, sizeof(b), 0);
      if (r == 0) return true;
      if (r < 0) return errno == ECONNRESET;
    }
  }

  std::map<int32_t, std::string> senders, types;

 private:
  int fd_ = -1;
};

StreamDescription Description() { return StreamDescription{{"cap", "vest"}, {}, "actor"}; }

StreamFrame MakeFrame(uint64_t number) {
  StreamFrame frame;
  frame.frame_number = number;
  frame.timestamp_ns = 1'234'567'891'234 + static_cast<int64_t>(number) * 8'333'333;
  frame.rigid_bodies.resize(2);
  frame.rigid_bodies[0] = {1, true, Vec3d(100.0 + number, -250.5, 1234.25), glm::normalize(Quatd(0.9, 0.1, -0.3, 0.2)), 0.4};
  frame.rigid_bodies[1] = {2, false, Vec3d(1, 2, 3), Quatd(1, 0, 0, 0), 0.0};  // not tracked: not sent
  frame.has_skeleton = true;
  for (size_t j = 0; j < kNumJoints; ++j) {
    frame.joint_known[j] = j != 5;
    frame.joint_mm[j] = Vec3d(10.0 * j, -3.5 * j + number, 900.0 + j);
    frame.joint_rotation[j] = glm::normalize(Quatd(1.0, 0.01 * j, 0.02, -0.03 * j));
  }
  return frame;
}

VrpnServerOptions AnyPort() {
  VrpnServerOptions o;
  o.port = 0;
  return o;
}

// Reads until the frame message of `number` and its poses (up to the next frame message or `expected` poses).
struct ReceivedFrame {
  bool found = false;
  vrpn::TimeVal frame_time;
  int64_t timestamp_ns = 0;
  std::map<std::pair<std::string, int32_t>, vrpn::PosQuat> poses;  // (device, sensor)
  std::vector<vrpn::TimeVal> pose_times;
};
ReceivedFrame ReadFrame(TestClient& client, uint64_t number, size_t expected_poses) {
  ReceivedFrame r;
  while (auto m = client.Read()) {
    if (client.TypeName(*m) == vrpn::kFrameType) {
      EXPECT_EQ(client.SenderName(*m), "irmocap");
      const auto decoded = vrpn::DecodeFrame(m->payload);
      if (!decoded) break;
      if (r.found) break;
      if (decoded->first == number) {
        r.found = true;
        r.frame_time = m->header.time;
        r.timestamp_ns = decoded->second;
      }
    } else if (r.found && client.TypeName(*m) == vrpn::kPosQuatType) {
      const auto pose = vrpn::DecodePosQuat(m->payload);
      EXPECT_TRUE(pose);
      r.poses[{client.SenderName(*m), pose->sensor}] = *pose;
      r.pose_times.push_back(m->header.time);
      if (r.poses.size() == expected_poses) break;
    }
  }
  return r;
}

TEST(VrpnMessages, HeaderPaddingAndTimeConversion) {
  std::vector<uint8_t> out;
  const std::array<uint8_t, 5> payload{1, 2, 3, 4, 5};
  vrpn::AppendMessage(out, {7, 8}, 3, 4, payload, 9);
  ASSERT_EQ(out.size(), 24u + 8u);  // payload padded to 8
  EXPECT_EQ(vrpn::GetU32(out.data()), 24u + 5u) << "length counts the header and the unpadded payload";
  std::string error;
  const auto h = vrpn::ParseHeader(out, &error);
  ASSERT_TRUE(h);
  EXPECT_EQ(h->time.seconds, 7);
  EXPECT_EQ(h->time.microseconds, 8);
  EXPECT_EQ(h->sender, 3);
  EXPECT_EQ(h->type, 4);
  EXPECT_EQ(out[24 + 5], 0);
  const vrpn::TimeVal t = vrpn::TimeValFromNs(-1500);  // floor: -1 s + 999998 us
  EXPECT_EQ(t.seconds, -1);
  EXPECT_EQ(t.microseconds, 999998);
  EXPECT_EQ(vrpn::TimeValFromNs(2'000'003'999).microseconds, 3);
}

TEST(VrpnServer, RefusesNamesVrpnCannotCarry) {
  EXPECT_THROW(VrpnServer(StreamDescription{{"a@b"}, {}, ""}), std::invalid_argument);
  EXPECT_THROW(VrpnServer(StreamDescription{{"actor"}, {}, "actor"}), std::invalid_argument);
  EXPECT_THROW(VrpnServer(StreamDescription{{std::string(120, 'x')}, {}, ""}), std::invalid_argument);
  VrpnServerOptions bad;
  bad.host = "localhost-ish";
  VrpnServer server(Description(), bad);
  EXPECT_THROW(server.Start(), std::invalid_argument);
}

TEST(VrpnServer, HandshakeDescriptionsAndPosesEqualToPublished) {
  VrpnServer server(Description(), AnyPort());
  server.Start();
  ASSERT_GT(server.Port(), 0);
  auto client = TestClient::Connect(server.Port());
  ASSERT_TRUE(client);
  client->Handshake();
  ASSERT_TRUE(WaitFor([&] { return server.ClientStats().clients_connected == 1; }));

  const StreamFrame frame = MakeFrame(7);
  server.Publish(frame);
  const ReceivedFrame got = ReadFrame(*client, 7, 1 + (kNumJoints - 1));
  ASSERT_TRUE(got.found) << "no 'irmocap frame' message for frame 7";
  EXPECT_EQ((std::map<int32_t, std::string>{{0, "cap"}, {1, "vest"}, {2, "actor"}, {3, "irmocap"}}), client->senders);
  EXPECT_EQ(got.timestamp_ns, frame.timestamp_ns);
  const vrpn::TimeVal want_time = vrpn::TimeValFromNs(frame.timestamp_ns);
  EXPECT_EQ(got.frame_time.seconds, want_time.seconds);
  EXPECT_EQ(got.frame_time.microseconds, want_time.microseconds);
  for (const vrpn::TimeVal& t : got.pose_times) {
    EXPECT_EQ(t.seconds, want_time.seconds);
    EXPECT_EQ(t.microseconds, want_time.microseconds) << "every message carries the mid-exposure time";
  }
  ASSERT_EQ(got.poses.size(), 1 + (kNumJoints - 1)) << "cap + 19 known joints (vest is not tracked, joint 5 unknown)";
  EXPECT_EQ(got.poses.count({"vest", 0}), 0u);
  EXPECT_EQ(got.poses.count({"actor", 5}), 0u);
  const vrpn::PosQuat& cap = got.poses.at({"cap", 0});
  const StreamRigidBody& body = frame.rigid_bodies[0];
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(cap.position[k], body.position_mm[k] / 1000.0, 1e-12) << "metres";
  EXPECT_DOUBLE_EQ(cap.quat_xyzw[0], body.rotation.x);
  EXPECT_DOUBLE_EQ(cap.quat_xyzw[1], body.rotation.y);
  EXPECT_DOUBLE_EQ(cap.quat_xyzw[2], body.rotation.z);
  EXPECT_DOUBLE_EQ(cap.quat_xyzw[3], body.rotation.w);
  for (size_t j = 0; j < kNumJoints; ++j) {
    if (j == 5) continue;
    const vrpn::PosQuat& joint = got.poses.at({"actor", static_cast<int32_t>(j)});
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(joint.position[k], frame.joint_mm[j][k] / 1000.0, 1e-12) << j;
    EXPECT_DOUBLE_EQ(joint.quat_xyzw[0], frame.joint_rotation[j].x);
    EXPECT_DOUBLE_EQ(joint.quat_xyzw[3], frame.joint_rotation[j].w);
  }

  // A client device pings; the server answers with a pong from the same device.
  std::vector<uint8_t> out;
  vrpn::AppendDescription(out, vrpn::kSenderDescription, 41, "vest", {0, 0}, 0);
  vrpn::AppendDescription(out, vrpn::kTypeDescription, 17, vrpn::kPingType, {0, 0}, 1);
  vrpn::AppendMessage(out, {0, 0}, 41, 17, {}, 2);
  client->Write(out.data(), out.size());
  bool pong = false;
  while (auto m = client->Read()) {
    if (client->TypeName(*m) == vrpn::kPongType) {
      EXPECT_EQ(client->SenderName(*m), "vest");
      pong = true;
      break;
    }
  }
  EXPECT_TRUE(pong);
  server.Stop();
  EXPECT_EQ(server.ClientStats().protocol_errors, 0u);
}

// VRPN's default client listens on a TCP port and sends "<ip> <port>" to the server's UDP port.
TEST(VrpnServer, ConnectionRequestIsCalledBack) {
  VrpnServer server(Description(), AnyPort());
  server.Start();
  const int listener = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in any = Loopback(0);
  ASSERT_EQ(::bind(listener, reinterpret_cast<sockaddr*>(&any), sizeof(any)), 0);
  ASSERT_EQ(::listen(listener, 1), 0);
  socklen_t length = sizeof(any);
  ::getsockname(listener, reinterpret_cast<sockaddr*>(&any), &length);
  const std::string request = "127.0.0.1 " + std::to_string(ntohs(any.sin_port));
  const int udp = ::socket(AF_INET, SOCK_DGRAM, 0);
  const sockaddr_in server_address = Loopback(server.Port());
  ASSERT_GT(::sendto(udp, request.c_str(), request.size() + 1, 0, reinterpret_cast<const sockaddr*>(&server_address),
                     sizeof(server_address)),
            0);
  pollfd p{listener, POLLIN, 0};
  ASSERT_EQ(::poll(&p, 1, 3000), 1) << "the server did not call back";
  TestClient client(::accept(listener, nullptr, nullptr));
  client.Handshake();
  ASSERT_TRUE(WaitFor([&] { return server.ClientStats().clients_connected == 1; }));
  server.Publish(MakeFrame(3));
  const ReceivedFrame got = ReadFrame(client, 3, kNumJoints);
  ASSERT_TRUE(got.found);
  EXPECT_NEAR(got.poses.at({"cap", 0}).position[0], 0.103, 1e-12);
  ::close(udp);
  ::close(listener);
}

// A UDP connection request whose call-back the policy does not allow is not called back.
void ExpectNoCallBack(VrpnServer& server, const sockaddr_in& from, const sockaddr_in& server_address) {
  const int listener = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in at = from;
  at.sin_port = 0;
  ASSERT_EQ(::bind(listener, reinterpret_cast<sockaddr*>(&at), sizeof(at)), 0);
  ASSERT_EQ(::listen(listener, 1), 0);
  socklen_t length = sizeof(at);
  ::getsockname(listener, reinterpret_cast<sockaddr*>(&at), &length);
  char ip[INET_ADDRSTRLEN] = {};
  ::inet_ntop(AF_INET, &at.sin_addr, ip, sizeof(ip));
  const std::string request = std::string(ip) + " " + std::to_string(ntohs(at.sin_port));
  const int udp = ::socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in udp_from = from;
  udp_from.sin_port = 0;
  ASSERT_EQ(::bind(udp, reinterpret_cast<sockaddr*>(&udp_from), sizeof(udp_from)), 0);
  const uint64_t refused = server.ClientStats().call_backs_refused;
  ASSERT_GT(::sendto(udp, request.c_str(), request.size() + 1, 0, reinterpret_cast<const sockaddr*>(&server_address),
                     sizeof(server_address)),
            0);
  ASSERT_TRUE(WaitFor([&] { return server.ClientStats().call_backs_refused == refused + 1; }));
  pollfd p{listener, POLLIN, 0};
  EXPECT_EQ(::poll(&p, 1, 300), 0) << "the server called back " << request;
  EXPECT_NE(server.ClientStats().last_error.find("not called back"), std::string::npos)
      << server.ClientStats().last_error;
  ::close(udp);
  ::close(listener);
}

// One forged UDP datagram used to make the server open a TCP connection to any port at the
// sender's address. Now: never with call_back = none; with the default, only for loopback senders.
TEST(VrpnServer, CallsBackOnlyWhereItsPolicyAllows) {
  VrpnServerOptions none = AnyPort();
  none.call_back = VrpnCallBack::kNone;
  VrpnServer closed(Description(), none);
  closed.Start();
  ExpectNoCallBack(closed, Loopback(0), Loopback(closed.Port()));

  // A sender on another interface of this machine (skipped where there is none, e.g. in a
  // loopback-only network namespace): refused under the default policy.
  ifaddrs* interfaces = nullptr;
  ASSERT_EQ(::getifaddrs(&interfaces), 0);
  std::optional<sockaddr_in> other;
  for (ifaddrs* i = interfaces; i != nullptr; i = i->ifa_next) {
    if (i->ifa_addr == nullptr || i->ifa_addr->sa_family != AF_INET) continue;
    const auto* a = reinterpret_cast<const sockaddr_in*>(i->ifa_addr);
    if ((ntohl(a->sin_addr.s_addr) >> 24) != 127) other = *a;
  }
  ::freeifaddrs(interfaces);
  if (!other) GTEST_SKIP() << "no non-loopback IPv4 interface to send from";
  VrpnServerOptions everywhere = AnyPort();
  everywhere.host = "0.0.0.0";
  VrpnServer open(Description(), everywhere);
  open.Start();
  sockaddr_in server_address = *other;
  server_address.sin_port = htons(open.Port());
  ExpectNoCallBack(open, *other, server_address);
}

// 40 idle TCP connections (no cookie) used to lock a real client out in 12 of 27 tries. The
// oldest unfinished handshakes now make room, so the real client always gets in.
TEST(VrpnServer, IdleConnectionsCannotLockARealClientOut) {
  VrpnServerOptions options = AnyPort();
  options.max_clients = 32;
  options.handshake_timeout_ms = 10000;  // the idle ones would hold their slots for 10 s
  VrpnServer server(Description(), options);
  server.Start();
  for (int attempt = 0; attempt < 5; ++attempt) {
    std::vector<std::unique_ptr<TestClient>> idle;
    for (int i = 0; i < 40; ++i) {
      idle.push_back(TestClient::Connect(server.Port()));
      ASSERT_NE(idle.back(), nullptr);
    }
    ASSERT_TRUE(WaitFor([&] { return server.ClientStats().clients_accepted >= 40u * (attempt + 1); }));
    auto real = TestClient::Connect(server.Port());
    ASSERT_NE(real, nullptr);
    real->Handshake();
    ASSERT_TRUE(WaitFor([&] { return server.ClientStats().clients_connected == 1; })) << "attempt " << attempt;
    real.reset();
    ASSERT_TRUE(WaitFor([&] { return server.ClientStats().clients_connected == 0; }));
  }
  const VrpnServerStats stats = server.ClientStats();
  EXPECT_GE(stats.handshakes_evicted, 5u * 36u);  // 4 unfinished handshakes from 127.0.0.1 at most
  EXPECT_NE(stats.last_error.find("replaced by a newer connection"), std::string::npos) << stats.last_error;
}

TEST(VrpnServer, GarbageDropsThatClientWithACountedErrorAndOthersKeepReceiving) {
  VrpnServer server(Description(), AnyPort());
  server.Start();
  auto good = TestClient::Connect(server.Port());
  good->Handshake();
  ASSERT_TRUE(WaitFor([&] { return server.ClientStats().clients_connected == 1; }));

  // 1. Not a VRPN cookie, shorter than one: refused at once, not after the 3 s handshake timeout.
  auto http = TestClient::Connect(server.Port());
  const std::string get = "GET / HTTP/1.0\r\n\r\n";
  const int64_t t0 = SteadyNowNs();
  http->Write(get.data(), get.size());
  EXPECT_TRUE(http->ClosedByServer());
  EXPECT_LT(SteadyNowNs() - t0, 1'000'000'000);
  ASSERT_TRUE(WaitFor([&] { return server.ClientStats().protocol_errors == 1; }));
  EXPECT_NE(server.ClientStats().last_error.find("not a VRPN 07 cookie"), std::string::npos)
      << server.ClientStats().last_error;

  // 2. A good cookie, then a truncated header and the connection closed.
  {
    auto truncated = TestClient::Connect(server.Port());
    truncated->Handshake();
    const uint8_t partial[10] = {0, 0, 0, 40, 0, 0, 0, 1, 0, 0};
    truncated->Write(partial, sizeof(partial));
  }
  ASSERT_TRUE(WaitFor([&] { return server.ClientStats().protocol_errors == 2; }));
  EXPECT_NE(server.ClientStats().last_error.find("truncated"), std::string::npos) << server.ClientStats().last_error;

  // 3. A header whose length is shorter than a header.
  auto liar = TestClient::Connect(server.Port());
  liar->Handshake();
  uint8_t header[24] = {};
  vrpn::PutU32(header, 8);
  liar->Write(header, sizeof(header));
  EXPECT_TRUE(liar->ClosedByServer());
  ASSERT_TRUE(WaitFor([&] { return server.ClientStats().protocol_errors == 3; }));
  EXPECT_NE(server.ClientStats().last_error.find("shorter than its header"), std::string::npos);

  // 4. A malformed connection request on the UDP port.
  const int udp = ::socket(AF_INET, SOCK_DGRAM, 0);
  const sockaddr_in server_address = Loopback(server.Port());
  ::sendto(udp, "hello", 5, 0, reinterpret_cast<const sockaddr*>(&server_address), sizeof(server_address));
  ASSERT_TRUE(WaitFor([&] { return server.ClientStats().protocol_errors == 4; }));
  ::close(udp);

  // The good client is still served.
  server.Publish(MakeFrame(11));
  const ReceivedFrame got = ReadFrame(*good, 11, kNumJoints);
  EXPECT_TRUE(got.found);
  EXPECT_EQ(got.poses.size(), kNumJoints);
  const VrpnServerStats stats = server.ClientStats();
  EXPECT_EQ(stats.clients_connected, 1u);
  EXPECT_EQ(stats.clients_dropped, 3u);
  EXPECT_EQ(server.Stats().send_errors, 0u);
}

TEST(VrpnServer, AClientThatStopsReadingNeverBlocksPublishAndIsDisconnected) {
  VrpnServerOptions options = AnyPort();
  options.client_buffer_bytes = 16 * 1024;
  options.socket_send_buffer_bytes = 8 * 1024;
  // Long enough that the reading client, starved of the CPU on a loaded 2-core machine (ctest runs
  // tests in parallel), is not taken for a stuck one: at 300 ms it once was, and stopped receiving.
  options.stuck_client_timeout_ms = 1000;
  VrpnServer server(Description(), options);
  server.Start();
  auto stuck = TestClient::Connect(server.Port(), 4096);
  stuck->Handshake();  // then never reads again
  auto reader = TestClient::Connect(server.Port());
  reader->Handshake();
  ASSERT_TRUE(WaitFor([&] { return server.ClientStats().clients_connected == 2; }));

  std::atomic<uint64_t> last_frame{0};
  std::atomic<bool> reading{true};
  std::thread reader_thread([&] {
    while (reading) {
      auto m = reader->Read();
      if (!m) continue;
      if (reader->TypeName(*m) == vrpn::kFrameType) last_frame = vrpn::DecodeFrame(m->payload)->first;
    }
  });

  constexpr uint64_t kFrames = 1500;  // ~1.9 kB each: ~2.9 MB, far more than the stuck client takes
  std::vector<int64_t> publish_ns;
  for (uint64_t f = 1; f <= kFrames; ++f) {
    const StreamFrame frame = MakeFrame(f);
    const int64_t t0 = SteadyNowNs();
    server.Publish(frame);
    publish_ns.push_back(SteadyNowNs() - t0);
    std::this_thread::sleep_for(100us);
  }
  EXPECT_TRUE(WaitFor([&] { return last_frame.load() == kFrames; })) << "reader got up to " << last_frame.load();
  EXPECT_TRUE(WaitFor([&] { return server.ClientStats().clients_dropped == 1; }));
  reading = false;
  reader_thread.join();
  const VrpnServerStats stats = server.ClientStats();
  std::sort(publish_ns.begin(), publish_ns.end());
  const int64_t median_ns = publish_ns[publish_ns.size() / 2], worst_ns = publish_ns.back();
  std::printf("Publish median %.4f ms, worst %.3f ms; frames skipped for the slow client %llu; last error: %s\n", median_ns * 1e-6,
              worst_ns * 1e-6,
              static_cast<unsigned long long>(stats.frames_skipped_for_slow_clients), stats.last_error.c_str());
  // A Publish that waited for the stuck client would take the 1 s stuck timeout (or forever); the
  // worst case allows for preemption on a loaded 2-core machine.
  EXPECT_LT(median_ns, 100'000) << "Publish waited";
  EXPECT_LT(worst_ns, 100'000'000) << "Publish waited";  // a waiting Publish takes the 1 s stuck timeout
  EXPECT_GT(stats.frames_skipped_for_slow_clients, 0u);
  EXPECT_NE(stats.last_error.find("took no data"), std::string::npos) << stats.last_error;
  EXPECT_EQ(stats.clients_connected, 1u);
  EXPECT_TRUE(stuck->ClosedByServer());
}

}  // namespace
}  // namespace irmocap
