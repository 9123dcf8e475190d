#pragma once
// A VRPN tracker server (what Unreal's LiveLinkVRPN, Unity VRPN plugins, ROS vrpn_mocap and
// libmotioncapture consume), implemented from VRPN's documented wire format (vrpn_messages.h).
//
// Devices (VRPN "senders"):
//   - one tracker per rigid model, named like the model, sensor 0 ("cap@127.0.0.1" on the client);
//   - one tracker per skeleton (per actor), named as in StreamDescription::SkeletonNames(), one
//     sensor per joint (sensor = joint index in JOINT_NAMES order); several actors' models and
//     the props are rigid models like any other ("alice:head", "stick");
//   - "irmocap", which sends one "irmocap frame" message per frame (frame number, timestamp ns)
//     before the frame's poses.
// Values: positions in metres (VRPN's convention; irmocap works in mm), irmocap's world axes
// unchanged (right-handed, Z up), quaternion world_from_local as (x, y, z, w). Every message's
// time field is the frame's mid-exposure timestamp (session clock, seconds + microseconds).
// Only tracked rigid bodies and known joints are sent (VRPN has no "not tracked" flag: a client
// keeps the last pose it received).
//
// Connections: TCP on `port` (direct clients, "tcp://host:port") and UDP on the same port for
// VRPN's connection requests (the default client lobs "<its ip> <tcp port>" and waits to be
// called back; the server calls back the datagram's source address, never an address named in it).
// Everything goes over TCP (VRPN's rule when the server opens no UDP channel). Sockets are
// non-blocking and serviced on the server's own thread; each client has a bounded outgoing buffer:
// a frame that does not fit is dropped for that client (counted) and a client that accepts no byte
// for `stuck_client_timeout_ms` is disconnected. A malformed cookie or message drops that client
// with a counted, reported error; the others are not affected.
#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "irmocap/net/stream_server.h"
#include "irmocap/net/udp_socket.h"

namespace irmocap {

// Whom a UDP connection request ("<ip> <tcp port>") may make the server connect to. The request's
// source address can be forged; the server calls back that address, never the one named.
enum class VrpnCallBack {
  kNone,      // only direct TCP clients ("tcp://host:port")
  kLoopback,  // only requests from this machine (the default)
  kAny,       // any sender (a studio network that is yours: serving on another host than loopback)
};

struct VrpnServerOptions {
  std::string host = "127.0.0.1";  // loopback; another interface (or 0.0.0.0) only when asked
  uint16_t port = 3883;            // TCP and UDP; 0 = any free port (tests)
  size_t client_buffer_bytes = 256 * 1024;  // per client, outgoing bytes not yet taken by the kernel
  int stuck_client_timeout_ms = 2000;       // a client that takes no byte this long is dropped
  int handshake_timeout_ms = 3000;          // a client that sends no cookie this long is dropped
  int max_clients = 32;
  int socket_send_buffer_bytes = 0;  // SO_SNDBUF per client; 0 = the kernel's default
  VrpnCallBack call_back = VrpnCallBack::kLoopback;
  // Connections from one address not yet past the cookie exchange. A new one beyond this, or one
  // that finds the server full, replaces the oldest such (idle connections cannot lock a real
  // client out: it completes its cookie exchange in milliseconds).
  int max_handshakes_per_address = 4;
};

struct VrpnServerStats {
  uint64_t clients_connected = 0;     // now, past the cookie exchange
  uint64_t clients_accepted = 0;      // connections made (TCP accept or call-back)
  uint64_t clients_disconnected = 0;  // closed by the client (or its network)
  uint64_t clients_dropped = 0;       // dropped by the server: protocol error, stuck, timeout, refused
  uint64_t handshakes_evicted = 0;    // unfinished handshakes replaced by newer connections (limits above)
  uint64_t call_backs_refused = 0;    // UDP connection requests the call-back policy did not allow
  uint64_t protocol_errors = 0;       // malformed cookie, header, description or request
  uint64_t frames_skipped_for_slow_clients = 0;  // (client, frame) pairs not queued: buffer full
  uint64_t messages_sent = 0;         // VRPN messages queued to clients (descriptions included)
  std::string last_error;             // the newest error, with the client's address
};

class VrpnServer : public StreamServer {
 public:
  explicit VrpnServer(StreamDescription description, VrpnServerOptions options = {});
  ~VrpnServer() override;

  std::string Name() const override { return "vrpn"; }
  // The TCP/UDP port in use (after Start; the one chosen when options.port was 0).
  uint16_t Port() const { return port_.load(); }
  VrpnServerStats ClientStats() const;
  std::optional<uint64_t> ClientsConnected() const override { return clients_connected_.load(); }
  const VrpnServerOptions& options() const { return options_; }
  // Sender names in id order: rigid bodies, then the skeletons (if any), then "irmocap".
  const std::vector<std::string>& sender_names() const { return sender_names_; }

  static constexpr const char* kFrameSenderName = "irmocap";

 protected:
  void Open() override;
  void Close() override;
  void Send(const StreamFrame& frame) override;
  void Poll() override;
  int PollIntervalMs() const override { return 2; }

 private:
  struct Client;
  void AcceptClients();
  // A new TCP client (accepted, or called back) in `state`, with the handshake deadline set.
  Client& AddClient(int fd, const sockaddr_in& peer, int state);
  // Makes room for a new connection from `peer`: drops the oldest unfinished handshake of that
  // address past max_handshakes_per_address, and when the server is full the oldest unfinished
  // handshake of anyone. False if the server is full of connected clients.
  bool MakeRoomFor(const sockaddr_in& peer);
  void HandleConnectionRequests();
  void ServiceClient(Client& client, int64_t now_ns);
  void ProcessInput(Client& client);
  void HandleMessage(Client& client, int32_t sender, int32_t type, std::span<const uint8_t> payload);
  void QueueDescriptions(Client& client);
  void Flush(Client& client, int64_t now_ns);
  void Drop(Client& client, const std::string& why, bool is_error);
  void ProtocolError(Client& client, const std::string& why);  // drop, report, count
  void ReportError(const std::string& message);

  VrpnServerOptions options_;
  std::vector<std::string> sender_names_;
  int32_t skeleton_sender_ = -1;  // the first skeleton's; the others follow it
  int32_t frame_sender_ = 0;
  std::atomic<uint16_t> port_{0};
  int listen_fd_ = -1;
  UdpSocket request_socket_;
  std::vector<std::unique_ptr<Client>> clients_;  // server thread only
  std::vector<uint8_t> frame_bytes_;              // one frame's messages, encoded once for all clients
  uint32_t sequence_ = 0;

  std::atomic<uint64_t> clients_connected_{0}, clients_accepted_{0}, clients_disconnected_{0}, clients_dropped_{0},
      protocol_errors_{0}, frames_skipped_{0}, messages_sent_{0}, handshakes_evicted_{0}, call_backs_refused_{0};
  mutable std::mutex error_mutex_;
  std::string last_error_;
};

}  // namespace irmocap
