#pragma once
// A NatNet 4.1 server (OptiTrack's streaming protocol; packet layout and the conventions of what
// is sent in natnet_packets.h). Two UDP sockets on `local_ip` (loopback unless configured):
//  - the command socket (default 1510) takes requests: NAT_CONNECT (-> NAT_SERVERINFO),
//    NAT_REQUEST_MODELDEF (-> NAT_MODELDEF), NAT_REQUEST_FRAMEOFDATA (-> the latest frame),
//    NAT_REQUEST "Bitstream" (-> "Bitstream,4.1"; asking for another version is refused with -1),
//    NAT_KEEPALIVE, NAT_DISCONNECT. Anything else, or a datagram shorter than its header says,
//    gets NAT_UNRECOGNIZED_REQUEST with a text saying why, and is counted; nothing a client sends
//    can stop the server.
//    A client is the sender of a NAT_CONNECT (its keep-alives and requests keep it one). UDP
//    source addresses can be forged, so a sender that is no client gets no answer bigger than
//    its request (counted in `unanswered`): the server cannot be made to flood a third party.
//  - the data socket (default 1511) sends every frame: to the multicast group (default
//    239.255.42.99, port data_port; the server joins the group on local_ip itself, so that the
//    frames reach receivers on this machine whichever interface they joined on) or, in unicast
//    (multicast_group empty), to each client that connected and sent a request or keep-alive
//    within `client_timeout_s`, at the address it sent from (where OptiTrack's clients listen).
//    Replies to requests are sent from the data socket too, to the requesting address, as strict
//    OptiTrack clients expect.
// Sends never block: a full socket buffer drops that datagram (counted); a client that stops
// sending keep-alives is dropped after `client_timeout_s` (counted, and named in last_error).
#include <atomic>
#include <mutex>
#include <string>
#include <vector>

#include <netinet/in.h>

#include "irmocap/net/natnet_packets.h"
#include "irmocap/net/stream_server.h"
#include "irmocap/net/udp_socket.h"

namespace irmocap {

struct NatNetOptions {
  std::string local_ip = "127.0.0.1";  // the interface to bind; another one only when set explicitly
  uint16_t command_port = 1510;
  uint16_t data_port = 1511;
  std::string multicast_group = "239.255.42.99";  // empty: unicast to the connected clients
  natnet::UpAxis up_axis = natnet::UpAxis::kY;     // NatNet clients assume Y up
  bool skeleton_local = true;                      // bones relative to their parent (Motive's default)
  double marker_size_mm = 14.0;
  size_t max_clients = 16;         // unicast clients served at once; more are refused
  double client_timeout_s = 5.0;   // a unicast client silent this long is dropped
  std::string application_name = "irmocap";
  size_t queue_frames = 4;         // frames waiting for the sender; the oldest are dropped
  // Throws std::invalid_argument naming the field and what is allowed.
  void Check() const;
};

struct NatNetStats {
  uint64_t requests = 0;          // well-formed requests answered
  uint64_t bad_requests = 0;      // malformed or unknown requests (refused)
  uint64_t clients = 0;           // unicast clients now
  uint64_t clients_timed_out = 0;
  uint64_t clients_refused = 0;   // more than max_clients
  uint64_t unanswered = 0;        // requests of senders that never connected, whose answer would be bigger
  uint64_t datagrams_sent = 0;
  uint64_t send_failures = 0;     // datagrams the kernel did not take (buffer full, unreachable)
  uint64_t markers_left_out = 0;  // markers that did not fit one datagram
  std::string last_error;         // the latest problem, for a status line
};

class NatNetServer : public StreamServer {
 public:
  NatNetServer(StreamDescription description, NatNetOptions options = {});
  ~NatNetServer() override;
  std::string Name() const override { return "natnet"; }
  const NatNetOptions& options() const { return options_; }
  NatNetStats NatNetStatistics() const;
  // Unicast: the clients served now. Multicast: nullopt (whoever joined the group is not known).
  std::optional<uint64_t> ClientsConnected() const override {
    if (multicast_) return std::nullopt;
    return clients_now_.load();
  }
  // Bound ports (useful with port 0 in tests); 0 before Start.
  uint16_t CommandPort() const { return command_port_.load(); }
  uint16_t DataPort() const { return data_port_.load(); }

 protected:
  void Open() override;
  void Close() override;
  void Send(const StreamFrame& frame) override;
  void Poll() override;
  int PollIntervalMs() const override { return 5; }

 private:
  struct Client {
    sockaddr_in address{};
    int64_t last_seen_ns = 0;
  };
  void HandleDatagram(std::span<const uint8_t> datagram, const sockaddr_in& from);
  void Reply(const sockaddr_in& to, const std::vector<uint8_t>& packet);
  // Sends `packet` to `to` unless `to` is no client and the packet is bigger than its request.
  void Answer(const sockaddr_in& to, const std::vector<uint8_t>& packet, size_t request_bytes, bool client);
  void Refuse(const sockaddr_in& from, const std::string& why, size_t request_bytes, bool client);
  bool RegisterClient(const sockaddr_in& from);  // NAT_CONNECT; false: refused (max_clients)
  bool TouchClient(const sockaddr_in& from);     // true (and seen now) if `from` is a client
  void ExpireClients(int64_t now_ns);
  void SetError(std::string message);
  void JoinGroupOnSendingInterface();  // multicast: so that every receiver on this machine gets the frames

  NatNetOptions options_;
  natnet::Layout layout_;
  natnet::EncodeOptions encode_;
  natnet::ServerInfo info_;
  UdpSocket command_socket_, data_socket_;
  sockaddr_in multicast_to_{};
  bool multicast_ = false;
  std::vector<Client> clients_;  // server thread only
  std::vector<natnet::BoneOffsets> bone_offsets_;  // per skeleton
  std::vector<uint8_t> frame_packet_, reply_packet_, latest_frame_packet_;
  std::vector<uint8_t> receive_buffer_;
  std::atomic<uint16_t> command_port_{0}, data_port_{0};
  std::atomic<uint64_t> requests_{0}, bad_requests_{0}, clients_now_{0}, clients_timed_out_{0}, clients_refused_{0},
      unanswered_{0}, datagrams_sent_{0}, send_failures_{0}, markers_left_out_{0};
  mutable std::mutex error_mutex_;
  std::string last_error_;
};

}  // namespace irmocap
