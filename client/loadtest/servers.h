// Servers: the channels of the load generator to the servers of
// --server a,b,...: `connections` channels (TCP connections) to each,
// connected on first use, so a server that is down at the start may come up
// later.
//
// Stations spread over the connections as the stations of a clinic would
// (each its own); one connection for hundreds of sessions would make its
// single HTTP/2 transport the bottleneck.
//
//   Servers servers(connection, {"127.0.0.1:50051", "127.0.0.1:50052"}, /*connections=*/32);
//   absl::StatusOr<client::RefinerClient*> client = servers.Get(/*index=*/0, /*slot=*/7, 10.0);
#ifndef MOCAP_CLIENT_LOADTEST_SERVERS_H_
#define MOCAP_CLIENT_LOADTEST_SERVERS_H_

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "client/lib/refiner_client.h"

namespace mocap::loadtest {

class Servers final {
 public:
  // connections below 1 count as 1.
  Servers(client::ConnectionOptions connection, std::vector<std::string> addresses,
          int connections);
  Servers(const Servers&) = delete;
  Servers& operator=(const Servers&) = delete;

  size_t size() const { return addresses_.size(); }
  int connections() const { return connections_; }
  // The channel `slot` (taken modulo the connection count) to server `index`,
  // connecting if needed (within connect_timeout_s). Thread-safe.
  absl::StatusOr<client::RefinerClient*> Get(size_t index, int slot, double connect_timeout_s);

 private:
  const client::ConnectionOptions connection_;
  const std::vector<std::string> addresses_;
  const int connections_;
  absl::Mutex mutex_;
  std::vector<std::unique_ptr<client::RefinerClient>> clients_ ABSL_GUARDED_BY(mutex_);
};

}  // namespace mocap::loadtest

#endif  // MOCAP_CLIENT_LOADTEST_SERVERS_H_
