#include "bench/bench_data.h"

#include <cstdio>
#include <cstdlib>
#include <random>

#include "core/noise/awgn.h"
#include "core/skeleton/builtin.h"
#include "core/synth/walk.h"

namespace mocap::bench {

namespace {

synth::WalkOptions WalkFor(const std::string& skeleton, double rate_hz, double duration_s,
                           uint64_t seed) {
  synth::WalkOptions walk;
  walk.skeleton = skeleton == "lower6" ? "lower6" : "cmu21";
  walk.rate_hz = rate_hz;
  walk.duration_s = duration_s;
  walk.seed = seed;
  return walk;
}

}  // namespace

Eigen::VectorXd WalkBoneLengths(const std::string& skeleton, double rate_hz, double duration_s,
                                uint64_t seed) {
  absl::StatusOr<Eigen::VectorXd> lengths =
      synth::WalkBoneLengths(WalkFor(skeleton, rate_hz, duration_s, seed));
  if (!lengths.ok()) std::abort();
  return *std::move(lengths);
}

motion::Recording NoisyWalk(const std::string& skeleton, double rate_hz, double duration_s,
                            uint64_t seed) {
  absl::StatusOr<motion::Recording> clean =
      synth::Walk(WalkFor(skeleton, rate_hz, duration_s, seed));
  absl::StatusOr<skeleton::Skeleton> target = skeleton::BuiltIn(skeleton);
  if (!clean.ok() || !target.ok()) {
    std::fprintf(stderr, "bench: no walk on '%s'\n", skeleton.c_str());
    std::abort();
  }
  if (target->name() != clean->skeleton.name()) {
    const int joints = target->joint_count();
    const int source = clean->skeleton.joint_count();
    for (motion::Frame& frame : clean->frames) {
      motion::Positions positions(3, joints);
      for (int j = 0; j < joints; ++j) positions.col(j) = frame.positions_m.col(j % source);
      frame.positions_m = positions;
      frame.confidence = Eigen::VectorXd::Ones(joints);
    }
    clean->skeleton = *target;
  }
  std::mt19937_64 engine(seed);
  absl::StatusOr<motion::Recording> noisy = noise::AddAwgn(*clean, {}, engine);
  if (!noisy.ok()) std::abort();
  return *std::move(noisy);
}

}  // namespace mocap::bench
