#include "irmocap/net/udp_socket.h"

#include <arpa/inet.h>
#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <stdexcept>
#include <sys/socket.h>
#include <unistd.h>

#include "irmocap/util/check.h"

namespace irmocap {

sockaddr_in ToSockaddr(const std::string& host, uint16_t port) {
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(port);
  if (inet_pton(AF_INET, host.c_str(), &a.sin_addr) != 1) {
    IRMOCAP_THROW_CHECK(false) << "'" << host << "' is not an IPv4 address (e.g. 127.0.0.1)";
  }
  return a;
}

UdpSocket::~UdpSocket() { Close(); }

UdpSocket::UdpSocket(UdpSocket&& other) noexcept : fd_(other.fd_) { other.fd_ = -1; }

UdpSocket& UdpSocket::operator=(UdpSocket&& other) noexcept {
  if (this != &other) {
    Close();
    fd_ = other.fd_;
    other.fd_ = -1;
  }
  return *this;
}

void UdpSocket::Close() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

void UdpSocket::Bind(const UdpEndpoint& local, bool reuse_address) {
  Close();
  const sockaddr_in address = ToSockaddr(local.host, local.port);
  fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd_ < 0) throw std::runtime_error(StrCat("cannot create a UDP socket: ", std::strerror(errno)));
  if (reuse_address) {
    const int on = 1;
    ::setsockopt(fd_, SOL_SOCKET, SO_REUSEADDR, &on, sizeof(on));
  }
  if (::bind(fd_, reinterpret_cast<const sockaddr*>(&address), sizeof(address)) != 0) {
    const int err = errno;
    Close();
    throw std::runtime_error(StrCat("cannot bind UDP ", local.ToString(), ": ", std::strerror(err),
                                    err == EADDRINUSE ? " (another program uses the port: stop it or choose another port)"
                                                      : ""));
  }
}

void UdpSocket::SetMulticastInterface(const std::string& interface_ip, int ttl) {
  in_addr interface{};
  if (inet_pton(AF_INET, interface_ip.c_str(), &interface) != 1)
    IRMOCAP_THROW_CHECK(false) << "'" << interface_ip << "' is not an IPv4 interface address";
  ::setsockopt(fd_, IPPROTO_IP, IP_MULTICAST_IF, &interface, sizeof(interface));
  const unsigned char t = static_cast<unsigned char>(ttl);
  ::setsockopt(fd_, IPPROTO_IP, IP_MULTICAST_TTL, &t, sizeof(t));
  const unsigned char loop = 1;
  ::setsockopt(fd_, IPPROTO_IP, IP_MULTICAST_LOOP, &loop, sizeof(loop));
}

void UdpSocket::JoinMulticast(const std::string& group_ip, const std::string& interface_ip) {
  ip_mreq request{};
  if (inet_pton(AF_INET, group_ip.c_str(), &request.imr_multiaddr) != 1 ||
      inet_pton(AF_INET, interface_ip.c_str(), &request.imr_interface) != 1)
    IRMOCAP_THROW_CHECK(false) << "bad multicast group '" << group_ip << "' or interface '" << interface_ip << "'";
  if (::setsockopt(fd_, IPPROTO_IP, IP_ADD_MEMBERSHIP, &request, sizeof(request)) != 0)
    throw std::runtime_error(StrCat("cannot join multicast group ", group_ip, ": ", std::strerror(errno)));
}

bool UdpSocket::SendTo(const sockaddr_in& to, std::span<const uint8_t> data) {
  if (fd_ < 0) return false;
  const ssize_t n = ::sendto(fd_, data.data(), data.size(), MSG_DONTWAIT | MSG_NOSIGNAL,
                             reinterpret_cast<const sockaddr*>(&to), sizeof(to));
  return n == static_cast<ssize_t>(data.size());
}

std::optional<size_t> UdpSocket::ReceiveFrom(std::span<uint8_t> buffer, sockaddr_in* from) {
  if (fd_ < 0) return std::nullopt;
  socklen_t length = sizeof(sockaddr_in);
  const ssize_t n = ::recvfrom(fd_, buffer.data(), buffer.size(), MSG_DONTWAIT, reinterpret_cast<sockaddr*>(from),
                               &length);
  if (n < 0) return std::nullopt;
  return static_cast<size_t>(n);
}

uint16_t UdpSocket::LocalPort() const {
  sockaddr_in a{};
  socklen_t length = sizeof(a);
  if (fd_ < 0 || ::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &length) != 0) return 0;
  return ntohs(a.sin_port);
}

std::string AddressString(const sockaddr_in& address) {
  char host[INET_ADDRSTRLEN] = "?";
  ::inet_ntop(AF_INET, &address.sin_addr, host, sizeof(host));
  return host + (":" + std::to_string(ntohs(address.sin_port)));
}

}  // namespace irmocap
