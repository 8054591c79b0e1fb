// The Refine stream's request messages as the server tests write them: one
// builder each, for every suite (the transport tests without gRPC included,
// so this needs the protobuf messages only). Builders that need the wire
// conversions or a stub are in test_server.h.
//
//   std::vector<v1::RefineRequest> requests = SessionRequests(open, frames);
//   stream->Write(FrameRequest(frames[0]));
//   transport.DeliverRead(*stream, FrameRequest(/*sequence=*/7));
#ifndef MOCAP_TESTS_SERVER_REQUESTS_H_
#define MOCAP_TESTS_SERVER_REQUESTS_H_

#include <cstdint>
#include <vector>

#include "mocap/refine/v1/refiner.pb.h"

namespace mocap::testing {

namespace v1 = ::mocap::refine::v1;

// A request that opens the session.
v1::RefineRequest OpenRequest(const v1::SessionOpen& open);
// A request carrying one frame.
v1::RefineRequest FrameRequest(const v1::Frame& frame);
// A frame with only its sequence set (for handlers that read nothing else).
v1::RefineRequest FrameRequest(uint64_t sequence);
// The open, then one request per frame, in order.
std::vector<v1::RefineRequest> SessionRequests(const v1::SessionOpen& open,
                                               const std::vector<v1::Frame>& frames);

}  // namespace mocap::testing

#endif  // MOCAP_TESTS_SERVER_REQUESTS_H_
