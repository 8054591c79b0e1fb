// Fills a RefinedFrame's derived fields (σ, bone lengths, angles, bone error)
// from a refined pose; shared by the streaming Refiner and the batch methods.
#ifndef MOCAP_CORE_PIPELINE_REFINED_FRAME_H_
#define MOCAP_CORE_PIPELINE_REFINED_FRAME_H_

#include <vector>

#include "Eigen/Core"
#include "core/angles/joint_angles.h"
#include "core/pipeline/refiner.h"

namespace mocap::pipeline {

// positions_m 3×J; covariances_m2 one P_j per joint (σ_j = sqrt(trace/3));
// reference_m per bone (NaN = unknown) for report.bone_error_m.
void FillRefinedFrame(const skeleton::Skeleton& skeleton, const angles::JointAngles& angles,
                      const motion::Positions& positions_m,
                      const std::vector<Eigen::Matrix3d>& covariances_m2,
                      const Eigen::VectorXd& reference_m, RefinedFrame& out);

}  // namespace mocap::pipeline

#endif  // MOCAP_CORE_PIPELINE_REFINED_FRAME_H_
