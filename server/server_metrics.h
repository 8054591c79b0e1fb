// ServerMetrics: the Prometheus metrics of mocap-refine-server.
//
//   mocap_active_sessions                 gauge      sessions admitted and not finished
//   mocap_sessions_total{outcome}         counter    finished sessions by final status
//                                                    ("ok", "invalid_argument", "unavailable", ...)
//   mocap_frames_total{result}            counter    Frame messages: "refined", "duplicate",
//   "rejected" mocap_frame_processing_seconds        histogram  worker time per frame (refiner
//   push) mocap_frame_end_to_end_seconds        histogram  server read of a frame -> its result
//   written mocap_inbox_frames                    gauge      frames waiting in all session inboxes
//   mocap_rejections_total{reason}        counter    streams refused at admission:
//                                                    "unauthenticated", "max_sessions", "draining"
//   mocap_frames_over_rate_total          counter    frames taken beyond their session's
//                                                    frame-rate bound (served after the others)
//   mocap_session_memory_bytes            gauge      bytes reserved by open sessions from the
//                                                    session memory budget
// Labels take values from those fixed sets only (no session ids). All
// methods are thread-safe and cheap (prometheus-cpp atomics), so reactions
// may call them.
//
//   ServerMetrics metrics;
//   metrics.FrameHandled(FrameOutcome::kRefined, absl::Milliseconds(2));
//   std::string text = metrics.Scrape();   // the text exposition format
#ifndef MOCAP_SERVER_SERVER_METRICS_H_
#define MOCAP_SERVER_SERVER_METRICS_H_

#include <cstdint>
#include <memory>
#include <string>

#include "absl/status/status.h"
#include "absl/time/time.h"
#include "prometheus/counter.h"
#include "prometheus/family.h"
#include "prometheus/gauge.h"
#include "prometheus/histogram.h"
#include "prometheus/registry.h"
#include "server/session_handler.h"

namespace mocap::server {

enum class Rejection { kUnauthenticated, kMaxSessions, kDraining };

class ServerMetrics final {
 public:
  // Not copyable or movable: metric references point into the registry.
  ServerMetrics(const ServerMetrics&) = delete;
  ServerMetrics& operator=(const ServerMetrics&) = delete;

  ServerMetrics();

  void SessionStarted();
  void SessionFinished(const absl::Status& status);
  void FrameHandled(FrameOutcome outcome, absl::Duration processing);
  void ResultWritten(absl::Duration end_to_end);
  void InboxChanged(int delta);
  void Rejected(Rejection reason);
  void FrameOverRate();
  void SessionMemoryReserved(int64_t bytes);

  // The registry to expose (prometheus::Exposer::RegisterCollectable).
  std::shared_ptr<prometheus::Registry> registry() const { return registry_; }
  // The current values in the text exposition format.
  std::string Scrape() const;

 private:
  // Declaration order is initialisation order: registry, families, series.
  std::shared_ptr<prometheus::Registry> registry_;
  prometheus::Family<prometheus::Gauge>& active_sessions_family_;
  prometheus::Family<prometheus::Counter>& sessions_;
  prometheus::Family<prometheus::Counter>& frames_;
  prometheus::Family<prometheus::Histogram>& processing_family_;
  prometheus::Family<prometheus::Histogram>& end_to_end_family_;
  prometheus::Family<prometheus::Gauge>& inbox_family_;
  prometheus::Family<prometheus::Counter>& rejections_;
  prometheus::Family<prometheus::Counter>& over_rate_family_;
  prometheus::Family<prometheus::Gauge>& session_memory_family_;
  prometheus::Gauge& active_sessions_;
  prometheus::Counter& frames_refined_;
  prometheus::Counter& frames_duplicate_;
  prometheus::Counter& frames_rejected_;
  prometheus::Histogram& processing_seconds_;
  prometheus::Histogram& end_to_end_seconds_;
  prometheus::Gauge& inbox_frames_;
  prometheus::Counter& rejected_unauthenticated_;
  prometheus::Counter& rejected_max_sessions_;
  prometheus::Counter& rejected_draining_;
  prometheus::Counter& frames_over_rate_;
  prometheus::Gauge& session_memory_bytes_;
};

}  // namespace mocap::server

#endif  // MOCAP_SERVER_SERVER_METRICS_H_
