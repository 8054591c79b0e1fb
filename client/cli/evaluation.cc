#include "client/cli/evaluation.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "client/cli/recording_flags.h"
#include "core/angles/joint_angles.h"
#include "core/io/recording_spec.h"
#include "core/metrics/angle_errors.h"
#include "core/metrics/bone_length_errors.h"
#include "core/metrics/position_errors.h"
#include "core/pipeline/batch.h"
#include "core/pipeline/sensor_profile.h"

namespace mocap::cli {
namespace {

Eigen::MatrixXd AnglesOf(const motion::Recording& recording, const angles::JointAngles& angles) {
  Eigen::MatrixXd out(recording.frame_count(), angles.angle_count());
  Eigen::VectorXd row(angles.angle_count());
  for (int k = 0; k < recording.frame_count(); ++k) {
    angles.Compute(recording.frames[k].positions_m, row);
    out.row(k) = row.transpose();
  }
  return out;
}

// Sums that pool a metric over cases: Σ value²·weight and Σ weight.
struct Pool {
  double sum = 0.0;
  double weight = 0.0;
  void AddRms(double rms, double w) {
    sum += rms * rms * w;
    weight += w;
  }
  void AddMean(double mean, double w) {
    sum += mean * w;
    weight += w;
  }
  double Rms() const { return weight > 0 ? std::sqrt(sum / weight) : NAN; }
  double Mean() const { return weight > 0 ? sum / weight : NAN; }
};

struct CaseErrors {
  double joint_rmse_m, mpjpe_m, bone_rmse_m, bone_sd_m;
  metrics::AngleErrors angles;
};

absl::StatusOr<CaseErrors> Compare(const EvalCase& c, const motion::Recording& estimate,
                                   const angles::JointAngles& joint_angles) {
  absl::StatusOr<metrics::PositionErrors> positions = metrics::ComparePositions(estimate, c.clean);
  if (!positions.ok()) return positions.status();
  absl::StatusOr<metrics::BoneLengthErrors> bones =
      metrics::CompareBoneLengths(estimate, c.true_bone_lengths_m);
  if (!bones.ok()) return bones.status();
  absl::StatusOr<metrics::AngleErrors> angles =
      metrics::CompareAngles(AnglesOf(estimate, joint_angles), c.true_angles_deg);
  if (!angles.ok()) return angles.status();
  return CaseErrors{positions->per_coordinate_rmse_m, positions->mpjpe_m, bones->rmse_m,
                    bones->mean_sd_m, *std::move(angles)};
}

bool Present(const motion::Frame& frame, int joint) {
  return (frame.confidence.size() == 0 || frame.confidence[joint] > 0) &&
         frame.positions_m.col(joint).allFinite();
}

// The raw input with missing joints holding their last valid value, as a
// station's consumer would see it (NaN before a joint's first valid value
// would make every metric NaN, so those take the first valid value).
motion::Recording HoldMissing(const motion::Recording& noisy) {
  motion::Recording held = noisy;
  const int J = noisy.skeleton.joint_count();
  for (int j = 0; j < J; ++j) {
    int first = -1;
    for (int k = 0; k < noisy.frame_count() && first < 0; ++k) {
      if (Present(noisy.frames[k], j)) first = k;
    }
    if (first < 0) continue;
    Eigen::Vector3d last = noisy.frames[first].positions_m.col(j);
    for (int k = 0; k < noisy.frame_count(); ++k) {
      const motion::Frame& frame = noisy.frames[k];
      if (Present(frame, j)) last = frame.positions_m.col(j);
      held.frames[k].positions_m.col(j) = last;
    }
  }
  return held;
}

// Whether joint j of frame k is compared: the truth has it and, for a
// paired reference, the input measured it too.
bool Compared(const EvalCase& c, int k, int j) {
  return Present(c.clean.frames[k], j) && (!c.paired || Present(c.noisy.frames[k], j));
}

double Median(std::vector<double> values) {
  if (values.empty()) return NAN;
  std::sort(values.begin(), values.end());
  const size_t n = values.size();
  return n % 2 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

// Every metric over the compared joint-frames only: as-is and with each
// joint's (angle's) constant offset removed, and the reference-free bone
// lengths (frames where the input measured both joints).
struct MaskedErrors {
  double joint_rmse_m = NAN, joint_rmse_debiased_m = NAN, mpjpe_m = NAN;
  double bone_sd_m = NAN;
  Eigen::VectorXd bone_median_m;                            // per bone
  Eigen::VectorXd angle_rmse_deg, angle_rmse_debiased_deg;  // per angle
  Eigen::VectorXd angle_counted;                            // frames per angle
  double frames = 0;                                        // frames with a compared joint
};

MaskedErrors CompareMasked(const EvalCase& c, const motion::Recording& estimate,
                           const angles::JointAngles& joint_angles) {
  MaskedErrors e;
  const int K = c.clean.frame_count(), J = c.clean.skeleton.joint_count();
  // Positions.
  std::vector<Eigen::Vector3d> sum_error(J, Eigen::Vector3d::Zero());
  std::vector<int> count(J, 0);
  double squared = 0.0, norm = 0.0;
  int pairs = 0;
  for (int k = 0; k < K; ++k) {
    bool any = false;
    for (int j = 0; j < J; ++j) {
      if (!Compared(c, k, j)) continue;
      const Eigen::Vector3d error =
          estimate.frames[k].positions_m.col(j) - c.clean.frames[k].positions_m.col(j);
      sum_error[j] += error;
      ++count[j];
      squared += error.squaredNorm();
      norm += error.norm();
      ++pairs;
      any = true;
    }
    e.frames += any ? 1 : 0;
  }
  if (pairs > 0) {
    double debiased = 0.0;
    for (int k = 0; k < K; ++k) {
      for (int j = 0; j < J; ++j) {
        if (!Compared(c, k, j)) continue;
        const Eigen::Vector3d error =
            estimate.frames[k].positions_m.col(j) - c.clean.frames[k].positions_m.col(j);
        debiased += (error - sum_error[j] / count[j]).squaredNorm();
      }
    }
    e.joint_rmse_m = std::sqrt(squared / (3.0 * pairs));
    e.joint_rmse_debiased_m = std::sqrt(debiased / (3.0 * pairs));
    e.mpjpe_m = norm / pairs;
  }
  // Angles, each side's joints masked alike.
  const int A = joint_angles.angle_count();
  e.angle_rmse_deg = Eigen::VectorXd::Constant(A, NAN);
  e.angle_rmse_debiased_deg = Eigen::VectorXd::Constant(A, NAN);
  e.angle_counted = Eigen::VectorXd::Zero(A);
  Eigen::VectorXd sum = Eigen::VectorXd::Zero(A), sum_squared = Eigen::VectorXd::Zero(A);
  Eigen::VectorXd truth_deg(A), estimate_deg(A);
  motion::Positions truth_pose, estimate_pose;
  for (int k = 0; k < K; ++k) {
    truth_pose = c.clean.frames[k].positions_m;
    estimate_pose = estimate.frames[k].positions_m;
    for (int j = 0; j < J; ++j) {
      if (Compared(c, k, j)) continue;
      truth_pose.col(j).setConstant(NAN);
      estimate_pose.col(j).setConstant(NAN);
    }
    joint_angles.Compute(truth_pose, truth_deg);
    joint_angles.Compute(estimate_pose, estimate_deg);
    for (int a = 0; a < A; ++a) {
      const double error = estimate_deg[a] - truth_deg[a];
      if (!std::isfinite(error)) continue;
      sum[a] += error;
      sum_squared[a] += error * error;
      e.angle_counted[a] += 1;
    }
  }
  for (int a = 0; a < A; ++a) {
    const double n = e.angle_counted[a];
    if (n == 0) continue;
    e.angle_rmse_deg[a] = std::sqrt(sum_squared[a] / n);
    const double mean = sum[a] / n;
    e.angle_rmse_debiased_deg[a] = std::sqrt(std::max(0.0, sum_squared[a] / n - mean * mean));
  }
  // Bone lengths over the frames where the input measured both joints.
  const skeleton::Skeleton& skeleton = c.noisy.skeleton;
  e.bone_median_m = Eigen::VectorXd::Constant(skeleton.bone_count(), NAN);
  double sd_sum = 0.0;
  int sd_bones = 0;
  std::vector<double> lengths;
  for (int m = 0; m < skeleton.bone_count(); ++m) {
    const skeleton::Bone& bone = skeleton.bones()[m];
    lengths.clear();
    for (int k = 0; k < K; ++k) {
      if (!Present(c.noisy.frames[k], bone.parent) || !Present(c.noisy.frames[k], bone.child)) {
        continue;
      }
      const motion::Positions& p = estimate.frames[k].positions_m;
      lengths.push_back((p.col(bone.child) - p.col(bone.parent)).norm());
    }
    if (lengths.size() < 2) continue;
    double mean = 0.0;
    for (double l : lengths) mean += l;
    mean /= lengths.size();
    double variance = 0.0;
    for (double l : lengths) variance += (l - mean) * (l - mean);
    sd_sum += std::sqrt(variance / lengths.size());
    ++sd_bones;
    e.bone_median_m[m] = Median(lengths);
  }
  if (sd_bones > 0) e.bone_sd_m = sd_sum / sd_bones;
  return e;
}

bool IsFlexion(const std::string& angle) {
  return absl::StrContains(angle, "hip_flexion") || absl::StrContains(angle, "knee_flexion") ||
         absl::StrContains(angle, "elbow_flexion");
}

}  // namespace

std::vector<std::string> EvalMethodNames() {
  std::vector<std::string> names = pipeline::MethodNames();
  for (const char* name : {"offline", "rts", "butterworth"}) names.push_back(name);
  return names;
}

void AddNoiseFlags(FlagSet& flags, const std::string& default_noise, const std::string& seed_help) {
  flags.Add("rate", "HZ", "decimate to this rate, e.g. 120 -> 30 (0: native)", "0");
  flags.Add("noise", "MODEL", "awgn | dmocap | none", default_noise);
  flags.Add("sigma", "M", "AWGN standard deviation per axis, metres", "0.07");
  flags.Add("seed", "N", seed_help, "1");
  AddRecordingFlags(flags);
}

absl::Status ReadNoiseFlags(const FlagSet& flags, EvalSetup& setup) {
  absl::StatusOr<std::optional<double>> rate = flags.GetDouble("rate");
  absl::StatusOr<std::optional<double>> sigma = flags.GetDouble("sigma");
  absl::StatusOr<std::optional<int64_t>> seed = flags.GetInt("seed");
  for (const absl::Status& s : {rate.status(), sigma.status(), seed.status()}) {
    if (!s.ok()) return s;
  }
  absl::StatusOr<noise::NoiseModel> model = noise::ParseNoiseModel(*flags.Get("noise"));
  if (!model.ok()) return model.status();
  setup.rate_hz = rate->value_or(0.0);
  setup.noise.model = *model;
  setup.noise.awgn.sigma_m = sigma->value_or(0.07);
  setup.seed = static_cast<uint64_t>(seed->value_or(1));
  absl::StatusOr<io::LoadOptions> load = ReadRecordingFlags(flags);
  if (!load.ok()) return load.status();
  setup.load = *std::move(load);
  return setup.noise.Validate();
}

void AddTruthFlags(FlagSet& flags) {
  flags.Add("truth", "SPEC",
            "reference recording of the same motion by another system (repeatable, paired in "
            "order with --input); the inputs are then refined as they are and compared with it");
  flags.Add("sensor", "NAME",
            "sensor profile the methods start from: kinect_v2, azure_kinect, orbbec, optical, "
            "awgn (default: with --truth the skeleton's own, awgn for cmu21 and lower6; with a "
            "noise model awgn, the tuned defaults)");
  flags.Add("align_time", "MODE",
            "with --truth: none (frame k = frame k) | timestamps (one clock) | search (input rate "
            "and lag fitted by least squares)",
            "search");
  flags.Add("align_space", "MODE",
            "with --truth: none | rigid (one rotation and translation per recording, fitted on "
            "the raw input, applied to every method alike)",
            "rigid");
}

absl::Status ReadTruthFlags(const FlagSet& flags, EvalSetup& setup) {
  setup.truths = flags.All("truth");
  setup.sensor = flags.Get("sensor").value_or("");
  if (!setup.sensor.empty()) {
    if (absl::Status known = pipeline::FindSensorProfile(setup.sensor).status(); !known.ok()) {
      return known;
    }
  }
  absl::StatusOr<metrics::TimeAlignment> time =
      metrics::ParseTimeAlignment(flags.Get("align_time").value_or("search"));
  if (!time.ok()) return time.status();
  setup.alignment.time = *time;
  const std::string space = flags.Get("align_space").value_or("rigid");
  if (space != "none" && space != "rigid") {
    return absl::InvalidArgumentError(
        absl::StrCat("--align_space must be none or rigid, got '", space, "'"));
  }
  setup.alignment.rigid = space == "rigid";
  if (!setup.truths.empty() && setup.truths.size() != setup.inputs.size()) {
    return absl::InvalidArgumentError(absl::StrCat("--truth is given ", setup.truths.size(),
                                                   " times for ", setup.inputs.size(),
                                                   " --input; they pair in order"));
  }
  return absl::OkStatus();
}

namespace {

// An input with its reference: aligned, the reference resampled at the
// input's frames and masked where either system lacks the joint.
absl::StatusOr<EvalCase> PreparePairedCase(const std::string& input, const std::string& truth,
                                           const metrics::AlignmentOptions& alignment) {
  EvalCase c;
  c.spec = input;
  c.truth_spec = truth;
  c.paired = true;
  absl::StatusOr<motion::Recording> noisy = io::LoadRecording(input);
  if (!noisy.ok()) return noisy.status();
  absl::StatusOr<motion::Recording> reference = io::LoadRecording(truth);
  if (!reference.ok()) return reference.status();
  noisy->source = input;
  reference->source = truth;
  if (noisy->frame_count() < 2) {
    return absl::InvalidArgumentError(absl::StrCat(input, " has fewer than 2 frames"));
  }
  absl::StatusOr<metrics::Alignment> aligned =
      metrics::AlignToReference(*noisy, *reference, alignment);
  if (!aligned.ok()) return aligned.status();
  c.noisy = *std::move(noisy);
  c.alignment = *std::move(aligned);
  c.clean = c.alignment.reference_on_input;
  const int K = c.clean.frame_count(), J = c.clean.skeleton.joint_count();
  for (int k = 0; k < K; ++k) {
    for (int j = 0; j < J; ++j) {
      if (!Present(c.noisy.frames[k], j)) c.clean.frames[k].confidence[j] = 0.0;
    }
  }
  // Reference bone lengths: each bone's median over the frames that have both joints.
  const skeleton::Skeleton& skeleton = c.clean.skeleton;
  c.true_bone_lengths_m = Eigen::VectorXd::Constant(skeleton.bone_count(), NAN);
  std::vector<double> lengths;
  for (int m = 0; m < skeleton.bone_count(); ++m) {
    const skeleton::Bone& bone = skeleton.bones()[m];
    lengths.clear();
    for (const motion::Frame& frame : c.clean.frames) {
      if (Present(frame, bone.parent) && Present(frame, bone.child)) {
        lengths.push_back(
            (frame.positions_m.col(bone.child) - frame.positions_m.col(bone.parent)).norm());
      }
    }
    c.true_bone_lengths_m[m] = Median(lengths);
  }
  absl::StatusOr<angles::JointAngles> joint_angles = angles::JointAngles::Create(skeleton, {});
  if (!joint_angles.ok()) return joint_angles.status();
  c.true_angles_deg = Eigen::MatrixXd::Constant(K, joint_angles->angle_count(), NAN);
  Eigen::VectorXd row(joint_angles->angle_count());
  for (int k = 0; k < K; ++k) {
    motion::Positions pose = c.clean.frames[k].positions_m;
    for (int j = 0; j < J; ++j) {
      if (!Present(c.clean.frames[k], j)) pose.col(j).setConstant(NAN);
    }
    joint_angles->Compute(pose, row);
    c.true_angles_deg.row(k) = row.transpose();
  }
  return c;
}

}  // namespace

absl::StatusOr<std::vector<EvalCase>> PrepareCases(const EvalSetup& setup) {
  std::vector<EvalCase> cases;
  if (!setup.truths.empty()) {
    if (setup.truths.size() != setup.inputs.size()) {
      return absl::InvalidArgumentError("--truth and --input pair in order: give as many of each");
    }
    for (size_t i = 0; i < setup.inputs.size(); ++i) {
      absl::StatusOr<EvalCase> c =
          PreparePairedCase(setup.inputs[i], setup.truths[i], setup.alignment);
      if (!c.ok()) return c.status();
      c->sensor =
          setup.sensor.empty() ? pipeline::DefaultSensorFor(c->noisy.skeleton) : setup.sensor;
      cases.push_back(*std::move(c));
    }
    return cases;
  }
  for (size_t i = 0; i < setup.inputs.size(); ++i) {
    EvalCase c;
    c.spec = setup.inputs[i];
    absl::StatusOr<motion::Recording> clean = io::LoadRecording(c.spec, setup.load);
    if (!clean.ok()) return clean.status();
    c.clean = *std::move(clean);
    PrintWarnings("", c.clean.warnings);
    if (setup.rate_hz > 0.0 && c.clean.nominal_rate_hz > 0.0) {
      const double factor = c.clean.nominal_rate_hz / setup.rate_hz;
      const int whole = static_cast<int>(std::lround(factor));
      if (whole < 1 || std::abs(factor - whole) > 1e-6) {
        return absl::InvalidArgumentError(
            absl::StrCat("--rate ", setup.rate_hz, " does not divide the ", c.clean.nominal_rate_hz,
                         " Hz of ", c.spec, " by a whole number"));
      }
      c.clean = motion::Decimate(c.clean, whole);
    }
    if (c.clean.frame_count() < 2) {
      return absl::InvalidArgumentError(absl::StrCat(c.spec, " has fewer than 2 frames"));
    }
    absl::StatusOr<motion::Recording> noisy = noise::Corrupt(c.clean, setup.noise, setup.seed + i);
    if (!noisy.ok()) return noisy.status();
    c.noisy = *std::move(noisy);
    c.true_bone_lengths_m = motion::BoneLengths(c.clean.skeleton, c.clean.frames[0].positions_m);
    absl::StatusOr<angles::JointAngles> joint_angles =
        angles::JointAngles::Create(c.clean.skeleton, {});
    if (!joint_angles.ok()) return joint_angles.status();
    c.true_angles_deg = AnglesOf(c.clean, *joint_angles);
    // Synthetic noise is the evaluation's own: the tuned defaults unless told.
    c.sensor = setup.sensor.empty() ? "awgn" : setup.sensor;
    cases.push_back(std::move(c));
  }
  if (cases.empty()) return absl::InvalidArgumentError("no --input given");
  return cases;
}

absl::StatusOr<MethodResult> EvaluateMethod(const std::vector<EvalCase>& cases,
                                            const std::string& method, const Params& params,
                                            int lag_ms,
                                            std::vector<pipeline::RefinedFrame>* first_case) {
  MethodResult result;
  result.method = method;
  result.lag_ms = lag_ms;
  const bool offline = pipeline::IsOfflineMethodName(method);
  if (offline && lag_ms > 0) {
    return absl::InvalidArgumentError(
        absl::StrCat(method, " is a whole-recording method; --lag_ms does not apply"));
  }
  Pool joint, mpjpe, bone, bone_sd, raw_joint, raw_bone, raw_bone_sd, joint_debiased,
      raw_joint_debiased;
  std::vector<Pool> angle_pools, angle_debiased_pools, raw_angle_pools, raw_angle_debiased_pools;
  double median_change = 0.0;
  double seconds = 0.0;
  for (const EvalCase& c : cases) {
    absl::StatusOr<angles::JointAngles> joint_angles =
        angles::JointAngles::Create(c.clean.skeleton, {});
    if (!joint_angles.ok()) return joint_angles.status();
    std::vector<pipeline::RefinedFrame> refined;
    const auto start = std::chrono::steady_clock::now();
    if (offline) {
      absl::StatusOr<pipeline::OfflineOptions> options = params.OfflineOptions(method, c.sensor);
      if (!options.ok()) return options.status();
      options->streaming.nominal_rate_hz = c.noisy.nominal_rate_hz;
      options->streaming.reference_bone_lengths_m.assign(
          c.true_bone_lengths_m.data(),
          c.true_bone_lengths_m.data() + c.true_bone_lengths_m.size());
      absl::StatusOr<std::vector<pipeline::RefinedFrame>> out =
          pipeline::RefineOffline(c.noisy, *options);
      if (!out.ok()) return out.status();
      refined = *std::move(out);
    } else {
      absl::StatusOr<pipeline::Options> options = params.StreamingOptions(method, c.sensor);
      if (!options.ok()) return options.status();
      options->nominal_rate_hz = c.noisy.nominal_rate_hz;
      options->lag_ms = lag_ms;
      if (options->bone_lengths == pipeline::BoneLengthSource::kGiven) {
        options->reference_bone_lengths_m.assign(
            c.true_bone_lengths_m.data(),
            c.true_bone_lengths_m.data() + c.true_bone_lengths_m.size());
      }
      absl::StatusOr<std::vector<pipeline::RefinedFrame>> out =
          pipeline::RefineRecording(c.noisy, *options);
      if (!out.ok()) return out.status();
      refined = *std::move(out);
    }
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (refined.size() != c.noisy.frames.size()) {
      return absl::InternalError(absl::StrCat(method, " returned ", refined.size(), " frames for ",
                                              c.noisy.frames.size()));
    }
    const motion::Recording estimate = pipeline::ToRecording(refined, c.clean);
    const motion::Recording held = HoldMissing(c.noisy);
    const MaskedErrors masked = CompareMasked(c, estimate, *joint_angles);
    const MaskedErrors raw_masked = CompareMasked(c, held, *joint_angles);
    absl::StatusOr<CaseErrors> errors = CaseErrors{};
    absl::StatusOr<CaseErrors> raw = CaseErrors{};
    if (c.paired) {
      // Against a reference only the compared joint-frames count.
      for (auto [to, from] : {std::pair{&*errors, &masked}, std::pair{&*raw, &raw_masked}}) {
        to->joint_rmse_m = from->joint_rmse_m;
        to->mpjpe_m = from->mpjpe_m;
        to->bone_sd_m = from->bone_sd_m;
        double squared = 0.0;
        int bones = 0;
        for (int m = 0; m < from->bone_median_m.size(); ++m) {
          const double d = from->bone_median_m[m] - c.true_bone_lengths_m[m];
          if (std::isfinite(d)) {
            squared += d * d;
            ++bones;
          }
        }
        to->bone_rmse_m = bones > 0 ? std::sqrt(squared / bones) : NAN;
        to->angles.angle_count = static_cast<int>(from->angle_rmse_deg.size());
        to->angles.rmse_deg = from->angle_rmse_deg;
        to->angles.counted = from->angle_counted.cast<int>();
      }
    } else {
      errors = Compare(c, estimate, *joint_angles);
      if (!errors.ok()) return errors.status();
      raw = Compare(c, held, *joint_angles);
      if (!raw.ok()) return raw.status();
    }
    const double frames = c.paired ? masked.frames : c.clean.frame_count();
    joint_debiased.AddRms(masked.joint_rmse_debiased_m, frames);
    raw_joint_debiased.AddRms(raw_masked.joint_rmse_debiased_m, frames);
    raw_bone_sd.AddMean(raw->bone_sd_m, frames);
    if (result.bone_names.empty()) {
      for (const skeleton::Bone& b : c.noisy.skeleton.bones()) result.bone_names.push_back(b.name);
      result.bone_median_change_percent = Eigen::VectorXd::Zero(c.noisy.skeleton.bone_count());
    }
    for (int m = 0; m < masked.bone_median_m.size(); ++m) {
      const double change = (masked.bone_median_m[m] / raw_masked.bone_median_m[m] - 1.0) * 100.0;
      if (!std::isfinite(change) || m >= result.bone_median_change_percent.size()) continue;
      median_change = std::max(median_change, std::abs(change));
      if (std::abs(change) > std::abs(result.bone_median_change_percent[m])) {
        result.bone_median_change_percent[m] = change;
      }
    }
    if (angle_debiased_pools.empty()) {
      angle_debiased_pools.resize(masked.angle_rmse_deg.size());
      raw_angle_pools.resize(masked.angle_rmse_deg.size());
      raw_angle_debiased_pools.resize(masked.angle_rmse_deg.size());
    }
    for (int a = 0; a < masked.angle_rmse_deg.size(); ++a) {
      if (std::isfinite(masked.angle_rmse_debiased_deg[a])) {
        angle_debiased_pools[a].AddRms(masked.angle_rmse_debiased_deg[a], masked.angle_counted[a]);
      }
      if (std::isfinite(raw_masked.angle_rmse_deg[a])) {
        raw_angle_pools[a].AddRms(raw_masked.angle_rmse_deg[a], raw_masked.angle_counted[a]);
        raw_angle_debiased_pools[a].AddRms(raw_masked.angle_rmse_debiased_deg[a],
                                           raw_masked.angle_counted[a]);
      }
    }
    joint.AddRms(errors->joint_rmse_m, frames);
    mpjpe.AddMean(errors->mpjpe_m, frames);
    bone.AddRms(errors->bone_rmse_m, frames);
    bone_sd.AddMean(errors->bone_sd_m, frames);
    raw_joint.AddRms(raw->joint_rmse_m, frames);
    raw_bone.AddRms(raw->bone_rmse_m, frames);
    if (angle_pools.empty()) {
      angle_pools.resize(errors->angles.angle_count);
      for (const skeleton::AngleDefinition& d : joint_angles->definitions())
        result.angle_names.push_back(d.name);
    }
    for (int a = 0; a < errors->angles.angle_count && a < static_cast<int>(angle_pools.size());
         ++a) {
      if (std::isfinite(errors->angles.rmse_deg[a]))
        angle_pools[a].AddRms(errors->angles.rmse_deg[a], errors->angles.counted[a]);
    }
    result.frames += c.clean.frame_count();
    if (first_case != nullptr && &c == &cases.front()) *first_case = std::move(refined);
  }
  result.joint_rmse_m = joint.Rms();
  result.mpjpe_m = mpjpe.Mean();
  result.bone_rmse_m = bone.Rms();
  result.bone_sd_m = bone_sd.Mean();
  result.raw_joint_rmse_m = raw_joint.Rms();
  result.raw_bone_rmse_m = raw_bone.Rms();
  result.angle_rmse_deg.resize(angle_pools.size());
  Pool lower_limb;
  for (size_t a = 0; a < angle_pools.size(); ++a) {
    result.angle_rmse_deg[a] = angle_pools[a].Rms();
    if (a < 6 && std::isfinite(result.angle_rmse_deg[a]))
      lower_limb.AddMean(result.angle_rmse_deg[a], 1.0);
  }
  result.angle_mean_rmse_deg = lower_limb.Mean();
  result.raw_bone_sd_m = raw_bone_sd.Mean();
  result.bone_median_change_max_percent = median_change;
  result.joint_rmse_debiased_m = joint_debiased.Rms();
  result.raw_joint_rmse_debiased_m = raw_joint_debiased.Rms();
  result.angle_rmse_debiased_deg.resize(angle_debiased_pools.size());
  Pool lower_limb_debiased, flexion, flexion_debiased, raw_flexion, raw_flexion_debiased;
  for (size_t a = 0; a < angle_debiased_pools.size(); ++a) {
    result.angle_rmse_debiased_deg[a] = angle_debiased_pools[a].Rms();
    if (a < 6 && std::isfinite(result.angle_rmse_debiased_deg[a]))
      lower_limb_debiased.AddMean(result.angle_rmse_debiased_deg[a], 1.0);
    if (a < result.angle_names.size() && IsFlexion(result.angle_names[a]) &&
        std::isfinite(result.angle_rmse_deg[a]) &&
        std::isfinite(result.angle_rmse_debiased_deg[a])) {
      flexion.AddMean(result.angle_rmse_deg[a], 1.0);
      flexion_debiased.AddMean(result.angle_rmse_debiased_deg[a], 1.0);
      raw_flexion.AddMean(raw_angle_pools[a].Rms(), 1.0);
      raw_flexion_debiased.AddMean(raw_angle_debiased_pools[a].Rms(), 1.0);
    }
  }
  result.angle_mean_rmse_debiased_deg = lower_limb_debiased.Mean();
  result.flexion_mean_rmse_deg = flexion.Mean();
  result.flexion_mean_rmse_debiased_deg = flexion_debiased.Mean();
  result.raw_flexion_mean_rmse_deg = raw_flexion.Mean();
  result.raw_flexion_mean_rmse_debiased_deg = raw_flexion_debiased.Mean();
  result.us_per_frame = result.frames > 0 ? seconds * 1e6 / result.frames : 0.0;
  return result;
}

}  // namespace mocap::cli
