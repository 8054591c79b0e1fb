// TcpProxy: a loopback TCP forwarder for fault tests. It listens on
// 127.0.0.1:<free port>, connects each accepted client to the upstream
// port and copies bytes both ways; Cut() breaks every open connection at
// once (both sockets shut down, as a network failure or a middlebox reset
// would), while the listener keeps accepting new ones. BlackHole() instead
// keeps every connection open and stops forwarding: bytes from either side
// are read and dropped, nothing is closed (a half-open peer: a host that
// vanished, a NAT that lost its mapping).
//
//   TcpProxy proxy(server_port);
//   ASSERT_GT(proxy.port(), 0);
//   ... connect a client to 127.0.0.1:proxy.port() ...
//   proxy.Cut();   // the client's stream breaks; its reconnect goes through again
//   proxy.BlackHole();   // or: both ends hear nothing more, neither is closed
#ifndef MOCAP_TESTS_SERVER_TCP_PROXY_H_
#define MOCAP_TESTS_SERVER_TCP_PROXY_H_

#include <atomic>
#include <memory>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"

namespace mocap::testing {

class TcpProxy final {
 public:
  explicit TcpProxy(int upstream_port);
  TcpProxy(const TcpProxy&) = delete;
  TcpProxy& operator=(const TcpProxy&) = delete;
  // Stops accepting, breaks every connection and joins every thread.
  ~TcpProxy();

  // The port clients connect to; 0 if the listener could not be set up.
  int port() const { return port_; }
  // Breaks every connection open now. Returns how many it broke.
  int Cut();
  // From now on every connection (open or new) forwards nothing and is not
  // closed by the proxy: what either side sends is read and dropped.
  void BlackHole() { black_hole_.store(true); }
  // Connections accepted so far.
  int connections_accepted() const { return accepted_.load(); }

 private:
  struct Link {
    int client_fd = -1;
    int upstream_fd = -1;
    std::thread pump;
  };
  void AcceptLoop();
  static void Pump(int client_fd, int upstream_fd, const std::atomic<bool>* black_hole);

  const int upstream_port_;
  int listen_fd_ = -1;
  int port_ = 0;
  int wake_[2] = {-1, -1};  // a pipe: written to stop the accept loop
  std::atomic<int> accepted_{0};
  std::atomic<bool> black_hole_{false};
  std::thread acceptor_;
  absl::Mutex mutex_;
  std::vector<std::unique_ptr<Link>> links_ ABSL_GUARDED_BY(mutex_);
};

}  // namespace mocap::testing

#endif  // MOCAP_TESTS_SERVER_TCP_PROXY_H_
