#include "core/noise/dmocap.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "absl/strings/str_cat.h"
#include "core/noise/awgn.h"

namespace mocap::noise {
namespace {

using Vector3 = Eigen::Vector3d;

absl::Status CheckSigma(const char* name, double value) {
  if (!std::isfinite(value) || value < 0.0) {
    return absl::InvalidArgumentError(
        absl::StrCat("DmocapOptions: ", name, " ", value, " must be finite and >= 0"));
  }
  return absl::OkStatus();
}

absl::Status CheckProbability(const char* name, double value) {
  if (!(value >= 0.0 && value < 1.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("DmocapOptions: ", name, " ", value, " must be in [0, 1)"));
  }
  return absl::OkStatus();
}

absl::Status CheckFrames(const char* name, int min_frames, int max_frames) {
  if (min_frames < 1 || max_frames < min_frames) {
    return absl::InvalidArgumentError(absl::StrCat("DmocapOptions: ", name, " lengths [",
                                                   min_frames, ", ", max_frames,
                                                   "] need 1 <= min <= max"));
  }
  return absl::OkStatus();
}

// A direction uniform on the unit sphere: a normalised isotropic Gaussian.
Vector3 RandomDirection(std::mt19937_64& engine) {
  std::normal_distribution<double> standard_normal(0.0, 1.0);
  while (true) {
    Vector3 v(standard_normal(engine), standard_normal(engine), standard_normal(engine));
    const double norm = v.norm();
    if (norm > 1e-12) return v / norm;
  }
}

// What each joint's processes carry from one frame to the next.
struct JointState {
  Vector3 bias_m = Vector3::Zero();   // (D2)
  Vector3 spike_m = Vector3::Zero();  // (D3) current offset
  int spike_frames_left = 0;          // (D3) frames of the current spike still to come
  int dropout_frames_left = 0;        // (D5) frames of the current burst still to come
  Vector3 held_m = Vector3::Zero();   // (D5) the value repeated during a burst
};

}  // namespace

absl::Status DmocapOptions::Validate() const {
  for (const auto& [name, value] :
       {std::pair{"jitter_sigma_m", jitter_sigma_m},
        std::pair{"depth_jitter_sigma_m", depth_jitter_sigma_m},
        std::pair{"bias_sigma_m", bias_sigma_m}, std::pair{"spike_min_m", spike_min_m},
        std::pair{"spike_max_m", spike_max_m}}) {
    absl::Status status = CheckSigma(name, value);
    if (!status.ok()) return status;
  }
  if (depth_axis < 0 || depth_axis > 2) {
    return absl::InvalidArgumentError(
        absl::StrCat("DmocapOptions: depth_axis ", depth_axis, " must be 0 (x), 1 (y) or 2 (z)"));
  }
  if (!std::isfinite(bias_correlation_time_s) || bias_correlation_time_s <= 0.0) {
    return absl::InvalidArgumentError(absl::StrCat("DmocapOptions: bias_correlation_time_s ",
                                                   bias_correlation_time_s,
                                                   " must be finite and > 0"));
  }
  if (spike_max_m < spike_min_m) {
    return absl::InvalidArgumentError(
        absl::StrCat("DmocapOptions: spike_max_m ", spike_max_m, " < spike_min_m ", spike_min_m));
  }
  absl::Status status = CheckProbability("spike_fraction", spike_fraction);
  if (!status.ok()) return status;
  status = CheckProbability("dropout_start_probability", dropout_start_probability);
  if (!status.ok()) return status;
  status = CheckFrames("spike", spike_min_frames, spike_max_frames);
  if (!status.ok()) return status;
  return CheckFrames("dropout", dropout_min_frames, dropout_max_frames);
}

double DmocapOptions::SpikeStartProbability() const {
  const double mean_length = 0.5 * (spike_min_frames + spike_max_frames);
  const double p = spike_fraction;
  return p / (mean_length * (1.0 - p) + p);  // (D3)
}

absl::StatusOr<DmocapCorruption> AddDmocap(const motion::Recording& clean,
                                           const DmocapOptions& options, std::mt19937_64& engine) {
  absl::Status status = options.Validate();
  if (!status.ok()) return status;
  status = CheckShape(clean);
  if (!status.ok()) return status;

  // One engine per process, seeded in a fixed order (see the header).
  std::mt19937_64 jitter_engine(engine());
  std::mt19937_64 bias_engine(engine());
  std::mt19937_64 spike_engine(engine());
  std::mt19937_64 dropout_engine(engine());
  std::normal_distribution<double> standard_normal(0.0, 1.0);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::uniform_real_distribution<double> spike_magnitude(options.spike_min_m, options.spike_max_m);
  std::uniform_int_distribution<int> spike_length(options.spike_min_frames,
                                                  options.spike_max_frames);
  std::uniform_int_distribution<int> dropout_length(options.dropout_min_frames,
                                                    options.dropout_max_frames);

  Vector3 jitter_sigma_m = Vector3::Constant(options.jitter_sigma_m);
  jitter_sigma_m[options.depth_axis] = options.depth_jitter_sigma_m;
  const double spike_start_probability = options.SpikeStartProbability();
  const double tau_s = options.bias_correlation_time_s;

  DmocapCorruption result;
  result.recording = clean;
  const int joint_count = clean.skeleton.joint_count();
  std::vector<JointState> joints(joint_count);
  for (int k = 0; k < clean.frame_count(); ++k) {
    motion::Frame& frame = result.recording.frames[k];
    // (D2) decay and diffusion over this frame's own Δt.
    double decay = 0.0;
    double diffusion_m = options.bias_sigma_m;  // k = 0: the stationary draw
    if (k > 0) {
      const double dt_s = std::max(0.0, static_cast<double>(clean.frames[k].capture_time_us -
                                                            clean.frames[k - 1].capture_time_us) *
                                            1e-6);
      decay = std::exp(-dt_s / tau_s);
      diffusion_m = options.bias_sigma_m * std::sqrt(-std::expm1(-2.0 * dt_s / tau_s));
    }
    for (int j = 0; j < joint_count; ++j) {
      JointState& state = joints[j];
      Vector3 jitter_m;
      for (int d = 0; d < 3; ++d) {
        jitter_m[d] = jitter_sigma_m[d] * standard_normal(jitter_engine);  // (D1)
        state.bias_m[d] =
            state.bias_m[d] * decay + diffusion_m * standard_normal(bias_engine);  // (D2)
      }
      // (D3) a spike in progress, or a new one.
      if (state.spike_frames_left == 0) {
        state.spike_m.setZero();
        if (unit(spike_engine) < spike_start_probability) {
          const int length = spike_length(spike_engine);
          const double magnitude_m = spike_magnitude(spike_engine);
          state.spike_m = magnitude_m * RandomDirection(spike_engine);
          state.spike_frames_left = length;
          result.spikes.push_back({k, j, length});
        }
      }
      const Vector3 output_m =
          clean.frames[k].positions_m.col(j) + state.bias_m + jitter_m + state.spike_m;  // (D4)
      if (state.spike_frames_left > 0) --state.spike_frames_left;

      // (D5) a burst in progress, or a new one; the held value is the last
      // output before it.
      if (state.dropout_frames_left == 0) {
        if (k == 0) state.held_m = output_m;
        if (unit(dropout_engine) < options.dropout_start_probability) {
          const int length = dropout_length(dropout_engine);
          state.dropout_frames_left = length;
          result.dropouts.push_back({k, j, length});
        }
      }
      if (state.dropout_frames_left > 0) {
        frame.positions_m.col(j) = state.held_m;
        frame.confidence[j] = 0.0;
        --state.dropout_frames_left;
      } else {
        frame.positions_m.col(j) = output_m;
        state.held_m = output_m;
      }
    }
  }
  return result;
}

}  // namespace mocap::noise
