// The flags every subcommand that reads recordings shares, and the folder
// expansion of --input.
//
//   --skeleton NAME   the built-in skeleton a CSV/TRC holds (mocap-refine skeletons)
//   --units m|cm|mm   CSV units (TRC: overrides the header's)
//   --joint_map FILE  CSV `column_name,joint`: which joint each column/marker is
//   --skip_frames N   BVH frames dropped at the start (the CMU T-pose: 1)
//   --body_id N       Azure Kinect JSON: the body to read
//
//   AddRecordingFlags(flags);
//   absl::StatusOr<io::LoadOptions> load = ReadRecordingFlags(flags);
//   absl::StatusOr<std::vector<std::string>> inputs = ExpandInputs(flags.All("input"));
#ifndef MOCAP_CLIENT_CLI_RECORDING_FLAGS_H_
#define MOCAP_CLIENT_CLI_RECORDING_FLAGS_H_

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "client/cli/flags.h"
#include "core/io/recording_spec.h"

namespace mocap::cli {

// The recording spec forms, for the --input help of every subcommand.
std::string InputHelp();

void AddRecordingFlags(FlagSet& flags);
// INVALID_ARGUMENT naming the flag for a bad value (unknown skeleton or units,
// a negative count); a --joint_map file is read when the recording is.
absl::StatusOr<io::LoadOptions> ReadRecordingFlags(const FlagSet& flags);

// Each spec as given, except that a folder becomes its recordings (files
// ending .bvh .csv .tsv .trc .json, sorted by name; ASF+AMC pairs are named
// one by one). INVALID_ARGUMENT for an unreadable folder or one without
// recordings.
absl::StatusOr<std::vector<std::string>> ExpandInputs(const std::vector<std::string>& specs);

// Prints each of the recording's warnings on stderr as "mocap-refine COMMAND: warning: ..."
// ("mocap-refine: warning: ..." for an empty command).
void PrintWarnings(const std::string& command, const std::vector<std::string>& warnings);

}  // namespace mocap::cli

#endif  // MOCAP_CLIENT_CLI_RECORDING_FLAGS_H_
