#include "irmocap/net/natnet_server.h"

#include <arpa/inet.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "irmocap/util/check.h"
#include "irmocap/util/clock.h"
#include "irmocap/version.h"

namespace irmocap {
namespace {

bool SameAddress(const sockaddr_in& a, const sockaddr_in& b) {
  return a.sin_addr.s_addr == b.sin_addr.s_addr && a.sin_port == b.sin_port;
}

}  // namespace

void NatNetOptions::Check() const {
  auto fail = [](const std::string& message) { throw std::invalid_argument("NatNetOptions: " + message); };
  in_addr a{};
  if (inet_pton(AF_INET, local_ip.c_str(), &a) != 1)
    return fail(StrCat("local_ip '", local_ip, "' is not an IPv4 address (e.g. 127.0.0.1)"));
  if (!multicast_group.empty()) {
    if (inet_pton(AF_INET, multicast_group.c_str(), &a) != 1 || (ntohl(a.s_addr) >> 28) != 0xE)
      return fail(StrCat("multicast_group '", multicast_group,
                         "' is not an IPv4 multicast address (224.0.0.0 to 239.255.255.255; NatNet's default is "
                         "239.255.42.99), or leave it empty for unicast"));
  }
  if (command_port != 0 && command_port == data_port)
    return fail(StrCat("command_port and data_port are both ", command_port, ": they must differ"));
  if (max_clients == 0) return fail("max_clients must be at least 1");
  if (!(client_timeout_s > 0.0)) return fail("client_timeout_s must be positive");
  if (!(marker_size_mm >= 0.0)) return fail("marker_size_mm must not be negative");
  if (application_name.empty()) return fail("application_name must not be empty");
}

NatNetServer::NatNetServer(StreamDescription description, NatNetOptions options)
    : StreamServer(std::move(description), options.queue_frames), options_(std::move(options)) {
  options_.Check();
  layout_ = natnet::Layout::FromDescription(this->description());
  bone_offsets_.assign(layout_.skeleton_ids.size(), natnet::BoneOffsets{});
  encode_ = natnet::EncodeOptions{options_.up_axis, options_.skeleton_local, options_.marker_size_mm};
  info_.application_name = options_.application_name;
  info_.server_version = {IRMOCAP_VERSION_MAJOR, IRMOCAP_VERSION_MINOR, IRMOCAP_VERSION_PATCH, 0};
  multicast_ = !options_.multicast_group.empty();
  info_.multicast = multicast_;
  if (multicast_) {
    in_addr group{};
    inet_pton(AF_INET, options_.multicast_group.c_str(), &group);
    const uint32_t g = ntohl(group.s_addr);
    info_.multicast_group = {static_cast<uint8_t>(g >> 24), static_cast<uint8_t>(g >> 16), static_cast<uint8_t>(g >> 8),
                             static_cast<uint8_t>(g)};
  } else {
    info_.multicast_group = {0, 0, 0, 0};
  }
  receive_buffer_.resize(65536);
  frame_packet_.reserve(natnet::kMaxPacketBytes);
}

NatNetServer::~NatNetServer() { Stop(); }

void NatNetServer::Open() {
  command_socket_.Bind(UdpEndpoint{options_.local_ip, options_.command_port});
  try {
    // Shared with clients on the same host that listen on the data port (multicast receivers).
    data_socket_.Bind(UdpEndpoint{options_.local_ip, options_.data_port}, /*reuse_address=*/true);
    if (multicast_) {
      data_socket_.SetMulticastInterface(options_.local_ip, 1);
      multicast_to_ = ToSockaddr(options_.multicast_group, data_socket_.LocalPort());
      JoinGroupOnSendingInterface();
    }
  } catch (...) {
    command_socket_.Close();
    throw;
  }
  command_port_ = command_socket_.LocalPort();
  data_port_ = data_socket_.LocalPort();
  info_.data_port = data_port_;
  clients_.clear();
  clients_now_ = 0;
}

void NatNetServer::JoinGroupOnSendingInterface() {
  // An interface delivers a multicast datagram to this machine's sockets only if some socket joined
  // the group on that interface. Receivers that join on "any interface" get the interface of the
  // route to the group (eth0 on a usual machine: libmotioncapture's optitrack client does this),
  // which never sees what is sent on loopback, so they waited forever. Joined here, the sending
  // interface takes the group in, and the kernel hands each frame to every socket of this machine
  // bound to the data port, whichever interface it joined on (IP_MULTICAST_ALL, Linux's default).
  // The data socket is bound to local_ip, not the group, so it does not receive its own frames;
  // with 0.0.0.0 it would, and the kernel's route already picks the receivers' interface: skip.
  if (options_.local_ip == "0.0.0.0") return;
  try {
    data_socket_.JoinMulticast(options_.multicast_group, options_.local_ip);
  } catch (const std::exception& error) {  // streaming goes on; receivers that joined on local_ip still get it
    SetError(StrCat(error.what(), ": receivers on this machine must join the group on ", options_.local_ip));
  }
}

void NatNetServer::Close() {
  command_socket_.Close();
  data_socket_.Close();
  clients_.clear();
  clients_now_ = 0;
}

void NatNetServer::SetError(std::string message) {
  std::lock_guard<std::mutex> lock(error_mutex_);
  last_error_ = std::move(message);
}

void NatNetServer::Reply(const sockaddr_in& to, const std::vector<uint8_t>& packet) {
  if (data_socket_.SendTo(to, packet)) {
    datagrams_sent_.fetch_add(1, std::memory_order_relaxed);
  } else {
    send_failures_.fetch_add(1, std::memory_order_relaxed);
    CountSendError();
  }
}

void NatNetServer::Answer(const sockaddr_in& to, const std::vector<uint8_t>& packet, size_t request_bytes,
                          bool client) {
  if (!client && packet.size() > request_bytes) {
    unanswered_.fetch_add(1, std::memory_order_relaxed);
    SetError(StrCat("did not answer ", AddressString(to), ": it has not connected (NAT_CONNECT) and the answer (",
                    packet.size(), " bytes) is bigger than its request (", request_bytes, " bytes)"));
    return;
  }
  Reply(to, packet);
}

void NatNetServer::Refuse(const sockaddr_in& from, const std::string& why, size_t request_bytes, bool client) {
  bad_requests_.fetch_add(1, std::memory_order_relaxed);
  SetError(StrCat("refused a request from ", AddressString(from), ": ", why));
  natnet::EncodeString(natnet::kUnrecognizedRequest, StrCat("irmocap NatNet server: ", why), &reply_packet_);
  Answer(from, reply_packet_, request_bytes, client);
}

bool NatNetServer::TouchClient(const sockaddr_in& from) {
  for (Client& c : clients_) {
    if (SameAddress(c.address, from)) {
      c.last_seen_ns = SteadyNowNs();
      return true;
    }
  }
  return false;
}

bool NatNetServer::RegisterClient(const sockaddr_in& from) {
  if (TouchClient(from)) return true;
  if (clients_.size() >= options_.max_clients) {
    clients_refused_.fetch_add(1, std::memory_order_relaxed);
    SetError(StrCat("refused client ", AddressString(from), ": already ", clients_.size(), " clients (max_clients)"));
    return false;
  }
  clients_.push_back(Client{from, SteadyNowNs()});
  clients_now_ = clients_.size();
  return true;
}

void NatNetServer::ExpireClients(int64_t now_ns) {
  const auto timeout_ns = static_cast<int64_t>(options_.client_timeout_s * 1e9);
  const size_t before = clients_.size();
  std::erase_if(clients_, [&](const Client& c) {
    if (now_ns - c.last_seen_ns <= timeout_ns) return false;
    clients_timed_out_.fetch_add(1, std::memory_order_relaxed);
    SetError(StrCat("client ", AddressString(c.address), " dropped: no request or keep-alive for ",
                    options_.client_timeout_s, " s"));
    return true;
  });
  if (clients_.size() != before) clients_now_ = clients_.size();
}

void NatNetServer::HandleDatagram(std::span<const uint8_t> datagram, const sockaddr_in& from) {
  const std::optional<natnet::Request> request = natnet::ParseRequest(datagram);
  const size_t bytes = datagram.size();
  if (request && request->id == natnet::kConnect) {
    if (!RegisterClient(from)) {
      natnet::EncodeString(natnet::kMessageString, "irmocap NatNet server: too many clients, not streaming to you",
                           &reply_packet_);
      Answer(from, reply_packet_, bytes, false);  // not a client: only if no bigger than the request
      return;
    }
    natnet::EncodeServerInfo(info_, &reply_packet_);
    Reply(from, reply_packet_);
    requests_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  const bool client = TouchClient(from);
  if (!request) {
    Refuse(from, StrCat("malformed request (", bytes,
                        " bytes; a NatNet request is a 4-byte header {uint16 id, uint16 payload bytes} and its "
                        "payload)"),
           bytes, client);
    return;
  }
  switch (request->id) {
    case natnet::kRequestModelDef:
      natnet::EncodeModelDefinitions(description(), layout_, bone_offsets_, options_.up_axis, &reply_packet_);
      Answer(from, reply_packet_, bytes, client);
      break;
    case natnet::kRequestFrameOfData:
      if (!latest_frame_packet_.empty()) {
        Answer(from, latest_frame_packet_, bytes, client);
      } else {
        natnet::EncodeString(natnet::kMessageString, "no frame yet", &reply_packet_);
        Answer(from, reply_packet_, bytes, client);
      }
      break;
    case natnet::kRequest: {
      const std::string_view command = natnet::PayloadString(*request);
      if (command == "Bitstream") {
        natnet::EncodeString(natnet::kResponse, StrCat("Bitstream,", int(natnet::kVersionMajor), ".",
                                                       int(natnet::kVersionMinor)),
                             &reply_packet_);
      } else if (command.starts_with("Bitstream,")) {
        const bool same = command == StrCat("Bitstream,", int(natnet::kVersionMajor), ".", int(natnet::kVersionMinor)) ||
                          command.starts_with(StrCat("Bitstream,", int(natnet::kVersionMajor), ".",
                                                     int(natnet::kVersionMinor), "."));
        natnet::EncodeResponseCode(same ? 0 : -1, &reply_packet_);
      } else {
        Refuse(from, StrCat("unknown command '", std::string(command.substr(0, 64)), "'"), bytes, client);
        return;
      }
      Answer(from, reply_packet_, bytes, client);
      break;
    }
    case natnet::kKeepAlive:
      break;  // a client's: seen now (TouchClient); anyone else's: nothing
    case natnet::kDisconnect:
      std::erase_if(clients_, [&](const Client& c) { return SameAddress(c.address, from); });
      clients_now_ = clients_.size();
      break;
    default:
      Refuse(from, StrCat("unrecognized message id ", request->id), bytes, client);
      return;
  }
  requests_.fetch_add(1, std::memory_order_relaxed);
}

void NatNetServer::Poll() {
  sockaddr_in from{};
  // A bounded number per call, so that a flood of requests cannot starve the frames.
  for (int i = 0; i < 64; ++i) {
    std::optional<size_t> n = command_socket_.ReceiveFrom(receive_buffer_, &from);
    if (!n) n = data_socket_.ReceiveFrom(receive_buffer_, &from);
    if (!n) break;
    HandleDatagram(std::span<const uint8_t>(receive_buffer_.data(), *n), from);
  }
  if (!multicast_) ExpireClients(SteadyNowNs());
}

void NatNetServer::Send(const StreamFrame& frame) {
  // Each skeleton's bone offsets (its description) from its latest frame with every joint known.
  for (size_t k = 0; k < bone_offsets_.size() && k < frame.NumSkeletons(); ++k) {
    const StreamSkeleton& skeleton = frame.skeleton(k);
    if (skeleton.has_skeleton &&
        std::all_of(skeleton.joint_known.begin(), skeleton.joint_known.end(), [](bool known) { return known; }))
      bone_offsets_[k] = natnet::BoneOffsetsFromFrame(skeleton);
  }
  const size_t left_out = natnet::EncodeFrame(frame, layout_, encode_, SteadyNowNs(), &frame_packet_);
  if (left_out > 0) {
    markers_left_out_.fetch_add(left_out, std::memory_order_relaxed);
    SetError(StrCat("frame ", frame.frame_number, ": ", left_out, " markers left out to fit one datagram"));
  }
  if (multicast_) {
    Reply(multicast_to_, frame_packet_);
  } else {
    for (const Client& c : clients_) Reply(c.address, frame_packet_);
  }
  latest_frame_packet_.assign(frame_packet_.begin(), frame_packet_.end());
}

NatNetStats NatNetServer::NatNetStatistics() const {
  NatNetStats s;
  s.requests = requests_.load();
  s.bad_requests = bad_requests_.load();
  s.clients = clients_now_.load();
  s.clients_timed_out = clients_timed_out_.load();
  s.clients_refused = clients_refused_.load();
  s.unanswered = unanswered_.load();
  s.datagrams_sent = datagrams_sent_.load();
  s.send_failures = send_failures_.load();
  s.markers_left_out = markers_left_out_.load();
  std::lock_guard<std::mutex> lock(error_mutex_);
  s.last_error = last_error_;
  return s;
}

}  // namespace irmocap
