#include "core/io/recording_spec.h"

#include <cmath>
#include <string>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "core/io/asf_amc_reader.h"
#include "core/io/azure_kinect_json_reader.h"
#include "core/io/bvh_reader.h"
#include "core/io/column_map.h"
#include "core/io/csv.h"
#include "core/io/kinect_tsv_reader.h"
#include "core/io/text_file.h"
#include "core/io/trc_reader.h"
#include "core/synth/walk.h"

namespace mocap::io {
namespace {

constexpr absl::string_view kSynthetic = "synthetic";

absl::Status BadSpec(absl::string_view spec, absl::string_view problem) {
  return absl::InvalidArgumentError(
      absl::StrCat("recording '", spec, "': ", problem, "; accepted: ", RecordingSpecForms()));
}

}  // namespace

absl::Status LoadOptions::Validate() const {
  if (!std::isfinite(amc_rate_hz) || amc_rate_hz <= 0.0) {
    return absl::InvalidArgumentError(absl::StrCat("amc_rate_hz must be > 0, got ", amc_rate_hz));
  }
  if (!units.empty()) {
    if (absl::StatusOr<double> scale = UnitsToMetres(units); !scale.ok()) return scale.status();
  }
  if (body_id < -1) {
    return absl::InvalidArgumentError(absl::StrCat("body_id must be >= 0, got ", body_id));
  }
  if (bvh_skip_frames < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("bvh_skip_frames must be >= 0, got ", bvh_skip_frames));
  }
  return absl::OkStatus();
}

std::string RecordingSpecForms() {
  return "FILE.bvh, FILE.csv, FILE.tsv (Kinect v2, Krajjat), FILE.trc (OpenSim), FILE.json "
         "(Azure Kinect), SKELETON.asf+MOTION.amc, synthetic, synthetic:SECONDS";
}

namespace {

absl::StatusOr<motion::Recording> LoadFile(absl::string_view spec, const std::string& lower,
                                           const LoadOptions& options) {
  ColumnMap joint_map;
  if (!options.joint_map.empty()) {
    absl::StatusOr<ColumnMap> map = ColumnMap::Read(options.joint_map);
    if (!map.ok()) return map.status();
    joint_map = *std::move(map);
  }
  const size_t plus = lower.find(".asf+");
  if (plus != std::string::npos) {
    if (!absl::EndsWith(lower, ".amc")) {
      return BadSpec(spec, "an ASF skeleton goes with an AMC motion: SKELETON.asf+MOTION.amc");
    }
    AsfAmcOptions asf_amc;
    asf_amc.rate_hz = options.amc_rate_hz;
    asf_amc.skeleton = options.to_cmu21 ? SkeletonChoice::kCmu21 : SkeletonChoice::kFull;
    asf_amc.match_cmu_bvh = options.match_cmu_bvh;
    return ReadAsfAmc(std::string(spec.substr(0, plus + 4)), std::string(spec.substr(plus + 5)),
                      asf_amc);
  }
  if (absl::EndsWith(lower, ".bvh")) {
    BvhOptions bvh;
    bvh.skeleton = options.to_cmu21 ? SkeletonChoice::kCmu21 : SkeletonChoice::kFull;
    bvh.skip_frames = options.bvh_skip_frames;
    return ReadBvh(std::string(spec), bvh);
  }
  if (absl::EndsWith(lower, ".csv")) {
    CsvReadOptions csv;
    csv.skeleton = options.skeleton;
    if (!options.units.empty()) csv.scale_to_m = *UnitsToMetres(options.units);
    csv.joint_map = std::move(joint_map);
    return ReadCsv(std::string(spec), csv);
  }
  if (absl::EndsWith(lower, ".trc")) {
    TrcReadOptions trc;
    trc.skeleton = options.skeleton;
    trc.units = options.units;
    trc.joint_map = std::move(joint_map);
    return ReadTrc(std::string(spec), trc);
  }
  if (absl::EndsWith(lower, ".json")) {
    AzureKinectJsonOptions azure;
    azure.body_id = options.body_id;
    return ReadAzureKinectJson(std::string(spec), azure);
  }
  if (absl::EndsWith(lower, ".tsv")) return ReadKinectTsv(std::string(spec));
  if (absl::EndsWith(lower, ".amc")) {
    return BadSpec(spec, "an AMC motion needs its skeleton: SKELETON.asf+MOTION.amc");
  }
  if (absl::EndsWith(lower, ".asf")) {
    return BadSpec(spec, "an ASF skeleton needs its motion: SKELETON.asf+MOTION.amc");
  }
  return BadSpec(spec, "unknown form");
}

}  // namespace

absl::StatusOr<motion::Recording> LoadRecording(absl::string_view spec,
                                                const LoadOptions& options) {
  if (absl::Status status = options.Validate(); !status.ok()) return status;
  if (spec.empty()) return BadSpec(spec, "empty");

  if (spec == kSynthetic || absl::StartsWith(spec, absl::StrCat(kSynthetic, ":"))) {
    synth::WalkOptions walk;
    if (!options.skeleton.empty()) walk.skeleton = options.skeleton;
    walk.seed = options.seed;
    if (spec != kSynthetic) {
      const absl::string_view seconds = spec.substr(kSynthetic.size() + 1);
      if (!ParseFiniteDouble(seconds, &walk.duration_s) || walk.duration_s <= 0.0) {
        return BadSpec(spec, absl::StrCat("'", seconds, "' is not a duration in seconds > 0"));
      }
    }
    return synth::Walk(walk);
  }

  const std::string lower = absl::AsciiStrToLower(spec);
  absl::StatusOr<motion::Recording> recording = LoadFile(spec, lower, options);
  if (!recording.ok()) return recording.status();
  if (absl::Status plausible = CheckPlausibleUnits(*recording); !plausible.ok()) return plausible;
  return recording;
}

}  // namespace mocap::io
