// The evaluation protocol of `mocap-refine eval` and `tune` (design.md
// "Evaluation protocol"): clean recordings are the truth, a noise model makes
// the input, every method refines the input, and the metrics compare.
//
//   absl::StatusOr<std::vector<EvalCase>> cases = PrepareCases(setup);
//   absl::StatusOr<MethodResult> kf = EvaluateMethod(*cases, "kf", params, /*lag_ms=*/0);
//   kf->joint_rmse_m;   // per-coordinate RMSE pooled over every case (paper eq. 29)
#ifndef MOCAP_CLIENT_CLI_EVALUATION_H_
#define MOCAP_CLIENT_CLI_EVALUATION_H_

#include <cstdint>
#include <string>
#include <vector>

#include "Eigen/Core"
#include "absl/status/statusor.h"
#include "client/cli/flags.h"
#include "client/cli/params.h"
#include "core/io/recording_spec.h"
#include "core/metrics/alignment.h"
#include "core/motion/motion.h"
#include "core/noise/noise_model.h"
#include "core/pipeline/refiner.h"

namespace mocap::cli {

struct EvalSetup {
  std::vector<std::string> inputs;  // recording specs
  // Reference recordings of the same motions by another system, paired in
  // order with inputs (empty: the clean inputs are the truth and `noise`
  // makes the methods' input). With truths, the inputs are refined as they
  // are (no noise, no decimation) and compared with the aligned reference.
  std::vector<std::string> truths;
  metrics::AlignmentOptions alignment;
  // The sensor profile the methods start from (sensor_profile.h); empty =
  // each recording's skeleton's own (DefaultSensorFor).
  std::string sensor;
  double rate_hz = 0.0;       // 0: native; else decimate to this rate (integer factor)
  noise::NoiseOptions noise;  // model and its options
  uint64_t seed = 1;          // case i uses seed + i for its noise
  io::LoadOptions load;       // how the recordings are read (--skeleton, --units, ...)
};

// The flags that turn clean recordings into an EvalSetup's inputs: --rate,
// --noise (default `default_noise`), --sigma and --seed (`seed_help`), and
// how recordings are read (AddRecordingFlags: --skeleton, --units,
// --joint_map, --skip_frames, --body_id). --input is each command's own (one
// file for convert, repeatable for eval and tune).
void AddNoiseFlags(FlagSet& flags, const std::string& default_noise, const std::string& seed_help);
// Reads those flags into setup.rate_hz, setup.noise and setup.seed;
// INVALID_ARGUMENT naming the flag or the bad noise option.
absl::Status ReadNoiseFlags(const FlagSet& flags, EvalSetup& setup);

// The flags of a paired evaluation: --truth (repeatable), --align_time,
// --align_space; read into setup.truths and setup.alignment.
void AddTruthFlags(FlagSet& flags);
absl::Status ReadTruthFlags(const FlagSet& flags, EvalSetup& setup);

// One recording: its truth and the input the methods see.
struct EvalCase {
  std::string spec;
  motion::Recording clean;  // the truth at the input's frames (paired: confidence 0 = not compared)
  motion::Recording noisy;  // what the methods refine
  Eigen::VectorXd
      true_bone_lengths_m;          // the clean recording's frame 0 (paired: median, NaN unknown)
  Eigen::MatrixXd true_angles_deg;  // K×A, angles of the clean recording
  // Paired with a reference recording (EvalSetup::truths): its spec and how
  // it was aligned. Only joint-frames present in both count.
  bool paired = false;
  std::string sensor;  // the profile the methods run with
  std::string truth_spec;
  metrics::Alignment alignment;
};

absl::StatusOr<std::vector<EvalCase>> PrepareCases(const EvalSetup& setup);

struct MethodResult {
  std::string method;
  int lag_ms = 0;
  int64_t frames = 0;
  double raw_joint_rmse_m = 0.0;  // of the input, for Δ%
  double raw_bone_rmse_m = 0.0;
  double joint_rmse_m = 0.0;  // per-coordinate RMSE (eq. 29)
  double mpjpe_m = 0.0;
  double bone_rmse_m = 0.0;  // against the true constant lengths
  double bone_sd_m = 0.0;    // mean over bones of each bone's SD over time
  double raw_bone_sd_m = 0.0;
  // The largest change of a bone's median length from the raw input's, %.
  double bone_median_change_max_percent = 0.0;
  std::vector<std::string> bone_names;
  Eigen::VectorXd bone_median_change_percent;  // per bone, the largest over the cases
  // Each joint's (angle's) constant offset from the truth removed: what is
  // left when two systems define joint centres differently.
  double joint_rmse_debiased_m = 0.0;
  double raw_joint_rmse_debiased_m = 0.0;
  Eigen::VectorXd angle_rmse_debiased_deg;    // per angle
  double angle_mean_rmse_debiased_deg = 0.0;  // over the same angles as angle_mean_rmse_deg
  // Mean over hip, knee and elbow flexion of both sides, where present (the
  // angles a Kinect-against-optical comparison reports), as is and debiased.
  double flexion_mean_rmse_deg = 0.0;
  double flexion_mean_rmse_debiased_deg = 0.0;
  double raw_flexion_mean_rmse_deg = 0.0;
  double raw_flexion_mean_rmse_debiased_deg = 0.0;
  std::vector<std::string> angle_names;
  Eigen::VectorXd angle_rmse_deg;    // per angle
  double angle_mean_rmse_deg = 0.0;  // over the six lower-limb angles where present
  double us_per_frame = 0.0;         // wall-clock processing time per frame
};

// Runs one method (a streaming name of pipeline::MethodNames() or a
// whole-recording name: offline, rts, butterworth) over every case with the
// parameters of params and pools the metrics over all frames of all cases.
// first_case, when given, receives the refined frames of cases[0] (for plots).
absl::StatusOr<MethodResult> EvaluateMethod(
    const std::vector<EvalCase>& cases, const std::string& method, const Params& params, int lag_ms,
    std::vector<pipeline::RefinedFrame>* first_case = nullptr);

// Every method name eval accepts.
std::vector<std::string> EvalMethodNames();

}  // namespace mocap::cli

#endif  // MOCAP_CLIENT_CLI_EVALUATION_H_
