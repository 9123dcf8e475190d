#include "irmocap/net/vrpn_server.h"

#include <algorithm>
#include <arpa/inet.h>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <fcntl.h>
#include <map>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <stdexcept>
#include <sys/socket.h>
#include <unistd.h>

#include "irmocap/net/vrpn_messages.h"
#include "irmocap/util/check.h"
#include "irmocap/util/clock.h"

namespace irmocap {

namespace {

// Our message type ids (the client maps them by name).
constexpr int32_t kTypePosQuat = 0;
constexpr int32_t kTypeFrame = 1;
constexpr int32_t kTypePong = 2;
constexpr std::string_view kTypeNames[] = {vrpn::kPosQuatType, vrpn::kFrameType, vrpn::kPongType};

vrpn::TimeVal WallNow() {
  return vrpn::TimeValFromNs(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                 std::chrono::system_clock::now().time_since_epoch())
                                 .count());
}

void SetNoDelay(int fd, int send_buffer_bytes) {
  const int on = 1;
  ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &on, sizeof(on));
  if (send_buffer_bytes > 0) ::setsockopt(fd, SOL_SOCKET, SO_SNDBUF, &send_buffer_bytes, sizeof(send_buffer_bytes));
}

}  // namespace

struct VrpnServer::Client {
  enum class State { kConnecting, kAwaitingCookie, kConnected, kClosed };
  int fd = -1;
  std::string address;
  sockaddr_in peer{};
  State state = State::kAwaitingCookie;
  int64_t deadline_ns = 0;       // connect / cookie deadline
  int64_t last_progress_ns = 0;  // last time the kernel took bytes (or the buffer was empty)
  std::vector<uint8_t> out;
  size_t out_offset = 0;
  std::vector<uint8_t> in;
  std::map<int32_t, std::string> their_types, their_senders;  // their ids -> names

  size_t Pending() const { return out.size() - out_offset; }
};

VrpnServer::VrpnServer(StreamDescription description, VrpnServerOptions options)
    : StreamServer(std::move(description)), options_(std::move(options)) {
  const StreamDescription& d = this->description();
  auto add_sender = [this](const std::string& name, const char* what) {
    IRMOCAP_THROW_CHECK(!name.empty()) << "VRPN: a " << what << " needs a name";
    IRMOCAP_THROW_CHECK(name.size() <= vrpn::kMaxNameBytes)
        << "VRPN: " << what << " name '" << name << "' is longer than " << vrpn::kMaxNameBytes << " bytes";
    IRMOCAP_THROW_CHECK(name.find('@') == std::string::npos)
        << "VRPN: " << what << " name '" << name << "' contains '@' (clients address devices as name@host)";
    for (const std::string& other : sender_names_)
      IRMOCAP_THROW_CHECK(other != name) << "VRPN: two devices are named '" << name << "' (rename the model)";
    sender_names_.push_back(name);
  };
  for (const std::string& name : d.rigid_bodies) add_sender(name, "rigid model");
  const std::vector<std::string> skeletons = d.SkeletonNames();
  if (!skeletons.empty()) skeleton_sender_ = static_cast<int32_t>(sender_names_.size());
  for (const std::string& name : skeletons) add_sender(name, "skeleton");
  frame_sender_ = static_cast<int32_t>(sender_names_.size());
  add_sender(kFrameSenderName, "frame sender");
  IRMOCAP_THROW_CHECK(options_.client_buffer_bytes >= 4096) << "VRPN: client_buffer_bytes must be at least 4096";
  IRMOCAP_THROW_CHECK(options_.max_clients >= 1) << "VRPN: max_clients must be at least 1";
  IRMOCAP_THROW_CHECK(options_.max_handshakes_per_address >= 1)
      << "VRPN: max_handshakes_per_address must be at least 1";
  frame_bytes_.reserve(4096);
}

VrpnServer::~VrpnServer() { Stop(); }

void VrpnServer::Open() {
  const sockaddr_in address = ToSockaddr(options_.host, options_.port);  // throws for a bad address
  const std::string where = StrCat(options_.host, ":", options_.port);
  listen_fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (listen_fd_ < 0) throw std::runtime_error(StrCat("VRPN: cannot create a TCP socket: ", std::strerror(errno)));
  const int on = 1;
  ::setsockopt(listen_fd_, SOL_SOCKET, SO_REUSEADDR, &on, sizeof(on));
  if (::bind(listen_fd_, reinterpret_cast<const sockaddr*>(&address), sizeof(address)) != 0 ||
      ::listen(listen_fd_, 16) != 0) {
    const int err = errno;
    ::close(listen_fd_);
    listen_fd_ = -1;
    throw std::runtime_error(StrCat("VRPN: cannot listen on TCP ", where, ": ", std::strerror(err),
                                    err == EADDRINUSE ? " (another VRPN server uses the port: stop it or choose another port)"
                                                      : ""));
  }
  sockaddr_in bound{};
  socklen_t length = sizeof(bound);
  ::getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&bound), &length);
  const uint16_t port = ntohs(bound.sin_port);
  try {
    request_socket_.Bind(UdpEndpoint{options_.host, port});
  } catch (const std::exception& e) {
    ::close(listen_fd_);
    listen_fd_ = -1;
    throw std::runtime_error(StrCat("VRPN: connection requests: ", e.what()));
  }
  port_ = port;
}

void VrpnServer::Close() {
  for (auto& client : clients_) {
    if (client->fd >= 0) ::close(client->fd);
  }
  clients_.clear();
  clients_connected_ = 0;
  if (listen_fd_ >= 0) ::close(listen_fd_);
  listen_fd_ = -1;
  request_socket_.Close();
}

void VrpnServer::ReportError(const std::string& message) {
  std::lock_guard<std::mutex> lock(error_mutex_);
  last_error_ = message;
}

VrpnServerStats VrpnServer::ClientStats() const {
  VrpnServerStats s;
  s.clients_connected = clients_connected_.load();
  s.clients_accepted = clients_accepted_.load();
  s.clients_disconnected = clients_disconnected_.load();
  s.clients_dropped = clients_dropped_.load();
  s.handshakes_evicted = handshakes_evicted_.load();
  s.call_backs_refused = call_backs_refused_.load();
  s.protocol_errors = protocol_errors_.load();
  s.frames_skipped_for_slow_clients = frames_skipped_.load();
  s.messages_sent = messages_sent_.load();
  std::lock_guard<std::mutex> lock(error_mutex_);
  s.last_error = last_error_;
  return s;
}

void VrpnServer::Drop(Client& client, const std::string& why, bool is_error) {
  if (client.state == Client::State::kClosed) return;
  if (client.state == Client::State::kConnected) clients_connected_.fetch_sub(1);
  ::close(client.fd);
  client.fd = -1;
  client.state = Client::State::kClosed;
  if (is_error) {
    ReportError(StrCat("VRPN client ", client.address, ": ", why));  // before the count: readers see both
    clients_dropped_.fetch_add(1);
  } else {
    clients_disconnected_.fetch_add(1);
  }
}

void VrpnServer::ProtocolError(Client& client, const std::string& why) {
  Drop(client, why, true);
  protocol_errors_.fetch_add(1);
}

void VrpnServer::AcceptClients() {
  while (true) {
    sockaddr_in peer{};
    socklen_t length = sizeof(peer);
    const int fd = ::accept4(listen_fd_, reinterpret_cast<sockaddr*>(&peer), &length, SOCK_NONBLOCK | SOCK_CLOEXEC);
    if (fd < 0) return;  // EAGAIN: nobody waiting (other errors: try again next poll)
    if (!MakeRoomFor(peer)) {
      ::close(fd);
      clients_dropped_.fetch_add(1);
      ReportError(StrCat("VRPN client ", AddressString(peer), ": refused, already ", options_.max_clients,
                         " clients (VrpnServerOptions::max_clients)"));
      continue;
    }
    Client& client = AddClient(fd, peer, static_cast<int>(Client::State::kAwaitingCookie));
    const auto cookie = vrpn::MakeCookie();
    client.out.assign(cookie.begin(), cookie.end());
    clients_accepted_.fetch_add(1);
  }
}

bool VrpnServer::MakeRoomFor(const sockaddr_in& peer) {
  auto unfinished = [](const Client& c) {
    return c.state == Client::State::kConnecting || c.state == Client::State::kAwaitingCookie;
  };
  auto evict_oldest = [&](auto&& which, const char* why) {
    Client* oldest = nullptr;  // clients_ is in connection order: the first match is the oldest
    for (const auto& c : clients_) {
      if (unfinished(*c) && which(*c)) {
        oldest = c.get();
        break;
      }
    }
    if (oldest == nullptr) return false;
    Drop(*oldest, why, true);
    handshakes_evicted_.fetch_add(1);
    return true;
  };
  const auto same_address = [&](const Client& c) { return c.peer.sin_addr.s_addr == peer.sin_addr.s_addr; };
  int from_address = 0;
  for (const auto& c : clients_) from_address += unfinished(*c) && same_address(*c);
  if (from_address >= options_.max_handshakes_per_address) {
    evict_oldest(same_address, "replaced by a newer connection from its address before it sent its cookie "
                               "(VrpnServerOptions::max_handshakes_per_address)");
  }
  int open = 0;
  for (const auto& c : clients_) open += c->state != Client::State::kClosed;
  if (open < options_.max_clients) return true;
  return evict_oldest([](const Client&) { return true; },
                      "replaced by a newer connection before it sent its cookie (the server is full)");
}

VrpnServer::Client& VrpnServer::AddClient(int fd, const sockaddr_in& peer, int state) {
  SetNoDelay(fd, options_.socket_send_buffer_bytes);
  auto client = std::make_unique<Client>();
  client->fd = fd;
  client->peer = peer;
  client->address = AddressString(peer);
  client->state = static_cast<Client::State>(state);
  const int64_t now = SteadyNowNs();
  client->deadline_ns = now + int64_t{options_.handshake_timeout_ms} * 1'000'000;
  client->last_progress_ns = now;
  clients_.push_back(std::move(client));
  return *clients_.back();
}

// VRPN's default client sends "<ip> <tcp port>\0" to the server's UDP port and waits for the
// server to connect to that TCP port.
void VrpnServer::HandleConnectionRequests() {
  std::array<uint8_t, 256> buffer{};
  while (true) {
    sockaddr_in from{};
    const std::optional<size_t> n = request_socket_.ReceiveFrom(buffer, &from);
    if (!n) return;
    std::string_view text(reinterpret_cast<const char*>(buffer.data()), *n);
    if (!text.empty() && text.back() == '\0') text.remove_suffix(1);
    const size_t space = text.rfind(' ');
    int port = 0;
    const bool printable = std::all_of(text.begin(), text.end(), [](char c) { return c >= 32 && c < 127; });
    const char* port_begin = space == std::string_view::npos ? nullptr : text.data() + space + 1;
    const auto parsed = port_begin ? std::from_chars(port_begin, text.data() + text.size(), port)
                                   : std::from_chars_result{nullptr, std::errc::invalid_argument};
    if (!printable || port_begin == nullptr || parsed.ec != std::errc() || parsed.ptr != text.data() + text.size() ||
        port <= 0 || port > 65535) {
      ReportError(StrCat("VRPN connection request from ", AddressString(from),
                         ": malformed (want '<ip> <tcp port>'), ignored"));
      protocol_errors_.fetch_add(1);
      continue;
    }
    sockaddr_in target = from;  // call back the sender's address, not an address the datagram names
    target.sin_port = htons(static_cast<uint16_t>(port));
    bool known = false;  // VRPN clients repeat the request every 2 s until called back
    for (const auto& c : clients_)
      known |= c->state != Client::State::kClosed && c->peer.sin_addr.s_addr == target.sin_addr.s_addr &&
               c->peer.sin_port == target.sin_port;
    if (known) continue;
    const bool loopback = (ntohl(from.sin_addr.s_addr) >> 24) == 127;
    if (options_.call_back == VrpnCallBack::kNone ||
        (options_.call_back == VrpnCallBack::kLoopback && !loopback)) {
      call_backs_refused_.fetch_add(1);
      ReportError(StrCat("VRPN connection request from ", AddressString(from), ": not called back (call_back = ",
                         options_.call_back == VrpnCallBack::kNone ? "none" : "loopback",
                         "; a client there can connect directly with tcp://host:port)"));
      continue;
    }
    if (!MakeRoomFor(target)) {
      clients_dropped_.fetch_add(1);
      ReportError(StrCat("VRPN connection request from ", AddressString(from), ": refused, already ",
                         options_.max_clients, " clients"));
      continue;
    }
    const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    if (fd < 0) continue;
    if (::connect(fd, reinterpret_cast<const sockaddr*>(&target), sizeof(target)) != 0 && errno != EINPROGRESS) {
      const int err = errno;
      ::close(fd);
      ReportError(StrCat("VRPN call-back to ", AddressString(target), " failed: ", std::strerror(err)));
      continue;
    }
    AddClient(fd, target, static_cast<int>(Client::State::kConnecting));
  }
}

void VrpnServer::QueueDescriptions(Client& client) {
  const vrpn::TimeVal now = WallNow();
  for (size_t i = 0; i < sender_names_.size(); ++i) {
    vrpn::AppendDescription(client.out, vrpn::kSenderDescription, static_cast<int32_t>(i), sender_names_[i], now,
                            sequence_++);
  }
  for (size_t i = 0; i < std::size(kTypeNames); ++i) {
    vrpn::AppendDescription(client.out, vrpn::kTypeDescription, static_cast<int32_t>(i), kTypeNames[i], now,
                            sequence_++);
  }
  messages_sent_.fetch_add(sender_names_.size() + std::size(kTypeNames));
}

void VrpnServer::HandleMessage(Client& client, int32_t sender, int32_t type, std::span<const uint8_t> payload) {
  if (type == vrpn::kSenderDescription || type == vrpn::kTypeDescription) {
    const std::optional<std::string> name = vrpn::ParseDescription(payload);
    if (!name) {
      ProtocolError(client, "malformed sender/type description");
      return;
    }
    if (client.their_senders.size() + client.their_types.size() > 4000) {
      ProtocolError(client, "too many sender/type descriptions");
      return;
    }
    (type == vrpn::kSenderDescription ? client.their_senders : client.their_types)[sender] = *name;
    return;
  }
  if (type < 0) return;  // UDP / log descriptions, disconnect: everything goes over TCP, we do not log
  // A client's device pings its server every second; answer so that it does not warn.
  const auto t = client.their_types.find(type);
  if (t == client.their_types.end() || t->second != vrpn::kPingType) return;
  const auto s = client.their_senders.find(sender);
  if (s == client.their_senders.end()) return;
  for (size_t i = 0; i < sender_names_.size(); ++i) {
    if (sender_names_[i] == s->second) {
      if (client.Pending() + vrpn::kHeaderSize <= options_.client_buffer_bytes) {
        vrpn::AppendMessage(client.out, WallNow(), static_cast<int32_t>(i), kTypePong, {}, sequence_++);
        messages_sent_.fetch_add(1);
      }
      return;
    }
  }
}

void VrpnServer::ProcessInput(Client& client) {
  size_t offset = 0;
  if (client.state == Client::State::kAwaitingCookie) {
    if (client.in.size() < vrpn::kCookieSize) {
      // Refuse a peer that is clearly not VRPN (an HTTP request, ...) without waiting for 24 bytes.
      const size_t n = std::min(client.in.size(), vrpn::kMajorPrefix.size());
      if (std::memcmp(client.in.data(), vrpn::kMajorPrefix.data(), n) != 0) {
        std::array<uint8_t, vrpn::kCookieSize> padded{};
        std::memcpy(padded.data(), client.in.data(), client.in.size());
        ProtocolError(client, vrpn::CheckCookie(padded));
      }
      return;
    }
    const std::string problem = vrpn::CheckCookie(std::span<const uint8_t>(client.in.data(), vrpn::kCookieSize));
    if (!problem.empty()) {
      ProtocolError(client, problem);
      return;
    }
    offset = vrpn::kCookieSize;
    client.state = Client::State::kConnected;
    clients_connected_.fetch_add(1);
    QueueDescriptions(client);
  }
  while (client.state == Client::State::kConnected && client.in.size() - offset >= vrpn::kHeaderSize) {
    std::string error;
    const std::optional<vrpn::MessageHeader> header =
        vrpn::ParseHeader(std::span<const uint8_t>(client.in.data() + offset, vrpn::kHeaderSize), &error);
    if (!header) {
      ProtocolError(client, error);
      return;
    }
    const size_t total = vrpn::kHeaderSize + vrpn::Padded(header->PayloadBytes());
    if (client.in.size() - offset < total) break;  // the rest of the message has not arrived yet
    HandleMessage(client, header->sender, header->type,
                  std::span<const uint8_t>(client.in.data() + offset + vrpn::kHeaderSize, header->PayloadBytes()));
    offset += total;
  }
  if (offset > 0 && client.state != Client::State::kClosed) client.in.erase(client.in.begin(), client.in.begin() + offset);
}

void VrpnServer::Flush(Client& client, int64_t now_ns) {
  while (client.Pending() > 0) {
    const ssize_t n = ::send(client.fd, client.out.data() + client.out_offset, client.Pending(),
                             MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n > 0) {
      client.out_offset += static_cast<size_t>(n);
      client.last_progress_ns = now_ns;
      continue;
    }
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) break;
    if (n < 0 && errno == EINTR) continue;
    Drop(client, StrCat("send failed: ", std::strerror(errno)), false);  // EPIPE, ECONNRESET: gone
    return;
  }
  if (client.Pending() == 0) {
    client.out.clear();  // keeps its capacity
    client.out_offset = 0;
    client.last_progress_ns = now_ns;
  } else if (client.out_offset > client.out.size() / 2) {
    client.out.erase(client.out.begin(), client.out.begin() + static_cast<std::ptrdiff_t>(client.out_offset));
    client.out_offset = 0;
  }
  if (client.Pending() > 0 && now_ns - client.last_progress_ns > int64_t{options_.stuck_client_timeout_ms} * 1'000'000) {
    Drop(client, StrCat("took no data for ", options_.stuck_client_timeout_ms, " ms, disconnected"), true);
  }
}

void VrpnServer::ServiceClient(Client& client, int64_t now_ns) {
  if (client.state == Client::State::kConnecting) {
    pollfd p{client.fd, POLLOUT, 0};
    if (::poll(&p, 1, 0) == 1) {
      int err = 0;
      socklen_t length = sizeof(err);
      ::getsockopt(client.fd, SOL_SOCKET, SO_ERROR, &err, &length);
      if (err != 0) {
        Drop(client, StrCat("call-back failed: ", std::strerror(err)), true);
        return;
      }
      const auto cookie = vrpn::MakeCookie();
      client.out.assign(cookie.begin(), cookie.end());
      client.state = Client::State::kAwaitingCookie;
      clients_accepted_.fetch_add(1);
    } else if (now_ns > client.deadline_ns) {
      Drop(client, "call-back timed out", true);
      return;
    } else {
      return;
    }
  }
  // Read what the client sent (bounded per poll, so one client cannot starve the others).
  std::array<uint8_t, 16384> buffer{};
  for (int reads = 0; reads < 8 && client.state != Client::State::kClosed; ++reads) {
    const ssize_t n = ::recv(client.fd, buffer.data(), buffer.size(), MSG_DONTWAIT);
    if (n > 0) {
      client.in.insert(client.in.end(), buffer.begin(), buffer.begin() + n);
      ProcessInput(client);
      continue;
    }
    if (n == 0) {  // closed by the client
      if (!client.in.empty()) {
        ProtocolError(client, client.state == Client::State::kAwaitingCookie
                                  ? "closed before sending a complete cookie"
                                  : "closed inside a message (truncated header or payload)");
      } else {
        Drop(client, "closed", false);
      }
      return;
    }
    if (errno == EAGAIN || errno == EWOULDBLOCK) break;
    if (errno == EINTR) continue;
    Drop(client, StrCat("receive failed: ", std::strerror(errno)), false);
    return;
  }
  if (client.state == Client::State::kClosed) return;
  if (client.state == Client::State::kAwaitingCookie && now_ns > client.deadline_ns) {
    ProtocolError(client, StrCat("sent no VRPN cookie within ", options_.handshake_timeout_ms, " ms"));
    return;
  }
  Flush(client, now_ns);
}

void VrpnServer::Poll() {
  if (listen_fd_ < 0) return;
  AcceptClients();
  HandleConnectionRequests();
  const int64_t now = SteadyNowNs();
  for (auto& client : clients_) ServiceClient(*client, now);
  std::erase_if(clients_, [](const std::unique_ptr<Client>& c) { return c->state == Client::State::kClosed; });
}

void VrpnServer::Send(const StreamFrame& frame) {
  // Encode the frame once.
  frame_bytes_.clear();
  const vrpn::TimeVal time = vrpn::TimeValFromNs(frame.timestamp_ns);
  uint64_t messages = 0;
  const auto frame_payload = vrpn::EncodeFrame(frame.frame_number, frame.timestamp_ns);
  vrpn::AppendMessage(frame_bytes_, time, frame_sender_, kTypeFrame, frame_payload, sequence_++);
  ++messages;
  const int32_t num_bodies = static_cast<int32_t>(description().rigid_bodies.size());
  for (const StreamRigidBody& body : frame.rigid_bodies) {
    if (!body.tracked || body.id < 1 || body.id > num_bodies) continue;
    vrpn::PosQuat pose;
    pose.sensor = 0;
    for (int k = 0; k < 3; ++k) pose.position[k] = body.position_mm[k] * 1e-3;
    pose.quat_xyzw = {body.rotation.x, body.rotation.y, body.rotation.z, body.rotation.w};
    vrpn::AppendMessage(frame_bytes_, time, body.id - 1, kTypePosQuat, vrpn::EncodePosQuat(pose), sequence_++);
    ++messages;
  }
  const size_t num_skeletons = skeleton_sender_ >= 0 ? description().NumSkeletons() : 0;
  for (size_t k = 0; k < num_skeletons && k < frame.NumSkeletons(); ++k) {
    const StreamSkeleton& skeleton = frame.skeleton(k);
    if (!skeleton.has_skeleton) continue;
    const int32_t sender = skeleton_sender_ + static_cast<int32_t>(k);
    for (size_t j = 0; j < kNumJoints; ++j) {
      if (!skeleton.joint_known[j]) continue;
      vrpn::PosQuat pose;
      pose.sensor = static_cast<int32_t>(j);
      for (int c = 0; c < 3; ++c) pose.position[c] = skeleton.joint_mm[j][c] * 1e-3;
      const Quatd& q = skeleton.joint_rotation[j];
      pose.quat_xyzw = {q.x, q.y, q.z, q.w};
      vrpn::AppendMessage(frame_bytes_, time, sender, kTypePosQuat, vrpn::EncodePosQuat(pose), sequence_++);
      ++messages;
    }
  }
  // Queue it for every connected client that has room; a full client misses this frame (whole
  // frames only, so the byte stream stays a valid sequence of messages).
  for (auto& client : clients_) {
    if (client->state != Client::State::kConnected) continue;
    if (client->Pending() + frame_bytes_.size() > options_.client_buffer_bytes) {
      frames_skipped_.fetch_add(1);
      continue;
    }
    client->out.insert(client->out.end(), frame_bytes_.begin(), frame_bytes_.end());
    messages_sent_.fetch_add(messages);
  }
  // The base calls Poll() right after Send(): that flushes.
}

}  // namespace irmocap
