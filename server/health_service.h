// HealthService: the serving status behind grpc.health.v1 when the server
// runs on its completion queues (completion_queue_server.h).
//
// gRPC's built-in health service runs on the callback API, and any
// callback-API service in the process starts gRPC's two callback threads,
// which then take turns with the completion-queue thread at polling the
// sockets (a hand-off per wake-up). So the completion-queue server answers
// Check and Watch itself, from this table; RefinerServer drives it through
// gRPC's HealthCheckServiceInterface exactly as it drives the built-in one
// (grpc::Server::GetHealthCheckService()).
//
// The rules are those of gRPC's built-in service: the empty name ("the
// whole server") starts SERVING; a name is known once a status was set for
// it; SetServingStatus(bool) sets every known name; after Shutdown every
// name is NOT_SERVING and stays so. Check of an unknown name is NOT_FOUND;
// Watch of one says SERVICE_UNKNOWN and then follows the name's changes.
//
//   HealthService health;
//   health.SetServingStatus("mocap.refine.v1.Refiner", true);
//   health.Status("");                                  // SERVING
//   int id = health.Watch("", [](HealthStatus s) {...});  // called at each change
//   health.Unwatch(id);
#ifndef MOCAP_SERVER_HEALTH_SERVICE_H_
#define MOCAP_SERVER_HEALTH_SERVICE_H_

#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "grpcpp/health_check_service_interface.h"
#include "mocap/refine/server/health.pb.h"

namespace mocap::server {

using HealthStatus = ::grpc::health::v1::HealthCheckResponse::ServingStatus;

class HealthService final : public grpc::HealthCheckServiceInterface {
 public:
  // Called with the name's new status, with the service's mutex held: it
  // must not call back into the service.
  using Watcher = std::function<void(HealthStatus status)>;

  HealthService();

  void SetServingStatus(const std::string& service_name, bool serving) override;
  void SetServingStatus(bool serving) override;
  void Shutdown() override;

  // The name's status; nullopt for a name never set.
  std::optional<HealthStatus> Status(const std::string& service_name) const;
  // Calls watcher at once with the name's status (SERVICE_UNKNOWN for an
  // unknown name) and after every change of it, until Unwatch(id).
  int64_t Watch(const std::string& service_name, Watcher watcher);
  void Unwatch(int64_t id);

 private:
  struct WatchEntry {
    std::string service_name;
    Watcher watcher;
  };
  void SetLocked(const std::string& service_name, HealthStatus status)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mutex_);

  mutable absl::Mutex mutex_;
  bool shut_down_ ABSL_GUARDED_BY(mutex_) = false;
  std::map<std::string, HealthStatus> statuses_ ABSL_GUARDED_BY(mutex_);
  int64_t next_watch_ ABSL_GUARDED_BY(mutex_) = 1;
  std::map<int64_t, WatchEntry> watches_ ABSL_GUARDED_BY(mutex_);
};

}  // namespace mocap::server

#endif  // MOCAP_SERVER_HEALTH_SERVICE_H_
