// AWGN: the paper's noise model, additive white Gaussian noise on every
// coordinate of every joint in every frame.
//
//   (N1) y_{k,j,d} = x_{k,j,d} + σ·ξ_{k,j,d},   ξ i.i.d. N(0, 1)
//
// σ = 7 cm by default (design.md "Evaluation protocol", paper.md §4). The
// confidences and times are copied; the clean recording is not touched. Every
// draw comes from the engine the caller passes in (frame by frame, joint by
// joint, x y z), so a seed fixes the result.
//
//   std::mt19937_64 engine(1);
//   absl::StatusOr<motion::Recording> noisy = AddAwgn(clean, AwgnOptions{}, engine);
//   // noisy->frames[k].positions_m - clean.frames[k].positions_m ~ N(0, 0.07²)
#ifndef MOCAP_CORE_NOISE_AWGN_H_
#define MOCAP_CORE_NOISE_AWGN_H_

#include <random>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/motion/motion.h"

namespace mocap::noise {

struct AwgnOptions {
  double sigma_m = 0.07;  // σ of (N1), per axis, metres

  // INVALID_ARGUMENT unless σ is finite and ≥ 0.
  absl::Status Validate() const;
};

// (N1) on every frame. INVALID_ARGUMENT for invalid options or a frame whose
// positions or confidences do not have the skeleton's joint count.
absl::StatusOr<motion::Recording> AddAwgn(const motion::Recording& clean,
                                          const AwgnOptions& options, std::mt19937_64& engine);

// The shape check every noise model makes: each frame has 3×J positions and J
// confidences for the skeleton's J joints; INVALID_ARGUMENT naming the frame.
absl::Status CheckShape(const motion::Recording& recording);

}  // namespace mocap::noise

#endif  // MOCAP_CORE_NOISE_AWGN_H_
