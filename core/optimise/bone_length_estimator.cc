#include "core/optimise/bone_length_estimator.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_replace.h"

namespace mocap::optimise {
namespace {

// (E1) Median of values[0..n), reordering them.
double MedianInPlace(double* values, int n) {
  double* middle = values + n / 2;
  std::nth_element(values, middle, values + n);
  if (n % 2 == 1) return *middle;
  // Even n: the lower middle is the largest of the half before it.
  const double lower = *std::max_element(values, middle);
  return 0.5 * (lower + *middle);
}

// (E4) The mean share r_m of each cmu21 bone in the summed bone length, from
// the true lengths of the tuning subjects 02 (02_02), 07 (07_01) and 16
// (16_24) of ../shared/data/cmu/asfamc: each subject's lengths divided by
// their sum, the three averaged, left and right averaged. Never the evaluated
// clips' own proportions (docs/methods.md, "Tuning").
struct BoneRatio {
  const char* bone;
  double ratio;
};
constexpr BoneRatio kCmuTuningRatios[] = {
    {"Hips-LeftUpLeg", 0.03533},
    {"LeftUpLeg-LeftLeg", 0.10105},
    {"LeftLeg-LeftFoot", 0.10355},
    {"LeftFoot-LeftToeBase", 0.03053},
    {"Hips-RightUpLeg", 0.03533},
    {"RightUpLeg-RightLeg", 0.10105},
    {"RightLeg-RightFoot", 0.10355},
    {"RightFoot-RightToeBase", 0.03053},
    {"Hips-Spine", 0.02997},
    {"Spine-Spine1", 0.02985},
    {"Spine1-Neck1", 0.02180},
    {"Neck1-Head", 0.02210},
    {"Spine1-LeftArm", 0.04840},
    {"LeftArm-LeftForeArm", 0.07104},
    {"LeftForeArm-LeftHand", 0.04874},
    {"LeftHand-LeftHandIndex1", 0.00951},
    {"Spine1-RightArm", 0.04840},
    {"RightArm-RightForeArm", 0.07104},
    {"RightForeArm-RightHand", 0.04874},
    {"RightHand-RightHandIndex1", 0.00951},
};

// The sensor skeletons' bones as fractions of stature H, from the segment
// lengths of Winter, "Biomechanics and Motor Control of Human Movement"
// (4th ed., 2009), Fig. 4.1: joint heights hip 0.530 H, knee 0.285 H, ankle
// 0.039 H, shoulder 0.818 H, elbow 0.630 H, wrist 0.485 H, chin 0.870 H, eye
// 0.936 H; shoulder width 0.259 H, hip width 0.191 H, hand 0.108 H, foot
// 0.152 H. Mapped to the SDK joints (the SDKs publish no definitions): the
// spine's mid joint halfway between hip and shoulder height, the neck at the
// chin and the head at the eyes; hip joint centres half the hip width apart;
// the hand joint 40 % and the thumb 45 % of the hand's length from the wrist;
// the foot joint 55 % of the foot's length from the ankle. Only the shares
// matter (E4a fits the scale), so the table is normalised per skeleton.
constexpr BoneRatio kWinterStatureRatios[] = {
    // kinect_v2
    {"SpineBase-SpineMid", 0.144},
    {"SpineMid-SpineShoulder", 0.144},
    {"SpineShoulder-Neck", 0.052},
    {"Neck-Head", 0.066},
    {"SpineShoulder-ShoulderLeft", 0.1295},
    {"ShoulderLeft-ElbowLeft", 0.188},
    {"ElbowLeft-WristLeft", 0.145},
    {"WristLeft-HandLeft", 0.043},
    {"HandLeft-HandTipLeft", 0.065},
    {"WristLeft-ThumbLeft", 0.049},
    {"SpineBase-HipLeft", 0.048},
    {"HipLeft-KneeLeft", 0.245},
    {"KneeLeft-AnkleLeft", 0.246},
    {"AnkleLeft-FootLeft", 0.084},
    {"SpineShoulder-ShoulderRight", 0.1295},
    {"ShoulderRight-ElbowRight", 0.188},
    {"ElbowRight-WristRight", 0.145},
    {"WristRight-HandRight", 0.043},
    {"HandRight-HandTipRight", 0.065},
    {"WristRight-ThumbRight", 0.049},
    {"SpineBase-HipRight", 0.048},
    {"HipRight-KneeRight", 0.245},
    {"KneeRight-AnkleRight", 0.246},
    {"AnkleRight-FootRight", 0.084},
    // azure_kinect: the same segments, its spine in three parts and the
    // clavicles from the chest to the shoulder (half the shoulder width).
    {"PELVIS-SPINE_NAVEL", 0.096},
    {"SPINE_NAVEL-SPINE_CHEST", 0.096},
    {"SPINE_CHEST-NECK", 0.148},
    {"NECK-HEAD", 0.066},
    {"HEAD-NOSE", 0.050},
    {"HEAD-EYE_LEFT", 0.045},
    {"HEAD-EAR_LEFT", 0.045},
    {"HEAD-EYE_RIGHT", 0.045},
    {"HEAD-EAR_RIGHT", 0.045},
    {"SPINE_CHEST-CLAVICLE_LEFT", 0.030},
    {"CLAVICLE_LEFT-SHOULDER_LEFT", 0.1},
    {"SHOULDER_LEFT-ELBOW_LEFT", 0.188},
    {"ELBOW_LEFT-WRIST_LEFT", 0.145},
    {"WRIST_LEFT-HAND_LEFT", 0.043},
    {"HAND_LEFT-HANDTIP_LEFT", 0.065},
    {"WRIST_LEFT-THUMB_LEFT", 0.049},
    {"PELVIS-HIP_LEFT", 0.048},
    {"HIP_LEFT-KNEE_LEFT", 0.245},
    {"KNEE_LEFT-ANKLE_LEFT", 0.246},
    {"ANKLE_LEFT-FOOT_LEFT", 0.084},
    {"SPINE_CHEST-CLAVICLE_RIGHT", 0.030},
    {"CLAVICLE_RIGHT-SHOULDER_RIGHT", 0.1},
    {"SHOULDER_RIGHT-ELBOW_RIGHT", 0.188},
    {"ELBOW_RIGHT-WRIST_RIGHT", 0.145},
    {"WRIST_RIGHT-HAND_RIGHT", 0.043},
    {"HAND_RIGHT-HANDTIP_RIGHT", 0.065},
    {"WRIST_RIGHT-THUMB_RIGHT", 0.049},
    {"PELVIS-HIP_RIGHT", 0.048},
    {"HIP_RIGHT-KNEE_RIGHT", 0.245},
    {"KNEE_RIGHT-ANKLE_RIGHT", 0.246},
    {"ANKLE_RIGHT-FOOT_RIGHT", 0.084},
    // lower6: the hip joint centres' distance, thighs, shanks.
    {"LeftHip-RightHip", 0.096},
    {"LeftHip-LeftKnee", 0.245},
    {"LeftKnee-LeftAnkle", 0.246},
    {"RightHip-RightKnee", 0.245},
    {"RightKnee-RightAnkle", 0.246},
};

// The entries of `table` for the skeleton's bones, normalised to shares of
// their sum when asked; empty when the table knows none.
template <size_t N>
std::vector<double> RatiosFrom(const skeleton::Skeleton& skeleton, const BoneRatio (&table)[N],
                               bool normalise) {
  std::vector<double> ratios(skeleton.bone_count(), std::numeric_limits<double>::quiet_NaN());
  double sum = 0.0;
  for (int m = 0; m < skeleton.bone_count(); ++m) {
    for (const BoneRatio& entry : table) {
      if (skeleton.bones()[m].name == entry.bone) {
        ratios[m] = entry.ratio;
        sum += entry.ratio;
      }
    }
  }
  if (sum == 0.0) return {};
  if (normalise) {
    for (double& ratio : ratios) ratio /= sum;
  }
  return ratios;
}

}  // namespace

std::vector<double> BoneLengthEstimator::BuiltInBoneRatios(const skeleton::Skeleton& skeleton) {
  // The measured CMU proportions where they apply (cmu21), else Winter's.
  // (The CMU table holds shares already.)
  std::vector<double> ratios = RatiosFrom(skeleton, kCmuTuningRatios, /*normalise=*/false);
  if (ratios.empty()) ratios = RatiosFrom(skeleton, kWinterStatureRatios, /*normalise=*/true);
  return ratios;
}

absl::Status BoneLengthEstimator::Options::Validate() const {
  if (window_frames < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("window_frames must be >= 1, got ", window_frames));
  }
  if (!(window_s >= 0.0 && std::isfinite(window_s))) {
    return absl::InvalidArgumentError(
        absl::StrCat("window_s must be finite and >= 0, got ", window_s));
  }
  if (!(gate_m > 0.0 && std::isfinite(gate_m))) {
    return absl::InvalidArgumentError(absl::StrCat("gate_m must be finite and > 0, got ", gate_m));
  }
  if (!(tracking_step_m > 0.0 && std::isfinite(tracking_step_m))) {
    return absl::InvalidArgumentError(
        absl::StrCat("tracking_step_m must be finite and > 0, got ", tracking_step_m));
  }
  if (!(prior_weight >= 0.0 && std::isfinite(prior_weight))) {
    return absl::InvalidArgumentError(
        absl::StrCat("prior_weight must be finite and >= 0, got ", prior_weight));
  }
  if (!(symmetry_weight >= 0.0 && std::isfinite(symmetry_weight))) {
    return absl::InvalidArgumentError(
        absl::StrCat("symmetry_weight must be finite and >= 0, got ", symmetry_weight));
  }
  if (!(range_guard_floor >= 0.0 && range_guard_floor < 1.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("range_guard_floor must be in [0, 1), got ", range_guard_floor));
  }
  if (!(prior_sample_sigma_m > 0.0 && std::isfinite(prior_sample_sigma_m))) {
    return absl::InvalidArgumentError(
        absl::StrCat("prior_sample_sigma_m must be finite and > 0, got ", prior_sample_sigma_m));
  }
  return absl::OkStatus();
}

absl::StatusOr<BoneLengthEstimator> BoneLengthEstimator::Create(const skeleton::Skeleton& skeleton,
                                                                const Options& options,
                                                                double rate_hz) {
  if (absl::Status status = options.Validate(); !status.ok()) return status;
  int window = options.window_frames;
  if (options.window_s > 0.0) {
    if (!(rate_hz > 0.0 && std::isfinite(rate_hz))) {
      return absl::InvalidArgumentError(
          absl::StrCat("window_s needs a rate_hz > 0, got ", rate_hz));
    }
    const double frames = std::ceil(options.window_s * rate_hz - 1e-9);  // 1 s · 30 Hz = 30
    if (frames > 1e6) {
      return absl::InvalidArgumentError(
          absl::StrCat("window of ", options.window_s, " s at ", rate_hz, " Hz is too long"));
    }
    window = std::max(1, static_cast<int>(frames));
  }
  return BoneLengthEstimator(skeleton, options, window);
}

BoneLengthEstimator::BoneLengthEstimator(const skeleton::Skeleton& skeleton, const Options& options,
                                         int window)
    : options_(options),
      joint_count_(skeleton.joint_count()),
      window_m_(Eigen::MatrixXd::Zero(window, skeleton.bone_count())),
      count_(skeleton.bone_count(), 0),
      lengths_m_(Eigen::VectorXd::Constant(skeleton.bone_count(),
                                           std::numeric_limits<double>::quiet_NaN())),
      sum_squared_m2_(Eigen::VectorXd::Zero(skeleton.bone_count())),
      sum_count_(skeleton.bone_count(), 0),
      raw_moments_(Eigen::MatrixXd::Zero(3, skeleton.bone_count())),
      guard_scratch_(Eigen::VectorXd::Zero(skeleton.bone_count())),
      scratch_(Eigen::VectorXd::Zero(window)),
      present_(skeleton.joint_count(), 0),
      ratio_(Eigen::VectorXd::Constant(skeleton.bone_count(),
                                       std::numeric_limits<double>::quiet_NaN())),
      twin_(skeleton.bone_count(), -1) {
  for (const skeleton::Bone& bone : skeleton.bones()) {
    parent_.push_back(bone.parent);
    child_.push_back(bone.child);
  }
  bool has_ratio = false, has_twin = false;
  if (options.prior_weight > 0.0) {
    const std::vector<double> ratios = BuiltInBoneRatios(skeleton);
    for (size_t m = 0; m < ratios.size(); ++m) ratio_[m] = ratios[m];
    has_ratio = !ratios.empty();
  }
  if (options.symmetry_weight > 0.0) {
    for (int m = 0; m < skeleton.bone_count(); ++m) {
      const std::string& name = skeleton.bones()[m].name;
      if (name.find("Left") == std::string::npos && name.find("Right") == std::string::npos) {
        continue;
      }
      const std::string twin = absl::StrReplaceAll(name, {{"Left", "Right"}, {"Right", "Left"}});
      for (int other = 0; other < skeleton.bone_count(); ++other) {
        if (other != m && skeleton.bones()[other].name == twin) {
          twin_[m] = other;
          has_twin = true;
        }
      }
    }
  }
  uses_prior_ = has_ratio || has_twin;
}

double BoneLengthEstimator::PriorSamples(double prior_m2, double weight) const {
  if (!(prior_m2 > 0.0) || weight <= 0.0) return 0.0;
  const double v = 2.0 * options_.prior_sample_sigma_m * options_.prior_sample_sigma_m;
  const double relative = v / prior_m2;
  return weight * (relative + 1.5 * relative * relative);  // ν of (E4)
}

void BoneLengthEstimator::AddPriorBone(int bone, double squared_m2) {
  if (count_[bone] >= window_frames() && std::isfinite(lengths_m_[bone]) &&
      std::abs(std::sqrt(std::max(squared_m2, 0.0)) - lengths_m_[bone]) > options_.gate_m) {
    return;  // (E3) gate
  }
  sum_squared_m2_[bone] += squared_m2;
  ++sum_count_[bone];
  if (count_[bone] < window_frames() && ++count_[bone] == window_frames()) ++calibrated_bones_;
}

void BoneLengthEstimator::UpdatePrior() {
  const int bones = bone_count();
  // (E4a) one scale from every bone with a ratio and samples.
  double numerator = 0.0, denominator = 0.0;
  for (int m = 0; m < bones; ++m) {
    if (!std::isfinite(ratio_[m]) || sum_count_[m] == 0) continue;
    numerator += sum_squared_m2_[m];
    denominator += static_cast<double>(sum_count_[m]) * ratio_[m] * ratio_[m];
  }
  const double scale_m2 = denominator > 0.0 ? std::max(numerator / denominator, 0.0) : 0.0;
  const double weight = options_.prior_weight;
  for (int m = 0; m < bones; ++m) {
    const double n = static_cast<double>(sum_count_[m]);
    // (E4b) Π_m and its weight ν_m (0 without a ratio or a scale).
    const double prior_m2 = std::isfinite(ratio_[m]) ? scale_m2 * ratio_[m] * ratio_[m] : 0.0;
    const double nu = PriorSamples(prior_m2, weight);
    const int twin = twin_[m];
    double estimate_m2 = std::numeric_limits<double>::quiet_NaN();
    if (twin < 0) {
      if (n + nu > 0.0) estimate_m2 = (sum_squared_m2_[m] + nu * prior_m2) / (n + nu);  // (E4c)
    } else {
      // (E4d) the pair mean μ from the pair's prior and both bones' data.
      const double twin_n = static_cast<double>(sum_count_[twin]);
      const double twin_prior_m2 =
          std::isfinite(ratio_[twin]) ? scale_m2 * ratio_[twin] * ratio_[twin] : 0.0;
      const double pair_prior_m2 = 0.5 * (prior_m2 + twin_prior_m2);
      const double pair_nu = 0.5 * (nu + PriorSamples(twin_prior_m2, weight));
      // Without a prior, ν'_m is judged at the pair's pooled mean square.
      const double pooled_m2 =
          n + twin_n > 0.0 ? (sum_squared_m2_[m] + sum_squared_m2_[twin]) / (n + twin_n) : 0.0;
      const double sym =
          PriorSamples(pair_prior_m2 > 0.0 ? pair_prior_m2 : pooled_m2, options_.symmetry_weight);
      double mu_numerator = pair_nu * pair_prior_m2, mu_denominator = pair_nu;
      for (int b : {m, twin}) {
        const double nb = static_cast<double>(sum_count_[b]);
        if (nb == 0.0) continue;
        const double w = nb * sym / (nb + sym);
        mu_numerator += w * sum_squared_m2_[b] / nb;
        mu_denominator += w;
      }
      if (mu_denominator > 0.0) {
        const double mu_m2 = mu_numerator / mu_denominator;
        estimate_m2 = (sum_squared_m2_[m] + sym * mu_m2) / (n + sym);  // (E4e)
      } else if (n > 0.0) {
        estimate_m2 = sum_squared_m2_[m] / n;
      }
    }
    lengths_m_[m] = std::isfinite(estimate_m2) ? std::sqrt(std::max(estimate_m2, 0.0))
                                               : std::numeric_limits<double>::quiet_NaN();
  }
}

void BoneLengthEstimator::Reset() {
  std::fill(count_.begin(), count_.end(), 0);
  sum_squared_m2_.setZero();
  std::fill(sum_count_.begin(), sum_count_.end(), 0);
  lengths_m_.setConstant(std::numeric_limits<double>::quiet_NaN());
  raw_moments_.setZero();
  calibrated_bones_ = 0;
}

double BoneLengthEstimator::BoneNoise(int bone) const {
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  const double n = raw_moments_(2, bone);
  if (n < window_frames() || n < 2) return kNaN;
  const double mean = raw_moments_(0, bone) / n;
  const double variance = std::max(0.0, raw_moments_(1, bone) / n - mean * mean);
  const double discriminant = 16.0 * mean * mean - 24.0 * variance;
  return discriminant > 0.0 ? (4.0 * mean - std::sqrt(discriminant)) / 12.0 : mean / 3.0;  // (E5)
}

double BoneLengthEstimator::PooledNoise() const {
  int n = 0;
  for (int m = 0; m < bone_count(); ++m) {
    const double v = BoneNoise(m);
    if (std::isfinite(v)) guard_scratch_[n++] = v;
  }
  if (n == 0) return std::numeric_limits<double>::quiet_NaN();
  return MedianInPlace(guard_scratch_.data(), n);
}

std::pair<double, double> BoneLengthEstimator::SupportedRange(int bone) const {
  return SupportedRange(bone, PooledNoise());
}

std::pair<double, double> BoneLengthEstimator::SupportedRange(int bone, double pooled_v) const {
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  const double n = raw_moments_(2, bone);
  if (n < window_frames() || n < 2 || !std::isfinite(pooled_v)) return {kNaN, kNaN};
  const double mean = raw_moments_(0, bone) / n;
  const double variance = std::max(0.0, raw_moments_(1, bone) / n - mean * mean);
  const double floor = options_.range_guard_floor * options_.range_guard_floor * mean;
  // The mean's own sampling error, 2 SD, widens the range while samples are few.
  const double sampling = 2.0 * std::sqrt(variance / n);
  const double spread = std::max(3.0 * kGuardNoiseMargin * pooled_v, std::sqrt(variance));
  const double lower_m2 = std::max(mean - spread - sampling, floor);  // (E6)
  const double upper_m2 = mean + 2.0 * std::sqrt(variance) + sampling;
  return {std::sqrt(std::max(lower_m2, 0.0)), std::sqrt(std::max(upper_m2, 0.0))};
}

void BoneLengthEstimator::Guard() {
  if (!options_.range_guard) return;
  const double pooled_v = PooledNoise();
  if (!std::isfinite(pooled_v)) return;
  for (int m = 0; m < bone_count(); ++m) {
    if (!std::isfinite(lengths_m_[m])) continue;
    const auto [lower, upper] = SupportedRange(m, pooled_v);
    if (std::isfinite(lower)) lengths_m_[m] = std::clamp(lengths_m_[m], lower, upper);
  }
}

BoneLengthEstimator::State BoneLengthEstimator::ExportState() const {
  return State{window_m_, count_, lengths_m_, sum_squared_m2_, sum_count_, raw_moments_};
}

absl::Status BoneLengthEstimator::ImportState(const State& state) {
  const int bones = bone_count();
  const int window = window_frames();
  if (state.window_m.rows() != window || state.window_m.cols() != bones ||
      static_cast<int>(state.count.size()) != bones || state.lengths_m.size() != bones ||
      state.sum_squared_m2.size() != bones || static_cast<int>(state.sum_count.size()) != bones ||
      state.raw_moments.rows() != 3 || state.raw_moments.cols() != bones) {
    return absl::InvalidArgumentError("BoneLengthEstimator state: shapes do not fit");
  }
  int calibrated = 0;
  for (int m = 0; m < bones; ++m) {
    if (state.count[m] < 0 || state.count[m] > window || state.sum_count[m] < 0) {
      return absl::InvalidArgumentError("BoneLengthEstimator state: count out of range");
    }
    if (state.count[m] == window) ++calibrated;
    if (!state.raw_moments.col(m).allFinite() || state.raw_moments(2, m) < 0 ||
        state.raw_moments(0, m) < 0 || state.raw_moments(1, m) < 0) {
      return absl::InvalidArgumentError("BoneLengthEstimator state: raw moments out of range");
    }
  }
  window_m_ = state.window_m;
  count_ = state.count;
  lengths_m_ = state.lengths_m;
  sum_squared_m2_ = state.sum_squared_m2;
  sum_count_ = state.sum_count;
  raw_moments_ = state.raw_moments;
  calibrated_bones_ = calibrated;
  return absl::OkStatus();
}

void BoneLengthEstimator::AddRawMoments(int bone, double raw_squared_m2) {
  raw_moments_(0, bone) += raw_squared_m2;
  raw_moments_(1, bone) += raw_squared_m2 * raw_squared_m2;
  raw_moments_(2, bone) += 1.0;
}

void BoneLengthEstimator::ObserveRaw(const motion::Positions& positions_m) {
  assert(positions_m.cols() == joint_count_);
  for (int m = 0; m < bone_count(); ++m) {
    const Eigen::Vector3d difference = positions_m.col(parent_[m]) - positions_m.col(child_[m]);
    if (difference.allFinite()) AddRawMoments(m, difference.squaredNorm());
  }
}

void BoneLengthEstimator::AddBone(int bone, double squared_m2) {
  if (uses_prior_) {
    AddPriorBone(bone, squared_m2);
    return;
  }
  const double length_m = std::sqrt(std::max(squared_m2, 0.0));
  const int window = window_frames();
  if (count_[bone] < window) {
    sum_squared_m2_[bone] += squared_m2;
    ++sum_count_[bone];
    window_m_(count_[bone], bone) = length_m;
    if (++count_[bone] == window) {
      scratch_ = window_m_.col(bone);
      lengths_m_[bone] = MedianInPlace(scratch_.data(), window);  // (E1)
      ++calibrated_bones_;
    }
    return;
  }
  if (options_.after_calibration == AfterCalibration::kRunningMean) {
    if (std::abs(length_m - lengths_m_[bone]) > options_.gate_m) return;
    sum_squared_m2_[bone] += squared_m2;
    ++sum_count_[bone];
    lengths_m_[bone] = std::sqrt(std::max(sum_squared_m2_[bone] / sum_count_[bone], 0.0));  // (E3)
    return;
  }
  if (options_.after_calibration == AfterCalibration::kTrackMedian) {
    const double difference = length_m - lengths_m_[bone];
    if (difference > 0.0) lengths_m_[bone] += options_.tracking_step_m;  // (E2)
    if (difference < 0.0) lengths_m_[bone] -= options_.tracking_step_m;
  }
}

void BoneLengthEstimator::Add(const motion::Positions& positions_m) {
  assert(positions_m.cols() == joint_count_);
  for (int m = 0; m < bone_count(); ++m) {
    const Eigen::Vector3d difference = positions_m.col(parent_[m]) - positions_m.col(child_[m]);
    if (!difference.allFinite()) continue;  // a joint of this bone is missing
    AddRawMoments(m, difference.squaredNorm());
    AddBone(m, difference.squaredNorm());
  }
  if (uses_prior_) UpdatePrior();
  Guard();
}

void BoneLengthEstimator::Add(const motion::Positions& positions_m,
                              absl::Span<const Eigen::Matrix3d> covariances_m2, double bias_scale) {
  assert(positions_m.cols() == joint_count_);
  assert(static_cast<int>(covariances_m2.size()) == joint_count_);
  for (int m = 0; m < bone_count(); ++m) {
    const Eigen::Vector3d difference = positions_m.col(parent_[m]) - positions_m.col(child_[m]);
    if (!difference.allFinite()) continue;
    const double bias_m2 =
        bias_scale * (covariances_m2[parent_[m]].trace() + covariances_m2[child_[m]].trace());
    AddBone(m, difference.squaredNorm() - bias_m2);
  }
  if (uses_prior_) UpdatePrior();
  Guard();
}

void BoneLengthEstimator::Add(const motion::Frame& frame) {
  assert(frame.positions_m.cols() == joint_count_);
  const bool has_confidence = frame.confidence.size() == joint_count_;
  for (int j = 0; j < joint_count_; ++j) {
    present_[j] =
        frame.positions_m.col(j).allFinite() && (!has_confidence || frame.confidence[j] > 0.0);
  }
  for (int m = 0; m < bone_count(); ++m) {
    if (!present_[parent_[m]] || !present_[child_[m]]) continue;
    const double squared_m2 =
        (frame.positions_m.col(parent_[m]) - frame.positions_m.col(child_[m])).squaredNorm();
    AddRawMoments(m, squared_m2);
    AddBone(m, squared_m2);
  }
  if (uses_prior_) UpdatePrior();
  Guard();
}

}  // namespace mocap::optimise
