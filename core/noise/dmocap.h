// D-Mocap noise: a corruption model closer to what depth-sensor skeletons
// (Kinect, Orbbec, RealSense body tracking) really send than AWGN, as
// design.md "Evaluation protocol" defines it. Four independent processes per
// joint, all in metres, frame k at capture time t_k:
//
//   (D1) jitter   w_{k,j} ~ N(0, diag(σ_x², σ_y², σ_z²)), σ = 1.5 cm, except
//                 2.5 cm along the sensor's depth axis (z by default)
//   (D2) bias     Ornstein–Uhlenbeck per joint and axis, stationary σ_b = 3 cm,
//                 correlation time τ = 1.5 s, discretised exactly with the
//                 frame's actual Δt_k = t_k − t_{k−1} (clamped at 0):
//                   b_{j,0} ~ N(0, σ_b²),
//                   b_{j,k} = b_{j,k−1}·e^{−Δt_k/τ} + σ_b·sqrt(1 − e^{−2Δt_k/τ})·ξ
//   (D3) spikes   a fraction p = 1 % of joint-frames carry an outlier s = m·u,
//                 m ~ U[10, 30] cm, u uniform on the sphere, held for L ~ U{1..3}
//                 frames. A spike starts at a joint-frame not already in one with
//                 probability q = p / (L̄(1 − p) + p), L̄ = mean L: the renewal
//                 cycle then spends the fraction qL̄/(1 − q + qL̄) = p in spikes.
//   (D4) output   ỹ_{k,j} = x_{k,j} + b_{j,k} + w_{k,j} + s_{k,j}
//   (D5) dropouts a burst of L_d ~ U{5..30} frames starts with probability
//                 0.5 % at a joint-frame not already in one; during it the sensor
//                 repeats the last output before the burst (at frame 0: that
//                 frame's own ỹ) with confidence 0.
//
// The processes keep running under a dropout; only the output is frozen.
// Each process draws from its own engine, seeded from the caller's engine in
// the order jitter, bias, spikes, dropouts, so switching one off (σ = 0,
// p = 0) leaves the others' realisations unchanged. Other confidences are
// copied from the clean recording, which is not touched.
//
//   std::mt19937_64 engine(7);
//   absl::StatusOr<DmocapCorruption> noisy = AddDmocap(clean, DmocapOptions{}, engine);
//   noisy->recording;  noisy->dropouts[0].frame;  // where the model dropped joints
#ifndef MOCAP_CORE_NOISE_DMOCAP_H_
#define MOCAP_CORE_NOISE_DMOCAP_H_

#include <random>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/motion/motion.h"

namespace mocap::noise {

struct DmocapOptions {
  double jitter_sigma_m = 0.015;             // (D1) σ on the two axes across the view, metres
  double depth_jitter_sigma_m = 0.025;       // (D1) σ along the depth axis, metres
  int depth_axis = 2;                        // (D1) which recording axis is depth: 0 x, 1 y, 2 z
  double bias_sigma_m = 0.03;                // (D2) stationary σ_b per axis, metres
  double bias_correlation_time_s = 1.5;      // (D2) τ, seconds
  double spike_fraction = 0.01;              // (D3) p, long-run fraction of joint-frames in a spike
  double spike_min_m = 0.10;                 // (D3) smallest spike magnitude, metres
  double spike_max_m = 0.30;                 // (D3) largest spike magnitude, metres
  int spike_min_frames = 1;                  // (D3) shortest spike, frames
  int spike_max_frames = 3;                  // (D3) longest spike, frames
  double dropout_start_probability = 0.005;  // (D5) per joint-frame not in a dropout
  int dropout_min_frames = 5;                // (D5) shortest burst, frames
  int dropout_max_frames = 30;               // (D5) longest burst, frames

  // INVALID_ARGUMENT unless: σs finite and ≥ 0; depth_axis in {0, 1, 2};
  // τ finite and > 0; spike_fraction and dropout_start_probability in [0, 1);
  // 0 ≤ spike_min_m ≤ spike_max_m finite; 1 ≤ min ≤ max frames for both.
  absl::Status Validate() const;

  // q of (D3): the start probability that gives the long-run fraction p.
  double SpikeStartProbability() const;
};

// One spike or dropout: where it started and the length drawn for it (it may
// run past the last frame).
struct NoiseEvent {
  int frame = 0;          // first frame index
  int joint = 0;          // joint index
  int length_frames = 0;  // drawn length L
};

struct DmocapCorruption {
  motion::Recording recording;       // the corrupted copy
  std::vector<NoiseEvent> spikes;    // (D3) in start order (frame, then joint)
  std::vector<NoiseEvent> dropouts;  // (D5) in start order (frame, then joint)
};

// (D1)-(D5) over the whole recording. INVALID_ARGUMENT for invalid options or
// a frame whose positions or confidences do not have the skeleton's joint count.
absl::StatusOr<DmocapCorruption> AddDmocap(const motion::Recording& clean,
                                           const DmocapOptions& options, std::mt19937_64& engine);

}  // namespace mocap::noise

#endif  // MOCAP_CORE_NOISE_DMOCAP_H_
