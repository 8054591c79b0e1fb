// Reference-free quality numbers of a refinement, for a recording without
// truth (what `mocap-refine refine --json` reports per input):
//
//   bone-length SD   per bone, the standard deviation over frames of its
//                    length (a rigid bone keeps its length: smaller is better);
//                    raw counts the frames where both joints were observed
//   jitter           RMS over joints, axes and frames k of the second
//                    difference x[k+1] − 2·x[k] + x[k−1] (metres per frame²);
//                    raw counts the triples where the joint was observed
//   missing joint-frames   (frame, joint) pairs with confidence 0 or a
//                    non-finite position in the input
//   mean position σ  mean of the refined frames' position_sigma_m over the
//                    joints the input observed at least once
//
//   Quality q = MeasureQuality(recording, refined);
//   q.refined_jitter_m < q.raw_jitter_m;   // smoothing lowers the jitter
#ifndef MOCAP_CLIENT_CLI_REFINE_QUALITY_H_
#define MOCAP_CLIENT_CLI_REFINE_QUALITY_H_

#include <cstdint>
#include <vector>

#include "core/motion/motion.h"
#include "core/pipeline/refiner.h"

namespace mocap::cli {

struct Quality {
  int64_t frames = 0;
  int64_t missing_joint_frames = 0;
  std::vector<double> raw_bone_sd_m;      // per skeleton bone; NaN: fewer than 2 frames
  std::vector<double> refined_bone_sd_m;  // per skeleton bone
  double raw_jitter_m = 0.0;
  double refined_jitter_m = 0.0;
  double mean_position_sigma_m = 0.0;  // NaN when no frame has a finite σ
};

// refined holds one frame per input frame (fewer are measured as far as they go).
Quality MeasureQuality(const motion::Recording& input,
                       const std::vector<pipeline::RefinedFrame>& refined);

// The mean of the finite values; NaN when there are none.
double MeanFinite(const std::vector<double>& values);

}  // namespace mocap::cli

#endif  // MOCAP_CLIENT_CLI_REFINE_QUALITY_H_
