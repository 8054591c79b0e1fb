#include "client/loadtest/servers.h"

#include <algorithm>
#include <utility>

namespace mocap::loadtest {

Servers::Servers(client::ConnectionOptions connection, std::vector<std::string> addresses,
                 int connections)
    : connection_(std::move(connection)),
      addresses_(std::move(addresses)),
      connections_(std::max(1, connections)) {
  clients_.resize(addresses_.size() * static_cast<size_t>(connections_));
}

absl::StatusOr<client::RefinerClient*> Servers::Get(size_t index, int slot,
                                                    double connect_timeout_s) {
  const size_t at =
      index * static_cast<size_t>(connections_) + static_cast<size_t>(slot % connections_);
  absl::MutexLock lock(&mutex_);
  if (clients_[at] == nullptr) {
    client::ConnectionOptions options = connection_;
    options.server = addresses_[index];
    options.connect_timeout_s = connect_timeout_s;
    options.own_connection = true;
    absl::StatusOr<std::unique_ptr<client::RefinerClient>> connected =
        client::RefinerClient::Connect(options);
    if (!connected.ok()) return connected.status();
    clients_[at] = *std::move(connected);
  }
  return clients_[at].get();
}

}  // namespace mocap::loadtest
