#include "core/io/asf_amc_reader.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/strip.h"
#include "core/io/text_file.h"
#include "core/skeleton/builtin.h"

namespace mocap::io {
namespace {

// CMU FAQ: ASF lengths are inches / `:units length`.
constexpr double kMetresPerInch = 0.0254;

// (cmu21 joint, ASF bone whose end point it is; "" = the root), design.md.
const std::vector<std::pair<const char*, const char*>>& Cmu21Bones() {
  static const auto* const kTable = new std::vector<std::pair<const char*, const char*>>{
      {"Hips", ""},
      {"LeftUpLeg", "lhipjoint"},
      {"LeftLeg", "lfemur"},
      {"LeftFoot", "ltibia"},
      {"LeftToeBase", "lfoot"},
      {"RightUpLeg", "rhipjoint"},
      {"RightLeg", "rfemur"},
      {"RightFoot", "rtibia"},
      {"RightToeBase", "rfoot"},
      {"Spine", "lowerback"},
      {"Spine1", "upperback"},
      {"Neck1", "lowerneck"},
      {"Head", "upperneck"},
      {"LeftArm", "lclavicle"},
      {"LeftForeArm", "lhumerus"},
      {"LeftHand", "lradius"},
      {"LeftHandIndex1", "lhand"},
      {"RightArm", "rclavicle"},
      {"RightForeArm", "rhumerus"},
      {"RightHand", "rradius"},
      {"RightHandIndex1", "rhand"},
  };
  return *kTable;
}

bool IsRotation(AsfDof dof) {
  return dof == AsfDof::kRx || dof == AsfDof::kRy || dof == AsfDof::kRz;
}

CoordinateAxis DofAxis(AsfDof dof) {
  switch (dof) {
    case AsfDof::kRx:
    case AsfDof::kTx:
      return CoordinateAxis::kX;
    case AsfDof::kRy:
    case AsfDof::kTy:
      return CoordinateAxis::kY;
    default:
      return CoordinateAxis::kZ;
  }
}

bool ParseDof(absl::string_view token, AsfDof* dof) {
  const std::string lower = absl::AsciiStrToLower(token);
  if (lower == "rx")
    *dof = AsfDof::kRx;
  else if (lower == "ry")
    *dof = AsfDof::kRy;
  else if (lower == "rz")
    *dof = AsfDof::kRz;
  else if (lower == "tx")
    *dof = AsfDof::kTx;
  else if (lower == "ty")
    *dof = AsfDof::kTy;
  else if (lower == "tz")
    *dof = AsfDof::kTz;
  else if (lower == "l")
    *dof = AsfDof::kL;
  else
    return false;
  return true;
}

// "XYZ" -> {X, Y, Z}: three distinct axes.
bool ParseAxisOrder(absl::string_view token, std::vector<CoordinateAxis>* order) {
  if (token.size() != 3) return false;
  std::vector<CoordinateAxis> axes;
  bool seen[3] = {false, false, false};
  for (char c : token) {
    const char upper = absl::ascii_toupper(static_cast<unsigned char>(c));
    if (upper < 'X' || upper > 'Z') return false;
    const int index = upper - 'X';
    if (seen[index]) return false;
    seen[index] = true;
    axes.push_back(static_cast<CoordinateAxis>(index));
  }
  *order = std::move(axes);
  return true;
}

// Angles about X, Y, Z applied in `order` in fixed axes: R = R_o3 · R_o2 · R_o1.
Eigen::Matrix3d EulerRotation(const Eigen::Vector3d& angles_rad,
                              const std::vector<CoordinateAxis>& order) {
  Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
  for (CoordinateAxis axis : order) {
    r = AxisRotation(axis, angles_rad[static_cast<int>(axis)]) * r;
  }
  return r;
}

// Parses tokens[first..first+3) into v; false with *message set otherwise.
bool ParseVector3(const std::vector<absl::string_view>& tokens, size_t first, absl::string_view key,
                  Eigen::Vector3d* v, std::string* message) {
  if (tokens.size() < first + 3) {
    *message = absl::StrCat("expected 3 values for '", key, "', got ", tokens.size() - first);
    return false;
  }
  for (int i = 0; i < 3; ++i) {
    if (!ParseFiniteDouble(tokens[first + i], &(*v)[i])) {
      *message = absl::StrCat("'", tokens[first + i], "' is not a number (value ", i + 1, " of '",
                              key, "')");
      return false;
    }
  }
  return true;
}

// A bone as written, before the units are known.
struct RawBone {
  AsfBone bone;
  int line = 0;  // of its `begin`
  bool has_name = false, has_direction = false, has_length = false;
  double length = 0.0;                                // ASF units
  std::vector<std::pair<double, double>> raw_limits;  // ASF units
  int limits_line = 0;
  int dof_line = 0;
};

class AsfParser {
 public:
  explicit AsfParser(TextFile file) : file_(std::move(file)) {}

  absl::StatusOr<AsfSkeleton> Parse() {
    if (file_.IsBlank()) return file_.FileError("empty file");
    asf_.path = file_.path();
    asf_.root.axis_order = {CoordinateAxis::kX, CoordinateAxis::kY, CoordinateAxis::kZ};
    absl::string_view line;
    enum class Section { kNone, kUnits, kRoot, kBonedata, kHierarchy, kSkipped };
    Section section = Section::kNone;
    while (file_.NextLine(&line)) {
      line = absl::StripAsciiWhitespace(line);
      if (line.empty() || line[0] == '#') continue;
      if (line[0] == ':') {
        std::vector<absl::string_view> tokens = SplitWhitespace(line);
        const absl::string_view keyword = tokens[0];
        if (keyword == ":version") {
          section = Section::kNone;
        } else if (keyword == ":name") {
          asf_.name = tokens.size() > 1 ? std::string(tokens[1]) : "";
          section = Section::kNone;
        } else if (keyword == ":units") {
          section = Section::kUnits;
        } else if (keyword == ":root") {
          section = Section::kRoot;
          has_root_ = true;
        } else if (keyword == ":bonedata") {
          section = Section::kBonedata;
        } else if (keyword == ":hierarchy") {
          section = Section::kHierarchy;
          if (absl::Status status = ParseHierarchy(); !status.ok()) return status;
          section = Section::kNone;
        } else {
          section = Section::kSkipped;  // :documentation, :skin and other free text
        }
        continue;
      }
      absl::Status status;
      switch (section) {
        case Section::kUnits:
          status = ParseUnitsLine(line);
          break;
        case Section::kRoot:
          status = ParseRootLine(line);
          break;
        case Section::kBonedata:
          status = ParseBone(line);
          break;
        case Section::kSkipped:
          break;
        case Section::kNone:
        case Section::kHierarchy:
          status = file_.Error(absl::StrCat("unexpected '", line, "' outside any section"));
          break;
      }
      if (!status.ok()) return status;
    }
    return Finish();
  }

 private:
  absl::Status ParseUnitsLine(absl::string_view line) {
    std::vector<absl::string_view> tokens = SplitWhitespace(line);
    if (tokens.size() != 2) {
      return file_.Error(
          absl::StrCat("expected 1 value for '", tokens[0], "', got ", tokens.size() - 1));
    }
    if (tokens[0] == "angle") {
      const std::string unit = absl::AsciiStrToLower(tokens[1]);
      if (unit == "deg") {
        asf_.angles_in_degrees = true;
      } else if (unit == "rad") {
        asf_.angles_in_degrees = false;
      } else {
        return file_.Error(absl::StrCat("unknown angle unit '", tokens[1], "' (deg or rad)"));
      }
      return absl::OkStatus();
    }
    double value = 0.0;
    if (!ParseFiniteDouble(tokens[1], &value)) {
      return file_.Error(absl::StrCat("'", tokens[1], "' is not a number (", tokens[0], ")"));
    }
    if (tokens[0] == "length") {
      if (value <= 0.0) return file_.Error("length unit must be > 0");
      length_unit_ = value;
    } else if (tokens[0] != "mass") {
      return file_.Error(absl::StrCat("unknown unit '", tokens[0], "'"));
    }
    return absl::OkStatus();
  }

  absl::Status ParseRootLine(absl::string_view line) {
    std::vector<absl::string_view> tokens = SplitWhitespace(line);
    const absl::string_view key = tokens[0];
    std::string message;
    if (key == "order") {
      asf_.root.order.clear();
      for (size_t i = 1; i < tokens.size(); ++i) {
        AsfDof dof;
        if (!ParseDof(tokens[i], &dof) || dof == AsfDof::kL) {
          return file_.Error(absl::StrCat("unknown root dof '", tokens[i], "'"));
        }
        for (AsfDof seen : asf_.root.order) {
          if (seen == dof) return file_.Error(absl::StrCat("root dof '", tokens[i], "' twice"));
        }
        asf_.root.order.push_back(dof);
      }
    } else if (key == "axis") {
      if (tokens.size() != 2 || !ParseAxisOrder(tokens[1], &asf_.root.axis_order)) {
        return file_.Error("expected an axis order such as XYZ for 'axis'");
      }
    } else if (key == "position") {
      if (!ParseVector3(tokens, 1, key, &root_position_, &message)) return file_.Error(message);
    } else if (key == "orientation") {
      if (!ParseVector3(tokens, 1, key, &root_orientation_, &message)) return file_.Error(message);
    } else {
      return file_.Error(absl::StrCat("unknown root keyword '", key, "'"));
    }
    return absl::OkStatus();
  }

  // `line` is the first line of a bone ("begin"); reads through its "end".
  absl::Status ParseBone(absl::string_view line) {
    if (line != "begin") return file_.Error(absl::StrCat("expected 'begin', got '", line, "'"));
    RawBone raw;
    raw.line = file_.line_number();
    raw.bone.axis_order = {CoordinateAxis::kX, CoordinateAxis::kY, CoordinateAxis::kZ};
    while (true) {
      if (!file_.NextLine(&line)) {
        return file_.ErrorAt(raw.line, "file ends inside this bone (truncated: no 'end')");
      }
      line = absl::StripAsciiWhitespace(line);
      if (line.empty() || line[0] == '#') continue;
      std::vector<absl::string_view> tokens = SplitWhitespace(line);
      const absl::string_view key = tokens[0];
      std::string message;
      if (key == "end") break;
      if (key[0] == ':' || key == "begin") {
        return file_.Error(absl::StrCat("'", key, "' inside a bone (truncated: no 'end')"));
      }
      if (key == "id") {
        if (tokens.size() != 2 || !ParseInt(tokens[1], &raw.bone.id)) {
          return file_.Error("expected one integer for 'id'");
        }
      } else if (key == "name") {
        if (tokens.size() != 2) return file_.Error("expected one name for 'name'");
        raw.bone.name = std::string(tokens[1]);
        raw.has_name = true;
      } else if (key == "direction") {
        if (tokens.size() != 4) {
          return file_.Error(
              absl::StrCat("expected 3 values for 'direction', got ", tokens.size() - 1));
        }
        if (!ParseVector3(tokens, 1, key, &raw.bone.direction, &message)) {
          return file_.Error(message);
        }
        raw.has_direction = true;
      } else if (key == "length") {
        if (tokens.size() != 2) {
          return file_.Error(
              absl::StrCat("expected 1 value for 'length', got ", tokens.size() - 1));
        }
        if (!ParseFiniteDouble(tokens[1], &raw.length)) {
          return file_.Error(absl::StrCat("'", tokens[1], "' is not a number (length)"));
        }
        if (raw.length < 0.0) return file_.Error("negative length");
        raw.has_length = true;
      } else if (key == "axis") {
        if (tokens.size() != 5) {
          return file_.Error(
              absl::StrCat("expected 3 angles and an order such as XYZ for 'axis', got ",
                           tokens.size() - 1, " values"));
        }
        if (!ParseVector3(tokens, 1, key, &raw.bone.axis_rad, &message)) {
          return file_.Error(message);
        }
        if (!ParseAxisOrder(tokens[4], &raw.bone.axis_order)) {
          return file_.Error(absl::StrCat("'", tokens[4], "' is not an axis order such as XYZ"));
        }
      } else if (key == "dof") {
        raw.bone.dofs.clear();
        raw.dof_line = file_.line_number();
        for (size_t i = 1; i < tokens.size(); ++i) {
          AsfDof dof;
          if (!ParseDof(tokens[i], &dof)) {
            return file_.Error(absl::StrCat("unknown dof '", tokens[i], "'"));
          }
          for (AsfDof seen : raw.bone.dofs) {
            if (seen == dof) return file_.Error(absl::StrCat("dof '", tokens[i], "' twice"));
          }
          raw.bone.dofs.push_back(dof);
        }
      } else if (key == "limits") {
        raw.limits_line = file_.line_number();
        if (absl::Status status = ParseLimits(tokens, &raw.raw_limits); !status.ok()) {
          return status;
        }
      } else if (key == "bodymass" || key == "cofmass") {
        // Dynamics data; not needed for kinematics.
      } else {
        return file_.Error(absl::StrCat("unknown bone keyword '", key, "'"));
      }
    }
    const int end_line = file_.line_number();
    if (!raw.has_name) return file_.ErrorAt(raw.line, "bone without 'name'");
    const std::string where = absl::StrCat("bone '", raw.bone.name, "' ");
    if (!raw.has_direction) return file_.ErrorAt(end_line, where + "has no 'direction'");
    if (!raw.has_length) return file_.ErrorAt(end_line, where + "has no 'length'");
    const double norm = raw.bone.direction.norm();
    if (norm == 0.0) return file_.ErrorAt(end_line, where + "has a zero direction");
    raw.bone.direction /= norm;
    if (!raw.raw_limits.empty() && raw.raw_limits.size() != raw.bone.dofs.size()) {
      return file_.ErrorAt(raw.limits_line,
                           absl::StrCat("expected ", raw.bone.dofs.size(), " limits for '",
                                        raw.bone.name, "', got ", raw.raw_limits.size()));
    }
    if (bone_index_.contains(raw.bone.name) || raw.bone.name == "root") {
      return file_.ErrorAt(raw.line, absl::StrCat("bone '", raw.bone.name, "' defined twice"));
    }
    bone_index_[raw.bone.name] = static_cast<int>(raw_bones_.size());
    raw_bones_.push_back(std::move(raw));
    return absl::OkStatus();
  }

  // "limits (-160.0 20.0)" and continuation lines "(-70.0 70.0)".
  absl::Status ParseLimits(const std::vector<absl::string_view>& first_tokens,
                           std::vector<std::pair<double, double>>* limits) {
    limits->clear();
    std::vector<double> numbers;
    auto take = [&](const std::vector<absl::string_view>& tokens, size_t from) -> absl::Status {
      for (size_t i = from; i < tokens.size(); ++i) {
        std::string token(tokens[i]);
        std::string cleaned;
        for (char c : token) {
          if (c != '(' && c != ')') cleaned.push_back(c);
        }
        if (cleaned.empty()) continue;
        double value = 0.0;
        if (!ParseFiniteDouble(cleaned, &value)) {
          return file_.Error(absl::StrCat("'", tokens[i], "' is not a number (limits)"));
        }
        numbers.push_back(value);
      }
      return absl::OkStatus();
    };
    if (absl::Status status = take(first_tokens, 1); !status.ok()) return status;
    absl::string_view line;
    while (file_.NextLine(&line)) {
      line = absl::StripAsciiWhitespace(line);
      if (!absl::StartsWith(line, "(")) {
        file_.UnreadLine();
        break;
      }
      if (absl::Status status = take(SplitWhitespace(line), 0); !status.ok()) return status;
    }
    if (numbers.size() % 2 != 0) {
      return file_.Error(absl::StrCat("limits need pairs of numbers, got ", numbers.size()));
    }
    for (size_t i = 0; i < numbers.size(); i += 2) limits->push_back({numbers[i], numbers[i + 1]});
    return absl::OkStatus();
  }

  absl::Status ParseHierarchy() {
    absl::string_view line;
    bool begun = false;
    const int start_line = file_.line_number();
    while (file_.NextLine(&line)) {
      line = absl::StripAsciiWhitespace(line);
      if (line.empty() || line[0] == '#') continue;
      std::vector<absl::string_view> tokens = SplitWhitespace(line);
      if (!begun) {
        if (tokens[0] != "begin") {
          return file_.Error(absl::StrCat("expected 'begin' after :hierarchy, got '", line, "'"));
        }
        begun = true;
        continue;
      }
      if (tokens[0] == "end") {
        has_hierarchy_ = true;
        return absl::OkStatus();
      }
      if (tokens[0][0] == ':') break;
      if (tokens.size() < 2) return file_.Error(absl::StrCat("'", tokens[0], "' has no children"));
      int parent = kAsfRoot;
      if (tokens[0] != "root") {
        auto it = bone_index_.find(tokens[0]);
        if (it == bone_index_.end()) {
          return file_.Error(absl::StrCat("unknown bone '", tokens[0], "' in :hierarchy"));
        }
        parent = it->second;
      }
      for (size_t i = 1; i < tokens.size(); ++i) {
        auto it = bone_index_.find(tokens[i]);
        if (it == bone_index_.end()) {
          return file_.Error(absl::StrCat("unknown bone '", tokens[i], "' in :hierarchy"));
        }
        if (parent_line_[it->second] != 0) {
          return file_.Error(absl::StrCat("bone '", tokens[i], "' already has a parent (line ",
                                          parent_line_[it->second], ")"));
        }
        raw_bones_[it->second].bone.parent = parent;
        parent_line_[it->second] = file_.line_number();
      }
    }
    return file_.ErrorAt(start_line, ":hierarchy has no 'end' (truncated file?)");
  }

  absl::StatusOr<AsfSkeleton> Finish() {
    if (raw_bones_.empty()) return file_.FileError("no bones (:bonedata)");
    if (!has_root_) return file_.FileError("no :root section");
    if (!has_hierarchy_) return file_.FileError("no :hierarchy section");
    asf_.length_to_m = kMetresPerInch / length_unit_;
    const double angle_to_rad = asf_.angles_in_degrees ? kDegreesToRadians : 1.0;
    const double length_to_m = asf_.length_to_m;
    asf_.root.position_m = root_position_ * length_to_m;
    asf_.root.orientation_rad = root_orientation_ * angle_to_rad;
    asf_.root.axis_rotation = EulerRotation(asf_.root.orientation_rad, asf_.root.axis_order);
    int value = static_cast<int>(asf_.root.order.size());
    for (size_t b = 0; b < raw_bones_.size(); ++b) {
      RawBone& raw = raw_bones_[b];
      if (parent_line_[b] == 0) {
        return file_.ErrorAt(raw.line,
                             absl::StrCat("bone '", raw.bone.name, "' is not in :hierarchy"));
      }
      AsfBone bone = std::move(raw.bone);
      bone.length_m = raw.length * length_to_m;
      bone.axis_rad *= angle_to_rad;
      bone.axis_rotation = EulerRotation(bone.axis_rad, bone.axis_order);
      for (size_t i = 0; i < raw.raw_limits.size(); ++i) {
        const double scale = IsRotation(bone.dofs[i]) ? angle_to_rad : length_to_m;
        bone.limits.push_back({raw.raw_limits[i].first * scale, raw.raw_limits[i].second * scale});
      }
      bone.first_value = value;
      value += static_cast<int>(bone.dofs.size());
      asf_.bones.push_back(std::move(bone));
    }
    asf_.value_count = value;
    // Breadth-first from the root; a bone not reached sits on a cycle.
    std::vector<int> frontier = {kAsfRoot};
    std::vector<bool> reached(asf_.bones.size(), false);
    while (!frontier.empty()) {
      std::vector<int> next;
      for (int parent : frontier) {
        for (size_t b = 0; b < asf_.bones.size(); ++b) {
          if (asf_.bones[b].parent == parent && !reached[b]) {
            reached[b] = true;
            asf_.topological_order.push_back(static_cast<int>(b));
            next.push_back(static_cast<int>(b));
          }
        }
      }
      frontier = std::move(next);
    }
    for (size_t b = 0; b < asf_.bones.size(); ++b) {
      if (!reached[b]) {
        return file_.ErrorAt(parent_line_[b], absl::StrCat("bone '", asf_.bones[b].name,
                                                           "' is not connected to the root"));
      }
    }
    return std::move(asf_);
  }

  TextFile file_;
  AsfSkeleton asf_;
  std::vector<RawBone> raw_bones_;
  absl::flat_hash_map<std::string, int> bone_index_;
  absl::flat_hash_map<int, int> parent_line_;  // bone -> :hierarchy line naming its parent
  double length_unit_ = 1.0;
  Eigen::Vector3d root_position_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d root_orientation_ = Eigen::Vector3d::Zero();
  bool has_root_ = false;
  bool has_hierarchy_ = false;
};

// Scale from AMC values to radians / metres for one dof.
double DofScale(AsfDof dof, double angle_to_rad, double length_to_m) {
  return IsRotation(dof) ? angle_to_rad : length_to_m;
}

}  // namespace

absl::Status AsfAmcOptions::Validate() const {
  if (!std::isfinite(rate_hz) || rate_hz <= 0.0) {
    return absl::InvalidArgumentError(absl::StrCat("rate_hz must be > 0, got ", rate_hz));
  }
  if (decimation < 1) {
    return absl::InvalidArgumentError(absl::StrCat("decimation must be >= 1, got ", decimation));
  }
  return absl::OkStatus();
}

int AsfSkeleton::FindBone(absl::string_view bone_name) const {
  for (size_t b = 0; b < bones.size(); ++b) {
    if (bones[b].name == bone_name) return static_cast<int>(b);
  }
  return -1;
}

absl::StatusOr<double> AsfSkeleton::BoneLengthM(absl::string_view bone_name) const {
  const int b = FindBone(bone_name);
  if (b < 0) {
    return absl::NotFoundError(absl::StrCat(path, ": no bone '", bone_name, "'"));
  }
  return bones[b].length_m;
}

absl::StatusOr<AsfSkeleton> ReadAsf(const std::string& path) {
  absl::StatusOr<TextFile> file = TextFile::Read(path);
  if (!file.ok()) return file.status();
  return AsfParser(*std::move(file)).Parse();
}

absl::StatusOr<std::vector<AmcFrame>> ReadAmc(const std::string& path, const AsfSkeleton& asf,
                                              std::vector<std::string>* warnings) {
  absl::StatusOr<TextFile> read = TextFile::Read(path);
  if (!read.ok()) return read.status();
  TextFile& file = *read;
  if (file.IsBlank()) return file.FileError("empty file");

  absl::flat_hash_map<std::string, int> index;  // "root" -> -1, bone name -> bone
  index["root"] = kAsfRoot;
  for (size_t b = 0; b < asf.bones.size(); ++b) index[asf.bones[b].name] = static_cast<int>(b);
  const int bone_count = static_cast<int>(asf.bones.size());

  double angle_to_rad = asf.angles_in_degrees ? kDegreesToRadians : 1.0;
  std::vector<AmcFrame> frames;
  std::vector<int> seen_line(bone_count + 1, 0);  // slot 0 = root, 1 + b = bone b
  int frame_line = 0;
  int truncated_line = 0;  // > 0: the file ends inside the last frame, on this line

  // A frame is complete when the root and every bone with dofs appeared.
  auto check_complete = [&]() -> absl::Status {
    if (frames.empty()) return absl::OkStatus();
    const bool root_needed = !asf.root.order.empty();
    if (root_needed && seen_line[0] == 0) {
      return file.ErrorAt(
          frame_line, absl::StrCat("frame ", frames.back().number, " has no values for 'root'"));
    }
    for (int b = 0; b < bone_count; ++b) {
      if (!asf.bones[b].dofs.empty() && seen_line[b + 1] == 0) {
        return file.ErrorAt(frame_line,
                            absl::StrCat("frame ", frames.back().number, " has no values for '",
                                         asf.bones[b].name, "' (truncated file?)"));
      }
    }
    return absl::OkStatus();
  };

  absl::string_view line;
  while (file.NextLine(&line)) {
    line = absl::StripAsciiWhitespace(line);
    if (line.empty() || line[0] == '#') continue;
    if (line[0] == ':') {
      if (!frames.empty()) {
        return file.Error(absl::StrCat("keyword '", line, "' after the first frame"));
      }
      const std::string keyword = absl::AsciiStrToUpper(line);
      if (keyword == ":DEGREES") angle_to_rad = kDegreesToRadians;
      if (keyword == ":RADIANS") angle_to_rad = 1.0;
      continue;  // :FULLY-SPECIFIED and others carry nothing we need
    }
    std::vector<absl::string_view> tokens = SplitWhitespace(line);
    int number = 0;
    if (tokens.size() == 1 && ParseInt(tokens[0], &number)) {
      if (absl::Status status = check_complete(); !status.ok()) return status;
      if (!frames.empty() && number != frames.back().number + 1) {
        return file.Error(absl::StrCat("frame ", number, " follows frame ", frames.back().number,
                                       " (frames must count up by one)"));
      }
      AmcFrame frame;
      frame.number = number;
      frame.values = Eigen::VectorXd::Zero(asf.value_count);
      frames.push_back(std::move(frame));
      std::fill(seen_line.begin(), seen_line.end(), 0);
      frame_line = file.line_number();
      continue;
    }
    // The file's last line, in a frame after the first: an unreadable line
    // there is where the file was cut off.
    const bool last_line = frames.size() > 1 && file.RestIsBlank();
    auto it = index.find(tokens[0]);
    if (it == index.end() && last_line) {
      truncated_line = file.line_number();
      break;
    }
    if (it == index.end()) {
      double ignored = 0.0;
      if (tokens.size() == 1 && ParseFiniteDouble(tokens[0], &ignored)) {
        return file.Error(absl::StrCat("'", tokens[0], "' is not a frame number"));
      }
      return file.Error(absl::StrCat("unknown bone '", tokens[0], "'"));
    }
    if (frames.empty()) {
      return file.Error(absl::StrCat("values for '", tokens[0], "' before the first frame number"));
    }
    const int bone = it->second;
    const int slot = bone + 1;
    if (seen_line[slot] != 0) {
      return file.Error(absl::StrCat("'", tokens[0], "' twice in frame ", frames.back().number,
                                     " (first on line ", seen_line[slot], ")"));
    }
    seen_line[slot] = file.line_number();
    const std::vector<AsfDof>& dofs = bone == kAsfRoot ? asf.root.order : asf.bones[bone].dofs;
    const int first = bone == kAsfRoot ? 0 : asf.bones[bone].first_value;
    const size_t got = tokens.size() - 1;
    if (got < dofs.size() && last_line) {
      truncated_line = file.line_number();  // the file ends inside this line
      break;
    }
    if (got != dofs.size()) {
      return file.Error(
          absl::StrCat("expected ", dofs.size(), " values for '", tokens[0], "', got ", got));
    }
    Eigen::VectorXd& values = frames.back().values;
    bool unreadable = false;
    for (size_t i = 0; i < dofs.size() && !unreadable; ++i) {
      double value = 0.0;
      if (!ParseFiniteDouble(tokens[i + 1], &value) && last_line) {
        unreadable = true;
        continue;
      }
      if (!ParseFiniteDouble(tokens[i + 1], &value)) {
        return file.Error(absl::StrCat("'", tokens[i + 1], "' is not a number (value ", i + 1,
                                       " of '", tokens[0], "')"));
      }
      values[first + static_cast<int>(i)] =
          value * DofScale(dofs[i], angle_to_rad, asf.length_to_m);
    }
    if (unreadable) {
      truncated_line = file.line_number();
      break;
    }
  }
  if (frames.empty()) return file.FileError("no frames");
  if (truncated_line == 0 && frames.size() > 1) {
    if (absl::Status status = check_complete(); !status.ok()) truncated_line = file.line_number();
  }
  if (truncated_line > 0) {
    // The file ends inside its last frame: keep the complete ones before it.
    if (warnings != nullptr) {
      warnings->push_back(absl::StrCat(path, ":", truncated_line, ": the last frame (",
                                       frames.back().number, ") is cut off; kept the ",
                                       frames.size() - 1, " complete frames before it"));
    }
    frames.pop_back();
    return frames;
  }
  if (absl::Status status = check_complete(); !status.ok()) return status;
  return frames;
}

motion::Positions AsfForwardKinematics(const AsfSkeleton& asf, const AmcFrame& frame) {
  const int bone_count = static_cast<int>(asf.bones.size());
  motion::Positions positions(3, 1 + bone_count);
  std::vector<Eigen::Matrix3d> rotations(bone_count);

  // (A4) the root.
  Eigen::Vector3d root_m = asf.root.position_m;
  Eigen::Vector3d root_angles_rad = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < asf.root.order.size(); ++i) {
    const AsfDof dof = asf.root.order[i];
    const int axis = static_cast<int>(DofAxis(dof));
    if (IsRotation(dof)) {
      root_angles_rad[axis] = frame.values[static_cast<int>(i)];
    } else {
      root_m[axis] = frame.values[static_cast<int>(i)];
    }
  }
  const Eigen::Matrix3d& root_c = asf.root.axis_rotation;
  const Eigen::Matrix3d root_rotation =
      root_c * EulerRotation(root_angles_rad, asf.root.axis_order) * root_c.transpose();
  positions.col(0) = root_m;

  for (int b : asf.topological_order) {
    const AsfBone& bone = asf.bones[b];
    Eigen::Matrix3d motion_rotation = Eigen::Matrix3d::Identity();  // M_b
    Eigen::Vector3d translation_m = Eigen::Vector3d::Zero();
    double extra_length_m = 0.0;
    for (size_t i = 0; i < bone.dofs.size(); ++i) {
      const double value = frame.values[bone.first_value + static_cast<int>(i)];
      const AsfDof dof = bone.dofs[i];
      if (IsRotation(dof)) {
        motion_rotation = AxisRotation(DofAxis(dof), value) * motion_rotation;
      } else if (dof == AsfDof::kL) {
        extra_length_m = value;
      } else {
        translation_m[static_cast<int>(DofAxis(dof))] = value;
      }
    }
    const Eigen::Matrix3d& parent_rotation =
        bone.parent == kAsfRoot ? root_rotation : rotations[bone.parent];
    const Eigen::Vector3d parent_end_m = positions.col(bone.parent + 1);  // root: column 0
    const Eigen::Matrix3d& c = bone.axis_rotation;
    // (A1) L = C·M·C⁻¹ (C is a rotation: C⁻¹ = Cᵀ), (A2) R = R_parent·L.
    rotations[b] = parent_rotation * (c * motion_rotation * c.transpose());
    // (A3) e = e_parent + R_parent·C·t + (ℓ + l)·R·d.
    positions.col(b + 1) = parent_end_m + parent_rotation * (c * translation_m) +
                           (bone.length_m + extra_length_m) * (rotations[b] * bone.direction);
  }
  return positions;
}

absl::StatusOr<skeleton::Skeleton> AsfFullSkeleton(const AsfSkeleton& asf) {
  std::vector<std::string> names = {"root"};
  std::vector<int> parents = {skeleton::kNoParent};
  for (const AsfBone& bone : asf.bones) {
    names.push_back(bone.name);
    parents.push_back(bone.parent + 1);  // kAsfRoot (-1) -> joint 0
  }
  absl::StatusOr<skeleton::Skeleton> full =
      skeleton::Skeleton::Create(absl::StrCat("asf:", FileStem(asf.path)), names, parents);
  if (!full.ok()) return full.status();
  absl::Status angles = full->SetAngles(skeleton::LowerLimbAngles(
      *full, "lhipjoint", "rhipjoint", "lowerback", "lfemur", "rfemur", "ltibia", "rtibia"));
  if (!angles.ok()) return angles;
  return full;
}

absl::StatusOr<std::vector<int>> AsfCmu21Columns(const AsfSkeleton& asf) {
  absl::StatusOr<skeleton::Skeleton> cmu21 = skeleton::BuiltIn("cmu21");
  if (!cmu21.ok()) return cmu21.status();
  std::vector<int> columns(cmu21->joint_count(), 0);
  for (const auto& [joint, bone] : Cmu21Bones()) {
    const int j = cmu21->FindJoint(joint);
    if (j == skeleton::kNoJoint) {
      return absl::InternalError(absl::StrCat("cmu21 has no joint '", joint, "'"));
    }
    if (bone[0] == '\0') {
      columns[j] = 0;
      continue;
    }
    const int b = asf.FindBone(bone);
    if (b < 0) {
      return absl::InvalidArgumentError(
          absl::StrCat(asf.path, ": no bone '", bone, "', needed for the cmu21 joint ", joint));
    }
    columns[j] = b + 1;
  }
  return columns;
}

const std::vector<std::string>& BonesAbsentFromCmuBvh() {
  // 02_01.bvh: Spine1 -> Neck and LeftHand -> LeftFingerBase have OFFSET 0 0 0.
  static const auto* const kBones = new std::vector<std::string>{"thorax", "lwrist", "rwrist"};
  return *kBones;
}

absl::StatusOr<motion::Recording> ReadAsfAmc(const std::string& asf_path,
                                             const std::string& amc_path,
                                             const AsfAmcOptions& options) {
  if (absl::Status status = options.Validate(); !status.ok()) return status;
  absl::StatusOr<AsfSkeleton> asf = ReadAsf(asf_path);
  if (!asf.ok()) return asf.status();
  if (options.match_cmu_bvh) {
    for (const std::string& name : BonesAbsentFromCmuBvh()) {
      const int b = asf->FindBone(name);
      if (b >= 0) asf->bones[b].length_m = 0.0;
    }
  }
  motion::Recording recording;
  absl::StatusOr<std::vector<AmcFrame>> frames = ReadAmc(amc_path, *asf, &recording.warnings);
  if (!frames.ok()) return frames.status();

  std::vector<int> columns;
  if (options.skeleton == SkeletonChoice::kCmu21) {
    absl::StatusOr<skeleton::Skeleton> cmu21 = skeleton::BuiltIn("cmu21");
    if (!cmu21.ok()) return cmu21.status();
    absl::StatusOr<std::vector<int>> map = AsfCmu21Columns(*asf);
    if (!map.ok()) return map.status();
    recording.skeleton = *std::move(cmu21);
    columns = *std::move(map);
  } else {
    absl::StatusOr<skeleton::Skeleton> full = AsfFullSkeleton(*asf);
    if (!full.ok()) return full.status();
    recording.skeleton = *std::move(full);
    for (int j = 0; j < recording.skeleton.joint_count(); ++j) columns.push_back(j);
  }
  recording.nominal_rate_hz = options.rate_hz / options.decimation;
  recording.source = absl::StrCat(asf_path, "+", amc_path);
  const int joint_count = static_cast<int>(columns.size());
  recording.frames.reserve(frames->size() / options.decimation + 1);
  for (size_t k = 0; k < frames->size(); k += options.decimation) {
    const motion::Positions all = AsfForwardKinematics(*asf, (*frames)[k]);
    motion::Frame frame = motion::Frame::Zero(
        joint_count, motion::UniformTimeUs(static_cast<int64_t>(k), options.rate_hz));
    for (int j = 0; j < joint_count; ++j) frame.positions_m.col(j) = all.col(columns[j]);
    recording.frames.push_back(std::move(frame));
  }
  return recording;
}

}  // namespace mocap::io
