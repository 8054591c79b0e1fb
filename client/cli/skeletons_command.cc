// mocap-refine skeletons: the built-in skeletons, their joints (with each
// joint's parent), bones and clinical angles; what the server's
// DescribeSkeletons returns, without a server.
//
//   mocap-refine skeletons                    # every skeleton, as text
//   mocap-refine skeletons --name kinect_v2 --json
#include <cstdio>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "client/cli/commands.h"
#include "client/cli/flags.h"
#include "core/io/json_writer.h"
#include "core/skeleton/builtin.h"

namespace mocap::cli {
namespace {

const char* SideName(skeleton::Side side) {
  switch (side) {
    case skeleton::Side::kLeft:
      return "left";
    case skeleton::Side::kRight:
      return "right";
    case skeleton::Side::kCentre:
      return "centre";
  }
  return "?";
}

std::string ParentName(const skeleton::Skeleton& s, int joint) {
  const int parent = s.parents()[joint];
  return parent == skeleton::kNoParent ? "" : s.joint_names()[parent];
}

void Describe(io::JsonWriter& json, const skeleton::Skeleton& s) {
  json.BeginObject();
  json.Key("name").String(s.name());
  json.Key("root").String(s.joint_names()[s.root()]);
  json.Key("joints");
  json.BeginArray();
  for (int j = 0; j < s.joint_count(); ++j) {
    json.BeginObject();
    json.Key("name").String(s.joint_names()[j]);
    json.Key("parent").String(ParentName(s, j));
    json.EndObject();
  }
  json.EndArray();
  json.Key("bones");
  json.BeginArray();
  for (const skeleton::Bone& bone : s.bones()) json.String(bone.name);
  json.EndArray();
  json.Key("angles");
  json.BeginArray();
  for (const skeleton::AngleDefinition& angle : s.angles()) {
    json.BeginObject();
    json.Key("name").String(angle.name);
    json.Key("side").String(SideName(angle.side));
    json.EndObject();
  }
  json.EndArray();
  json.EndObject();
}

void Print(const skeleton::Skeleton& s) {
  std::printf("%s: %d joints, %d bones, %zu angles\n", s.name().c_str(), s.joint_count(),
              s.bone_count(), s.angles().size());
  std::printf("  joints (parent):");
  for (int j = 0; j < s.joint_count(); ++j) {
    const std::string parent = ParentName(s, j);
    std::printf("%s %s%s", j == 0 ? "" : ",", s.joint_names()[j].c_str(),
                parent.empty() ? " (root)" : absl::StrCat(" (", parent, ")").c_str());
  }
  std::vector<std::string> bones, angles;
  for (const skeleton::Bone& bone : s.bones()) bones.push_back(bone.name);
  for (const skeleton::AngleDefinition& angle : s.angles()) angles.push_back(angle.name);
  std::printf("\n  bones: %s\n  angles: %s\n\n", absl::StrJoin(bones, ", ").c_str(),
              absl::StrJoin(angles, ", ").c_str());
}

}  // namespace

int RunSkeletons(int argc, char** argv) {
  FlagSet flags("skeletons",
                "Lists the built-in skeletons: joints and their parents, bones, clinical angles.");
  flags.Add(
      "name", "NAME",
      absl::StrCat("only this skeleton (", absl::StrJoin(skeleton::BuiltInNames(), ", "), ")"));
  flags.AddSwitch("json", "print JSON instead of text");
  if (absl::Status parsed = flags.Parse(argc, argv); !parsed.ok())
    return ReportFailure("skeletons", parsed);
  if (flags.help_requested()) {
    std::printf("%s", flags.Usage().c_str());
    return 0;
  }
  std::vector<std::string> names = skeleton::BuiltInNames();
  if (std::optional<std::string> name = flags.Get("name")) names = {*name};
  std::vector<skeleton::Skeleton> skeletons;
  for (const std::string& name : names) {
    absl::StatusOr<skeleton::Skeleton> s = skeleton::BuiltIn(name);
    if (!s.ok()) {
      return ReportFailure("skeletons", absl::InvalidArgumentError(s.status().message()));
    }
    skeletons.push_back(*std::move(s));
  }
  if (flags.Switch("json")) {
    io::JsonWriter json;
    json.BeginObject();
    json.Key("skeletons");
    json.BeginArray();
    for (const skeleton::Skeleton& s : skeletons) Describe(json, s);
    json.EndArray();
    json.EndObject();
    std::printf("%s\n", json.Take().c_str());
    return 0;
  }
  for (const skeleton::Skeleton& s : skeletons) Print(s);
  return 0;
}

}  // namespace mocap::cli
