// SessionHandler: what SessionStream runs on a worker for one stream, one
// client message at a time: the real Session, or a fake in the flow tests.
//
//   class Echo final : public SessionHandler { ... };
//   auto stream = std::make_shared<SessionStream>(options, std::make_unique<Echo>(), ...);
#ifndef MOCAP_SERVER_SESSION_HANDLER_H_
#define MOCAP_SERVER_SESSION_HANDLER_H_

#include <cstdint>
#include <vector>

#include "absl/status/status.h"
#include "mocap/refine/v1/refiner.pb.h"

namespace mocap::server {

namespace v1 = ::mocap::refine::v1;

// What became of one Frame message (for metrics).
enum class FrameOutcome {
  kRefined,    // pushed into the refiner
  kDuplicate,  // sequence not above the last one: ignored
  kRejected,   // wrong shape or before open: the stream ends
};

class SessionHandler {
 public:
  virtual ~SessionHandler() = default;
  // One client message; a non-OK status ends the stream after what was
  // appended to out is sent. outcome (may be null) says what became of a Frame.
  virtual absl::Status Handle(const v1::RefineRequest& request, int64_t queue_us,
                              std::vector<v1::RefineResponse>& out, FrameOutcome* outcome) = 0;
  // The client half-closed: the last responses.
  virtual void End(std::vector<v1::RefineResponse>& out) = 0;
  // The server drains: a final checkpoint (nothing if there is no state yet).
  virtual void AppendCheckpoint(std::vector<v1::RefineResponse>& out) = 0;
  virtual const v1::SessionSummary& summary() const = 0;
  // Whether each message costs little (tens of µs, no optimiser), so the
  // stream may handle it on the gRPC thread that read it instead of handing
  // it to the worker pool. Asked after every message; false by default.
  virtual bool cheap() const { return false; }
  // The frames per second the client said it sends (SessionOpen.nominal_rate_hz,
  // resolved), once open; 0 = not known: no frame-rate bound applies.
  virtual double nominal_rate_hz() const { return 0.0; }
};

}  // namespace mocap::server

#endif  // MOCAP_SERVER_SESSION_HANDLER_H_
