// Session configuration on the wire: SessionOpen -> (skeleton, Refiner
// options) and back, the resolved SessionOpened description, and the
// proto <-> pipeline method enums.
//
// A SessionOpen names a built-in skeleton and a method; unset fields take the
// server's defaults (OpenDefaults). The resolution rules:
//   method    METHOD_UNSPECIFIED -> defaults.method
//   bones     BONE_LENGTHS_UNSPECIFIED -> GIVEN if reference lengths were sent,
//             else the default method's source (FROM_FILTER for "default")
//   rate      0 -> 30 Hz;  seed 0 -> 1;  checkpoint interval 0 -> the default
// and every error is INVALID_ARGUMENT naming the field (an unknown skeleton
// too: it is the request that is wrong, not the server's state).
//
//   absl::StatusOr<SessionConfig> config = SessionConfigFromProto(open, {});
//   absl::StatusOr<pipeline::Refiner> refiner =
//       pipeline::Refiner::Create(config->skeleton, config->options);
//   v1::SessionOpened opened = DescribeSession(*config, "s-17", /*inbox_capacity=*/64);
#ifndef MOCAP_PROTO_WIRE_SESSION_CONFIG_H_
#define MOCAP_PROTO_WIRE_SESSION_CONFIG_H_

#include <cstdint>
#include <string>

#include "absl/status/statusor.h"
#include "core/pipeline/refiner.h"
#include "core/skeleton/skeleton.h"
#include "mocap/refine/v1/refiner.pb.h"

namespace mocap::wire {

namespace v1 = ::mocap::refine::v1;

// The bounds of SessionOpen: the core's own (pipeline::Options::Validate),
// so the proto, this layer and the refiner agree. The fixed-lag window is
// per-session memory (frames held back), so it is bounded in milliseconds
// and, with the rate, in frames.
inline constexpr uint32_t kMaxLagMs = static_cast<uint32_t>(pipeline::kMaxLagMs);
inline constexpr double kMaxNominalRateHz = pipeline::kMaxNominalRateHz;
inline constexpr int kMaxLagFrames = pipeline::kMaxLagFrames;
// A skeleton name longer than this is cut in error messages (the name is
// the client's; everything echoed is bounded).
inline constexpr size_t kMaxEchoedNameBytes = 64;

// What the server fills in for fields the client leaves unset.
struct OpenDefaults {
  pipeline::MethodChoice method;            // for METHOD_UNSPECIFIED
  uint32_t checkpoint_interval_frames = 0;  // frames between checkpoints; 0 = none
};

// A SessionOpen resolved against the built-in skeletons and the defaults.
struct SessionConfig {
  skeleton::Skeleton skeleton;
  pipeline::Options options;
  uint32_t checkpoint_interval_frames = 0;  // 0 = no periodic checkpoints
  std::string resume_checkpoint;            // Checkpoint.state to resume from; empty = fresh
  std::string sensor;  // the sensor profile applied (sensor_profile.h), never empty
};

// INVALID_ARGUMENT for an unknown skeleton, an unknown enum value, a
// negative, non-finite or too high rate (> kMaxNominalRateHz), a lag above
// kMaxLagMs or of more than kMaxLagFrames frames at the rate, bone lengths that do not fit the
// skeleton or options that pipeline::Options::Validate rejects.
absl::StatusOr<SessionConfig> SessionConfigFromProto(const v1::SessionOpen& open,
                                                     const OpenDefaults& defaults);

// The SessionOpen a client sends for these options (the inverse of
// SessionConfigFromProto for resolved options).
v1::SessionOpen SessionOpenToProto(const std::string& skeleton_name,
                                   const pipeline::Options& options,
                                   uint32_t checkpoint_interval_frames = 0,
                                   const std::string& sensor = "");

// The resolved description the server answers with.
v1::SessionOpened DescribeSession(const SessionConfig& config, const std::string& session_id,
                                  uint32_t inbox_capacity);

// Names, parents, bones and angles of a skeleton.
v1::SkeletonDescription DescribeSkeleton(const skeleton::Skeleton& skeleton);

// Method enums. MethodFromProto: INVALID_ARGUMENT for METHOD_UNSPECIFIED and
// values this build does not know.
absl::StatusOr<pipeline::Method> MethodFromProto(v1::Method method);
v1::Method MethodToProto(pipeline::Method method);
// BONE_LENGTHS_UNSPECIFIED and unknown values: INVALID_ARGUMENT.
absl::StatusOr<pipeline::BoneLengthSource> BoneLengthSourceFromProto(v1::BoneLengthSource source);
v1::BoneLengthSource BoneLengthSourceToProto(pipeline::BoneLengthSource source);

}  // namespace mocap::wire

#endif  // MOCAP_PROTO_WIRE_SESSION_CONFIG_H_
