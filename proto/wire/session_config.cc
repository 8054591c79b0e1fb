#include "proto/wire/session_config.h"

#include <cmath>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "core/pipeline/sensor_profile.h"
#include "core/skeleton/builtin.h"
#include "proto/wire/status_conversion.h"

namespace mocap::wire {

absl::StatusOr<pipeline::Method> MethodFromProto(v1::Method method) {
  switch (method) {
    case v1::METHOD_RAW:
      return pipeline::Method::kRaw;
    case v1::METHOD_KF:
      return pipeline::Method::kKalman;
    case v1::METHOD_EKF:
      return pipeline::Method::kExtendedKalman;
    case v1::METHOD_UKF:
      return pipeline::Method::kUnscentedKalman;
    case v1::METHOD_TKF:
      return pipeline::Method::kTobit;
    case v1::METHOD_TKF_PLUS_DE:
      return pipeline::Method::kTobitPlusDe;
    case v1::METHOD_TKF_U_DE:
      return pipeline::Method::kTobitUniformDe;
    case v1::METHOD_TKF_G_DE:
      return pipeline::Method::kTobitGaussianDe;
    case v1::METHOD_DEFAULT:
      return pipeline::Method::kDefault;
    case v1::METHOD_ONE_EURO:
      return pipeline::Method::kOneEuro;
    case v1::METHOD_KF_PROJECTION:
      return pipeline::Method::kKalmanProjection;
    default:
      break;
  }
  return absl::InvalidArgumentError(
      absl::StrCat("SessionOpen.method: unknown method value ", static_cast<int>(method)));
}

v1::Method MethodToProto(pipeline::Method method) {
  switch (method) {
    case pipeline::Method::kRaw:
      return v1::METHOD_RAW;
    case pipeline::Method::kKalman:
      return v1::METHOD_KF;
    case pipeline::Method::kExtendedKalman:
      return v1::METHOD_EKF;
    case pipeline::Method::kUnscentedKalman:
      return v1::METHOD_UKF;
    case pipeline::Method::kTobit:
      return v1::METHOD_TKF;
    case pipeline::Method::kTobitPlusDe:
      return v1::METHOD_TKF_PLUS_DE;
    case pipeline::Method::kTobitUniformDe:
      return v1::METHOD_TKF_U_DE;
    case pipeline::Method::kTobitGaussianDe:
      return v1::METHOD_TKF_G_DE;
    case pipeline::Method::kDefault:
      return v1::METHOD_DEFAULT;
    case pipeline::Method::kOneEuro:
      return v1::METHOD_ONE_EURO;
    case pipeline::Method::kKalmanProjection:
      return v1::METHOD_KF_PROJECTION;
  }
  return v1::METHOD_UNSPECIFIED;
}

absl::StatusOr<pipeline::BoneLengthSource> BoneLengthSourceFromProto(v1::BoneLengthSource source) {
  switch (source) {
    case v1::BONE_LENGTHS_FROM_RAW:
      return pipeline::BoneLengthSource::kFromRaw;
    case v1::BONE_LENGTHS_FROM_FILTER:
      return pipeline::BoneLengthSource::kFromFilter;
    case v1::BONE_LENGTHS_GIVEN:
      return pipeline::BoneLengthSource::kGiven;
    default:
      break;
  }
  return absl::InvalidArgumentError(absl::StrCat(
      "SessionOpen.bone_lengths: unknown bone-length source value ", static_cast<int>(source)));
}

v1::BoneLengthSource BoneLengthSourceToProto(pipeline::BoneLengthSource source) {
  switch (source) {
    case pipeline::BoneLengthSource::kFromRaw:
      return v1::BONE_LENGTHS_FROM_RAW;
    case pipeline::BoneLengthSource::kFromFilter:
      return v1::BONE_LENGTHS_FROM_FILTER;
    case pipeline::BoneLengthSource::kGiven:
      return v1::BONE_LENGTHS_GIVEN;
  }
  return v1::BONE_LENGTHS_UNSPECIFIED;
}

absl::StatusOr<SessionConfig> SessionConfigFromProto(const v1::SessionOpen& open,
                                                     const OpenDefaults& defaults) {
  SessionConfig config;
  absl::StatusOr<skeleton::Skeleton> skeleton = skeleton::BuiltIn(open.skeleton());
  if (!skeleton.ok()) {
    // BuiltIn says NOT_FOUND; for the caller it is a bad argument. The name
    // is the client's and may be huge: it is cut, not echoed whole.
    return absl::InvalidArgumentError(
        absl::StrCat("SessionOpen.skeleton: unknown skeleton '",
                     TruncateForEcho(open.skeleton(), kMaxEchoedNameBytes),
                     "'; known: ", absl::StrJoin(skeleton::BuiltInNames(), ", ")));
  }
  config.skeleton = *std::move(skeleton);

  pipeline::MethodChoice choice;
  if (open.method() == v1::METHOD_UNSPECIFIED) {
    choice.method = defaults.method.method;
  } else {
    absl::StatusOr<pipeline::Method> method = MethodFromProto(open.method());
    if (!method.ok()) return method.status();
    choice.method = *method;
  }
  if (open.bone_lengths() == v1::BONE_LENGTHS_UNSPECIFIED) {
    if (open.reference_bone_lengths_m_size() > 0) {
      choice.bone_lengths = pipeline::BoneLengthSource::kGiven;
    } else if (open.method() == v1::METHOD_UNSPECIFIED) {
      choice.bone_lengths = defaults.method.bone_lengths;
    } else {
      choice.bone_lengths = pipeline::BoneLengthSource::kFromFilter;
    }
  } else {
    absl::StatusOr<pipeline::BoneLengthSource> source =
        BoneLengthSourceFromProto(open.bone_lengths());
    if (!source.ok()) return source.status();
    choice.bone_lengths = *source;
  }
  // The method's tuned stage options and the sensor's profile; the client
  // sets only what the proto carries.
  config.options = pipeline::DefaultOptions(choice);
  pipeline::Options& options = config.options;
  options.method = choice.method;
  options.bone_lengths = choice.bone_lengths;
  config.sensor =
      open.sensor().empty() ? pipeline::DefaultSensorFor(config.skeleton) : open.sensor();
  if (!pipeline::FindSensorProfile(config.sensor).ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat("SessionOpen.sensor: unknown sensor profile '",
                     TruncateForEcho(config.sensor, kMaxEchoedNameBytes),
                     "'; known: ", absl::StrJoin(pipeline::SensorProfileNames(), ", ")));
  }
  if (absl::Status applied = pipeline::ApplySensorProfile(config.sensor, options); !applied.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("SessionOpen.sensor: ", applied.message()));
  }

  const int bone_count = config.skeleton.bone_count();
  if (open.reference_bone_lengths_m_size() > 0 &&
      open.reference_bone_lengths_m_size() != bone_count) {
    return absl::InvalidArgumentError(absl::StrCat(
        "SessionOpen.reference_bone_lengths_m: skeleton '", config.skeleton.name(), "' has ",
        bone_count, " bones, got ", open.reference_bone_lengths_m_size(), " lengths"));
  }
  for (int m = 0; m < open.reference_bone_lengths_m_size(); ++m) {
    const double length_m = open.reference_bone_lengths_m(m);
    if (!std::isfinite(length_m) || length_m <= 0.0) {
      return absl::InvalidArgumentError(absl::StrCat(
          "SessionOpen.reference_bone_lengths_m[", m, "] (bone '", config.skeleton.bones()[m].name,
          "'): must be a positive length, got ", length_m));
    }
    options.reference_bone_lengths_m.push_back(length_m);
  }
  if (options.bone_lengths == pipeline::BoneLengthSource::kGiven &&
      options.reference_bone_lengths_m.empty()) {
    return absl::InvalidArgumentError(
        "SessionOpen.bone_lengths: BONE_LENGTHS_GIVEN needs reference_bone_lengths_m");
  }

  if (!std::isfinite(open.nominal_rate_hz()) || open.nominal_rate_hz() < 0.0 ||
      open.nominal_rate_hz() > kMaxNominalRateHz) {
    return absl::InvalidArgumentError(absl::StrCat("SessionOpen.nominal_rate_hz: must be in (0, ",
                                                   kMaxNominalRateHz, "] Hz (or 0 for 30 Hz), got ",
                                                   open.nominal_rate_hz()));
  }
  if (open.nominal_rate_hz() > 0.0) options.nominal_rate_hz = open.nominal_rate_hz();
  options.seed = open.seed() == 0 ? 1 : open.seed();
  if (open.lag_ms() > kMaxLagMs) {
    return absl::InvalidArgumentError(
        absl::StrCat("SessionOpen.lag_ms: at most ", kMaxLagMs, " ms, got ", open.lag_ms()));
  }
  options.lag_ms = static_cast<int>(open.lag_ms());
  const double lag_frames = std::round(options.lag_ms * 1e-3 * options.nominal_rate_hz);
  if (lag_frames > kMaxLagFrames) {
    return absl::InvalidArgumentError(absl::StrCat(
        "SessionOpen.lag_ms: ", open.lag_ms(), " ms at ", options.nominal_rate_hz, " Hz is ",
        lag_frames, " frames; the fixed-lag window holds at most ", kMaxLagFrames, " frames"));
  }
  config.checkpoint_interval_frames = open.checkpoint_interval_frames() == 0
                                          ? defaults.checkpoint_interval_frames
                                          : open.checkpoint_interval_frames();
  config.resume_checkpoint = open.resume_checkpoint();

  if (absl::Status valid = options.Validate(config.skeleton); !valid.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("SessionOpen: ", valid.message()));
  }
  return config;
}

v1::SessionOpen SessionOpenToProto(const std::string& skeleton_name,
                                   const pipeline::Options& options,
                                   uint32_t checkpoint_interval_frames, const std::string& sensor) {
  v1::SessionOpen open;
  open.set_skeleton(skeleton_name);
  open.set_sensor(sensor);
  open.set_method(MethodToProto(options.method));
  open.set_bone_lengths(BoneLengthSourceToProto(options.bone_lengths));
  for (double length_m : options.reference_bone_lengths_m) {
    open.add_reference_bone_lengths_m(static_cast<float>(length_m));
  }
  open.set_nominal_rate_hz(options.nominal_rate_hz);
  open.set_seed(options.seed);
  open.set_lag_ms(static_cast<uint32_t>(options.lag_ms < 0 ? 0 : options.lag_ms));
  open.set_checkpoint_interval_frames(checkpoint_interval_frames);
  return open;
}

v1::SkeletonDescription DescribeSkeleton(const skeleton::Skeleton& skeleton) {
  v1::SkeletonDescription description;
  description.set_name(skeleton.name());
  for (const std::string& name : skeleton.joint_names()) description.add_joint_names(name);
  for (int parent : skeleton.parents()) description.add_parents(parent);
  for (const skeleton::Bone& bone : skeleton.bones()) {
    v1::Bone* out = description.add_bones();
    out->set_name(bone.name);
    out->set_parent(bone.parent);
    out->set_child(bone.child);
  }
  for (const skeleton::AngleDefinition& angle : skeleton.angles()) {
    description.add_angle_names(angle.name);
  }
  return description;
}

v1::SessionOpened DescribeSession(const SessionConfig& config, const std::string& session_id,
                                  uint32_t inbox_capacity) {
  v1::SessionOpened opened;
  opened.set_session_id(session_id);
  *opened.mutable_skeleton() = DescribeSkeleton(config.skeleton);
  opened.set_position_unit("m");
  opened.set_angle_unit("deg");
  opened.set_time_unit("us");
  const pipeline::Options& options = config.options;
  opened.set_method(MethodToProto(options.method));
  opened.set_method_name(pipeline::MethodName({options.method, options.bone_lengths}));
  opened.set_bone_lengths(BoneLengthSourceToProto(options.bone_lengths));
  for (double length_m : options.reference_bone_lengths_m) {
    opened.add_reference_bone_lengths_m(static_cast<float>(length_m));
  }
  opened.set_seed(options.seed);
  opened.set_nominal_rate_hz(options.nominal_rate_hz);
  opened.set_lag_ms(static_cast<uint32_t>(options.lag_ms));
  opened.set_checkpoint_interval_frames(config.checkpoint_interval_frames);
  opened.set_inbox_capacity(inbox_capacity);
  opened.set_sensor(config.sensor);
  return opened;
}

}  // namespace mocap::wire
