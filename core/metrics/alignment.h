// Alignment of a recording with a reference recording of the same motion
// captured by another system (a Kinect against an optical tracker): the two
// share no clock and no axes, and define their joints by name.
//
// Time. Input frame k is placed at τ_k on the reference's clock:
//
//   kNone        τ_k = t_ref(k)                 frame k pairs with reference frame k
//   kTimestamps  τ_k = t_in(k)                  both clocks are the same clock
//   kSearch      τ_k = t_ref(0) + k / f + λ     f (Hz) and λ (s) fitted
//
// and the reference is interpolated linearly at τ_k (a joint counts there only
// when both reference frames around τ_k have it). kSearch fits (f, λ) by
// least squares: the mean squared distance between input and reference joints
// after the best rigid transform (below) of each candidate, over a grid of f
// in [min_rate_hz, max_rate_hz] and λ in [−max_lag_s, max_lag_s], refined on
// a grid 5× finer around the best; a candidate needs an overlap of at least
// min_overlap_fraction of the input frames (and min_overlap_frames). The
// irregular-rate Kinect recordings of UI-PRMD need this: their files carry
// only a nominal k/30 s.
//
// Space. One rigid transform (Kabsch, rotation and translation, no scale)
//
//   (K1) (R, t) = argmin Σ_i ‖R r_i + t − x_i‖²,  H = Σ (r_i − r̄)(x_i − x̄)ᵀ = U S Vᵀ,
//        R = V diag(1, 1, det(V Uᵀ)) Uᵀ,  t = x̄ − R r̄
//
// maps the reference onto the raw input over every overlapping joint-frame;
// the same transform then serves every method's output (Kabsch 1976,
// "A solution for the best rotation to relate two sets of vectors").
//
//   absl::StatusOr<Alignment> a = AlignToReference(kinect, vicon, {});
//   motion::Recording truth = a->reference_on_input;   // frames of kinect, confidence = usable
#ifndef MOCAP_CORE_METRICS_ALIGNMENT_H_
#define MOCAP_CORE_METRICS_ALIGNMENT_H_

#include <string>
#include <utility>
#include <vector>

#include "Eigen/Core"
#include "absl/status/statusor.h"
#include "core/motion/motion.h"

namespace mocap::metrics {

struct RigidTransform {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d Apply(const Eigen::Vector3d& point_m) const {
    return rotation * point_m + translation_m;
  }
};

// (K1) over point pairs (columns), from → to. INVALID_ARGUMENT for fewer than
// 3 pairs or different counts.
absl::StatusOr<RigidTransform> FitRigidTransform(const Eigen::Matrix3Xd& from_m,
                                                 const Eigen::Matrix3Xd& to_m);

enum class TimeAlignment { kNone, kTimestamps, kSearch };
// "none", "timestamps", "search"; INVALID_ARGUMENT naming them otherwise.
absl::StatusOr<TimeAlignment> ParseTimeAlignment(const std::string& name);
std::string TimeAlignmentName(TimeAlignment alignment);

struct AlignmentOptions {
  TimeAlignment time = TimeAlignment::kSearch;
  bool rigid = true;  // fit (K1); false: the reference's axes are the input's
  double min_rate_hz = 15.0;
  double max_rate_hz = 31.0;
  double rate_step_hz = 0.25;  // coarse grid; the fine grid is 5× finer
  double max_lag_s = 2.0;
  double lag_step_s = 0.02;
  double min_overlap_fraction = 0.5;  // of the input frames, in (0, 1]
  int min_overlap_frames = 10;

  absl::Status Validate() const;
};

struct Alignment {
  // Joint pairs matched by name: (input joint, reference joint).
  std::vector<std::pair<int, int>> joints;
  double rate_hz = 0.0;     // kSearch: f; else the input's nominal rate
  double lag_s = 0.0;       // kSearch: λ; else 0
  double residual_m = 0.0;  // RMS distance input ↔ transformed reference over the overlap
  double mean_distance_m = 0.0;
  int overlap_frames = 0;  // input frames with at least one usable reference joint
  RigidTransform reference_to_input;
  // The reference at the input's frames, in the input's skeleton and axes:
  // confidence 1 where the reference has the joint at τ_k, 0 elsewhere (and
  // for input joints the reference does not have).
  motion::Recording reference_on_input;
};

// INVALID_ARGUMENT naming both sources when they have no joint in common or
// no overlap in time after alignment, or on bad options.
absl::StatusOr<Alignment> AlignToReference(const motion::Recording& input,
                                           const motion::Recording& reference,
                                           const AlignmentOptions& options);

}  // namespace mocap::metrics

#endif  // MOCAP_CORE_METRICS_ALIGNMENT_H_
