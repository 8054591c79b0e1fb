#include "core/io/azure_kinect_json_reader.h"

#include <cmath>
#include <limits>
#include <set>
#include <string>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "core/io/json_value.h"
#include "core/io/median_rate.h"
#include "core/io/text_file.h"
#include "core/skeleton/builtin.h"

namespace mocap::io {
namespace {

absl::Status ErrorAt(const std::string& path, const JsonValue& value, absl::string_view problem) {
  return absl::InvalidArgumentError(absl::StrCat(path, ":", value.line(), ": ", problem));
}

// Confidence of a k4abt_joint_confidence_level_t.
double ConfidenceOfLevel(int level) {
  switch (level) {
    case 0:
      return 0.0;
    case 1:
      return 0.5;
    default:
      return 1.0;
  }
}

}  // namespace

absl::Status AzureKinectJsonOptions::Validate() const {
  if (body_id < -1) {
    return absl::InvalidArgumentError(absl::StrCat("body_id must be >= 0, got ", body_id));
  }
  return absl::OkStatus();
}

absl::StatusOr<motion::Recording> ReadAzureKinectJson(const std::string& path,
                                                      const AzureKinectJsonOptions& options) {
  if (absl::Status status = options.Validate(); !status.ok()) return status;
  std::string text;
  {
    absl::StatusOr<TextFile> file = TextFile::Read(path);
    if (!file.ok()) return file.status();
    if (file->IsBlank()) return file->FileError("empty file");
    absl::string_view line;
    while (file->NextLine(&line)) absl::StrAppend(&text, line, "\n");
  }
  absl::StatusOr<JsonValue> document = ParseJson(text, path);
  if (!document.ok()) return document.status();
  if (!document->is_object()) {
    return ErrorAt(path, *document, "expected an object with a \"frames\" array");
  }
  absl::StatusOr<skeleton::Skeleton> azure = skeleton::BuiltIn("azure_kinect");
  if (!azure.ok()) return azure.status();
  const int joint_count = azure->joint_count();

  if (const JsonValue* names = document->Find("joint_names"); names != nullptr) {
    if (!names->is_array() || static_cast<int>(names->items().size()) != joint_count) {
      return ErrorAt(path, *names,
                     absl::StrCat("\"joint_names\" must list the ", joint_count, " k4abt joints"));
    }
  }
  const JsonValue* frames = document->Find("frames");
  if (frames == nullptr) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": no \"frames\" array"));
  }
  if (!frames->is_array()) {
    return ErrorAt(path, *frames,
                   absl::StrCat("\"frames\" is ", frames->TypeName(), ", expected an array"));
  }

  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  motion::Recording recording;
  recording.source = path;
  int body_id = options.body_id;
  std::set<int> other_ids;
  int frames_with_body = 0;
  for (const JsonValue& item : frames->items()) {
    if (!item.is_object()) return ErrorAt(path, item, "a frame must be an object");
    const JsonValue* time = item.Find("timestamp_usec");
    if (time == nullptr || !time->is_number()) {
      return ErrorAt(path, item, "a frame without a numeric \"timestamp_usec\"");
    }
    const JsonValue* bodies = item.Find("bodies");
    if (bodies == nullptr || !bodies->is_array()) {
      return ErrorAt(path, item, "a frame without a \"bodies\" array");
    }
    motion::Frame frame =
        motion::Frame::Zero(joint_count, static_cast<int64_t>(std::llround(time->number())));
    if (!recording.frames.empty() &&
        frame.capture_time_us <= recording.frames.back().capture_time_us) {
      return ErrorAt(path, *time,
                     absl::StrCat("timestamp_usec ", frame.capture_time_us, " does not increase"));
    }
    frame.positions_m.setConstant(kNaN);
    frame.confidence.setZero();
    for (const JsonValue& body : bodies->items()) {
      const JsonValue* id = body.Find("body_id");
      if (id == nullptr || !id->is_number()) {
        return ErrorAt(path, body, "a body without a numeric \"body_id\"");
      }
      const int this_id = static_cast<int>(id->number());
      if (body_id < 0) body_id = this_id;
      if (this_id != body_id) {
        other_ids.insert(this_id);
        continue;
      }
      const JsonValue* positions = body.Find("joint_positions");
      if (positions == nullptr || !positions->is_array() ||
          static_cast<int>(positions->items().size()) != joint_count) {
        return ErrorAt(path, body,
                       absl::StrCat("\"joint_positions\" must hold ", joint_count, " [x, y, z]"));
      }
      const JsonValue* levels = body.Find("confidence_level");
      if (levels != nullptr &&
          (!levels->is_array() || static_cast<int>(levels->items().size()) != joint_count)) {
        return ErrorAt(path, *levels,
                       absl::StrCat("\"confidence_level\" must hold ", joint_count, " levels"));
      }
      for (int j = 0; j < joint_count; ++j) {
        const JsonValue& xyz = positions->items()[j];
        if (!xyz.is_array() || xyz.items().size() != 3 || !xyz.items()[0].is_number() ||
            !xyz.items()[1].is_number() || !xyz.items()[2].is_number()) {
          return ErrorAt(path, xyz,
                         absl::StrCat("joint ", azure->joint_names()[j],
                                      ": expected [x, y, z] in millimetres"));
        }
        frame.positions_m(0, j) = xyz.items()[0].number() * 1e-3;
        frame.positions_m(1, j) = -xyz.items()[1].number() * 1e-3;
        frame.positions_m(2, j) = -xyz.items()[2].number() * 1e-3;
        double confidence = 1.0;
        if (levels != nullptr) {
          const JsonValue& level = levels->items()[j];
          if (!level.is_number() || level.number() < 0 || level.number() > 3 ||
              level.number() != std::floor(level.number())) {
            return ErrorAt(path, level,
                           absl::StrCat("joint ", azure->joint_names()[j],
                                        ": a confidence level is 0, 1, 2 or 3"));
          }
          confidence = ConfidenceOfLevel(static_cast<int>(level.number()));
        }
        frame.confidence[j] = confidence;
        if (confidence == 0.0) frame.positions_m.col(j).setConstant(kNaN);
      }
      ++frames_with_body;
    }
    recording.frames.push_back(std::move(frame));
  }
  if (recording.frames.empty()) return ErrorAt(path, *frames, "\"frames\" is empty");
  if (frames_with_body == 0) {
    return absl::InvalidArgumentError(
        options.body_id >= 0
            ? absl::StrCat(path, ": no frame has body_id ", options.body_id,
                           other_ids.empty()
                               ? ""
                               : absl::StrCat(" (ids: ", absl::StrJoin(other_ids, ", "), ")"))
            : absl::StrCat(path, ": no frame has a body"));
  }
  if (!other_ids.empty() && options.body_id < 0) {
    recording.warnings.push_back(
        absl::StrCat(path, ": read body_id ", body_id, "; the file also has ",
                     absl::StrJoin(other_ids, ", "), " (--body_id chooses)"));
  }
  recording.nominal_rate_hz = MedianRateHz(recording.frames);
  recording.skeleton = *std::move(azure);
  return recording;
}

}  // namespace mocap::io
