// Whole-recording refinement: a Refiner run over a recording, and the
// methods that need the whole recording at once (our `offline`, and the peer
// smoothers `rts` and `butterworth` of the evaluation).
//
//   offline   the `default` forward pass (TKF, covariance-weighted bone
//             projection fed back into the filter), then the exact RTS
//             smoother over the whole recording, then every smoothed pose
//             projected onto the bone lengths the forward pass's estimator
//             learned from the whole recording (its debiased running mean
//             with the prior; a depth-sensor profile: the raw medians),
//             weighted by the smoothed covariances.
//             The forward pass is not kept but re-run block by block
//             (offline_smoother.h): beyond its results it holds a few MB
//             (8 MB for an hour of 25 joints at 30 Hz).
//   rts       peer: the Kalman filter and the RTS smoother, no bones
//             (confidence-0 frames are skipped by the filter).
//   butterworth  peer: zero-phase 2nd-order Butterworth per coordinate.
//
//   absl::StatusOr<std::vector<RefinedFrame>> out = RefineRecording(noisy, DefaultOptions({}));
//   absl::StatusOr<std::vector<RefinedFrame>> best = RefineOffline(noisy, OfflineOptions{});
#ifndef MOCAP_CORE_PIPELINE_BATCH_H_
#define MOCAP_CORE_PIPELINE_BATCH_H_

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/filters/butterworth_filter.h"
#include "core/motion/motion.h"
#include "core/pipeline/refiner.h"

namespace mocap::pipeline {

// Streams every frame of the recording through a Refiner (sequence = frame
// index) and flushes: one result per frame, in order.
absl::StatusOr<std::vector<RefinedFrame>> RefineRecording(const motion::Recording& recording,
                                                          const Options& options);

enum class OfflineMethod {
  kOffline,      // ours, see above
  kRts,          // peer RTS smoother
  kButterworth,  // peer zero-phase Butterworth
};

// The stage options `offline` runs with: those of `default`, except that the
// forward pass does not feed the projection back (the RTS pass needs the
// filter's own estimates; feeding back cost 60% of the gain, docs/methods.md).
Options DefaultOfflineStreamingOptions();

struct OfflineOptions {
  OfflineMethod method = OfflineMethod::kOffline;
  // Filter, projection, bone-length and angle options (method and lag are
  // ignored): DefaultOptions of `default` unless set.
  Options streaming = DefaultOfflineStreamingOptions();
  filters::ButterworthFilter::Options butterworth;
};

// The tuned defaults of each whole-recording method (docs/methods.md).
OfflineOptions DefaultOfflineOptions(OfflineMethod method);

// The whole-recording methods by name: "offline", "rts", "butterworth"
// (INVALID_ARGUMENT otherwise).
absl::StatusOr<OfflineMethod> ParseOfflineMethodName(const std::string& name);
bool IsOfflineMethodName(const std::string& name);

absl::StatusOr<std::vector<RefinedFrame>> RefineOffline(const motion::Recording& recording,
                                                        const OfflineOptions& options);

// The refined positions as a recording (skeleton, rate, times of `like`).
motion::Recording ToRecording(const std::vector<RefinedFrame>& frames,
                              const motion::Recording& like);

}  // namespace mocap::pipeline

#endif  // MOCAP_CORE_PIPELINE_BATCH_H_
