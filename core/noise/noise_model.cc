#include "core/noise/noise_model.h"

#include <random>
#include <utility>

#include "absl/strings/str_cat.h"

namespace mocap::noise {

absl::StatusOr<NoiseModel> ParseNoiseModel(absl::string_view name) {
  for (NoiseModel model : {NoiseModel::kNone, NoiseModel::kAwgn, NoiseModel::kDmocap}) {
    if (name == NoiseModelName(model)) return model;
  }
  return absl::InvalidArgumentError(
      absl::StrCat("unknown noise model '", name, "'; known: none, awgn, dmocap"));
}

std::string NoiseModelName(NoiseModel model) {
  switch (model) {
    case NoiseModel::kNone:
      return "none";
    case NoiseModel::kAwgn:
      return "awgn";
    case NoiseModel::kDmocap:
      return "dmocap";
  }
  return "unknown";
}

absl::Status NoiseOptions::Validate() const {
  switch (model) {
    case NoiseModel::kNone:
      return absl::OkStatus();
    case NoiseModel::kAwgn:
      return awgn.Validate();
    case NoiseModel::kDmocap:
      return dmocap.Validate();
  }
  return absl::InvalidArgumentError("NoiseOptions: unknown model");
}

absl::StatusOr<motion::Recording> Corrupt(const motion::Recording& clean,
                                          const NoiseOptions& options, uint64_t seed) {
  absl::Status status = options.Validate();
  if (!status.ok()) return status;
  status = CheckShape(clean);
  if (!status.ok()) return status;
  std::mt19937_64 engine(seed);
  absl::StatusOr<motion::Recording> noisy;
  switch (options.model) {
    case NoiseModel::kNone:
      return clean;
    case NoiseModel::kAwgn:
      noisy = AddAwgn(clean, options.awgn, engine);
      break;
    case NoiseModel::kDmocap: {
      absl::StatusOr<DmocapCorruption> corruption = AddDmocap(clean, options.dmocap, engine);
      if (!corruption.ok()) return corruption.status();
      noisy = std::move(corruption->recording);
      break;
    }
  }
  if (!noisy.ok()) return noisy.status();
  noisy->source = absl::StrCat(clean.source, "+", NoiseModelName(options.model), ":seed=", seed);
  return noisy;
}

}  // namespace mocap::noise
