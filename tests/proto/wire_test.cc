// proto/wire: SessionOpen resolution, frame validation, result conversion and
// the status mapping.
#include <cmath>
#include <cstring>
#include <limits>
#include <string>

#include "core/pipeline/refiner.h"
#include "core/skeleton/builtin.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "proto/wire/frame_conversion.h"
#include "proto/wire/session_config.h"
#include "proto/wire/status_conversion.h"
#include "tests/testing/eigen_matchers.h"

namespace mocap::wire {
namespace {

using ::mocap::testing::IsOk;
using ::mocap::testing::StatusIs;
using ::testing::HasSubstr;

v1::Frame LowerSixFrame(uint64_t sequence) {
  v1::Frame frame;
  frame.set_sequence(sequence);
  frame.set_capture_time_us(1000 * static_cast<int64_t>(sequence));
  for (int i = 0; i < 18; ++i) frame.add_positions_m(0.1f * static_cast<float>(i));
  return frame;
}

TEST(SessionConfigFromProto, AppliesTheDefaultsOfUnsetFields) {
  v1::SessionOpen open;
  open.set_skeleton("lower6");
  OpenDefaults defaults;
  defaults.method = {pipeline::Method::kTobitPlusDe, pipeline::BoneLengthSource::kFromRaw};
  defaults.checkpoint_interval_frames = 120;
  absl::StatusOr<SessionConfig> config = SessionConfigFromProto(open, defaults);
  ASSERT_THAT(config.status(), IsOk());
  EXPECT_EQ(config->skeleton.name(), "lower6");
  EXPECT_EQ(config->options.method, pipeline::Method::kTobitPlusDe);
  EXPECT_EQ(config->options.bone_lengths, pipeline::BoneLengthSource::kFromRaw);
  EXPECT_EQ(config->options.seed, 1u);
  EXPECT_EQ(config->options.nominal_rate_hz, 30.0);
  EXPECT_EQ(config->options.lag_ms, 0);
  EXPECT_EQ(config->checkpoint_interval_frames, 120u);
}

TEST(SessionConfigFromProto, ReferenceLengthsMeanGivenUnlessToldOtherwise) {
  const skeleton::Skeleton lower6 = *skeleton::BuiltIn("lower6");
  v1::SessionOpen open;
  open.set_skeleton("lower6");
  open.set_method(v1::METHOD_TKF_U_DE);
  for (int m = 0; m < lower6.bone_count(); ++m) open.add_reference_bone_lengths_m(0.25f + 0.1f * m);
  absl::StatusOr<SessionConfig> config = SessionConfigFromProto(open, {});
  ASSERT_THAT(config.status(), IsOk());
  EXPECT_EQ(config->options.bone_lengths, pipeline::BoneLengthSource::kGiven);
  ASSERT_EQ(config->options.reference_bone_lengths_m.size(), 5u);
  EXPECT_EQ(config->options.reference_bone_lengths_m[1], static_cast<double>(0.35f));
}

TEST(SessionConfigFromProto, RejectsWhatDoesNotFit) {
  v1::SessionOpen open;
  open.set_skeleton("lower7");
  EXPECT_THAT(SessionConfigFromProto(open, {}).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("lower6")));  // lists names
  open.set_skeleton("lower6");
  open.set_method(static_cast<v1::Method>(42));
  EXPECT_THAT(SessionConfigFromProto(open, {}).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("42")));
  open.set_method(v1::METHOD_KF);
  open.set_bone_lengths(static_cast<v1::BoneLengthSource>(7));
  EXPECT_THAT(SessionConfigFromProto(open, {}).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("bone_lengths")));
  open.set_bone_lengths(v1::BONE_LENGTHS_UNSPECIFIED);
  open.add_reference_bone_lengths_m(-0.3f);
  for (int m = 1; m < 5; ++m) open.add_reference_bone_lengths_m(0.3f);
  EXPECT_THAT(SessionConfigFromProto(open, {}).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("[0]")));
  open.clear_reference_bone_lengths_m();
  open.set_nominal_rate_hz(std::numeric_limits<double>::infinity());
  EXPECT_THAT(SessionConfigFromProto(open, {}).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("nominal_rate_hz")));
  open.set_nominal_rate_hz(30.0);
  open.set_lag_ms(kMaxLagMs + 1);
  EXPECT_THAT(SessionConfigFromProto(open, {}).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("lag_ms")));
}

TEST(SessionOpenToProto, IsTheInverseOfSessionConfigFromProto) {
  for (const std::string& name : pipeline::MethodNames()) {
    SCOPED_TRACE(name);
    const pipeline::MethodChoice choice = *pipeline::ParseMethodName(name);
    pipeline::Options options;
    options.method = choice.method;
    options.bone_lengths = choice.bone_lengths;
    options.seed = 77;
    options.nominal_rate_hz = 60.0;
    if (choice.bone_lengths == pipeline::BoneLengthSource::kGiven) {
      options.reference_bone_lengths_m = {0.25, 0.5, 0.5, 0.375, 0.375};  // exact in float
    }
    absl::StatusOr<SessionConfig> back =
        SessionConfigFromProto(SessionOpenToProto("lower6", options, 9), {});
    ASSERT_THAT(back.status(), IsOk());
    EXPECT_EQ(back->options.method, options.method);
    EXPECT_EQ(back->options.bone_lengths, options.bone_lengths);
    EXPECT_EQ(back->options.seed, 77u);
    EXPECT_EQ(back->options.nominal_rate_hz, 60.0);
    EXPECT_EQ(back->options.reference_bone_lengths_m, options.reference_bone_lengths_m);
    EXPECT_EQ(back->checkpoint_interval_frames, 9u);
    EXPECT_EQ(pipeline::MethodName({back->options.method, back->options.bone_lengths}), name);
  }
}

TEST(MethodToProto, RoundTripsEveryMethod) {
  for (const std::string& name : pipeline::MethodNames()) {
    const pipeline::Method method = pipeline::ParseMethodName(name)->method;
    absl::StatusOr<pipeline::Method> back = MethodFromProto(MethodToProto(method));
    ASSERT_THAT(back.status(), IsOk());
    EXPECT_EQ(*back, method);
  }
  EXPECT_THAT(MethodFromProto(v1::METHOD_UNSPECIFIED).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("unknown method")));
}

TEST(DescribeSession, ListsTheSkeletonAndTheResolvedOptions) {
  v1::SessionOpen open;
  open.set_skeleton("cmu21");
  open.set_method(v1::METHOD_KF);
  open.set_lag_ms(100);
  const SessionConfig config = *SessionConfigFromProto(open, {});
  const v1::SessionOpened opened = DescribeSession(config, "s-9", 64);
  const skeleton::Skeleton cmu21 = *skeleton::BuiltIn("cmu21");
  EXPECT_EQ(opened.session_id(), "s-9");
  ASSERT_EQ(opened.skeleton().joint_names_size(), cmu21.joint_count());
  for (int j = 0; j < cmu21.joint_count(); ++j) {
    EXPECT_EQ(opened.skeleton().joint_names(j), cmu21.joint_names()[j]);
    EXPECT_EQ(opened.skeleton().parents(j), cmu21.parents()[j]);
  }
  ASSERT_EQ(opened.skeleton().bones_size(), cmu21.bone_count());
  EXPECT_EQ(opened.skeleton().bones(0).name(), cmu21.bones()[0].name);
  EXPECT_EQ(opened.skeleton().angle_names_size(), static_cast<int>(cmu21.angles().size()));
  EXPECT_EQ(opened.method_name(), "kf");
  EXPECT_EQ(opened.bone_lengths(), v1::BONE_LENGTHS_FROM_FILTER);
  EXPECT_EQ(opened.lag_ms(), 100u);
  EXPECT_EQ(opened.inbox_capacity(), 64u);
  EXPECT_EQ(opened.angle_unit(), "deg");
}

TEST(FrameFromProto, WidensFloatsAndDefaultsConfidenceToOne) {
  absl::StatusOr<DecodedFrame> decoded = FrameFromProto(LowerSixFrame(3), 6, {});
  ASSERT_THAT(decoded.status(), IsOk());
  EXPECT_EQ(decoded->frame.capture_time_us, 3000);
  // Column j = joint j, rows x y z: value 3j + axis of the proto, as float.
  EXPECT_EQ(decoded->frame.positions_m(1, 2), static_cast<double>(0.1f * 7.0f));
  EXPECT_EQ(decoded->frame.confidence, Eigen::VectorXd::Ones(6));
  EXPECT_EQ(decoded->missing_joints, 0);
  EXPECT_EQ(decoded->problems.SerializeAsString(), "");
}

TEST(FrameFromProto, AWrongShapeIsAnErrorNamingTheSequence) {
  v1::Frame frame = LowerSixFrame(17);
  frame.add_positions_m(1.0f);
  EXPECT_THAT(
      FrameFromProto(frame, 6, {}).status(),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("frame 17: positions_m has 19")));
  frame = LowerSixFrame(18);
  frame.add_confidence(1.0f);
  EXPECT_THAT(
      FrameFromProto(frame, 6, {}).status(),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("frame 18: confidence has 1")));
}

TEST(FrameFromProto, BadValuesBecomeMissingJointsAndAreCounted) {
  v1::Frame frame = LowerSixFrame(1);
  frame.set_positions_m(0, std::numeric_limits<float>::quiet_NaN());  // joint 0
  frame.set_positions_m(5, -std::numeric_limits<float>::infinity());  // joint 1
  frame.set_positions_m(7, 150.0f);                                   // joint 2, beyond 100 m
  for (float c : {1.0f, 1.0f, 1.0f, 0.0f, 2.0f, std::numeric_limits<float>::quiet_NaN()}) {
    frame.add_confidence(c);
  }
  absl::StatusOr<DecodedFrame> decoded = FrameFromProto(frame, 6, {});
  ASSERT_THAT(decoded.status(), IsOk());
  EXPECT_EQ(decoded->problems.nonfinite_joints(), 1u + 1u);
  EXPECT_EQ(decoded->problems.absurd_joints(), 1u);
  EXPECT_EQ(decoded->problems.zero_confidence_joints(), 1u);
  EXPECT_EQ(decoded->problems.confidence_out_of_range(), 2u);  // 2 -> 1, NaN -> 0
  const Eigen::VectorXd expected_confidence =
      (Eigen::VectorXd(6) << 0.0, 0.0, 0.0, 0.0, 1.0, 0.0).finished();
  EXPECT_EQ(decoded->frame.confidence, expected_confidence);
  EXPECT_EQ(decoded->missing_joints, 5);
  EXPECT_TRUE(decoded->frame.positions_m.allFinite());  // the refiner never sees NaN
  EXPECT_EQ(decoded->frame.positions_m.col(0), Eigen::Vector3d::Zero());
}

TEST(FrameFromProto, IntoABufferResetsWhatTheLastFrameLeft) {
  // The server decodes every frame into one per-session buffer: a clean
  // frame after a bad one must come out exactly as a fresh decode of it.
  v1::Frame bad = LowerSixFrame(1);
  bad.set_positions_m(0, std::numeric_limits<float>::quiet_NaN());
  for (float c : {1.0f, 0.0f, 1.0f, 1.0f, 1.0f, 1.0f}) bad.add_confidence(c);
  DecodedFrame buffer;
  ASSERT_THAT(FrameFromProto(bad, 6, {}, &buffer), IsOk());
  ASSERT_EQ(buffer.missing_joints, 2);
  const double* storage = buffer.frame.positions_m.data();
  ASSERT_THAT(FrameFromProto(LowerSixFrame(2), 6, {}, &buffer), IsOk());
  absl::StatusOr<DecodedFrame> fresh = FrameFromProto(LowerSixFrame(2), 6, {});
  ASSERT_THAT(fresh.status(), IsOk());
  EXPECT_EQ(buffer.frame.positions_m, fresh->frame.positions_m);
  EXPECT_EQ(buffer.frame.confidence, fresh->frame.confidence);
  EXPECT_EQ(buffer.frame.capture_time_us, fresh->frame.capture_time_us);
  EXPECT_EQ(buffer.missing_joints, 0);
  EXPECT_EQ(buffer.problems.SerializeAsString(), "");
  EXPECT_EQ(buffer.frame.positions_m.data(), storage);  // same size: the storage is kept
}

TEST(FrameToProto, IntoAMessageEqualsTheReturnedOne) {
  motion::Frame frame = motion::Frame::Zero(6, 500);
  frame.positions_m(2, 5) = 1.25;
  frame.confidence[3] = 0.0;
  v1::Frame reused = FrameToProto(9, motion::Frame::Zero(6, 7));
  FrameToProto(4, frame, &reused);
  EXPECT_EQ(reused.SerializeAsString(), FrameToProto(4, frame).SerializeAsString());
  frame.confidence[3] = 1.0;  // all one again: the confidences must go
  FrameToProto(4, frame, &reused);
  EXPECT_EQ(reused.confidence_size(), 0);
  EXPECT_EQ(reused.SerializeAsString(), FrameToProto(4, frame).SerializeAsString());
}

TEST(FrameToProto, OmitsAllOneConfidence) {
  motion::Frame frame = motion::Frame::Zero(6, 500);
  frame.positions_m(2, 5) = 1.25;
  v1::Frame proto = FrameToProto(4, frame);
  EXPECT_EQ(proto.sequence(), 4u);
  EXPECT_EQ(proto.capture_time_us(), 500);
  ASSERT_EQ(proto.positions_m_size(), 18);
  EXPECT_EQ(proto.positions_m(17), 1.25f);
  EXPECT_EQ(proto.confidence_size(), 0);
  frame.confidence[3] = 0.0;
  proto = FrameToProto(4, frame);
  ASSERT_EQ(proto.confidence_size(), 6);
  EXPECT_EQ(proto.confidence(3), 0.0f);
}

TEST(RefinedFrameToProto, RoundTripsThroughFloat) {
  pipeline::RefinedFrame refined;
  refined.sequence = 12;
  refined.capture_time_us = 400'000;
  refined.positions_m = motion::Positions::Zero(3, 2);
  refined.positions_m(0, 1) = 0.125;  // exact in float
  refined.position_sigma_m = Eigen::Vector2d(0.01, 0.02);
  refined.bone_lengths_m = Eigen::VectorXd::Constant(1, 0.5);
  refined.angles_deg = Eigen::VectorXd::Constant(1, std::numeric_limits<double>::quiet_NaN());
  refined.report.censored_axes = 2;
  refined.report.optimiser_generations = 30;
  v1::RefinedFrame proto;
  RefinedFrameToProto(refined, &proto);
  const pipeline::RefinedFrame back = RefinedFrameFromProto(proto);
  EXPECT_EQ(back.sequence, 12u);
  EXPECT_EQ(back.capture_time_us, 400'000);
  EXPECT_EQ(back.positions_m, refined.positions_m);
  EXPECT_EQ(back.position_sigma_m[1], static_cast<double>(0.02f));
  EXPECT_EQ(back.bone_lengths_m[0], 0.5);
  EXPECT_TRUE(std::isnan(back.angles_deg[0]));
  EXPECT_EQ(back.report.censored_axes, 2);
  EXPECT_EQ(back.report.optimiser_generations, 30);
}

TEST(ToGrpcStatus, KeepsEveryCanonicalCodeAndTheMessage) {
  // The canonical codes 1..16, named in both libraries; the pairs below are
  // checked by name so a renumbering on either side would show.
  const std::pair<absl::StatusCode, grpc::StatusCode> kPairs[] = {
      {absl::StatusCode::kCancelled, grpc::StatusCode::CANCELLED},
      {absl::StatusCode::kUnknown, grpc::StatusCode::UNKNOWN},
      {absl::StatusCode::kInvalidArgument, grpc::StatusCode::INVALID_ARGUMENT},
      {absl::StatusCode::kDeadlineExceeded, grpc::StatusCode::DEADLINE_EXCEEDED},
      {absl::StatusCode::kNotFound, grpc::StatusCode::NOT_FOUND},
      {absl::StatusCode::kAlreadyExists, grpc::StatusCode::ALREADY_EXISTS},
      {absl::StatusCode::kPermissionDenied, grpc::StatusCode::PERMISSION_DENIED},
      {absl::StatusCode::kResourceExhausted, grpc::StatusCode::RESOURCE_EXHAUSTED},
      {absl::StatusCode::kFailedPrecondition, grpc::StatusCode::FAILED_PRECONDITION},
      {absl::StatusCode::kAborted, grpc::StatusCode::ABORTED},
      {absl::StatusCode::kOutOfRange, grpc::StatusCode::OUT_OF_RANGE},
      {absl::StatusCode::kUnimplemented, grpc::StatusCode::UNIMPLEMENTED},
      {absl::StatusCode::kInternal, grpc::StatusCode::INTERNAL},
      {absl::StatusCode::kUnavailable, grpc::StatusCode::UNAVAILABLE},
      {absl::StatusCode::kDataLoss, grpc::StatusCode::DATA_LOSS},
      {absl::StatusCode::kUnauthenticated, grpc::StatusCode::UNAUTHENTICATED},
  };
  for (const auto& [absl_code, grpc_code] : kPairs) {
    const grpc::Status converted = ToGrpcStatus(absl::Status(absl_code, "why"));
    EXPECT_EQ(converted.error_code(), grpc_code);
    EXPECT_EQ(converted.error_message(), "why");
    EXPECT_EQ(FromGrpcStatus(converted), absl::Status(absl_code, "why"));
  }
  EXPECT_TRUE(ToGrpcStatus(absl::OkStatus()).ok());
  EXPECT_EQ(ToGrpcStatus(absl::Status(static_cast<absl::StatusCode>(99), "odd")).error_code(),
            grpc::StatusCode::UNKNOWN);
}

}  // namespace
}  // namespace mocap::wire
