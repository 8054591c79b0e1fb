#include "server/server_metrics.h"

#include <sstream>

#include "absl/strings/ascii.h"
#include "prometheus/text_serializer.h"

namespace mocap::server {
namespace {

// 100 µs .. ~13 s, doubling: per-frame work is sub-millisecond for the
// filters and milliseconds to tens of milliseconds for DE.
prometheus::Histogram::BucketBoundaries LatencyBuckets() {
  prometheus::Histogram::BucketBoundaries buckets;
  for (double bound_s = 1e-4; bound_s < 15.0; bound_s *= 2.0) buckets.push_back(bound_s);
  return buckets;
}

}  // namespace

ServerMetrics::ServerMetrics()
    : registry_(std::make_shared<prometheus::Registry>()),
      active_sessions_family_(prometheus::BuildGauge()
                                  .Name("mocap_active_sessions")
                                  .Help("Sessions admitted and not yet finished")
                                  .Register(*registry_)),
      sessions_(prometheus::BuildCounter()
                    .Name("mocap_sessions_total")
                    .Help("Finished sessions by final status")
                    .Register(*registry_)),
      frames_(prometheus::BuildCounter()
                  .Name("mocap_frames_total")
                  .Help("Frame messages by result")
                  .Register(*registry_)),
      processing_family_(prometheus::BuildHistogram()
                             .Name("mocap_frame_processing_seconds")
                             .Help("Worker time per frame in the refiner")
                             .Register(*registry_)),
      end_to_end_family_(prometheus::BuildHistogram()
                             .Name("mocap_frame_end_to_end_seconds")
                             .Help("From the server reading a frame to its result written")
                             .Register(*registry_)),
      inbox_family_(prometheus::BuildGauge()
                        .Name("mocap_inbox_frames")
                        .Help("Frames waiting in all session inboxes")
                        .Register(*registry_)),
      rejections_(prometheus::BuildCounter()
                      .Name("mocap_rejections_total")
                      .Help("Streams refused at admission by reason")
                      .Register(*registry_)),
      over_rate_family_(prometheus::BuildCounter()
                            .Name("mocap_frames_over_rate_total")
                            .Help("Frames beyond their session's frame-rate bound, served after "
                                  "the sessions within theirs")
                            .Register(*registry_)),
      session_memory_family_(prometheus::BuildGauge()
                                 .Name("mocap_session_memory_bytes")
                                 .Help("Bytes open sessions reserved from the session memory "
                                       "budget (what they can hold at worst)")
                                 .Register(*registry_)),
      active_sessions_(active_sessions_family_.Add({})),
      frames_refined_(frames_.Add({{"result", "refined"}})),
      frames_duplicate_(frames_.Add({{"result", "duplicate"}})),
      frames_rejected_(frames_.Add({{"result", "rejected"}})),
      processing_seconds_(processing_family_.Add({}, LatencyBuckets())),
      end_to_end_seconds_(end_to_end_family_.Add({}, LatencyBuckets())),
      inbox_frames_(inbox_family_.Add({})),
      rejected_unauthenticated_(rejections_.Add({{"reason", "unauthenticated"}})),
      rejected_max_sessions_(rejections_.Add({{"reason", "max_sessions"}})),
      rejected_draining_(rejections_.Add({{"reason", "draining"}})),
      frames_over_rate_(over_rate_family_.Add({})),
      session_memory_bytes_(session_memory_family_.Add({})) {}

void ServerMetrics::SessionStarted() { active_sessions_.Increment(); }

void ServerMetrics::SessionFinished(const absl::Status& status) {
  active_sessions_.Decrement();
  sessions_.Add({{"outcome", absl::AsciiStrToLower(absl::StatusCodeToString(status.code()))}})
      .Increment();
}

void ServerMetrics::FrameHandled(FrameOutcome outcome, absl::Duration processing) {
  switch (outcome) {
    case FrameOutcome::kRefined:
      frames_refined_.Increment();
      processing_seconds_.Observe(absl::ToDoubleSeconds(processing));
      break;
    case FrameOutcome::kDuplicate:
      frames_duplicate_.Increment();
      break;
    case FrameOutcome::kRejected:
      frames_rejected_.Increment();
      break;
  }
}

void ServerMetrics::ResultWritten(absl::Duration end_to_end) {
  end_to_end_seconds_.Observe(absl::ToDoubleSeconds(end_to_end));
}

void ServerMetrics::InboxChanged(int delta) { inbox_frames_.Increment(delta); }

void ServerMetrics::Rejected(Rejection reason) {
  switch (reason) {
    case Rejection::kUnauthenticated:
      rejected_unauthenticated_.Increment();
      break;
    case Rejection::kMaxSessions:
      rejected_max_sessions_.Increment();
      break;
    case Rejection::kDraining:
      rejected_draining_.Increment();
      break;
  }
}

void ServerMetrics::FrameOverRate() { frames_over_rate_.Increment(); }

void ServerMetrics::SessionMemoryReserved(int64_t bytes) {
  session_memory_bytes_.Set(static_cast<double>(bytes));
}

std::string ServerMetrics::Scrape() const {
  std::ostringstream out;
  prometheus::TextSerializer().Serialize(out, registry_->Collect());
  return out.str();
}

}  // namespace mocap::server
