// Method parameters as text: what `mocap-refine tune` writes and `eval`,
// `refine` and `tune --params FILE` read. One `method.key = value` per line; `#` starts a
// comment. A method without an entry keeps pipeline::DefaultOptions.
//
//   default.process_noise = 30
//   kf.process_noise = 12.5
//   one_euro.min_cutoff_hz = 0.8
//
// Keys (all methods share them; each method reads those it uses) come from
// the fields' lists, pipeline::Options::VisitFields and the nested Options
// structs' (core/base/field_visitor.h), so a field added there is a key with
// no edit here:
//   - every numeric, bool or enum field by its dotted path, nested structs
//     joined with '.': `filter.model.process_noise`, `evolution.scale_factor`,
//     and the whole-recording Butterworth's under `butterworth.`
//     (`butterworth.cutoff_hz`);
//   - the older short keys files use, each another name of one field
//     (kKeyTable in params.cc: `process_noise` is filter.model.process_noise,
//     `bone_window_frames` bone_estimator.window_frames, `cutoff_hz`
//     butterworth.cutoff_hz, `filter_method` default_filter, ...);
//   - `measurement_sigma_m`: σ per axis (m), stored as the variances of
//     filter.measurement_noise.
// Not keys: what the line's method or the command decides (method,
// bone_lengths, lag_ms, the nominal rates, filter.method) and the vector
// fields (reference_bone_lengths_m, angles.up, the noise variances).
//
// Values are numbers; an int field takes the nearest integer, a bool field 0
// or 1 (any other number is true). An enum field takes its name, snake_case
// of the enumerator (`bone_estimator.after_calibration = running_mean`;
// `filter_method` and `default_filter`: kf, ekf, ukf or tkf, the methods that
// run that filter alone) or its code, as older files write filter_method
// (0-3); Format writes the name. docs/formats.md, "--params files".
#ifndef MOCAP_CLIENT_CLI_PARAMS_H_
#define MOCAP_CLIENT_CLI_PARAMS_H_

#include <map>
#include <optional>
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
  // Text that Parse reads back to the same entries (sorted; enums by name,
  // numbers in the fewest digits, at least 6 significant, that read back to
  // the same double).
  std::string Format() const;

  // DefaultOptions of the streaming method with its entries applied.
  // sensor: a profile of core/pipeline/sensor_profile.h applied to the
  // method's defaults before the file's values ("" = none, the tuned defaults).
  absl::StatusOr<pipeline::Options> StreamingOptions(const std::string& method,
                                                     const std::string& sensor = "") const;
  // The same for the whole-recording methods (offline, rts, butterworth).
  absl::StatusOr<pipeline::OfflineOptions> OfflineOptions(const std::string& method,
                                                          const std::string& sensor = "") const;

  // Every key Parse takes: the short keys of kKeyTable, measurement_sigma_m,
  // then every field's dotted path (in VisitFields order).
  static const std::vector<std::string>& Keys();

  // What a key sets; nullopt for an unknown key.
  struct Field {
    enum class Type { kReal, kInteger, kBool, kChoice };
    std::string path;  // dotted path from pipeline::Options ("butterworth." for the Butterworth's)
    Type type = Type::kReal;
    std::vector<std::string> choices;  // kChoice: the names, each at its code
  };
  static std::optional<Field> FieldOf(const std::string& key);

 private:
  std::map<std::string, std::map<std::string, double>> values_;
};

// Applies one key to options; INVALID_ARGUMENT for an unknown key, an enum
// code out of range or an integer out of its field's range. butterworth:
// nullptr ignores the butterworth.* keys (the streaming methods have none).
absl::Status ApplyParam(const std::string& key, double value, pipeline::Options& options,
                        filters::ButterworthFilter::Options* butterworth);

// The value of a key in options, as ApplyParam takes it (an enum as its code,
// a bool as 0 or 1, measurement_sigma_m as the σ); INVALID_ARGUMENT for an
// unknown key or a measurement noise that differs between axes.
absl::StatusOr<double> ParamValue(const std::string& key, const pipeline::Options& options,
                                  const filters::ButterworthFilter::Options& butterworth);

}  // namespace mocap::cli

#endif  // MOCAP_CLIENT_CLI_PARAMS_H_
