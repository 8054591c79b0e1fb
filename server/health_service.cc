#include "server/health_service.h"

#include <utility>

namespace mocap::server {

using Response = ::grpc::health::v1::HealthCheckResponse;

HealthService::HealthService() { statuses_[""] = Response::SERVING; }

void HealthService::SetLocked(const std::string& service_name, HealthStatus status) {
  auto [entry, added] = statuses_.try_emplace(service_name, status);
  if (!added && entry->second == status) return;
  entry->second = status;
  for (auto& [id, watch] : watches_) {
    if (watch.service_name == service_name) watch.watcher(status);
  }
}

void HealthService::SetServingStatus(const std::string& service_name, bool serving) {
  absl::MutexLock lock(&mutex_);
  if (shut_down_) return;
  SetLocked(service_name, serving ? Response::SERVING : Response::NOT_SERVING);
}

void HealthService::SetServingStatus(bool serving) {
  absl::MutexLock lock(&mutex_);
  if (shut_down_) return;
  for (auto& [name, status] : statuses_) {
    SetLocked(name, serving ? Response::SERVING : Response::NOT_SERVING);
  }
}

void HealthService::Shutdown() {
  absl::MutexLock lock(&mutex_);
  if (shut_down_) return;
  for (auto& [name, status] : statuses_) SetLocked(name, Response::NOT_SERVING);
  shut_down_ = true;
}

std::optional<HealthStatus> HealthService::Status(const std::string& service_name) const {
  absl::MutexLock lock(&mutex_);
  auto found = statuses_.find(service_name);
  if (found == statuses_.end()) return std::nullopt;
  return found->second;
}

int64_t HealthService::Watch(const std::string& service_name, Watcher watcher) {
  absl::MutexLock lock(&mutex_);
  auto found = statuses_.find(service_name);
  watcher(found == statuses_.end() ? Response::SERVICE_UNKNOWN : found->second);
  const int64_t id = next_watch_++;
  watches_.emplace(id, WatchEntry{service_name, std::move(watcher)});
  return id;
}

void HealthService::Unwatch(int64_t id) {
  absl::MutexLock lock(&mutex_);
  watches_.erase(id);
}

}  // namespace mocap::server
