// Sensor profiles: what the filters assume about a sensor's noise before
// they have seen a frame. The project's tuned defaults (DefaultOptions) are
// for the paper's evaluation noise, white σ = 7 cm per axis ("awgn"); a real
// depth sensor's skeleton jitters by about a centimetre and drifts slowly by
// several, and filters tuned for 7 cm of white noise lag behind it. A
// profile sets, on top of a method's defaults:
//
//   measurement σ per axis   R = σ² I of every filter, the band's κσ, the
//                            bone prior's sample σ (bone_length_estimator.h)
//   process noise q          of the method's constant-velocity model, m²/s⁴
//                            (one for the plain filters, one for the methods
//                            with the fed-back projection)
//   bone debias fraction     of the filter covariance's trace (refiner.h)
//   bone prior weight        of the whole-skeleton prior (default only)
//   smoothing q              the process noise when the output is smoothed
//                            (lag_ms > 0, offline): lower than the causal q,
//                            since a smoother does not lag
//   adaptive noise           whether each joint's R is learned from the data
//                            (noise_estimator.h), the σ above its start
//
// and, for `offline` (the OfflineOptions overload), bone lengths from the
// raw input's medians: a depth sensor's short bones (feet, shoulders) vary
// with the pose, and the smoothed poses' medians move them by 10–13 %.
//
// "awgn" changes nothing. The kinect_v2 values were learned from paired data
// with `mocap-refine tune --truth` on the UI-PRMD episode-2 trials
// (docs/methods.md, "Sensor profiles", has the command); the others are
// stated from the sensors' published jitter and marked so there.
//
//   pipeline::Options options = DefaultOptions(choice);
//   absl::Status applied = ApplySensorProfile("kinect_v2", options);
#ifndef MOCAP_CORE_PIPELINE_SENSOR_PROFILE_H_
#define MOCAP_CORE_PIPELINE_SENSOR_PROFILE_H_

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "core/pipeline/batch.h"
#include "core/pipeline/refiner.h"
#include "core/skeleton/skeleton.h"

namespace mocap::pipeline {

struct SensorProfile {
  std::string name;
  bool changes_defaults = true;  // false: the tuned defaults as they are (awgn)
  double measurement_sigma_m = 0.07;
  double process_noise = 71.0;              // kf, ekf, ukf, tkf and the DE rows' TKF
  double projection_process_noise = 119.0;  // default, kf+projection, offline
  double bone_debias_fraction = 0.7;
  // The whole-skeleton prior's weight λ (bone_length_estimator.h, E4) for
  // `default`: at a depth sensor's centimetre of jitter a bone's own samples
  // say more than a population table.
  double bone_prior_weight = 1000.0;
  double smoothing_process_noise = 0.0;  // Options::smoothing_process_noise; 0 = the causal q
  // Learn each joint's measurement noise from the data, starting at
  // measurement_sigma_m (filters::AdaptiveNoiseOptions; causal output only).
  bool adaptive_measurement_noise = false;
  // Where the learned σ starts (AdaptiveNoiseOptions::start_sigma_m; 0: the σ above).
  double adaptive_start_sigma_m = 0.0;
  std::string source;  // where the values come from (one line)
};

// The built-in profiles, and one by name (INVALID_ARGUMENT listing them).
const std::vector<SensorProfile>& SensorProfiles();
absl::StatusOr<SensorProfile> FindSensorProfile(absl::string_view name);
std::vector<std::string> SensorProfileNames();

// The profile a skeleton's sessions use when none is named: kinect_v2 and
// azure_kinect their sensor's, every other skeleton "awgn".
std::string DefaultSensorFor(const skeleton::Skeleton& skeleton);

// Sets the profile's values into options (whose method must already be set;
// DefaultOptions does that). INVALID_ARGUMENT for an unknown name.
absl::Status ApplySensorProfile(absl::string_view name, Options& options);
// The same for a whole-recording method: `offline` takes the streaming
// values above (options.streaming) and, for a profile that changes the
// defaults, bone lengths from the raw input (BoneLengthSource::kFromRaw);
// rts and butterworth keep their own tuned values.
absl::Status ApplySensorProfile(absl::string_view name, OfflineOptions& options);

}  // namespace mocap::pipeline

#endif  // MOCAP_CORE_PIPELINE_SENSOR_PROFILE_H_
