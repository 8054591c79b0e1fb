#include "tests/server/requests.h"

namespace mocap::testing {

v1::RefineRequest OpenRequest(const v1::SessionOpen& open) {
  v1::RefineRequest request;
  *request.mutable_open() = open;
  return request;
}

v1::RefineRequest FrameRequest(const v1::Frame& frame) {
  v1::RefineRequest request;
  *request.mutable_frame() = frame;
  return request;
}

v1::RefineRequest FrameRequest(uint64_t sequence) {
  v1::RefineRequest request;
  request.mutable_frame()->set_sequence(sequence);
  return request;
}

std::vector<v1::RefineRequest> SessionRequests(const v1::SessionOpen& open,
                                               const std::vector<v1::Frame>& frames) {
  std::vector<v1::RefineRequest> requests{OpenRequest(open)};
  for (const v1::Frame& frame : frames) requests.push_back(FrameRequest(frame));
  return requests;
}

}  // namespace mocap::testing
