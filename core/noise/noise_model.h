// NoiseModel: which corruption the evaluation applies to a clean recording,
// by name, and the one entry point that applies it.
//
//   none    the clean recording, unchanged
//   awgn    (N1) of awgn.h: i.i.d. N(0, σ²) per axis, σ = 7 cm
//   dmocap  (D1)-(D5) of dmocap.h: jitter, wandering bias, spikes, dropouts
//
// The seed fixes the result: Corrupt builds a std::mt19937_64 from it and
// hands it to AddAwgn or AddDmocap, so Corrupt(clean, options, s) is the same
// recording on every run.
//
//   NoiseOptions options;
//   options.model = *ParseNoiseModel("dmocap");
//   absl::StatusOr<motion::Recording> noisy = Corrupt(clean, options, /*seed=*/1);
#ifndef MOCAP_CORE_NOISE_NOISE_MODEL_H_
#define MOCAP_CORE_NOISE_NOISE_MODEL_H_

#include <cstdint>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "core/motion/motion.h"
#include "core/noise/awgn.h"
#include "core/noise/dmocap.h"

namespace mocap::noise {

enum class NoiseModel {
  kNone,    // no corruption
  kAwgn,    // awgn.h
  kDmocap,  // dmocap.h
};

// "none", "awgn", "dmocap" (exactly, lower case); INVALID_ARGUMENT listing
// them otherwise.
absl::StatusOr<NoiseModel> ParseNoiseModel(absl::string_view name);

// The name ParseNoiseModel accepts for the model.
std::string NoiseModelName(NoiseModel model);

struct NoiseOptions {
  NoiseModel model = NoiseModel::kNone;  // which model Corrupt applies
  AwgnOptions awgn;                      // used when model is kAwgn
  DmocapOptions dmocap;                  // used when model is kDmocap

  // The chosen model's options' Validate().
  absl::Status Validate() const;
};

// The clean recording corrupted by options.model, seeded. The source gets
// "+<model>:seed=<seed>" appended (unchanged for kNone). INVALID_ARGUMENT for
// invalid options or a frame of the wrong shape.
absl::StatusOr<motion::Recording> Corrupt(const motion::Recording& clean,
                                          const NoiseOptions& options, uint64_t seed);

}  // namespace mocap::noise

#endif  // MOCAP_CORE_NOISE_NOISE_MODEL_H_
