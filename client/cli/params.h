// Method parameters as text: what `mocap-refine tune` writes and
// `eval --params FILE` reads. One `method.key = value` per line; `#` starts a
// comment. A method without an entry keeps pipeline::DefaultOptions.
//
//   default.process_noise = 30
//   kf.process_noise = 12.5
//   one_euro.min_cutoff_hz = 0.8
//
// Keys (all methods share them; each method reads those it uses):
//   process_noise          q of the constant-velocity model (m²/s⁴)
//   measurement_sigma_m    σ per axis of a measurement (m)
//   velocity_window_frames N of the TKF band's |v_max| window
//   band_margin_sigmas     κ of the TKF band
//   bone_window_frames     calibration window of the online bone lengths
//   population_size, max_generations, scale_factor, crossover_rate   DE
//   min_cutoff_hz, beta, derivative_cutoff_hz                        One Euro
//   cutoff_hz                                                        Butterworth
//   projection_feedback, debias_bone_lengths (0 or 1), projection_tolerance_m,
//   filter_method: kf, ekf, ukf or tkf (older files: 0, 1, 2, 3)     default, offline
//
// Every value is a number except filter_method's, a method name (Format
// writes the name; Parse also reads the codes 0-3 of older files).
#ifndef MOCAP_CLIENT_CLI_PARAMS_H_
#define MOCAP_CLIENT_CLI_PARAMS_H_

#include <map>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/pipeline/batch.h"
#include "core/pipeline/refiner.h"

namespace mocap::cli {

class Params final {
 public:
  // Parses the text; INVALID_ARGUMENT naming the line for a malformed line,
  // an unknown key or a value that is not a number.
  static absl::StatusOr<Params> Parse(const std::string& text, const std::string& origin);
  static absl::StatusOr<Params> ReadFile(const std::string& path);

  void Set(const std::string& method, const std::string& key, double value);
  // The method's entries, key → value.
  std::map<std::string, double> Of(const std::string& method) const;
  // Text that Parse reads back to the same entries (sorted, fixed format).
  std::string Format() const;

  // DefaultOptions of the streaming method with its entries applied.
  // sensor: a profile of core/pipeline/sensor_profile.h applied to the
  // method's defaults before the file's values ("" = none, the tuned defaults).
  absl::StatusOr<pipeline::Options> StreamingOptions(const std::string& method,
                                                     const std::string& sensor = "") const;
  // The same for the whole-recording methods (offline, rts, butterworth).
  absl::StatusOr<pipeline::OfflineOptions> OfflineOptions(const std::string& method,
                                                          const std::string& sensor = "") const;

  static const std::vector<std::string>& Keys();

 private:
  std::map<std::string, std::map<std::string, double>> values_;
};

// Applies one key to options; INVALID_ARGUMENT for an unknown key.
absl::Status ApplyParam(const std::string& key, double value, pipeline::Options& options,
                        filters::ButterworthFilter::Options* butterworth);

}  // namespace mocap::cli

#endif  // MOCAP_CLIENT_CLI_PARAMS_H_
