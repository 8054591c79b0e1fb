#include "core/io/bvh_reader.h"

#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/strip.h"
#include "core/io/axis_rotation.h"
#include "core/io/text_file.h"
#include "core/skeleton/builtin.h"

namespace mocap::io {
namespace {

// cmu21 joint -> 3dsMax-friendly CMU conversion joint (131_01_3dsmax.bvh).
const std::vector<std::pair<const char*, const char*>>& Cmu21To3dsMax() {
  static const auto* const kTable = new std::vector<std::pair<const char*, const char*>>{
      {"Hips", "Hips"},
      {"LeftUpLeg", "LeftHip"},
      {"LeftLeg", "LeftKnee"},
      {"LeftFoot", "LeftAnkle"},
      {"LeftToeBase", "LeftToe"},
      {"RightUpLeg", "RightHip"},
      {"RightLeg", "RightKnee"},
      {"RightFoot", "RightAnkle"},
      {"RightToeBase", "RightToe"},
      {"Spine", "Chest"},
      {"Spine1", "Chest2"},
      {"Neck1", "Neck"},
      {"Head", "Head"},
      {"LeftArm", "LeftShoulder"},
      {"LeftForeArm", "LeftElbow"},
      {"LeftHand", "LeftWrist"},
      {"LeftHandIndex1", "LFingers"},
      {"RightArm", "RightShoulder"},
      {"RightForeArm", "RightElbow"},
      {"RightHand", "RightWrist"},
      {"RightHandIndex1", "RFingers"},
  };
  return *kTable;
}

bool ParseChannel(absl::string_view token, BvhChannel* channel) {
  const std::string lower = absl::AsciiStrToLower(token);
  if (lower == "xposition")
    *channel = BvhChannel::kXposition;
  else if (lower == "yposition")
    *channel = BvhChannel::kYposition;
  else if (lower == "zposition")
    *channel = BvhChannel::kZposition;
  else if (lower == "xrotation")
    *channel = BvhChannel::kXrotation;
  else if (lower == "yrotation")
    *channel = BvhChannel::kYrotation;
  else if (lower == "zrotation")
    *channel = BvhChannel::kZrotation;
  else
    return false;
  return true;
}

struct Token {
  absl::string_view text;
  int line = 0;
};

class BvhParser {
 public:
  explicit BvhParser(TextFile file) : file_(std::move(file)) {}

  absl::StatusOr<BvhFile> Parse() {
    if (file_.IsBlank()) return file_.FileError("empty file");
    bvh_.path = file_.path();
    // Tokens of the HIERARCHY part, up to the MOTION line.
    absl::string_view line;
    bool found_motion = false;
    while (file_.NextLine(&line)) {
      std::vector<absl::string_view> words = SplitWhitespace(line);
      if (!words.empty() && words[0] == "MOTION") {
        found_motion = true;
        break;
      }
      for (absl::string_view word : words) tokens_.push_back({word, file_.line_number()});
    }
    if (absl::Status status = ParseHierarchy(); !status.ok()) return status;
    if (!found_motion) return file_.Error("no MOTION section (truncated file?)");
    if (absl::Status status = ParseMotion(); !status.ok()) return status;
    return std::move(bvh_);
  }

 private:
  bool AtEnd() const { return next_ >= tokens_.size(); }
  int LastLine() const { return tokens_.empty() ? file_.line_number() : tokens_.back().line; }

  absl::Status Expect(absl::string_view what) {
    if (AtEnd()) {
      return file_.ErrorAt(
          LastLine(), absl::StrCat("HIERARCHY ends where '", what, "' was expected (truncated?)"));
    }
    const Token& token = tokens_[next_];
    if (token.text != what) {
      return file_.ErrorAt(token.line,
                           absl::StrCat("expected '", what, "', got '", token.text, "'"));
    }
    ++next_;
    return absl::OkStatus();
  }

  absl::Status ParseHierarchy() {
    if (absl::Status status = Expect("HIERARCHY"); !status.ok()) return status;
    if (absl::Status status = Expect("ROOT"); !status.ok()) return status;
    if (absl::Status status = ParseJoint(skeleton::kNoParent, false); !status.ok()) return status;
    if (!AtEnd()) {
      const Token& token = tokens_[next_];
      if (token.text == "ROOT") {
        return file_.ErrorAt(token.line, "a second ROOT: only one skeleton per file is supported");
      }
      return file_.ErrorAt(token.line, absl::StrCat("unexpected '", token.text,
                                                    "' after the ROOT joint's closing '}'"));
    }
    return absl::OkStatus();
  }

  // After ROOT / JOINT / End: name (not for End Site), '{', body, '}'.
  absl::Status ParseJoint(int parent, bool end_site) {
    BvhJoint joint;
    joint.parent = parent;
    joint.end_site = end_site;
    if (end_site) {
      if (absl::Status status = Expect("Site"); !status.ok()) return status;
      const std::string base = absl::StrCat(bvh_.joints[parent].name, "_End");
      joint.name = base;
      for (int copy = 2; FindName(joint.name); ++copy) joint.name = absl::StrCat(base, copy);
    } else {
      if (AtEnd()) return file_.ErrorAt(LastLine(), "joint name missing (truncated?)");
      joint.name = std::string(tokens_[next_].text);
      if (FindName(joint.name)) {
        return file_.ErrorAt(tokens_[next_].line, absl::StrCat("joint '", joint.name, "' twice"));
      }
      ++next_;
    }
    const int start_line = tokens_[next_ - 1].line;
    if (absl::Status status = Expect("{"); !status.ok()) return status;
    const int index = static_cast<int>(bvh_.joints.size());
    bvh_.joints.push_back(joint);
    bool has_offset = false;
    while (true) {
      if (AtEnd()) {
        return file_.ErrorAt(start_line, absl::StrCat("joint '", joint.name,
                                                      "' has no closing '}' (truncated file?)"));
      }
      const Token token = tokens_[next_++];
      if (token.text == "}") break;
      if (token.text == "OFFSET") {
        for (int i = 0; i < 3; ++i) {
          if (AtEnd() || tokens_[next_].line != token.line) {
            return file_.ErrorAt(token.line, absl::StrCat("expected 3 values for OFFSET of '",
                                                          joint.name, "', got ", i));
          }
          const Token& value = tokens_[next_++];
          if (!ParseFiniteDouble(value.text, &bvh_.joints[index].offset[i])) {
            return file_.ErrorAt(
                value.line,
                absl::StrCat("'", value.text, "' is not a number (OFFSET of '", joint.name, "')"));
          }
        }
        if (!AtEnd() && tokens_[next_].line == token.line) {
          return file_.ErrorAt(token.line, absl::StrCat("expected 3 values for OFFSET of '",
                                                        joint.name, "', got more"));
        }
        has_offset = true;
      } else if (token.text == "CHANNELS") {
        if (end_site) return file_.ErrorAt(token.line, "an End Site has no CHANNELS");
        int count = 0;
        if (AtEnd() || !ParseInt(tokens_[next_].text, &count) || count < 0 || count > 6) {
          return file_.ErrorAt(token.line, "CHANNELS needs a count from 0 to 6");
        }
        ++next_;
        std::vector<BvhChannel>& channels = bvh_.joints[index].channels;
        channels.clear();
        for (int i = 0; i < count; ++i) {
          BvhChannel channel;
          if (AtEnd() || tokens_[next_].line != token.line) {
            return file_.ErrorAt(token.line, absl::StrCat("CHANNELS of '", joint.name, "' says ",
                                                          count, ", lists ", i));
          }
          if (!ParseChannel(tokens_[next_].text, &channel)) {
            return file_.ErrorAt(token.line,
                                 absl::StrCat("unknown channel '", tokens_[next_].text, "'"));
          }
          for (BvhChannel seen : channels) {
            if (seen == channel) {
              return file_.ErrorAt(token.line,
                                   absl::StrCat("channel '", tokens_[next_].text, "' twice"));
            }
          }
          channels.push_back(channel);
          ++next_;
        }
        if (!AtEnd() && tokens_[next_].line == token.line) {
          return file_.ErrorAt(token.line, absl::StrCat("CHANNELS of '", joint.name, "' says ",
                                                        count, ", lists more"));
        }
        bvh_.joints[index].first_channel = bvh_.channel_count;
        bvh_.channel_count += count;
      } else if (token.text == "JOINT") {
        if (end_site) return file_.ErrorAt(token.line, "an End Site has no children");
        if (absl::Status status = ParseJoint(index, false); !status.ok()) return status;
      } else if (token.text == "End") {
        if (end_site) return file_.ErrorAt(token.line, "an End Site has no children");
        if (absl::Status status = ParseJoint(index, true); !status.ok()) return status;
      } else {
        return file_.ErrorAt(token.line,
                             absl::StrCat("unknown keyword '", token.text, "' in HIERARCHY"));
      }
    }
    if (!has_offset) {
      return file_.ErrorAt(start_line, absl::StrCat("joint '", joint.name, "' has no OFFSET"));
    }
    return absl::OkStatus();
  }

  bool FindName(const std::string& name) const {
    for (const BvhJoint& joint : bvh_.joints) {
      if (joint.name == name) return true;
    }
    return false;
  }

  // Next non-blank line's tokens, false at the end of the file.
  bool NextTokens(std::vector<absl::string_view>* tokens) {
    absl::string_view line;
    while (file_.NextLine(&line)) {
      *tokens = SplitWhitespace(line);
      if (!tokens->empty()) return true;
    }
    return false;
  }

  absl::Status ParseMotion() {
    std::vector<absl::string_view> tokens;
    // "Frames: N"
    if (!NextTokens(&tokens)) return file_.Error("no 'Frames:' after MOTION (truncated file?)");
    int frame_count = 0;
    if (tokens.size() != 2 || tokens[0] != "Frames:" || !ParseInt(tokens[1], &frame_count) ||
        frame_count < 0) {
      return file_.Error("expected 'Frames: <count>'");
    }
    // "Frame Time: T"
    if (!NextTokens(&tokens)) return file_.Error("no 'Frame Time:' (truncated file?)");
    if (tokens.size() != 3 || tokens[0] != "Frame" || tokens[1] != "Time:" ||
        !ParseFiniteDouble(tokens[2], &bvh_.frame_time_s) || bvh_.frame_time_s <= 0.0) {
      return file_.Error("expected 'Frame Time: <seconds > 0>'");
    }
    if (frame_count == 0) return file_.Error("no frames ('Frames: 0')");
    bvh_.values.resize(bvh_.channel_count, frame_count);
    for (int k = 0; k < frame_count; ++k) {
      const bool read = NextTokens(&tokens);
      // The file cut off after k complete frames (inside frame k's line, or
      // before it): keep those, with a warning.
      const bool cut_short =
          read && static_cast<int>(tokens.size()) < bvh_.channel_count && file_.RestIsBlank();
      bool unreadable = false;
      for (size_t c = 0; read && c < tokens.size() && file_.RestIsBlank(); ++c) {
        double ignored = 0.0;
        unreadable = unreadable || !ParseFiniteDouble(tokens[c], &ignored);
      }
      if (k > 0 && (!read || cut_short || unreadable)) {
        bvh_.warnings.push_back(absl::StrCat(
            file_.path(), ":", file_.line_number(), ": the file ends inside frame ", k, " of ",
            frame_count, " (cut off); kept the ", k, " complete frames before it"));
        bvh_.values.conservativeResize(Eigen::NoChange, k);
        break;
      }
      if (!read) {
        return file_.Error(
            absl::StrCat("file ends after ", k, " of ", frame_count, " frames (truncated file?)"));
      }
      if (static_cast<int>(tokens.size()) != bvh_.channel_count) {
        return file_.Error(absl::StrCat("expected ", bvh_.channel_count, " values in frame ", k,
                                        ", got ", tokens.size()));
      }
      for (int c = 0; c < bvh_.channel_count; ++c) {
        if (!ParseFiniteDouble(tokens[c], &bvh_.values(c, k))) {
          return file_.Error(absl::StrCat("'", tokens[c], "' is not a number (value ", c + 1,
                                          " of frame ", k, ")"));
        }
      }
    }
    if (bvh_.warnings.empty() && NextTokens(&tokens)) {
      return file_.Error(absl::StrCat("more frames than 'Frames: ", frame_count, "'"));
    }
    return absl::OkStatus();
  }

  TextFile file_;
  BvhFile bvh_;
  std::vector<Token> tokens_;
  size_t next_ = 0;
};

}  // namespace

absl::Status BvhOptions::Validate() const {
  if (!std::isfinite(scale_to_m) || scale_to_m <= 0.0) {
    return absl::InvalidArgumentError(absl::StrCat("scale_to_m must be > 0, got ", scale_to_m));
  }
  if (skip_frames < 0) {
    return absl::InvalidArgumentError(absl::StrCat("skip_frames must be >= 0, got ", skip_frames));
  }
  if (decimation < 1) {
    return absl::InvalidArgumentError(absl::StrCat("decimation must be >= 1, got ", decimation));
  }
  return absl::OkStatus();
}

int BvhFile::FindJoint(absl::string_view joint_name) const {
  for (size_t j = 0; j < joints.size(); ++j) {
    if (joints[j].name == joint_name) return static_cast<int>(j);
  }
  return skeleton::kNoJoint;
}

absl::StatusOr<BvhFile> ReadBvhFile(const std::string& path) {
  absl::StatusOr<TextFile> file = TextFile::Read(path);
  if (!file.ok()) return file.status();
  return BvhParser(*std::move(file)).Parse();
}

motion::Positions BvhForwardKinematics(const BvhFile& bvh, int frame, double scale_to_m) {
  const int joint_count = static_cast<int>(bvh.joints.size());
  motion::Positions positions(3, joint_count);
  std::vector<Eigen::Matrix3d> rotations(joint_count);
  for (int j = 0; j < joint_count; ++j) {  // file order: parents first
    const BvhJoint& joint = bvh.joints[j];
    Eigen::Vector3d translation = joint.offset;
    Eigen::Matrix3d local = Eigen::Matrix3d::Identity();
    for (size_t c = 0; c < joint.channels.size(); ++c) {
      const double value = bvh.values(joint.first_channel + static_cast<int>(c), frame);
      switch (joint.channels[c]) {
        case BvhChannel::kXposition:
          translation.x() += value;
          break;
        case BvhChannel::kYposition:
          translation.y() += value;
          break;
        case BvhChannel::kZposition:
          translation.z() += value;
          break;
        case BvhChannel::kXrotation:  // (B1) intrinsic: multiply on the right
          local = local * AxisRotation(CoordinateAxis::kX, value * kDegreesToRadians);
          break;
        case BvhChannel::kYrotation:
          local = local * AxisRotation(CoordinateAxis::kY, value * kDegreesToRadians);
          break;
        case BvhChannel::kZrotation:
          local = local * AxisRotation(CoordinateAxis::kZ, value * kDegreesToRadians);
          break;
      }
    }
    if (joint.parent == skeleton::kNoParent) {
      rotations[j] = local;
      positions.col(j) = scale_to_m * translation;
    } else {
      // (B2), (B3)
      rotations[j] = rotations[joint.parent] * local;
      positions.col(j) =
          positions.col(joint.parent) + scale_to_m * (rotations[joint.parent] * translation);
    }
  }
  return positions;
}

absl::StatusOr<skeleton::Skeleton> BvhFullSkeleton(const BvhFile& bvh) {
  std::vector<std::string> names;
  std::vector<int> parents;
  for (const BvhJoint& joint : bvh.joints) {
    names.push_back(joint.name);
    parents.push_back(joint.parent);
  }
  absl::StatusOr<skeleton::Skeleton> full =
      skeleton::Skeleton::Create(absl::StrCat("bvh:", FileStem(bvh.path)), names, parents);
  if (!full.ok()) return full.status();
  const bool motion_builder = full->FindJoint("LeftUpLeg") != skeleton::kNoJoint;
  absl::Status angles = motion_builder ? full->SetAngles(skeleton::LowerLimbAngles(
                                             *full, "LeftUpLeg", "RightUpLeg", "Spine", "LeftLeg",
                                             "RightLeg", "LeftFoot", "RightFoot"))
                                       : full->SetAngles(skeleton::LowerLimbAngles(
                                             *full, "LeftHip", "RightHip", "Chest", "LeftKnee",
                                             "RightKnee", "LeftAnkle", "RightAnkle"));
  if (!angles.ok()) return angles;
  return full;
}

absl::StatusOr<std::vector<int>> BvhCmu21Joints(const BvhFile& bvh) {
  absl::StatusOr<skeleton::Skeleton> cmu21 = skeleton::BuiltIn("cmu21");
  if (!cmu21.ok()) return cmu21.status();
  // MotionBuilder names: the cmu21 names themselves.
  std::vector<int> joints(cmu21->joint_count(), skeleton::kNoJoint);
  std::vector<std::string> missing_motion_builder;
  for (int j = 0; j < cmu21->joint_count(); ++j) {
    joints[j] = bvh.FindJoint(cmu21->joint_names()[j]);
    if (joints[j] == skeleton::kNoJoint) missing_motion_builder.push_back(cmu21->joint_names()[j]);
  }
  if (missing_motion_builder.empty()) return joints;
  std::vector<std::string> missing_3dsmax;
  for (const auto& [target, source] : Cmu21To3dsMax()) {
    const int j = cmu21->FindJoint(target);
    joints[j] = bvh.FindJoint(source);
    if (joints[j] == skeleton::kNoJoint) missing_3dsmax.push_back(source);
  }
  if (missing_3dsmax.empty()) return joints;
  return absl::InvalidArgumentError(
      absl::StrCat(bvh.path, ": cannot map to cmu21: no joints named ",
                   absl::StrJoin(missing_motion_builder, ", "), " (MotionBuilder names) nor ",
                   absl::StrJoin(missing_3dsmax, ", "), " (3dsMax names)"));
}

absl::StatusOr<motion::Recording> ReadBvh(const std::string& path, const BvhOptions& options) {
  if (absl::Status status = options.Validate(); !status.ok()) return status;
  absl::StatusOr<BvhFile> bvh = ReadBvhFile(path);
  if (!bvh.ok()) return bvh.status();
  if (options.skip_frames >= bvh->frame_count()) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": skip_frames ", options.skip_frames,
                                                   " leaves none of ", bvh->frame_count(),
                                                   " frames"));
  }
  motion::Recording recording;
  recording.warnings = bvh->warnings;
  std::vector<int> joints;
  if (options.skeleton == SkeletonChoice::kCmu21) {
    absl::StatusOr<skeleton::Skeleton> cmu21 = skeleton::BuiltIn("cmu21");
    if (!cmu21.ok()) return cmu21.status();
    absl::StatusOr<std::vector<int>> map = BvhCmu21Joints(*bvh);
    if (!map.ok()) return map.status();
    recording.skeleton = *std::move(cmu21);
    joints = *std::move(map);
  } else {
    absl::StatusOr<skeleton::Skeleton> full = BvhFullSkeleton(*bvh);
    if (!full.ok()) return full.status();
    recording.skeleton = *std::move(full);
    for (int j = 0; j < recording.skeleton.joint_count(); ++j) joints.push_back(j);
  }
  const double rate_hz = 1.0 / bvh->frame_time_s;
  recording.nominal_rate_hz = rate_hz / options.decimation;
  recording.source = path;
  const int joint_count = static_cast<int>(joints.size());
  for (int k = options.skip_frames; k < bvh->frame_count(); k += options.decimation) {
    const motion::Positions all = BvhForwardKinematics(*bvh, k, options.scale_to_m);
    motion::Frame frame = motion::Frame::Zero(
        joint_count,
        std::llround(static_cast<double>(k - options.skip_frames) * bvh->frame_time_s * 1e6));
    for (int j = 0; j < joint_count; ++j) frame.positions_m.col(j) = all.col(joints[j]);
    recording.frames.push_back(std::move(frame));
  }
  return recording;
}

}  // namespace mocap::io
