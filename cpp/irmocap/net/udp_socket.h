#pragma once
// A UDP socket for the streaming servers: non-blocking, bound to loopback unless an interface is
// named explicitly (a mocap stream is not for the whole network unless someone says so).
#include <cstdint>
#include <netinet/in.h>
#include <optional>
#include <span>
#include <string>

namespace irmocap {

struct UdpEndpoint {
  std::string host = "127.0.0.1";
  uint16_t port = 0;
  std::string ToString() const { return host + ":" + std::to_string(port); }
};

class UdpSocket {
 public:
  UdpSocket() = default;
  ~UdpSocket();
  UdpSocket(const UdpSocket&) = delete;
  UdpSocket& operator=(const UdpSocket&) = delete;
  UdpSocket(UdpSocket&& other) noexcept;
  UdpSocket& operator=(UdpSocket&& other) noexcept;

  // Throws std::runtime_error naming the address and the reason (port in use: say so).
  void Bind(const UdpEndpoint& local, bool reuse_address = false);
  // For multicast senders: the interface to send from and the TTL (1 = this subnet).
  void SetMulticastInterface(const std::string& interface_ip, int ttl = 1);
  void JoinMulticast(const std::string& group_ip, const std::string& interface_ip);
  // Non-blocking; false when the kernel buffer is full or the peer is gone (the datagram is dropped).
  bool SendTo(const sockaddr_in& to, std::span<const uint8_t> data);
  // Non-blocking; the number of bytes, or nullopt when nothing is waiting.
  std::optional<size_t> ReceiveFrom(std::span<uint8_t> buffer, sockaddr_in* from);
  uint16_t LocalPort() const;
  bool IsOpen() const { return fd_ >= 0; }
  void Close();

 private:
  int fd_ = -1;
};

// "127.0.0.1" + port -> sockaddr_in; throws std::invalid_argument for a bad address.
sockaddr_in ToSockaddr(const std::string& host, uint16_t port);
// "127.0.0.1:3883": for messages that name a peer.
std::string AddressString(const sockaddr_in& address);

}  // namespace irmocap
