#include "client/cli/refine_quality.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace mocap::cli {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Running mean and variance (Welford) of one bone's length.
struct Spread {
  int64_t count = 0;
  double mean = 0.0;
  double m2 = 0.0;
  void Add(double value) {
    ++count;
    const double delta = value - mean;
    mean += delta / static_cast<double>(count);
    m2 += delta * (value - mean);
  }
  double Sd() const { return count >= 2 ? std::sqrt(m2 / static_cast<double>(count)) : kNaN; }
};

bool Observed(const motion::Frame& frame, int joint) {
  return (frame.confidence.size() == 0 || frame.confidence[joint] > 0) &&
         frame.positions_m.col(joint).allFinite();
}

}  // namespace

double MeanFinite(const std::vector<double>& values) {
  double sum = 0.0;
  int count = 0;
  for (double value : values) {
    if (std::isfinite(value)) {
      sum += value;
      ++count;
    }
  }
  return count > 0 ? sum / count : kNaN;
}

Quality MeasureQuality(const motion::Recording& input,
                       const std::vector<pipeline::RefinedFrame>& refined) {
  const skeleton::Skeleton& skeleton = input.skeleton;
  const int J = skeleton.joint_count();
  const int B = skeleton.bone_count();
  const int K = input.frame_count();
  const int R = static_cast<int>(std::min<size_t>(refined.size(), input.frames.size()));
  Quality q;
  q.frames = K;
  std::vector<Spread> raw_bones(B), refined_bones(B);
  for (int k = 0; k < K; ++k) {
    const motion::Frame& frame = input.frames[k];
    for (int j = 0; j < J; ++j) {
      if (!Observed(frame, j)) ++q.missing_joint_frames;
    }
    for (int m = 0; m < B; ++m) {
      const skeleton::Bone& bone = skeleton.bones()[m];
      if (Observed(frame, bone.parent) && Observed(frame, bone.child)) {
        raw_bones[m].Add(
            (frame.positions_m.col(bone.child) - frame.positions_m.col(bone.parent)).norm());
      }
      if (k < R) {
        const double length =
            (refined[k].positions_m.col(bone.child) - refined[k].positions_m.col(bone.parent))
                .norm();
        if (std::isfinite(length)) refined_bones[m].Add(length);
      }
    }
  }
  for (int m = 0; m < B; ++m) {
    q.raw_bone_sd_m.push_back(raw_bones[m].Sd());
    q.refined_bone_sd_m.push_back(refined_bones[m].Sd());
  }
  double raw_sum = 0.0, refined_sum = 0.0;
  int64_t raw_count = 0, refined_count = 0;
  for (int k = 1; k + 1 < K; ++k) {
    for (int j = 0; j < J; ++j) {
      if (Observed(input.frames[k - 1], j) && Observed(input.frames[k], j) &&
          Observed(input.frames[k + 1], j)) {
        raw_sum += (input.frames[k + 1].positions_m.col(j) -
                    2 * input.frames[k].positions_m.col(j) + input.frames[k - 1].positions_m.col(j))
                       .squaredNorm();
        raw_count += 3;
      }
      if (k + 1 < R) {
        const Eigen::Vector3d d = refined[k + 1].positions_m.col(j) -
                                  2 * refined[k].positions_m.col(j) +
                                  refined[k - 1].positions_m.col(j);
        if (d.allFinite()) {
          refined_sum += d.squaredNorm();
          refined_count += 3;
        }
      }
    }
  }
  q.raw_jitter_m = raw_count > 0 ? std::sqrt(raw_sum / static_cast<double>(raw_count)) : kNaN;
  q.refined_jitter_m =
      refined_count > 0 ? std::sqrt(refined_sum / static_cast<double>(refined_count)) : kNaN;
  // σ of the joints the input observed at least once (a joint the file never
  // has is only ever predicted: its σ grows without bound and says nothing).
  std::vector<bool> ever_observed(J, false);
  for (const motion::Frame& frame : input.frames) {
    for (int j = 0; j < J; ++j) ever_observed[j] = ever_observed[j] || Observed(frame, j);
  }
  double sigma_sum = 0.0;
  int64_t sigma_count = 0;
  for (int k = 0; k < R; ++k) {
    for (Eigen::Index j = 0; j < refined[k].position_sigma_m.size() && j < J; ++j) {
      if (ever_observed[j] && std::isfinite(refined[k].position_sigma_m[j])) {
        sigma_sum += refined[k].position_sigma_m[j];
        ++sigma_count;
      }
    }
  }
  q.mean_position_sigma_m = sigma_count > 0 ? sigma_sum / static_cast<double>(sigma_count) : kNaN;
  return q;
}

}  // namespace mocap::cli
