// The NatNet server seen from a bare UDP client on loopback: NAT_CONNECT gets NAT_SERVERINFO
// (NatNet 4.1), NAT_REQUEST_MODELDEF the definitions, replies and frames come from the data
// socket, every frame ends with the end-of-data tag and carries the frame number and the
// mid-exposure timestamp; garbage is refused and counted; a silent client is dropped. (The real
// check, with OptiTrack's and other clients, is tests/python/test_natnet.py.)
#include <gtest/gtest.h>

#include <arpa/inet.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <numbers>
#include <thread>

#include "irmocap/net/natnet_server.h"
#include "irmocap/net/udp_socket.h"
#include "irmocap/util/clock.h"

namespace irmocap {
namespace {

using namespace std::chrono_literals;

template <typename T>
T Read(const std::vector<uint8_t>& b, size_t at) {
  T v{};
  EXPECT_LE(at + sizeof(T), b.size());
  if (at + sizeof(T) <= b.size()) std::memcpy(&v, b.data() + at, sizeof(T));
  return v;
}

std::string ReadString(const std::vector<uint8_t>& b, size_t* at) {
  std::string s;
  while (*at < b.size() && b[*at] != 0) s.push_back(static_cast<char>(b[(*at)++]));
  ++*at;
  return s;
}

struct Received {
  std::vector<uint8_t> bytes;
  uint16_t from_port = 0;
  uint16_t id() const { return bytes.size() >= 2 ? Read<uint16_t>(bytes, 0) : 0xFFFF; }
};

class Client {
 public:
  Client() { socket_.Bind(UdpEndpoint{"127.0.0.1", 0}); }
  void SendRaw(uint16_t port, const std::vector<uint8_t>& bytes) {
    ASSERT_TRUE(socket_.SendTo(ToSockaddr("127.0.0.1", port), bytes));
  }
  void Send(uint16_t port, uint16_t id, const std::string& payload = "") {
    std::vector<uint8_t> b(4);
    const uint16_t n = static_cast<uint16_t>(payload.empty() ? 0 : payload.size() + 1);
    std::memcpy(b.data(), &id, 2);
    std::memcpy(b.data() + 2, &n, 2);
    if (!payload.empty()) {
      b.insert(b.end(), payload.begin(), payload.end());
      b.push_back(0);
    }
    SendRaw(port, b);
  }
  // The next datagram whose message id is `id` (others skipped), within 2 s.
  std::optional<Received> Wait(uint16_t id, std::chrono::milliseconds timeout = 2000ms) {
    const int64_t end = SteadyNowNs() + std::chrono::nanoseconds(timeout).count();
    std::vector<uint8_t> buffer(70000);
    while (SteadyNowNs() < end) {
      sockaddr_in from{};
      if (auto n = socket_.ReceiveFrom(buffer, &from)) {
        Received r{std::vector<uint8_t>(buffer.begin(), buffer.begin() + static_cast<std::ptrdiff_t>(*n)),
                   ntohs(from.sin_port)};
        if (r.id() == id) return r;
      } else {
        std::this_thread::sleep_for(1ms);
      }
    }
    return std::nullopt;
  }
  // Every byte that arrives within `window` (to measure what a server sends back).
  size_t BytesWithin(std::chrono::milliseconds window) {
    const int64_t end = SteadyNowNs() + std::chrono::nanoseconds(window).count();
    std::vector<uint8_t> buffer(70000);
    size_t total = 0;
    while (SteadyNowNs() < end) {
      sockaddr_in from{};
      if (auto n = socket_.ReceiveFrom(buffer, &from)) total += *n;
      else std::this_thread::sleep_for(1ms);
    }
    return total;
  }
  void Connect(uint16_t port) {
    Send(port, natnet::kConnect, "Ping");
    ASSERT_TRUE(Wait(natnet::kServerInfo)) << "no NAT_SERVERINFO";
  }
  void Drain() {
    std::vector<uint8_t> buffer(70000);
    sockaddr_in from{};
    while (socket_.ReceiveFrom(buffer, &from)) {
    }
  }

 private:
  UdpSocket socket_;
};

StreamDescription TestDescription() {
  return StreamDescription{{"cap", "wand"}, {"cap:front", "cap:back", "loose"}, "actor"};
}

NatNetOptions UnicastOptions() {
  NatNetOptions o;
  o.command_port = 0;  // any free ports
  o.data_port = 0;
  o.multicast_group.clear();
  return o;
}

StreamFrame TestFrame(uint64_t number) {
  StreamFrame f;
  f.frame_number = number;
  f.timestamp_ns = 1'234'567'890 + static_cast<int64_t>(number) * 8'333'333;
  f.processed_host_ns = SteadyNowNs();
  f.rigid_bodies.resize(2);
  f.rigid_bodies[0] = StreamRigidBody{1, true, Vec3d(100.0, 2000.0, 1700.0),
                                      glm::angleAxis(0.3, glm::normalize(glm::dvec3(0.0, 0.0, 1.0))), 0.5};
  f.rigid_bodies[1] = StreamRigidBody{2, false, Vec3d(0.0), Quatd(1, 0, 0, 0), 0.0};
  f.markers = {StreamMarker{1, Vec3d(110.0, 2010.0, 1720.0)}, StreamMarker{0, Vec3d(-5.0, 6.0, 7.0)}};
  return f;
}

// Offsets of the frame's sections: skips marker sets and other markers via their byte counts.
size_t RigidBodySectionAt(const std::vector<uint8_t>& frame) {
  size_t at = 4 + 4;                       // header, frame number
  at += 8 + Read<uint32_t>(frame, at + 4);  // marker sets: count, bytes, data
  at += 8 + Read<uint32_t>(frame, at + 4);  // other markers
  return at;
}

TEST(NatNetServer, AnswersConnectWithServerInfoFromTheDataSocket) {
  NatNetServer server(TestDescription(), UnicastOptions());
  server.Start();
  Client client;
  client.Send(server.CommandPort(), natnet::kConnect, "Ping");
  const auto info = client.Wait(natnet::kServerInfo);
  ASSERT_TRUE(info) << "no NAT_SERVERINFO";
  EXPECT_EQ(info->from_port, server.DataPort()) << "replies come from the data socket";
  EXPECT_EQ(Read<uint16_t>(info->bytes, 2), info->bytes.size() - 4) << "header payload bytes";
  ASSERT_GE(info->bytes.size(), 4u + 279u);
  EXPECT_STREQ(reinterpret_cast<const char*>(info->bytes.data() + 4), "irmocap");
  EXPECT_EQ(info->bytes[4 + 256 + 4], 4) << "NatNet major";
  EXPECT_EQ(info->bytes[4 + 256 + 5], 1) << "NatNet minor";
  EXPECT_EQ(Read<uint64_t>(info->bytes, 4 + 264), 1'000'000'000u) << "clock ticks per second";
  EXPECT_EQ(Read<uint16_t>(info->bytes, 4 + 272), server.DataPort());
  EXPECT_EQ(info->bytes[4 + 274], 0) << "unicast";
  // A NAT_CONNECT without payload (libmotioncapture sends one) is answered too.
  client.Send(server.CommandPort(), natnet::kConnect);
  EXPECT_TRUE(client.Wait(natnet::kServerInfo));
  EXPECT_EQ(server.NatNetStatistics().clients, 1u);
  EXPECT_EQ(server.NatNetStatistics().bad_requests, 0u);
}

TEST(NatNetServer, SendsTheModelDefinitions) {
  NatNetServer server(TestDescription(), UnicastOptions());
  server.Start();
  Client client;
  client.Connect(server.CommandPort());
  client.Send(server.CommandPort(), natnet::kRequestModelDef);
  const auto def = client.Wait(natnet::kModelDef);
  ASSERT_TRUE(def);
  EXPECT_EQ(def->from_port, server.DataPort());
  const std::vector<uint8_t>& b = def->bytes;
  EXPECT_EQ(Read<uint16_t>(b, 2), b.size() - 4);
  size_t at = 4;
  const uint32_t count = Read<uint32_t>(b, at);
  at += 4;
  EXPECT_EQ(count, 4u + 2u + 1u) << "marker sets cap, wand, actor, all; rigid bodies cap, wand; skeleton";
  std::vector<std::string> marker_sets, rigid_bodies, bones;
  std::vector<int32_t> bone_parents;
  std::string skeleton;
  for (uint32_t i = 0; i < count && at < b.size(); ++i) {
    const int32_t type = Read<int32_t>(b, at);
    const uint32_t bytes = Read<uint32_t>(b, at + 4);
    at += 8;
    const size_t end = at + bytes;
    size_t p = at;
    if (type == 0) {
      std::string name = ReadString(b, &p);
      const uint32_t n = Read<uint32_t>(b, p);
      p += 4;
      for (uint32_t k = 0; k < n; ++k) name += "/" + ReadString(b, &p);
      marker_sets.push_back(name);
    } else if (type == 1) {
      const std::string name = ReadString(b, &p);
      rigid_bodies.push_back(name + "#" + std::to_string(Read<int32_t>(b, p)));
      EXPECT_EQ(Read<int32_t>(b, p + 4), -1) << "no parent";
      p += 4 + 4 + 12 + 4;  // id, parent, offset, marker count (0)
    } else if (type == 2) {
      skeleton = ReadString(b, &p);
      EXPECT_EQ(Read<int32_t>(b, p), 3) << "skeleton id after the rigid bodies";
      const uint32_t n = Read<uint32_t>(b, p + 4);
      p += 8;
      for (uint32_t k = 0; k < n; ++k) {
        const std::string bone = ReadString(b, &p);
        bones.push_back(bone);
        EXPECT_EQ(Read<int32_t>(b, p), static_cast<int32_t>(k + 1)) << "bone id";
        bone_parents.push_back(Read<int32_t>(b, p + 4));
        p += 4 + 4 + 12 + 4;
      }
    }
    EXPECT_EQ(p, end) << "dataset " << i << " (type " << type << ") byte count";
    at = end;
  }
  EXPECT_EQ(at, b.size());
  EXPECT_EQ(marker_sets, (std::vector<std::string>{"cap/front/back", "wand", "actor", "all/cap:front/cap:back/loose"}));
  EXPECT_EQ(rigid_bodies, (std::vector<std::string>{"cap#1", "wand#2"}));
  EXPECT_EQ(skeleton, "actor");
  ASSERT_EQ(bones.size(), kNumJoints);
  EXPECT_EQ(bones[static_cast<size_t>(Joint::kHumanoidRoot)], "humanoidroot");
  EXPECT_EQ(bone_parents[static_cast<size_t>(Joint::kHumanoidRoot)], 0);
  EXPECT_EQ(bone_parents[static_cast<size_t>(Joint::kLKnee)], static_cast<int32_t>(Joint::kLHip) + 1);
}

TEST(NatNetServer, StreamsFramesToConnectedClientsEndingWithTheEndOfDataTag) {
  NatNetServer server(TestDescription(), UnicastOptions());
  server.Start();
  Client client;
  client.Send(server.CommandPort(), natnet::kConnect, "Ping");
  ASSERT_TRUE(client.Wait(natnet::kServerInfo));
  const StreamFrame sent = TestFrame(42);
  server.Publish(sent);
  const auto frame = client.Wait(natnet::kFrameOfData);
  ASSERT_TRUE(frame) << "no frame";
  const std::vector<uint8_t>& b = frame->bytes;
  EXPECT_EQ(frame->from_port, server.DataPort()) << "frames come from the data socket";
  EXPECT_EQ(Read<uint16_t>(b, 2), b.size() - 4);
  EXPECT_EQ(Read<int32_t>(b, 4), 42) << "frame number";
  EXPECT_EQ(Read<int32_t>(b, b.size() - 4), 0) << "end-of-data tag";
  EXPECT_EQ(Read<uint64_t>(b, b.size() - 38), static_cast<uint64_t>(sent.timestamp_ns)) << "mid-exposure ticks";
  EXPECT_DOUBLE_EQ(Read<double>(b, b.size() - 46), sent.timestamp_ns * 1e-9) << "timestamp in seconds";
  // The first rigid body, in metres and Y up: (x, z, -y).
  size_t at = RigidBodySectionAt(b);
  ASSERT_EQ(Read<int32_t>(b, at), 2) << "rigid body count";
  at += 8;
  EXPECT_EQ(Read<int32_t>(b, at), 1);
  EXPECT_FLOAT_EQ(Read<float>(b, at + 4), 0.1f);
  EXPECT_FLOAT_EQ(Read<float>(b, at + 8), 1.7f);
  EXPECT_FLOAT_EQ(Read<float>(b, at + 12), -2.0f);
  // A rotation about world Z (up) is a rotation about NatNet's Y (up).
  const Quatd q(Read<float>(b, at + 28), Read<float>(b, at + 16), Read<float>(b, at + 20), Read<float>(b, at + 24));
  const glm::dvec3 axis = glm::axis(q);
  EXPECT_NEAR(glm::angle(q), 0.3, 1e-6);
  EXPECT_NEAR(axis.y, 1.0, 1e-6) << "Z up becomes Y up";
  EXPECT_FLOAT_EQ(Read<float>(b, at + 32), 0.0005f) << "error in metres";
  EXPECT_EQ(Read<int16_t>(b, at + 36), 1) << "tracked";
  EXPECT_EQ(Read<int16_t>(b, at + 38 + 36), 0) << "second body not tracked";
}

TEST(NatNetServer, RefusesGarbageAndKeepsServing) {
  NatNetServer server(TestDescription(), UnicastOptions());
  server.Start();
  Client rogue;
  rogue.Connect(server.CommandPort());  // a stranger gets no refusal bigger than its request (below)
  rogue.SendRaw(server.CommandPort(), {0x07});                    // shorter than a header
  ASSERT_TRUE(rogue.Wait(natnet::kUnrecognizedRequest));
  rogue.SendRaw(server.CommandPort(), {0x00, 0x00, 0xFF, 0x00});  // declares 255 bytes, has none
  ASSERT_TRUE(rogue.Wait(natnet::kUnrecognizedRequest));
  rogue.Send(server.CommandPort(), 77, "what");                  // unknown message id
  const auto refusal = rogue.Wait(natnet::kUnrecognizedRequest);
  ASSERT_TRUE(refusal);
  EXPECT_NE(std::string(reinterpret_cast<const char*>(refusal->bytes.data() + 4)).find("message id 77"),
            std::string::npos);
  rogue.Send(server.CommandPort(), natnet::kRequest, "FormatTheDisk");
  ASSERT_TRUE(rogue.Wait(natnet::kUnrecognizedRequest));
  std::vector<uint8_t> noise(3000);
  for (size_t i = 0; i < noise.size(); ++i) noise[i] = static_cast<uint8_t>(i * 131 + 7);
  rogue.SendRaw(server.CommandPort(), noise);
  rogue.SendRaw(server.DataPort(), noise);
  std::this_thread::sleep_for(50ms);
  NatNetStats stats = server.NatNetStatistics();
  EXPECT_GE(stats.bad_requests, 5u);
  EXPECT_FALSE(stats.last_error.empty());
  // A well-behaved client is still served: info, a version query, frames.
  Client good;
  good.Send(server.CommandPort(), natnet::kConnect, "Ping");
  ASSERT_TRUE(good.Wait(natnet::kServerInfo));
  good.Send(server.CommandPort(), natnet::kRequest, "Bitstream");
  const auto version = good.Wait(natnet::kResponse);
  ASSERT_TRUE(version);
  EXPECT_STREQ(reinterpret_cast<const char*>(version->bytes.data() + 4), "Bitstream,4.1");
  server.Publish(TestFrame(7));
  const auto frame = good.Wait(natnet::kFrameOfData);
  ASSERT_TRUE(frame);
  EXPECT_EQ(Read<int32_t>(frame->bytes, 4), 7);
  EXPECT_TRUE(server.IsRunning());
}

// UDP source addresses can be forged: a sender that never connected must not get more bytes
// back than it sent (a spoofed 4-byte request once returned about 1 MB over 6 s), nor become a
// client by any request but NAT_CONNECT.
TEST(NatNetServer, AnswersNoStrangerMoreThanItSent) {
  NatNetServer server(TestDescription(), UnicastOptions());
  server.Start();
  server.Publish(TestFrame(1));
  std::this_thread::sleep_for(50ms);
  Client stranger;
  stranger.SendRaw(server.CommandPort(), {0x07});  // 1 byte: once answered with 142
  stranger.Send(server.CommandPort(), natnet::kRequestModelDef);
  stranger.Send(server.CommandPort(), natnet::kRequestFrameOfData);
  stranger.Send(server.CommandPort(), natnet::kKeepAlive);
  stranger.Send(server.CommandPort(), natnet::kRequest, "Bitstream");
  stranger.Send(server.CommandPort(), 77, "what");
  for (uint64_t f = 2; f <= 20; ++f) {
    server.Publish(TestFrame(f));
    std::this_thread::sleep_for(5ms);
  }
  EXPECT_EQ(stranger.BytesWithin(300ms), 0u);
  const NatNetStats stats = server.NatNetStatistics();
  EXPECT_EQ(stats.clients, 0u) << "a keep-alive or request made a stranger a client";
  EXPECT_GE(stats.unanswered, 5u);
  EXPECT_NE(stats.last_error.find("has not connected"), std::string::npos) << stats.last_error;
  // Once connected, the same requests are answered.
  stranger.Connect(server.CommandPort());
  stranger.Send(server.CommandPort(), natnet::kRequestModelDef);
  EXPECT_TRUE(stranger.Wait(natnet::kModelDef));
  EXPECT_EQ(server.NatNetStatistics().clients, 1u);
}

TEST(NatNetServer, DropsASilentClientAndKeepsPublishing) {
  NatNetOptions options = UnicastOptions();
  options.client_timeout_s = 0.2;
  NatNetServer server(TestDescription(), options);
  server.Start();
  {
    Client gone;
    gone.Send(server.CommandPort(), natnet::kConnect, "Ping");
    ASSERT_TRUE(gone.Wait(natnet::kServerInfo));
  }  // its socket is closed: frames to it go nowhere
  EXPECT_EQ(server.NatNetStatistics().clients, 1u);
  int64_t worst_ns = 0;
  for (uint64_t f = 1; f <= 60; ++f) {
    const int64_t t0 = SteadyNowNs();
    server.Publish(TestFrame(f));
    worst_ns = std::max(worst_ns, SteadyNowNs() - t0);
    std::this_thread::sleep_for(8ms);
  }
  const NatNetStats stats = server.NatNetStatistics();
  EXPECT_EQ(stats.clients, 0u);
  EXPECT_EQ(stats.clients_timed_out, 1u);
  EXPECT_NE(stats.last_error.find("dropped"), std::string::npos) << stats.last_error;
  EXPECT_EQ(server.Stats().published, 60u);
  EXPECT_GE(server.Stats().sent, 1u);
  // Generous: a Publish that waited on a socket would take as long as the client stayed silent (200 ms).
  EXPECT_LT(worst_ns, 50'000'000);
}

TEST(NatNetServer, AnswersAFrameRequestAndFitsHugeFramesInOneDatagram) {
  NatNetServer server(TestDescription(), UnicastOptions());
  server.Start();
  StreamFrame big = TestFrame(9);
  big.markers.assign(4000, StreamMarker{0, Vec3d(1.0, 2.0, 3.0)});
  server.Publish(big);
  std::this_thread::sleep_for(50ms);
  Client client;
  client.Connect(server.CommandPort());
  client.Drain();
  client.Send(server.CommandPort(), natnet::kRequestFrameOfData);
  const auto frame = client.Wait(natnet::kFrameOfData);
  ASSERT_TRUE(frame);
  EXPECT_LE(frame->bytes.size(), natnet::kMaxPacketBytes);
  EXPECT_EQ(Read<int32_t>(frame->bytes, frame->bytes.size() - 4), 0);
  EXPECT_GT(server.NatNetStatistics().markers_left_out, 0u);
  EXPECT_LT(server.NatNetStatistics().markers_left_out, 4000u - 1000u) << "only what does not fit is left out";
}

TEST(NatNetServer, RejectsBadOptionsAndNamesAPortInUse) {
  NatNetOptions bad = UnicastOptions();
  bad.multicast_group = "10.0.0.1";
  EXPECT_THROW(NatNetServer(TestDescription(), bad), std::invalid_argument);
  bad = UnicastOptions();
  bad.local_ip = "localhost";
  EXPECT_THROW(NatNetServer(TestDescription(), bad), std::invalid_argument);
  NatNetServer first(TestDescription(), UnicastOptions());
  first.Start();
  NatNetOptions same = UnicastOptions();
  same.command_port = first.CommandPort();
  NatNetServer second(TestDescription(), same);
  try {
    second.Start();
    FAIL() << "a command port in use was bound twice";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("another program uses the port"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(second.IsRunning());
}

TEST(NatNetPackets, SkeletonBonesAreRelativeToTheirParents) {
  const StreamDescription d{{}, {}, "actor"};
  const natnet::Layout layout = natnet::Layout::FromDescription(d);
  StreamFrame f;
  f.has_skeleton = true;
  for (size_t j = 0; j < kNumJoints; ++j) {
    f.joint_known[j] = true;
    f.joint_mm[j] = Vec3d(10.0 * j, 5.0, 1000.0 + j);
    f.joint_rotation[j] = glm::angleAxis(0.1 * j, glm::dvec3(0, 0, 1));
  }
  std::vector<uint8_t> b;
  natnet::EncodeFrame(f, layout, natnet::EncodeOptions{}, 0, &b);
  size_t at = RigidBodySectionAt(b);
  at += 8 + Read<uint32_t>(b, at + 4);  // rigid bodies (none)
  ASSERT_EQ(Read<int32_t>(b, at), 1) << "one skeleton";
  at += 8;
  EXPECT_EQ(Read<int32_t>(b, at), 1) << "skeleton id";
  ASSERT_EQ(Read<int32_t>(b, at + 4), static_cast<int32_t>(kNumJoints));
  at += 8;
  const size_t knee = static_cast<size_t>(Joint::kLKnee), hip = static_cast<size_t>(Joint::kLHip);
  const size_t bone_at = at + knee * 38;
  EXPECT_EQ(Read<int32_t>(b, bone_at), (1 << 16) | static_cast<int32_t>(knee + 1));
  const Vec3d expected = glm::inverse(f.joint_rotation[hip]) * (f.joint_mm[knee] - f.joint_mm[hip]) * 1e-3;
  EXPECT_NEAR(Read<float>(b, bone_at + 4), expected.x, 1e-6);
  EXPECT_NEAR(Read<float>(b, bone_at + 8), expected.y, 1e-6);
  EXPECT_NEAR(Read<float>(b, bone_at + 12), expected.z, 1e-6);
  const Quatd local(Read<float>(b, bone_at + 28), Read<float>(b, bone_at + 16), Read<float>(b, bone_at + 20),
                    Read<float>(b, bone_at + 24));
  EXPECT_NEAR(glm::angle(local), 0.1 * (double(knee) - double(hip)), 1e-5);
}


// Several actors (issue 20): one skeleton per actor, ids after the rigid bodies', each with its
// own bone ids and its own description; a skeleton not fitted in a frame is left out of it.
TEST(NatNetPackets, SeveralSkeletonsEachWithItsOwnIdAfterTheRigidBodies) {
  StreamDescription d{{"cap"}, {}, "ann"};
  d.more_skeletons = {"bob"};
  const natnet::Layout layout = natnet::Layout::FromDescription(d);
  ASSERT_EQ(layout.skeleton_ids, (std::vector<int32_t>{2, 3}));
  StreamFrame f;
  f.rigid_bodies.push_back(StreamRigidBody{1, true, Vec3d(1.0, 2.0, 3.0)});
  f.more_skeletons.resize(1);
  for (size_t k = 0; k < 2; ++k) {
    StreamSkeleton& s = f.skeleton(k);
    s.has_skeleton = true;
    for (size_t j = 0; j < kNumJoints; ++j) {
      s.joint_known[j] = true;
      s.joint_mm[j] = Vec3d(10.0 * j, 1000.0 * k, 900.0 + j);
      s.joint_rotation[j] = Quatd(1.0, 0.0, 0.0, 0.0);
    }
  }
  const natnet::EncodeOptions world{natnet::UpAxis::kZ, false, 14.0};
  std::vector<uint8_t> b;
  natnet::EncodeFrame(f, layout, world, 0, &b);
  size_t at = RigidBodySectionAt(b);
  at += 8 + Read<uint32_t>(b, at + 4);  // the rigid body
  ASSERT_EQ(Read<int32_t>(b, at), 2) << "two skeletons";
  at += 8;
  for (int32_t id : {2, 3}) {
    EXPECT_EQ(Read<int32_t>(b, at), id) << "skeleton id";
    ASSERT_EQ(Read<int32_t>(b, at + 4), static_cast<int32_t>(kNumJoints));
    at += 8;
    EXPECT_EQ(Read<int32_t>(b, at), (id << 16) | 1) << "its root bone";
    EXPECT_NEAR(Read<float>(b, at + 8), 1.0 * (id - 2), 1e-6) << "its own joints (y = 1 m for the second)";
    at += kNumJoints * 38;
  }
  // The second actor not fitted: one skeleton, the first's.
  f.more_skeletons[0].has_skeleton = false;
  natnet::EncodeFrame(f, layout, world, 0, &b);
  at = RigidBodySectionAt(b);
  at += 8 + Read<uint32_t>(b, at + 4);
  ASSERT_EQ(Read<int32_t>(b, at), 1);
  EXPECT_EQ(Read<int32_t>(b, at + 8), 2);
  // Definitions: a skeleton description per actor, named, with its id.
  natnet::EncodeModelDefinitions(d, layout, {}, natnet::UpAxis::kZ, &b);
  const std::string bytes(b.begin(), b.end());
  for (const auto& [name, id] : {std::pair<std::string, int32_t>{"ann", 2}, {"bob", 3}}) {
    const size_t name_at = bytes.rfind(name + std::string(1, '\0'));  // after its marker set
    ASSERT_NE(name_at, std::string::npos) << name;
    EXPECT_EQ(Read<int32_t>(b, name_at + name.size() + 1), id) << name;
    EXPECT_EQ(Read<int32_t>(b, name_at + name.size() + 5), static_cast<int32_t>(kNumJoints)) << name;
  }
}

}  // namespace
}  // namespace irmocap
