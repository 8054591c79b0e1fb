#include "tests/server/tcp_proxy.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <utility>

namespace mocap::testing {
namespace {

sockaddr_in Loopback(int port) {
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(static_cast<uint16_t>(port));
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  return address;
}

// Writes all of [data, data + size) or fails (the peer is gone or cut).
bool SendAll(int fd, const char* data, size_t size) {
  while (size > 0) {
    const ssize_t sent = ::send(fd, data, size, MSG_NOSIGNAL);
    if (sent < 0 && errno == EINTR) continue;
    if (sent <= 0) return false;
    data += sent;
    size -= static_cast<size_t>(sent);
  }
  return true;
}

}  // namespace

TcpProxy::TcpProxy(int upstream_port) : upstream_port_(upstream_port) {
  listen_fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
  if (listen_fd_ < 0 || ::pipe(wake_) != 0) return;
  const int one = 1;
  ::setsockopt(listen_fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one));
  sockaddr_in address = Loopback(0);
  socklen_t length = sizeof(address);
  if (::bind(listen_fd_, reinterpret_cast<const sockaddr*>(&address), sizeof(address)) != 0 ||
      ::listen(listen_fd_, 16) != 0 ||
      ::getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&address), &length) != 0) {
    return;
  }
  port_ = ntohs(address.sin_port);
  acceptor_ = std::thread([this] { AcceptLoop(); });
}

TcpProxy::~TcpProxy() {
  if (wake_[1] >= 0) {
    const char stop = 's';
    (void)!::write(wake_[1], &stop, 1);
  }
  if (acceptor_.joinable()) acceptor_.join();
  Cut();
  for (int fd : {listen_fd_, wake_[0], wake_[1]}) {
    if (fd >= 0) ::close(fd);
  }
}

int TcpProxy::Cut() {
  std::vector<std::unique_ptr<Link>> links;
  {
    absl::MutexLock lock(&mutex_);
    links.swap(links_);
  }
  for (auto& link : links) {
    // Shutting down (not closing) wakes the pump's poll and fails its sends;
    // the descriptors are closed only after the pump has stopped using them.
    ::shutdown(link->client_fd, SHUT_RDWR);
    ::shutdown(link->upstream_fd, SHUT_RDWR);
  }
  for (auto& link : links) {
    if (link->pump.joinable()) link->pump.join();
    ::close(link->client_fd);
    ::close(link->upstream_fd);
  }
  return static_cast<int>(links.size());
}

void TcpProxy::AcceptLoop() {
  while (true) {
    pollfd fds[2] = {{listen_fd_, POLLIN, 0}, {wake_[0], POLLIN, 0}};
    if (::poll(fds, 2, -1) < 0) {
      if (errno == EINTR) continue;
      return;
    }
    if (fds[1].revents != 0) return;
    if ((fds[0].revents & POLLIN) == 0) continue;
    const int client_fd = ::accept(listen_fd_, nullptr, nullptr);
    if (client_fd < 0) continue;
    const int upstream_fd = ::socket(AF_INET, SOCK_STREAM, 0);
    const sockaddr_in upstream = Loopback(upstream_port_);
    if (upstream_fd < 0 || ::connect(upstream_fd, reinterpret_cast<const sockaddr*>(&upstream),
                                     sizeof(upstream)) != 0) {
      // The upstream is down: the client sees its connection refused-like
      // close, as it would without the proxy.
      if (upstream_fd >= 0) ::close(upstream_fd);
      ::close(client_fd);
      continue;
    }
    const int one = 1;
    ::setsockopt(client_fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
    ::setsockopt(upstream_fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
    accepted_.fetch_add(1);
    auto link = std::make_unique<Link>();
    link->client_fd = client_fd;
    link->upstream_fd = upstream_fd;
    link->pump = std::thread(&TcpProxy::Pump, client_fd, upstream_fd, &black_hole_);
    absl::MutexLock lock(&mutex_);
    links_.push_back(std::move(link));
  }
}

void TcpProxy::Pump(int client_fd, int upstream_fd, const std::atomic<bool>* black_hole) {
  char buffer[1 << 16];
  while (true) {
    pollfd fds[2] = {{client_fd, POLLIN, 0}, {upstream_fd, POLLIN, 0}};
    if (::poll(fds, 2, -1) < 0) {
      if (errno == EINTR) continue;
      break;
    }
    bool open = true;
    for (int side = 0; side < 2 && open; ++side) {
      if (fds[side].revents == 0) continue;
      const int from = fds[side].fd;
      const int to = side == 0 ? upstream_fd : client_fd;
      const ssize_t received = ::recv(from, buffer, sizeof(buffer), 0);
      // Black-holed: the bytes are dropped and the connection stays open
      // (a side that closes is still passed on as a close, below).
      open = received > 0 &&
             (black_hole->load() || SendAll(to, buffer, static_cast<size_t>(received)));
    }
    if (!open) break;
  }
  // One side closed or was cut: the connection is over for both (gRPC never
  // half-closes its TCP connection).
  ::shutdown(client_fd, SHUT_RDWR);
  ::shutdown(upstream_fd, SHUT_RDWR);
}

}  // namespace mocap::testing
