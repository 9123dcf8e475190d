// irmocap_bench_stream_latency: from the end of the skeleton module to the client's receive, on
// loopback, at 240 frames/s with 4 clients, for each streaming protocol (issue 5 target: p99 <= 1 ms).
// The frames are what the MoCap module produces (a fitted synthetic actor: 20 joints with rotations,
// 2 models, 30 markers). The publish time is stamped where the StreamModule runs, just after the
// skeleton module; the servers send from their own threads; 4 client threads receive and decode
// the frame number. Latency = the time the client has the whole frame - publish time, same host
// steady clock. Each protocol serves its 4 clients the way it does in a studio:
//   VMC    one sender per target application (OSC over UDP pushes to a configured address);
//   NatNet one server, 4 unicast clients that each sent NAT_CONNECT to the command port;
//   VRPN   one server, 4 TCP clients after the cookie exchange; a frame is complete when its
//          frame message and all its pose messages are read.
#include <arpa/inet.h>
#include <sys/socket.h>
#include <unistd.h>

#include <oscpack/osc/OscReceivedElements.h>

#include <array>
#include <atomic>
#include <cstdio>
#include <functional>
#include <memory>
#include <thread>

#include "bench_common.h"
#include "irmocap/net/natnet_server.h"
#include "irmocap/net/vmc_server.h"
#include "irmocap/net/vrpn_messages.h"
#include "irmocap/net/vrpn_server.h"
#include "irmocap/skeleton/skeleton_fitter.h"
#include "irmocap/skeleton/synthetic_actor.h"
#include "irmocap/util/clock.h"

namespace {

using namespace irmocap;

constexpr int kClients = 4;
constexpr double kFps = 240.0;

sockaddr_in LoopbackAddress(uint16_t port) {
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(port);
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  return a;
}

// A client thread: Receive() blocks for at most 100 ms and records (frame, time it was complete).
class Client {
 public:
  virtual ~Client() = default;
  void Run() {
    received_.reserve(20000);
    thread_ = std::thread([this] {
      while (!stop_) Receive();
    });
  }
  void Stop() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
  }
  const std::vector<std::pair<uint64_t, int64_t>>& received() const { return received_; }

 protected:
  virtual void Receive() = 0;
  void Got(uint64_t frame, int64_t now_ns) { received_.emplace_back(frame, now_ns); }
  std::vector<char> buffer_ = std::vector<char>(1 << 17);

 private:
  std::vector<std::pair<uint64_t, int64_t>> received_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
};

// A UDP socket on a free loopback port with a 100 ms receive timeout.
int OpenUdpClientSocket(uint16_t* port) {
  const int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in a = LoopbackAddress(0);
  ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a));
  timeval tv{0, 100000};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
  socklen_t length = sizeof(a);
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &length);
  *port = ntohs(a.sin_port);
  return fd;
}

// VMC: OSC bundles; the frame number is the argument of /irmocap/frame.
class VmcClient : public Client {
 public:
  VmcClient() { fd_ = OpenUdpClientSocket(&port_); }
  ~VmcClient() override { ::close(fd_); }
  uint16_t port() const { return port_; }

 protected:
  void Receive() override {
    const ssize_t n = ::recv(fd_, buffer_.data(), buffer_.size(), 0);
    if (n <= 0) return;
    const int64_t now = SteadyNowNs();
    osc::ReceivedPacket packet(buffer_.data(), static_cast<osc::osc_bundle_element_size_t>(n));
    if (!packet.IsBundle()) return;
    osc::ReceivedBundle bundle(packet);
    for (auto e = bundle.ElementsBegin(); e != bundle.ElementsEnd(); ++e) {
      osc::ReceivedMessage m(*e);
      if (std::string(m.AddressPattern()) == "/irmocap/frame") Got(static_cast<uint64_t>(m.ArgumentsBegin()->AsInt64()), now);
    }
  }

 private:
  int fd_ = -1;
  uint16_t port_ = 0;
};

// NatNet unicast: NAT_CONNECT to the command port, then NAT_FRAMEOFDATA datagrams arrive from the
// data port; the frame number is the uint32 after the 4-byte header. Like OptiTrack's unicast
// clients it sends NAT_KEEPALIVE every second (the server drops a client silent for 5 s).
class NatNetClient : public Client {
 public:
  explicit NatNetClient(uint16_t command_port) : command_(LoopbackAddress(command_port)) {
    uint16_t port = 0;
    fd_ = OpenUdpClientSocket(&port);
    SendRequest(natnet::kConnect);
  }
  ~NatNetClient() override { ::close(fd_); }

 protected:
  void Receive() override {
    if (const int64_t now = SteadyNowNs(); now - last_request_ns_ > 1'000'000'000) SendRequest(natnet::kKeepAlive);
    const ssize_t n = ::recv(fd_, buffer_.data(), buffer_.size(), 0);
    if (n < 8) return;
    const int64_t now = SteadyNowNs();
    uint16_t id = 0;
    uint32_t frame = 0;
    std::memcpy(&id, buffer_.data(), 2);
    std::memcpy(&frame, buffer_.data() + 4, 4);
    if (id == natnet::kFrameOfData) Got(frame, now);
  }

 private:
  void SendRequest(uint16_t id) {
    const uint8_t request[4] = {static_cast<uint8_t>(id), 0, 0, 0};
    ::sendto(fd_, request, sizeof(request), 0, reinterpret_cast<const sockaddr*>(&command_), sizeof(command_));
    last_request_ns_ = SteadyNowNs();
  }
  sockaddr_in command_;
  int fd_ = -1;
  int64_t last_request_ns_ = 0;
};

// VRPN over TCP: the cookie exchange, then a stream of messages. A frame is complete when its
// "irmocap frame" message and the `messages_per_frame` - 1 pose messages after it are read.
class VrpnClient : public Client {
 public:
  VrpnClient(uint16_t port, const std::vector<uint32_t>& messages_per_frame) : messages_per_frame_(messages_per_frame) {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    const sockaddr_in a = LoopbackAddress(port);
    if (::connect(fd_, reinterpret_cast<const sockaddr*>(&a), sizeof(a)) != 0) throw std::runtime_error("VRPN connect failed");
    timeval tv{0, 100000};
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
    const auto cookie = vrpn::MakeCookie();
    ::send(fd_, cookie.data(), cookie.size(), MSG_NOSIGNAL);
  }
  ~VrpnClient() override { ::close(fd_); }

 protected:
  void Receive() override {
    const ssize_t n = ::recv(fd_, buffer_.data(), buffer_.size(), 0);
    if (n <= 0) return;
    const int64_t now = SteadyNowNs();
    stream_.insert(stream_.end(), buffer_.begin(), buffer_.begin() + n);
    size_t at = 0;
    if (!cookie_read_) {
      if (stream_.size() < vrpn::kCookieSize) return;
      at = vrpn::kCookieSize;
      cookie_read_ = true;
    }
    while (stream_.size() - at >= vrpn::kHeaderSize) {
      std::string error;
      const auto header = vrpn::ParseHeader(std::span(stream_).subspan(at, vrpn::kHeaderSize), &error);
      if (!header) throw std::runtime_error("VRPN client: " + error);
      const size_t bytes = vrpn::kHeaderSize + vrpn::Padded(header->PayloadBytes());
      if (stream_.size() - at < bytes) break;
      const auto payload = std::span(stream_).subspan(at + vrpn::kHeaderSize, header->PayloadBytes());
      if (header->type == vrpn::kSenderDescription) {
        if (vrpn::ParseDescription(payload) == std::string(VrpnServer::kFrameSenderName)) frame_sender_ = header->sender;
      } else if (header->sender == frame_sender_ && header->type >= 0) {
        if (const auto frame = vrpn::DecodeFrame(payload)) {
          frame_ = frame->first;
          remaining_ = messages_per_frame_[frame_] - 1;
        }
      } else if (header->type >= 0 && remaining_ > 0) {
        --remaining_;
      }
      if (frame_ != kNone && remaining_ == 0) {
        Got(frame_, now);
        frame_ = kNone;
      }
      at += bytes;
    }
    stream_.erase(stream_.begin(), stream_.begin() + static_cast<std::ptrdiff_t>(at));
  }

 private:
  static constexpr uint64_t kNone = ~uint64_t{0};
  int fd_ = -1;
  const std::vector<uint32_t>& messages_per_frame_;
  std::vector<uint8_t> stream_;
  bool cookie_read_ = false;
  int32_t frame_sender_ = -1000;
  uint64_t frame_ = kNone;
  uint32_t remaining_ = 0;
};

struct Result {
  std::string protocol;
  size_t received = 0, expected = 0;
  uint64_t dropped = 0;
  std::vector<double> latency_us;  // sorted
  double Quantile(double p) const {
    return latency_us.empty() ? 0.0 : latency_us[std::min(latency_us.size() - 1, static_cast<size_t>(p * latency_us.size()))];
  }
};

// Publishes `frames` at 240 Hz to `servers` and collects what `clients` received.
Result Measure(const std::string& protocol, const std::vector<StreamFrame>& frames,
               const std::vector<std::shared_ptr<StreamServer>>& servers,
               const std::vector<std::unique_ptr<Client>>& clients) {
  for (const auto& c : clients) c->Run();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // connections and descriptions settle
  std::vector<int64_t> published(frames.size());
  const int64_t start = SteadyNowNs() + 100'000'000;
  for (size_t f = 0; f < frames.size(); ++f) {
    SleepUntilSteadyNs(start + static_cast<int64_t>(static_cast<double>(f) * 1e9 / kFps));
    published[f] = SteadyNowNs();  // the end of the skeleton module
    for (const auto& server : servers) server->Publish(frames[f]);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  Result result;
  result.protocol = protocol;
  result.expected = frames.size() * clients.size();
  for (const auto& server : servers) {
    result.dropped += server->Stats().dropped;
    server->Stop();
  }
  for (const auto& c : clients) {
    c->Stop();
    result.received += c->received().size();
    for (const auto& [frame, t] : c->received()) result.latency_us.push_back(static_cast<double>(t - published[frame]) * 1e-3);
  }
  std::sort(result.latency_us.begin(), result.latency_us.end());
  return result;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace irmocap::bench;
  const bool quick = HasFlag(argc, argv, "--quick");
  const int num_frames = quick ? 480 : 2400;  // 2 s or 10 s per protocol
  // Frames as the MoCap module makes them: the fitted synthetic actor.
  const SyntheticActor actor;
  SkeletonFitter fitter(actor.Models(), actor.Config());
  std::vector<StreamFrame> frames(static_cast<size_t>(num_frames));
  std::vector<uint32_t> vrpn_messages_per_frame(frames.size());
  ActorFrame pose;
  for (int f = 0; f < num_frames; ++f) {
    actor.Pose(ActorMotion::kWalking, std::fmod(f / kFps, 4.0), &pose);
    const SkeletonFit& fit = fitter.Fit(pose.markers_mm, static_cast<uint64_t>(f));
    StreamFrame& s = frames[static_cast<size_t>(f)];
    s.frame_number = static_cast<uint64_t>(f);
    s.timestamp_ns = static_cast<int64_t>(f * 1e9 / kFps);
    s.has_skeleton = true;
    uint32_t& vrpn_messages = vrpn_messages_per_frame[static_cast<size_t>(f)];
    vrpn_messages = 1;
    for (size_t j = 0; j < kNumJoints; ++j) {
      s.joint_mm[j] = fit.skeleton.Get(static_cast<Joint>(j)).value_or(Vec3d(0.0));
      s.joint_known[j] = fit.rotations.known[j];
      s.joint_rotation[j] = glm::quat_cast(fit.rotations.world_from_joint[j]);
      vrpn_messages += s.joint_known[j] ? 1 : 0;
    }
    for (size_t m = 0; m < fitter.matches().size(); ++m) {
      const ModelMatch& match = fitter.matches()[m];
      s.rigid_bodies.push_back(StreamRigidBody{static_cast<int32_t>(m + 1), match.found, match.position_mm,
                                               glm::quat_cast(match.world_from_model.rotation), match.rms_mm});
      vrpn_messages += match.found ? 1 : 0;
    }
    for (const Vec3d& p : pose.markers_mm) s.markers.push_back(StreamMarker{0, p});
  }
  StreamDescription description;
  for (const RigidModel& m : actor.Models()) description.rigid_bodies.push_back(m.name);
  description.skeleton_name = "actor";

  std::vector<Result> results;
  {  // VMC: one sender per target.
    std::vector<std::shared_ptr<StreamServer>> servers;
    std::vector<std::unique_ptr<Client>> clients;
    for (int i = 0; i < kClients; ++i) {
      auto client = std::make_unique<VmcClient>();
      VmcServerOptions o;
      o.target = UdpEndpoint{"127.0.0.1", client->port()};
      servers.push_back(std::make_shared<VmcServer>(description, o));
      servers.back()->Start();
      clients.push_back(std::move(client));
    }
    results.push_back(Measure("VMC", frames, servers, clients));
  }
  {  // NatNet: one unicast server, 4 connected clients.
    NatNetOptions o;
    o.command_port = 0;
    o.data_port = 0;
    o.multicast_group.clear();
    auto server = std::make_shared<NatNetServer>(description, o);
    server->Start();
    std::vector<std::unique_ptr<Client>> clients;
    for (int i = 0; i < kClients; ++i) clients.push_back(std::make_unique<NatNetClient>(server->CommandPort()));
    results.push_back(Measure("NatNet 4.1 (unicast)", frames, {server}, clients));
  }
  {  // VRPN: one server, 4 TCP clients.
    VrpnServerOptions o;
    o.port = 0;
    auto server = std::make_shared<VrpnServer>(description, o);
    server->Start();
    std::vector<std::unique_ptr<Client>> clients;
    for (int i = 0; i < kClients; ++i) clients.push_back(std::make_unique<VrpnClient>(server->Port(), vrpn_messages_per_frame));
    results.push_back(Measure("VRPN (TCP)", frames, {server}, clients));
  }

  std::printf("%d clients per protocol on loopback, %d frames at %.0f frames/s (20 joints with rotations, 2 models, "
              "30 markers).\n\n", kClients, num_frames, kFps);
  std::printf("| protocol | frames received | dropped by the server queue | latency us: median | p90 | p99 | p99.9 | max |\n"
              "|---|---:|---:|---:|---:|---:|---:|---:|\n");
  bool all_met = true;
  for (const Result& r : results) {
    std::printf("| %s | %zu of %zu | %llu | %.1f | %.1f | %.1f | %.1f | %.1f |\n", r.protocol.c_str(), r.received,
                r.expected, static_cast<unsigned long long>(r.dropped), r.Quantile(0.5), r.Quantile(0.9),
                r.Quantile(0.99), r.Quantile(0.999), r.latency_us.empty() ? 0.0 : r.latency_us.back());
    all_met = all_met && !r.latency_us.empty() && r.Quantile(0.99) <= 1000.0 && r.received == r.expected;
  }
  std::printf("\nTarget p99 <= 1000 us with every frame received, for every protocol: %s.\n", all_met ? "met" : "NOT met");
  return 0;
}
