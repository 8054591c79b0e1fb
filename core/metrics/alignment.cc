#include "core/metrics/alignment.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "Eigen/LU"
#include "Eigen/SVD"
#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace mocap::metrics {
namespace {

bool Usable(const motion::Frame& frame, int joint) {
  return (frame.confidence.size() == 0 || frame.confidence[joint] > 0.0) &&
         frame.positions_m.col(joint).allFinite();
}

// Running sums of point pairs (r reference, x input) from which (K1) and its
// residual follow without keeping the points.
struct PairSums {
  int n = 0;
  Eigen::Vector3d sum_r = Eigen::Vector3d::Zero(), sum_x = Eigen::Vector3d::Zero();
  Eigen::Matrix3d sum_rx = Eigen::Matrix3d::Zero();  // Σ r xᵀ
  double sum_rr = 0.0, sum_xx = 0.0;

  void Add(const Eigen::Vector3d& r, const Eigen::Vector3d& x) {
    ++n;
    sum_r += r;
    sum_x += x;
    sum_rx.noalias() += r * x.transpose();
    sum_rr += r.squaredNorm();
    sum_xx += x.squaredNorm();
  }

  // (K1): R maps r onto x.
  RigidTransform Fit(bool rigid) const {
    RigidTransform transform;
    const Eigen::Vector3d mean_r = sum_r / n, mean_x = sum_x / n;
    if (!rigid) return transform;
    const Eigen::Matrix3d H = sum_rx - n * mean_r * mean_x.transpose();
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
    const Eigen::Matrix3d VUt = svd.matrixV() * svd.matrixU().transpose();
    D(2, 2) = VUt.determinant() < 0 ? -1.0 : 1.0;
    transform.rotation = svd.matrixV() * D * svd.matrixU().transpose();
    transform.translation_m = mean_x - transform.rotation * mean_r;
    return transform;
  }

  // Mean squared distance ‖R r + t − x‖² of the pairs after Fit(rigid).
  double MeanSquaredResidual(bool rigid) const {
    const RigidTransform t = Fit(rigid);
    // Σ‖R r + t − x‖² = Σ‖R r + t‖² − 2 Σ (R r + t)·x + Σ‖x‖²
    const Eigen::Matrix3d& R = t.rotation;
    const double cross = (R * sum_rx).trace() + t.translation_m.dot(sum_x);
    const double moved =
        sum_rr + 2.0 * t.translation_m.dot(R * sum_r) + n * t.translation_m.squaredNorm();
    return std::max(0.0, (moved - 2.0 * cross + sum_xx) / n);
  }
};

// The reference sampled at τ (seconds): per matched pair, the interpolated
// position or nothing.
class ReferenceSampler {
 public:
  explicit ReferenceSampler(const motion::Recording& reference) : reference_(reference) {
    times_s_.reserve(reference.frames.size());
    for (const motion::Frame& frame : reference.frames) times_s_.push_back(frame.capture_time_s());
  }
  double first_s() const { return times_s_.front(); }
  double time_s(int frame) const { return times_s_[frame]; }
  int frame_count() const { return static_cast<int>(times_s_.size()); }

  // false outside the reference's span or where a frame around τ lacks the joint.
  bool Sample(double tau_s, int joint, Eigen::Vector3d& out) const {
    if (!(tau_s >= times_s_.front()) || !(tau_s <= times_s_.back())) return false;
    const auto upper = std::upper_bound(times_s_.begin(), times_s_.end(), tau_s);
    const int b = std::min<int>(static_cast<int>(upper - times_s_.begin()), frame_count() - 1);
    const int a = std::max(0, b - 1);
    const motion::Frame& fa = reference_.frames[a];
    const motion::Frame& fb = reference_.frames[b];
    if (!Usable(fa, joint) || !Usable(fb, joint)) return false;
    const double span = times_s_[b] - times_s_[a];
    const double w = span > 0.0 ? std::clamp((tau_s - times_s_[a]) / span, 0.0, 1.0) : 0.0;
    out = (1.0 - w) * fa.positions_m.col(joint) + w * fb.positions_m.col(joint);
    return true;
  }

 private:
  const motion::Recording& reference_;
  std::vector<double> times_s_;
};

// τ_k of every input frame (NaN: no reference frame for it).
std::vector<double> FrameTimes(const motion::Recording& input, const ReferenceSampler& sampler,
                               TimeAlignment mode, double rate_hz, double lag_s) {
  const int K = input.frame_count();
  std::vector<double> tau(K, std::numeric_limits<double>::quiet_NaN());
  for (int k = 0; k < K; ++k) {
    switch (mode) {
      case TimeAlignment::kNone:
        if (k < sampler.frame_count()) tau[k] = sampler.time_s(k);
        break;
      case TimeAlignment::kTimestamps:
        tau[k] = input.frames[k].capture_time_s();
        break;
      case TimeAlignment::kSearch:
        tau[k] = sampler.first_s() + k / rate_hz + lag_s;
        break;
    }
  }
  return tau;
}

struct Candidate {
  PairSums sums;
  int overlap_frames = 0;
};

Candidate Evaluate(const motion::Recording& input, const ReferenceSampler& sampler,
                   const std::vector<std::pair<int, int>>& joints, const std::vector<double>& tau) {
  Candidate candidate;
  Eigen::Vector3d r;
  for (int k = 0; k < input.frame_count(); ++k) {
    bool any = false;
    for (const auto& [in, ref] : joints) {
      if (!Usable(input.frames[k], in) || !sampler.Sample(tau[k], ref, r)) continue;
      candidate.sums.Add(r, input.frames[k].positions_m.col(in));
      any = true;
    }
    candidate.overlap_frames += any ? 1 : 0;
  }
  return candidate;
}

}  // namespace

absl::StatusOr<RigidTransform> FitRigidTransform(const Eigen::Matrix3Xd& from_m,
                                                 const Eigen::Matrix3Xd& to_m) {
  if (from_m.cols() != to_m.cols() || from_m.cols() < 3) {
    return absl::InvalidArgumentError(absl::StrCat("a rigid fit needs ≥ 3 point pairs; got ",
                                                   from_m.cols(), " and ", to_m.cols()));
  }
  PairSums sums;
  for (Eigen::Index i = 0; i < from_m.cols(); ++i) sums.Add(from_m.col(i), to_m.col(i));
  return sums.Fit(true);
}

absl::StatusOr<TimeAlignment> ParseTimeAlignment(const std::string& name) {
  if (name == "none") return TimeAlignment::kNone;
  if (name == "timestamps") return TimeAlignment::kTimestamps;
  if (name == "search") return TimeAlignment::kSearch;
  return absl::InvalidArgumentError(
      absl::StrCat("unknown time alignment '", name, "'; known: none, timestamps, search"));
}

std::string TimeAlignmentName(TimeAlignment alignment) {
  switch (alignment) {
    case TimeAlignment::kNone:
      return "none";
    case TimeAlignment::kTimestamps:
      return "timestamps";
    case TimeAlignment::kSearch:
      return "search";
  }
  return "unknown";
}

absl::Status AlignmentOptions::Validate() const {
  if (!(min_rate_hz > 0.0) || !(max_rate_hz >= min_rate_hz) || !std::isfinite(max_rate_hz) ||
      !(rate_step_hz > 0.0) || !(max_lag_s >= 0.0) || !std::isfinite(max_lag_s) ||
      !(lag_step_s > 0.0)) {
    return absl::InvalidArgumentError(
        "alignment search needs 0 < min_rate_hz <= max_rate_hz, steps > 0 and max_lag_s >= 0");
  }
  if (!(min_overlap_fraction > 0.0) || !(min_overlap_fraction <= 1.0) || min_overlap_frames < 1) {
    return absl::InvalidArgumentError(
        "alignment needs min_overlap_fraction in (0, 1] and min_overlap_frames >= 1");
  }
  // A grid of more than a million candidates is a typo, not a search.
  if ((max_rate_hz - min_rate_hz) / rate_step_hz * (2.0 * max_lag_s / lag_step_s) > 1e6) {
    return absl::InvalidArgumentError("alignment search grid has more than 10^6 candidates");
  }
  return absl::OkStatus();
}

absl::StatusOr<Alignment> AlignToReference(const motion::Recording& input,
                                           const motion::Recording& reference,
                                           const AlignmentOptions& options) {
  if (absl::Status valid = options.Validate(); !valid.ok()) return valid;
  const std::string names = absl::StrCat(input.source, " and ", reference.source);
  if (input.frames.empty() || reference.frames.empty()) {
    return absl::InvalidArgumentError(absl::StrCat(names, ": a recording has no frames"));
  }
  Alignment alignment;
  for (int j = 0; j < input.skeleton.joint_count(); ++j) {
    const int r = reference.skeleton.FindJoint(input.skeleton.joint_names()[j]);
    if (r >= 0) alignment.joints.emplace_back(j, r);
  }
  if (alignment.joints.empty()) {
    return absl::InvalidArgumentError(absl::StrCat(names, " have no joint name in common (",
                                                   input.skeleton.name(), " and ",
                                                   reference.skeleton.name(), ")"));
  }
  const ReferenceSampler sampler(reference);
  const int K = input.frame_count();
  const int needed = std::max(options.min_overlap_frames,
                              static_cast<int>(std::ceil(options.min_overlap_fraction * K)));

  alignment.rate_hz = input.nominal_rate_hz;
  std::vector<double> tau;
  if (options.time == TimeAlignment::kSearch) {
    double best = std::numeric_limits<double>::infinity();
    auto search = [&](double rate_lo, double rate_hi, double rate_step, double lag_lo,
                      double lag_hi, double lag_step) {
      const int rates = static_cast<int>(std::floor((rate_hi - rate_lo) / rate_step + 1e-9)) + 1;
      const int lags = static_cast<int>(std::floor((lag_hi - lag_lo) / lag_step + 1e-9)) + 1;
      for (int i = 0; i < rates; ++i) {
        const double rate = rate_lo + i * rate_step;
        if (rate < options.min_rate_hz - 1e-9 || rate > options.max_rate_hz + 1e-9) continue;
        for (int l = 0; l < lags; ++l) {
          const double lag = lag_lo + l * lag_step;
          if (std::abs(lag) > options.max_lag_s + 1e-9) continue;
          const Candidate c =
              Evaluate(input, sampler, alignment.joints,
                       FrameTimes(input, sampler, TimeAlignment::kSearch, rate, lag));
          if (c.overlap_frames < needed || c.sums.n < 3) continue;
          const double residual = c.sums.MeanSquaredResidual(options.rigid);
          if (residual < best) {
            best = residual;
            alignment.rate_hz = rate;
            alignment.lag_s = lag;
          }
        }
      }
    };
    search(options.min_rate_hz, options.max_rate_hz, options.rate_step_hz, -options.max_lag_s,
           options.max_lag_s, options.lag_step_s);
    if (!std::isfinite(best)) {
      return absl::InvalidArgumentError(
          absl::StrCat(names, " do not overlap in time: no rate in [", options.min_rate_hz, ", ",
                       options.max_rate_hz, "] Hz and lag within ±", options.max_lag_s, " s pairs ",
                       needed, " input frames with the reference"));
    }
    const double rate0 = alignment.rate_hz, lag0 = alignment.lag_s;
    search(rate0 - options.rate_step_hz, rate0 + options.rate_step_hz, options.rate_step_hz / 5,
           lag0 - options.lag_step_s, lag0 + options.lag_step_s, options.lag_step_s / 5);
  }
  tau = FrameTimes(input, sampler, options.time, alignment.rate_hz, alignment.lag_s);
  const Candidate chosen = Evaluate(input, sampler, alignment.joints, tau);
  if (chosen.overlap_frames == 0 || chosen.sums.n < 3) {
    return absl::InvalidArgumentError(
        absl::StrCat(names, " do not overlap in time (time alignment ",
                     TimeAlignmentName(options.time), "): no frame has a joint both define"));
  }
  alignment.overlap_frames = chosen.overlap_frames;
  alignment.reference_to_input = chosen.sums.Fit(options.rigid);

  motion::Recording& out = alignment.reference_on_input;
  out.skeleton = input.skeleton;
  out.nominal_rate_hz = input.nominal_rate_hz;
  out.source = reference.source;
  out.frames.resize(K);
  double squared = 0.0, distance = 0.0;
  int pairs = 0;
  Eigen::Vector3d r;
  for (int k = 0; k < K; ++k) {
    motion::Frame& frame = out.frames[k];
    frame.capture_time_us = input.frames[k].capture_time_us;
    frame.positions_m = input.frames[k].positions_m;
    frame.confidence = Eigen::VectorXd::Zero(input.skeleton.joint_count());
    for (const auto& [in, ref] : alignment.joints) {
      if (!sampler.Sample(tau[k], ref, r)) continue;
      frame.positions_m.col(in) = alignment.reference_to_input.Apply(r);
      frame.confidence[in] = 1.0;
      if (Usable(input.frames[k], in)) {
        const double d = (frame.positions_m.col(in) - input.frames[k].positions_m.col(in)).norm();
        squared += d * d;
        distance += d;
        ++pairs;
      }
    }
  }
  alignment.residual_m = std::sqrt(squared / pairs);
  alignment.mean_distance_m = distance / pairs;
  return alignment;
}

}  // namespace mocap::metrics
