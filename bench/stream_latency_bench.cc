// irmocap_bench_stream_latency: from the end of the skeleton module to the client's receive, on
// loopback, at 240 frames/s with 4 clients (issue 5 target: p99 <= 1 ms). The frames are what the
// MoCap module produces (a fitted synthetic actor: 20 joints with rotations, 2 models, 30 markers);
// the StreamModule's Publish stamps the time (steady clock) just after the skeleton module, the
// servers send from their own threads, and 4 client threads receive with recvfrom and decode the
// frame number. Latency = receive time - publish time, same host clock.
#include <arpa/inet.h>
#include <sys/socket.h>
#include <unistd.h>

#include <oscpack/osc/OscReceivedElements.h>

#include <atomic>
#include <cstdio>
#include <memory>
#include <thread>
#include <unordered_map>

#include "bench_common.h"
#include "irmocap/net/vmc_server.h"
#include "irmocap/skeleton/skeleton_fitter.h"
#include "irmocap/skeleton/synthetic_actor.h"
#include "irmocap/util/clock.h"

namespace {

using namespace irmocap;

// A VMC client: receives bundles, finds /irmocap/frame, records (frame, receive time).
struct Client {
  int fd = -1;
  uint16_t port = 0;
  std::vector<std::pair<int64_t, int64_t>> received;  // frame, receive ns
  std::thread thread;
  std::atomic<bool> stop{false};

  void Open() {
    fd = ::socket(AF_INET, SOCK_DGRAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a));
    timeval tv{0, 100000};
    ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
    socklen_t length = sizeof(a);
    ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &length);
    port = ntohs(a.sin_port);
    received.reserve(20000);
    thread = std::thread([this] { Loop(); });
  }
  void Loop() {
    std::vector<char> buffer(65536);
    while (!stop) {
      const ssize_t n = ::recv(fd, buffer.data(), buffer.size(), 0);
      if (n <= 0) continue;
      const int64_t now = SteadyNowNs();
      osc::ReceivedPacket packet(buffer.data(), static_cast<osc::osc_bundle_element_size_t>(n));
      if (!packet.IsBundle()) continue;
      osc::ReceivedBundle bundle(packet);
      for (auto e = bundle.ElementsBegin(); e != bundle.ElementsEnd(); ++e) {
        osc::ReceivedMessage m(*e);
        if (std::string(m.AddressPattern()) != "/irmocap/frame") continue;
        auto arg = m.ArgumentsBegin();
        received.emplace_back(arg->AsInt64(), now);
      }
    }
  }
  void Close() {
    stop = true;
    thread.join();
    ::close(fd);
  }
};

}  // namespace

int main(int argc, char** argv) {
  using namespace irmocap::bench;
  const bool quick = HasFlag(argc, argv, "--quick");
  const double fps = 240.0;
  const int frames = quick ? 480 : 2400;  // 2 s or 10 s
  constexpr int kClients = 4;
  // Frames as the MoCap module makes them: the fitted synthetic actor.
  const SyntheticActor actor;
  SkeletonFitter fitter(actor.Models(), actor.Config());
  std::vector<StreamFrame> stream(static_cast<size_t>(frames));
  ActorFrame pose;
  for (int f = 0; f < frames; ++f) {
    actor.Pose(ActorMotion::kWalking, std::fmod(f / fps, 4.0), &pose);
    const SkeletonFit& fit = fitter.Fit(pose.markers_mm, static_cast<uint64_t>(f));
    StreamFrame& s = stream[static_cast<size_t>(f)];
    s.frame_number = static_cast<uint64_t>(f);
    s.timestamp_ns = static_cast<int64_t>(f * 1e9 / fps);
    s.has_skeleton = true;
    for (size_t j = 0; j < kNumJoints; ++j) {
      s.joint_mm[j] = fit.skeleton.Get(static_cast<Joint>(j)).value_or(Vec3d(0.0));
      s.joint_known[j] = fit.rotations.known[j];
      s.joint_rotation[j] = glm::quat_cast(fit.rotations.world_from_joint[j]);
    }
    for (size_t m = 0; m < fitter.matches().size(); ++m) {
      const ModelMatch& match = fitter.matches()[m];
      s.rigid_bodies.push_back(StreamRigidBody{static_cast<int32_t>(m + 1), match.found, match.position_mm,
                                               glm::quat_cast(match.world_from_model.rotation), match.rms_mm});
    }
    for (const Vec3d& p : pose.markers_mm) s.markers.push_back(StreamMarker{0, p});
  }
  Client clients[kClients];
  std::vector<std::shared_ptr<VmcServer>> servers;
  StreamDescription description;
  for (const RigidModel& m : actor.Models()) description.rigid_bodies.push_back(m.name);
  for (Client& c : clients) {
    c.Open();
    VmcServerOptions o;
    o.target = UdpEndpoint{"127.0.0.1", c.port};
    servers.push_back(std::make_shared<VmcServer>(description, o));
    servers.back()->Start();
  }
  std::vector<int64_t> published(static_cast<size_t>(frames));
  const int64_t start = SteadyNowNs() + 100'000'000;
  for (int f = 0; f < frames; ++f) {
    SleepUntilSteadyNs(start + static_cast<int64_t>(f * 1e9 / fps));
    published[static_cast<size_t>(f)] = SteadyNowNs();  // the end of the skeleton module
    for (const auto& server : servers) server->Publish(stream[static_cast<size_t>(f)]);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  for (const auto& server : servers) server->Stop();
  std::vector<double> latency_us;
  size_t received = 0;
  for (Client& c : clients) {
    c.Close();
    received += c.received.size();
    for (const auto& [frame, t] : c.received) latency_us.push_back(static_cast<double>(t - published[static_cast<size_t>(frame)]) * 1e-3);
  }
  std::sort(latency_us.begin(), latency_us.end());
  auto q = [&](double p) { return latency_us.empty() ? 0.0 : latency_us[std::min(latency_us.size() - 1, static_cast<size_t>(p * latency_us.size()))]; };
  uint64_t dropped = 0;
  for (const auto& s : servers) dropped += s->Stats().dropped;
  std::printf("VMC (OSC over UDP), %d clients on loopback, %d frames at %.0f frames/s (20 joints with rotations, 2 "
              "models); %zu of %d frame messages received, %llu dropped by the servers' queues.\n\n",
              kClients, frames, fps, received, kClients * frames, static_cast<unsigned long long>(dropped));
  std::printf("| protocol | clients | latency us: median | p90 | p99 | p99.9 | max |\n|---|---:|---:|---:|---:|---:|---:|\n");
  std::printf("| VMC | %d | %.1f | %.1f | %.1f | %.1f | %.1f |\n", kClients, q(0.5), q(0.9), q(0.99), q(0.999),
              latency_us.empty() ? 0.0 : latency_us.back());
  std::printf("\np99 %.1f us against the target of 1000 us: %s.\n", q(0.99), q(0.99) <= 1000.0 ? "met" : "NOT met");
  return 0;
}
