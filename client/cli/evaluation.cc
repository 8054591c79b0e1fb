#include "client/cli/evaluation.h"

#include <chrono>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/angles/joint_angles.h"
#include "client/cli/recording_flags.h"
#include "core/io/recording_spec.h"
#include "core/metrics/angle_errors.h"
#include "core/metrics/bone_length_errors.h"
#include "core/metrics/position_errors.h"
#include "core/pipeline/batch.h"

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

absl::StatusOr<std::vector<EvalCase>> PrepareCases(const EvalSetup& setup) {
  std::vector<EvalCase> cases;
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
  Pool joint, mpjpe, bone, bone_sd, raw_joint, raw_bone;
  std::vector<Pool> angle_pools;
  double seconds = 0.0;
  for (const EvalCase& c : cases) {
    absl::StatusOr<angles::JointAngles> joint_angles =
        angles::JointAngles::Create(c.clean.skeleton, {});
    if (!joint_angles.ok()) return joint_angles.status();
    std::vector<pipeline::RefinedFrame> refined;
    const auto start = std::chrono::steady_clock::now();
    if (offline) {
      absl::StatusOr<pipeline::OfflineOptions> options = params.OfflineOptions(method);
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
      absl::StatusOr<pipeline::Options> options = params.StreamingOptions(method);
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
    absl::StatusOr<CaseErrors> errors = Compare(c, estimate, *joint_angles);
    if (!errors.ok()) return errors.status();
    absl::StatusOr<CaseErrors> raw = Compare(c, HoldMissing(c.noisy), *joint_angles);
    if (!raw.ok()) return raw.status();
    const double frames = c.clean.frame_count();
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
  result.us_per_frame = result.frames > 0 ? seconds * 1e6 / result.frames : 0.0;
  return result;
}

}  // namespace mocap::cli
