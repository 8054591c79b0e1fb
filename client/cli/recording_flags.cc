#include "client/cli/recording_flags.h"

#include <dirent.h>
#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <optional>
#include <string>
#include <vector>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "core/io/column_map.h"
#include "core/skeleton/builtin.h"

namespace mocap::cli {
namespace {

bool IsRecordingFile(const std::string& name) {
  const std::string lower = absl::AsciiStrToLower(name);
  for (const char* extension : {".bvh", ".csv", ".tsv", ".trc", ".json"}) {
    if (absl::EndsWith(lower, extension)) return true;
  }
  return false;
}

}  // namespace

std::string InputHelp() { return absl::StrCat("recording spec: ", io::RecordingSpecForms()); }

void AddRecordingFlags(FlagSet& flags) {
  flags.Add("skeleton", "NAME",
            "the built-in skeleton a CSV or TRC holds (default: inferred from its names; "
            "`mocap-refine skeletons` lists them)");
  flags.Add("units", "m|cm|mm", "units of CSV positions (TRC: overrides the header's)");
  flags.Add("joint_map", "FILE",
            "CSV `column_name,joint`: the joint each CSV column or TRC marker is");
  flags.Add("skip_frames", "N", "BVH frames dropped at the start (CMU BVH T-pose: 1)", "0");
  flags.Add("body_id", "N", "Azure Kinect JSON: the body to read (default: the first)");
}

absl::StatusOr<io::LoadOptions> ReadRecordingFlags(const FlagSet& flags) {
  io::LoadOptions options;
  if (std::optional<std::string> skeleton = flags.Get("skeleton")) {
    absl::StatusOr<skeleton::Skeleton> built_in = skeleton::BuiltIn(*skeleton);
    if (!built_in.ok()) {
      return absl::InvalidArgumentError(absl::StrCat("--skeleton: ", built_in.status().message()));
    }
    options.skeleton = *skeleton;
  }
  if (std::optional<std::string> units = flags.Get("units")) {
    absl::StatusOr<double> scale = io::UnitsToMetres(*units);
    if (!scale.ok())
      return absl::InvalidArgumentError(absl::StrCat("--units: ", scale.status().message()));
    options.units = *units;
  }
  options.joint_map = flags.Get("joint_map").value_or("");
  absl::StatusOr<std::optional<int64_t>> skip = flags.GetInt("skip_frames");
  if (!skip.ok()) return skip.status();
  if (skip->value_or(0) < 0 || skip->value_or(0) > 1000000) {
    return absl::InvalidArgumentError("--skip_frames must be between 0 and 1000000");
  }
  options.bvh_skip_frames = static_cast<int>(skip->value_or(0));
  absl::StatusOr<std::optional<int64_t>> body = flags.GetInt("body_id");
  if (!body.ok()) return body.status();
  if (body->has_value()) {
    if (**body < 0 || **body > 1000000) {
      return absl::InvalidArgumentError("--body_id must be between 0 and 1000000");
    }
    options.body_id = static_cast<int>(**body);
  }
  return options;
}

absl::StatusOr<std::vector<std::string>> ExpandInputs(const std::vector<std::string>& specs) {
  std::vector<std::string> out;
  for (const std::string& spec : specs) {
    struct stat info;
    if (::stat(spec.c_str(), &info) != 0 || !S_ISDIR(info.st_mode)) {
      out.push_back(spec);
      continue;
    }
    DIR* folder = ::opendir(spec.c_str());
    if (folder == nullptr) {
      return absl::InvalidArgumentError(
          absl::StrCat("--input ", spec, ": cannot read the folder (", std::strerror(errno), ")"));
    }
    std::vector<std::string> names;
    while (const dirent* entry = ::readdir(folder)) {
      const std::string name = entry->d_name;
      if (name.empty() || name[0] == '.' || !IsRecordingFile(name)) continue;
      const std::string path = absl::StrCat(spec, absl::EndsWith(spec, "/") ? "" : "/", name);
      struct stat file_info;
      if (::stat(path.c_str(), &file_info) == 0 && S_ISREG(file_info.st_mode))
        names.push_back(path);
    }
    ::closedir(folder);
    if (names.empty()) {
      return absl::InvalidArgumentError(absl::StrCat(
          "--input ", spec, ": the folder holds no recordings (.bvh .csv .tsv .trc .json)"));
    }
    std::sort(names.begin(), names.end());
    out.insert(out.end(), names.begin(), names.end());
  }
  return out;
}

void PrintWarnings(const std::string& command, const std::vector<std::string>& warnings) {
  for (const std::string& warning : warnings) {
    std::fprintf(stderr, "mocap-refine%s%s: warning: %s\n", command.empty() ? "" : " ",
                 command.c_str(), warning.c_str());
  }
}

}  // namespace mocap::cli
