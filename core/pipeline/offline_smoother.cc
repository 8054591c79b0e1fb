#include "core/pipeline/offline_smoother.h"

#include <algorithm>
#include <limits>
#include <utility>

#include "absl/strings/str_cat.h"
#include "core/filters/kalman_filter.h"
#include "core/filters/rts_smoother.h"

namespace mocap::pipeline {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// What the backward step into frame k needs of frame k for one axis: the
// transition and process noise into k (decayed where the joint was predicted
// only) and whether the axis restarted at k.
struct StepModel {
  Eigen::Matrix2d transition;
  Eigen::Matrix2d process_noise;
  bool restart = false;
};

StepModel ModelOf(const filters::FilterBank::Options& filter, const Eigen::Matrix2d& transition,
                  const Eigen::Matrix2d& process_noise, bool observed, bool restart) {
  StepModel step{transition, process_noise, restart};
  if (!observed) {
    // A predict-only step decayed the velocity: F' = D F, Q' = D Q D (filter_bank.h).
    const double d = filters::MissingVelocityDecay(filter, transition(0, 1));
    const Eigen::Matrix2d D = Eigen::Vector2d(1.0, d).asDiagonal();
    step.transition = D * step.transition;
    step.process_noise = D * step.process_noise * D;
  }
  return step;
}

// One block's forward history, frame-major (r = k − begin).
struct BlockHistory {
  std::vector<filters::AxisState> filtered;  // r·3J + a: x_{k|k}, P_{k|k}
  std::vector<char> restart;                 // r·3J + a
  std::vector<Eigen::Matrix2d> transition;   // r: F_k shared by every axis
  std::vector<Eigen::Matrix2d> process_noise;
};

}  // namespace

OfflineSmoother::OfflineSmoother(Options options, filters::FilterBank bank, int block_frames)
    : options_(std::move(options)), bank_(std::move(bank)), block_frames_(block_frames) {}

const filters::BankState& OfflineSmoother::StateOf(const Checkpoint& point) {
  return point.refiner ? *point.refiner->filter_state() : point.state;
}

absl::Status OfflineSmoother::Push(size_t k, const motion::Frame& frame, Checkpoint& point) const {
  if (point.refiner) {
    RefinedFrame unused;
    absl::StatusOr<bool> pushed = point.refiner->Push(k, frame, unused);
    return pushed.ok() ? absl::OkStatus() : pushed.status();
  }
  if (absl::Status stepped = bank_.Step(frame, point.state); !stepped.ok()) {
    return absl::Status(stepped.code(), absl::StrCat("frame ", k, ": ", stepped.message()));
  }
  return absl::OkStatus();
}

absl::StatusOr<OfflineSmoother> OfflineSmoother::Create(const motion::Recording& recording,
                                                        const Options& options, int block_frames) {
  if (block_frames < 1) {
    return absl::InvalidArgumentError(absl::StrCat("block_frames must be ≥ 1, got ", block_frames));
  }
  Options forward = options;
  forward.method = Method::kDefault;
  forward.lag_ms = 0;
  absl::StatusOr<Refiner> refiner = Refiner::Create(recording.skeleton, forward);
  if (!refiner.ok()) return refiner.status();
  // The bank exactly as the Refiner runs it (filter method and rate resolved).
  absl::StatusOr<filters::FilterBank> bank =
      filters::FilterBank::Create(recording.skeleton.joint_count(), refiner->filter_options());
  if (!bank.ok()) return bank.status();
  OfflineSmoother smoother(refiner->options(), *std::move(bank), block_frames);
  // Without feedback the Refiner's filter state is its bank's alone: stepping
  // the bank is the same pass without the per-frame projection.
  Checkpoint point;
  if (smoother.options_.projection_feedback) {
    point.refiner = *std::move(refiner);
  } else {
    point.state = smoother.bank_.InitialState();
  }
  const size_t K = recording.frames.size();
  smoother.frame_count_ = K;
  smoother.checkpoints_.reserve((K + block_frames - 1) / block_frames);
  for (size_t k = 0; k < K; ++k) {
    if (k % block_frames == 0) smoother.checkpoints_.push_back(point);
    if (absl::Status pushed = smoother.Push(k, recording.frames[k], point); !pushed.ok()) {
      return pushed;
    }
  }
  return smoother;
}

absl::Status OfflineSmoother::Smooth(const motion::Recording& recording,
                                     const std::function<void(const SmoothedBlock&)>& visit) const {
  const size_t K = recording.frames.size();
  if (K != frame_count_) {
    return absl::FailedPreconditionError(absl::StrCat(
        "the recording has ", K, " frames; the forward pass was run over ", frame_count_));
  }
  const int J = bank_.joint_count();
  const int A = 3 * J;
  const filters::FilterBank::Options& filter = bank_.options();
  const size_t B = static_cast<size_t>(block_frames_);
  BlockHistory history;
  history.filtered.resize(B * A);
  history.restart.resize(B * A);
  history.transition.resize(B);
  history.process_noise.resize(B);
  SmoothedBlock block;
  block.joint_count = J;
  // Per axis, of the first frame of the block after the current one: its
  // smoothed state and the step into it.
  std::vector<filters::AxisState> next_smoothed(A);
  std::vector<StepModel> next_step(A);

  for (size_t b = checkpoints_.size(); b-- > 0;) {
    const size_t begin = b * B;
    const size_t end = std::min(K, begin + B);
    const size_t n = end - begin;
    block.begin = begin;
    block.end = end;
    block.positions_m.resize(n * A);
    block.variances_m2.resize(n * A);
    block.initialized.resize(n * J);
    block.observed.resize(n * J);

    // The forward pass of this block again, from its checkpoint.
    Checkpoint point = checkpoints_[b];
    for (size_t k = begin; k < end; ++k) {
      const motion::Frame& frame = recording.frames[k];
      if (absl::Status pushed = Push(k, frame, point); !pushed.ok()) return pushed;
      const filters::BankState& state = StateOf(point);
      const size_t r = k - begin;
      history.transition[r] = state.last_transition;
      history.process_noise[r] = state.last_process_noise;
      for (int j = 0; j < J; ++j) {
        const filters::JointState& joint = state.joints[j];
        block.initialized[r * J + j] = joint.initialized;
        block.observed[r * J + j] = !bank_.IsMissing(frame, j);
        for (int i = 0; i < 3; ++i) {
          history.filtered[r * A + 3 * j + i] = joint.axes[i];
          history.restart[r * A + 3 * j + i] = joint.restarted || !joint.initialized;
        }
      }
    }

    // Backwards through the block, axis by axis (RtsSmoothAxis, rts_smoother.h).
    for (int a = 0; a < A; ++a) {
      const int j = a / 3;
      filters::AxisState smoothed = next_smoothed[a];
      for (size_t k = end; k-- > begin;) {
        const size_t r = k - begin;
        const filters::AxisState& filtered = history.filtered[r * A + a];
        if (k + 1 == K) {
          smoothed = filtered;
        } else {
          const StepModel next =
              k + 1 < end ? ModelOf(filter, history.transition[r + 1], history.process_noise[r + 1],
                                    block.observed[(r + 1) * J + j] != 0,
                                    history.restart[(r + 1) * A + a] != 0)
                          : next_step[a];
          smoothed = next.restart ? filtered
                                  : filters::RtsBackwardStep(filtered, smoothed, next.transition,
                                                             next.process_noise);
        }
        block.positions_m[r * A + a] = block.initialized[r * J + j] ? smoothed.x[0] : kNaN;
        block.variances_m2[r * A + a] = smoothed.P(0, 0);
      }
      next_smoothed[a] = smoothed;
      next_step[a] = ModelOf(filter, history.transition[0], history.process_noise[0],
                             block.observed[j] != 0, history.restart[a] != 0);
    }
    visit(block);
  }
  return absl::OkStatus();
}

}  // namespace mocap::pipeline
