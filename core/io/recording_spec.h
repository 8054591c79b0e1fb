// LoadRecording: one string names where a recording comes from, as the
// command line client and the tests write it.
//
//   FILE.bvh                   BVH motion (ReadBvh)
//   FILE.csv                   joint positions (ReadCsv)
//   FILE.tsv                   Kinect v2 export of the Krajjat toolbox (ReadKinectTsv)
//   FILE.trc                   OpenSim / Pose2Sim markers (ReadTrc)
//   FILE.json                  Azure Kinect Body Tracking JSON (ReadAzureKinectJson)
//   SKELETON.asf+MOTION.amc    CMU ASF skeleton and AMC motion (ReadAsfAmc)
//   synthetic, synthetic:SECONDS   the synthetic walk (core/synth/walk.h), 10 s by default
//
// Extensions are matched without regard to case.
//
//   absl::StatusOr<motion::Recording> walk = LoadRecording("02.asf+02_01_walk.amc");  // cmu21
//   absl::StatusOr<motion::Recording> demo = LoadRecording("synthetic:5");
#ifndef MOCAP_CORE_IO_RECORDING_SPEC_H_
#define MOCAP_CORE_IO_RECORDING_SPEC_H_

#include <cstdint>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "core/motion/motion.h"

namespace mocap::io {

struct LoadOptions {
  // CSV, TRC: the built-in skeleton its columns name (empty: inferred from the
  // header). Synthetic: the walk's skeleton, "cmu21" or "lower6" (empty: cmu21).
  std::string skeleton;
  // CSV: the positions' units, "m", "cm" or "mm" (empty: m); TRC: overrides
  // the header's Units (empty: the header's).
  std::string units;
  // CSV, TRC: a `column_name,joint` file (ColumnMap) saying which joint each
  // column or marker holds; empty: matched by name.
  std::string joint_map;
  int body_id = -1;            // Azure Kinect JSON: the body to read (-1: the first)
  bool to_cmu21 = true;        // ASF+AMC and BVH: cmu21 (true) or the file's own joints
  double amc_rate_hz = 120.0;  // ASF+AMC frame rate, Hz (AMC files store none; CMU: 120)
  // ASF+AMC as cmu21: zero the thorax and wrist bones the way the CMU BVH
  // conversion (and so the paper's 21-joint skeleton) does, which makes every
  // cmu21 bone rigid; false follows the ASF bone ends of design.md exactly.
  bool match_cmu_bvh = true;
  int bvh_skip_frames = 0;  // BVH frames dropped at the start (CMU BVH T-pose: 1)
  uint64_t seed = 1;        // synthetic: seeds the walk's speed, cadence and height

  // INVALID_ARGUMENT unless amc_rate_hz is finite and > 0, bvh_skip_frames ≥ 0,
  // units is empty or known and body_id ≥ -1.
  absl::Status Validate() const;
};

// The accepted forms, for help texts and error messages.
std::string RecordingSpecForms();

// Loads the recording the spec names. INVALID_ARGUMENT for an empty spec, an
// unknown extension, an AMC without its ASF, or a bad SECONDS (explaining the
// accepted forms); otherwise the reader's own status (NOT_FOUND for a missing
// file, INVALID_ARGUMENT "PATH:LINE: problem" for a malformed one). A file
// whose bones are implausibly long or short for its units is INVALID_ARGUMENT
// (CheckPlausibleUnits). What a reader accepted with a warning (a cut-off last
// frame) is in the result's `warnings`.
absl::StatusOr<motion::Recording> LoadRecording(absl::string_view spec,
                                                const LoadOptions& options = {});

}  // namespace mocap::io

#endif  // MOCAP_CORE_IO_RECORDING_SPEC_H_
