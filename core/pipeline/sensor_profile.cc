#include "core/pipeline/sensor_profile.h"

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "core/filters/filter_bank.h"

namespace mocap::pipeline {

const std::vector<SensorProfile>& SensorProfiles() {
  static const auto* const kProfiles = new std::vector<SensorProfile>{
      {"awgn", false, 0.07, 71.0, 119.0, 0.7, 1000.0, 0.0, false, 0.0,
       "the paper's evaluation noise: white, 7 cm per axis (the tuned defaults)"},
      {"kinect_v2", true, 0.02, 100.0, 100.0, 0.3, 0.0, 5.0, true, 0.006,
       "learned on UI-PRMD subject 1 episode 2 (Kinect v2 against Vicon), docs/methods.md"},
      {"azure_kinect", true, 0.015, 100.0, 100.0, 0.3, 0.0, 5.0, true, 0.0045,
       "stated: about half the Kinect v2's joint jitter (Azure Kinect Body Tracking); not learned"},
      {"orbbec", true, 0.02, 100.0, 100.0, 0.3, 0.0, 5.0, true, 0.006,
       "stated: as kinect_v2 (structured-light and ToF skeletons of the same class); not learned"},
      {"optical", true, 0.003, 3000.0, 3000.0, 1.0, 0.0, 0.0, false, 0.0,
       "stated: marker-based joint centres, millimetre jitter; not learned"},
  };
  return *kProfiles;
}

std::vector<std::string> SensorProfileNames() {
  std::vector<std::string> names;
  for (const SensorProfile& profile : SensorProfiles()) names.push_back(profile.name);
  return names;
}

absl::StatusOr<SensorProfile> FindSensorProfile(absl::string_view name) {
  for (const SensorProfile& profile : SensorProfiles()) {
    if (profile.name == name) return profile;
  }
  return absl::InvalidArgumentError(absl::StrCat(
      "unknown sensor profile '", name, "'; known: ", absl::StrJoin(SensorProfileNames(), ", ")));
}

std::string DefaultSensorFor(const skeleton::Skeleton& skeleton) {
  if (skeleton.name() == "kinect_v2") return "kinect_v2";
  if (skeleton.name() == "azure_kinect") return "azure_kinect";
  return "awgn";
}

absl::Status ApplySensorProfile(absl::string_view name, Options& options) {
  absl::StatusOr<SensorProfile> profile = FindSensorProfile(name);
  if (!profile.ok()) return profile.status();
  if (!profile->changes_defaults) return absl::OkStatus();
  options.filter.measurement_noise =
      filters::MeasurementNoise::FromSigma(profile->measurement_sigma_m);
  options.bone_estimator.prior_sample_sigma_m = profile->measurement_sigma_m;
  const MethodSpec* spec = FindMethodSpec(options.method);
  const bool projects = spec != nullptr && spec->projects();
  options.filter.model.process_noise =
      projects ? profile->projection_process_noise : profile->process_noise;
  options.bone_debias_fraction = profile->bone_debias_fraction;
  options.smoothing_process_noise = profile->smoothing_process_noise;
  options.filter.adaptive_noise.measurement = profile->adaptive_measurement_noise;
  options.filter.adaptive_noise.start_sigma_m = profile->adaptive_start_sigma_m;
  if (spec != nullptr && spec->bone_prior) {
    options.bone_estimator.prior_weight = profile->bone_prior_weight;
  }
  return absl::OkStatus();
}

absl::Status ApplySensorProfile(absl::string_view name, OfflineOptions& options) {
  absl::StatusOr<SensorProfile> profile = FindSensorProfile(name);
  if (!profile.ok()) return profile.status();
  if (options.method != OfflineMethod::kOffline || !profile->changes_defaults) {
    return absl::OkStatus();
  }
  if (absl::Status applied = ApplySensorProfile(name, options.streaming); !applied.ok()) {
    return applied;
  }
  options.streaming.bone_lengths = BoneLengthSource::kFromRaw;
  return absl::OkStatus();
}

}  // namespace mocap::pipeline
