// Inputs for the benchmark programs: a seeded noisy walk on a built-in
// skeleton, as a depth sensor would deliver it (AWGN of the paper, σ = 7 cm).
// Skeletons the walk does not know (kinect_v2, azure_kinect) get the cmu21
// walk's joints repeated in turn, which is all a per-joint filter bank needs.
//
//   motion::Recording noisy = NoisyWalk("cmu21", /*rate_hz=*/30.0, /*duration_s=*/10.0);
//   pipeline::Refiner refiner = *pipeline::Refiner::Create(noisy.skeleton, options);
#ifndef MOCAP_BENCH_BENCH_DATA_H_
#define MOCAP_BENCH_BENCH_DATA_H_

#include <cstdint>
#include <string>

#include "Eigen/Core"
#include "core/motion/motion.h"

namespace mocap::bench {

// Aborts (this is a benchmark program) when the skeleton is not built in.
motion::Recording NoisyWalk(const std::string& skeleton, double rate_hz, double duration_s,
                            uint64_t seed = 1);

// The true bone lengths of NoisyWalk(skeleton, rate_hz, duration_s, seed)
// (cmu21 or lower6), metres, skeleton bone order.
Eigen::VectorXd WalkBoneLengths(const std::string& skeleton, double rate_hz, double duration_s,
                                uint64_t seed = 1);

}  // namespace mocap::bench

#endif  // MOCAP_BENCH_BENCH_DATA_H_
