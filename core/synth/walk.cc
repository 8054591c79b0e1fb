#include "core/synth/walk.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "Eigen/Geometry"
#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/skeleton/builtin.h"

namespace mocap::synth {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kMaxFrames = 1e7;
constexpr int kLeft = 0;
constexpr int kRight = 1;

using Vector3 = Eigen::Vector3d;
using Rotation = Eigen::Matrix3d;

// Segment geometry as fractions of the body height H. Leg and arm lengths are
// Winter's segment ratios; the trunk split (hip joints to shoulders) and the
// foot points are chosen so the landmark heights match his chart
// (hip joint 0.530 H, shoulder 0.818 H, chin 0.870 H, eyes 0.936 H).
struct BodyRatios {
  double hip_half_width = 0.052;  // root to each hip joint, lateral (joint separation 0.104 H)
  double hip_drop = 0.045;        // root to each hip joint, downward
  double thigh = 0.245;           // hip to knee
  double shank = 0.246;           // knee to ankle
  double ankle_height = 0.039;    // ankle above the sole
  double toe_forward = 0.080;     // ankle to toe base (metatarsal heads), forward
  double heel_back = 0.035;       // ankle to heel contact point, backward
  double lower_back = 0.100;      // root to Spine
  double upper_back = 0.125;      // Spine to Spine1
  double lower_neck = 0.070;      // Spine1 to Neck1
  double upper_neck = 0.065;      // Neck1 to Head, upward
  double head_forward = 0.010;    // Neck1 to Head, forward
  double shoulder_half_width = 0.1295;  // Spine1 to each shoulder, lateral (0.259 H apart)
  double shoulder_rise = 0.018;         // Spine1 to each shoulder, upward
  double upper_arm = 0.186;             // shoulder to elbow
  double forearm = 0.146;               // elbow to wrist
  double hand = 0.055;                  // wrist to index knuckle
  double sway = 0.012;                  // lateral root sway amplitude (W6)
};
constexpr BodyRatios kBody;

// (W4) Constant anterior pelvic tilt, degrees.
constexpr double kPelvisTiltDeg = 8.0;

double Radians(double degrees) { return degrees * kPi / 180.0; }

Rotation RotX(double angle_rad) { return Eigen::AngleAxisd(angle_rad, Vector3::UnitX()).matrix(); }
Rotation RotY(double angle_rad) { return Eigen::AngleAxisd(angle_rad, Vector3::UnitY()).matrix(); }
Rotation RotZ(double angle_rad) { return Eigen::AngleAxisd(angle_rad, Vector3::UnitZ()).matrix(); }

// A key point of a gait curve: phase in [0, 1) and angle in degrees.
struct Knot {
  double phase;
  double degrees;
};

// Key points of normal gait (Perry; Winter), 0 = heel strike of that leg.
// Hip flexion is measured in the pelvis frame (algorithms.md §5.2).
constexpr Knot kHipFlexion[] = {{0.00, 30.0}, {0.12, 25.0}, {0.30, 8.0}, {0.50, -10.0},
                                {0.60, -4.0}, {0.75, 18.0}, {0.87, 31.0}};  // (W1)
constexpr Knot kKneeFlexion[] = {{0.00, 3.0},  {0.14, 17.0}, {0.38, 5.0},  {0.50, 15.0},
                                 {0.62, 42.0}, {0.72, 60.0}, {0.85, 35.0}, {0.95, 6.0}};  // (W2)
constexpr Knot kAnkleDorsiflexion[] = {{0.00, 0.0},  {0.07, -6.0}, {0.30, 5.0},
                                       {0.43, 10.0}, {0.50, 3.0},  {0.62, -18.0},
                                       {0.75, -3.0}, {0.90, 1.0}};  // (W3)

// (W0) The periodic cubic Hermite curve through the knots (Catmull–Rom
// tangents m_i = (y_{i+1} − y_{i−1}) / (t_{i+1} − t_{i−1}), wrapping at 1),
// in radians: C¹-smooth and through every key point.
template <size_t N>
double GaitCurveRad(const Knot (&knots)[N], double phase) {
  constexpr int n = static_cast<int>(N);
  auto time = [&](int i) {  // knot times unwrapped around the circle
    const int wraps = (i < 0 ? -1 : 0) + (i >= n ? 1 : 0);
    return knots[(i % n + n) % n].phase + wraps;
  };
  auto value = [&](int i) { return knots[(i % n + n) % n].degrees; };
  int i = n - 1;
  for (int k = 0; k < n; ++k) {
    if (knots[k].phase <= phase) i = k;
  }
  if (phase < knots[0].phase) phase += 1.0;
  auto tangent = [&](int k) { return (value(k + 1) - value(k - 1)) / (time(k + 1) - time(k - 1)); };
  const double h = time(i + 1) - time(i);
  const double s = (phase - time(i)) / h;
  const double h00 = (1.0 + 2.0 * s) * (1.0 - s) * (1.0 - s);
  const double h10 = s * (1.0 - s) * (1.0 - s);
  const double h01 = s * s * (3.0 - 2.0 * s);
  const double h11 = s * s * (s - 1.0);
  return Radians(h00 * value(i) + h10 * h * tangent(i) + h01 * value(i + 1) +
                 h11 * h * tangent(i + 1));
}

// The joint angles of one side at its gait phase φ (0 = its heel strike).
struct SideAngles {
  double hip_flexion_rad;         // (W1)
  double knee_flexion_rad;        // (W2)
  double ankle_dorsiflexion_rad;  // (W3)
  double shoulder_flexion_rad;    // (W5)
  double elbow_flexion_rad;       // (W5)
};

SideAngles AnglesAt(double phase) {
  const double c = std::cos(2.0 * kPi * phase);
  SideAngles angles;
  angles.hip_flexion_rad = GaitCurveRad(kHipFlexion, phase);
  angles.knee_flexion_rad = GaitCurveRad(kKneeFlexion, phase);
  angles.ankle_dorsiflexion_rad = GaitCurveRad(kAnkleDorsiflexion, phase);
  angles.shoulder_flexion_rad = Radians(3.0 - 15.0 * c);  // (W5)
  angles.elbow_flexion_rad = Radians(22.0 - 8.0 * c);     // (W5)
  return angles;
}

// Every point of the body at one instant; index 0 = left, 1 = right.
struct BodyPose {
  Vector3 hips;
  std::array<Vector3, 2> hip, knee, ankle, toe, heel;
  Vector3 spine, spine1, neck, head;
  std::array<Vector3, 2> shoulder, elbow, wrist, index;
};

// Forward kinematics (W1)-(W6) at time t_s; the root height puts the lowest
// heel or toe on y = 0.
BodyPose PoseAt(const WalkParameters& parameters, double t_s) {
  const double height_m = parameters.body_height_m;
  const double stride_s = 120.0 / parameters.cadence_steps_per_min;  // two steps
  const double left_phase = parameters.start_phase + t_s / stride_s;
  const std::array<double, 2> phase = {left_phase - std::floor(left_phase),
                                       left_phase + 0.5 - std::floor(left_phase + 0.5)};
  const std::array<double, 2> side_sign = {1.0, -1.0};  // +x is the walker's left
  const double s2 = std::sin(2.0 * kPi * phase[kLeft]);
  const double c2 = std::cos(2.0 * kPi * phase[kLeft]);
  const double c4 = std::cos(4.0 * kPi * phase[kLeft]);

  // (W4) pelvis rotation ψ about y (left hip forward at left heel strike) and
  // obliquity about z (the swing side drops).
  const double pelvis_rotation_rad = Radians(-4.0 * c2);
  const Rotation pelvis =
      RotY(pelvis_rotation_rad) * RotZ(Radians(3.0 * s2)) * RotX(Radians(kPelvisTiltDeg));
  const Rotation thorax = RotY(-0.5 * pelvis_rotation_rad) * RotX(Radians(4.0 + c4));
  const Rotation head = RotY(-0.5 * pelvis_rotation_rad);

  BodyPose pose;
  // (W6) root with height 0 for now.
  pose.hips = Vector3(kBody.sway * height_m * s2, 0.0, parameters.speed_m_per_s * t_s);
  for (int side = kLeft; side <= kRight; ++side) {
    const SideAngles angles = AnglesAt(phase[side]);
    const double sign = side_sign[side];
    pose.hip[side] = pose.hips + pelvis * Vector3(sign * kBody.hip_half_width * height_m,
                                                  -kBody.hip_drop * height_m, 0.0);
    // Flexion about the lateral axis: RotX(−θ) swings a hanging segment
    // forward. The thighs follow the heading, not the pelvis rotation and
    // obliquity; hip flexion is against the tilted pelvis, so the thigh's
    // pitch from the vertical is θ_h − tilt.
    const Rotation thigh = RotX(-(angles.hip_flexion_rad - Radians(kPelvisTiltDeg)));
    const Rotation shank = thigh * RotX(angles.knee_flexion_rad);
    const Rotation foot = shank * RotX(-angles.ankle_dorsiflexion_rad);
    pose.knee[side] = pose.hip[side] + thigh * Vector3(0.0, -kBody.thigh * height_m, 0.0);
    pose.ankle[side] = pose.knee[side] + shank * Vector3(0.0, -kBody.shank * height_m, 0.0);
    pose.toe[side] = pose.ankle[side] + foot * Vector3(0.0, -kBody.ankle_height * height_m,
                                                       kBody.toe_forward * height_m);
    pose.heel[side] = pose.ankle[side] + foot * Vector3(0.0, -kBody.ankle_height * height_m,
                                                        -kBody.heel_back * height_m);
  }
  pose.spine = pose.hips + pelvis * Vector3(0.0, kBody.lower_back * height_m, 0.0);
  pose.spine1 = pose.spine + thorax * Vector3(0.0, kBody.upper_back * height_m, 0.0);
  pose.neck = pose.spine1 + thorax * Vector3(0.0, kBody.lower_neck * height_m, 0.0);
  pose.head =
      pose.neck + head * Vector3(0.0, kBody.upper_neck * height_m, kBody.head_forward * height_m);
  for (int side = kLeft; side <= kRight; ++side) {
    const SideAngles angles = AnglesAt(phase[side]);
    const double sign = side_sign[side];
    pose.shoulder[side] =
        pose.spine1 + thorax * Vector3(sign * kBody.shoulder_half_width * height_m,
                                       kBody.shoulder_rise * height_m, 0.0);
    // Arms hang 6° away from the body, then flex forward.
    const Rotation upper_arm =
        thorax * RotZ(sign * Radians(6.0)) * RotX(-angles.shoulder_flexion_rad);
    const Rotation forearm = upper_arm * RotX(-angles.elbow_flexion_rad);
    pose.elbow[side] =
        pose.shoulder[side] + upper_arm * Vector3(0.0, -kBody.upper_arm * height_m, 0.0);
    pose.wrist[side] = pose.elbow[side] + forearm * Vector3(0.0, -kBody.forearm * height_m, 0.0);
    pose.index[side] = pose.wrist[side] + forearm * Vector3(0.0, -kBody.hand * height_m, 0.0);
  }

  // (W6) lift the whole body so the lowest contact point is on the floor.
  double lowest_m = pose.toe[kLeft].y();
  for (int side = kLeft; side <= kRight; ++side) {
    lowest_m = std::min({lowest_m, pose.toe[side].y(), pose.heel[side].y()});
  }
  const Vector3 lift(0.0, -lowest_m, 0.0);
  for (Vector3* point : {&pose.hips, &pose.spine, &pose.spine1, &pose.neck, &pose.head}) {
    *point += lift;
  }
  for (int side = kLeft; side <= kRight; ++side) {
    for (Vector3* point :
         {&pose.hip[side], &pose.knee[side], &pose.ankle[side], &pose.toe[side], &pose.heel[side],
          &pose.shoulder[side], &pose.elbow[side], &pose.wrist[side], &pose.index[side]}) {
      *point += lift;
    }
  }
  return pose;
}

// Joint name -> the body point it stands for, per output skeleton.
std::vector<std::pair<std::string, const Vector3*>> NamedPoints(const BodyPose& pose,
                                                                const std::string& skeleton) {
  if (skeleton == "lower6") {
    return {{"LeftHip", &pose.hip[kLeft]},     {"LeftKnee", &pose.knee[kLeft]},
            {"LeftAnkle", &pose.ankle[kLeft]}, {"RightHip", &pose.hip[kRight]},
            {"RightKnee", &pose.knee[kRight]}, {"RightAnkle", &pose.ankle[kRight]}};
  }
  return {{"Hips", &pose.hips},
          {"LeftUpLeg", &pose.hip[kLeft]},
          {"LeftLeg", &pose.knee[kLeft]},
          {"LeftFoot", &pose.ankle[kLeft]},
          {"LeftToeBase", &pose.toe[kLeft]},
          {"RightUpLeg", &pose.hip[kRight]},
          {"RightLeg", &pose.knee[kRight]},
          {"RightFoot", &pose.ankle[kRight]},
          {"RightToeBase", &pose.toe[kRight]},
          {"Spine", &pose.spine},
          {"Spine1", &pose.spine1},
          {"Neck1", &pose.neck},
          {"Head", &pose.head},
          {"LeftArm", &pose.shoulder[kLeft]},
          {"LeftForeArm", &pose.elbow[kLeft]},
          {"LeftHand", &pose.wrist[kLeft]},
          {"LeftHandIndex1", &pose.index[kLeft]},
          {"RightArm", &pose.shoulder[kRight]},
          {"RightForeArm", &pose.elbow[kRight]},
          {"RightHand", &pose.wrist[kRight]},
          {"RightHandIndex1", &pose.index[kRight]}};
}

// Column j of the result is skeleton joint j.
absl::StatusOr<motion::Positions> PositionsOf(const BodyPose& pose,
                                              const skeleton::Skeleton& skeleton) {
  motion::Positions positions_m(3, skeleton.joint_count());
  int filled = 0;
  for (const auto& [name, point] : NamedPoints(pose, skeleton.name())) {
    absl::StatusOr<int> joint = skeleton.JointIndex(name);
    if (!joint.ok()) return joint.status();
    positions_m.col(*joint) = *point;
    ++filled;
  }
  if (filled != skeleton.joint_count()) {
    return absl::InternalError(absl::StrCat("synthetic walk fills ", filled, " of ",
                                            skeleton.joint_count(), " joints of ",
                                            skeleton.name()));
  }
  return positions_m;
}

absl::Status CheckSpread(const char* name, double value, double spread, double low, double high) {
  if (!std::isfinite(value) || !std::isfinite(spread) || spread < 0.0 || spread >= value) {
    return absl::InvalidArgumentError(
        absl::StrCat("WalkOptions: ", name, " ", value, " with spread ", spread,
                     ": need a finite value and 0 <= spread < value"));
  }
  if (value - spread < low || value + spread > high) {
    return absl::InvalidArgumentError(absl::StrCat("WalkOptions: ", name, " ", value, " ± ", spread,
                                                   " leaves [", low, ", ", high, "]"));
  }
  return absl::OkStatus();
}

}  // namespace

absl::Status WalkOptions::Validate() const {
  if (skeleton != "cmu21" && skeleton != "lower6") {
    return absl::InvalidArgumentError(absl::StrCat("WalkOptions: skeleton '", skeleton,
                                                   "' is not one of the walk's: cmu21, lower6"));
  }
  if (!std::isfinite(duration_s) || duration_s <= 0.0) {
    return absl::InvalidArgumentError(
        absl::StrCat("WalkOptions: duration_s ", duration_s, " must be positive and finite"));
  }
  if (!std::isfinite(rate_hz) || rate_hz <= 0.0) {
    return absl::InvalidArgumentError(
        absl::StrCat("WalkOptions: rate_hz ", rate_hz, " must be positive and finite"));
  }
  const double frames = std::round(duration_s * rate_hz);
  if (frames < 1.0 || frames > kMaxFrames) {
    return absl::InvalidArgumentError(absl::StrCat("WalkOptions: duration_s ", duration_s,
                                                   " at rate_hz ", rate_hz, " gives ", frames,
                                                   " frames; need 1 to ", kMaxFrames));
  }
  absl::Status status = CheckSpread("speed_m_per_s", speed_m_per_s, speed_spread_m_per_s, 0.0, 3.0);
  if (!status.ok()) return status;
  status = CheckSpread("cadence_steps_per_min", cadence_steps_per_min, cadence_spread_steps_per_min,
                       40.0, 200.0);
  if (!status.ok()) return status;
  return CheckSpread("body_height_m", body_height_m, body_height_spread_m, 0.5, 2.5);
}

absl::StatusOr<WalkParameters> DrawWalkParameters(const WalkOptions& options) {
  absl::Status status = options.Validate();
  if (!status.ok()) return status;
  std::mt19937_64 engine(options.seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  // One draw each, always in this order, so a seed means the same walk.
  const double u_speed = unit(engine);
  const double u_cadence = unit(engine);
  const double u_height = unit(engine);
  const double u_phase = unit(engine);
  WalkParameters parameters;
  parameters.speed_m_per_s =
      options.speed_m_per_s + options.speed_spread_m_per_s * (2.0 * u_speed - 1.0);
  parameters.cadence_steps_per_min = options.cadence_steps_per_min +
                                     options.cadence_spread_steps_per_min * (2.0 * u_cadence - 1.0);
  parameters.body_height_m =
      options.body_height_m + options.body_height_spread_m * (2.0 * u_height - 1.0);
  parameters.start_phase = u_phase;
  return parameters;
}

absl::StatusOr<Eigen::VectorXd> WalkBoneLengths(const WalkOptions& options) {
  absl::StatusOr<WalkParameters> parameters = DrawWalkParameters(options);
  if (!parameters.ok()) return parameters.status();
  absl::StatusOr<skeleton::Skeleton> skeleton = skeleton::BuiltIn(options.skeleton);
  if (!skeleton.ok()) return skeleton.status();
  absl::StatusOr<motion::Positions> positions_m = PositionsOf(PoseAt(*parameters, 0.0), *skeleton);
  if (!positions_m.ok()) return positions_m.status();
  return motion::BoneLengths(*skeleton, *positions_m);
}

absl::StatusOr<motion::Recording> Walk(const WalkOptions& options) {
  absl::StatusOr<WalkParameters> parameters = DrawWalkParameters(options);
  if (!parameters.ok()) return parameters.status();
  absl::StatusOr<skeleton::Skeleton> skeleton = skeleton::BuiltIn(options.skeleton);
  if (!skeleton.ok()) return skeleton.status();

  motion::Recording recording;
  recording.skeleton = *std::move(skeleton);
  recording.nominal_rate_hz = options.rate_hz;
  recording.source = absl::StrCat("synthetic:", options.duration_s);
  const int64_t frame_count = std::llround(options.duration_s * options.rate_hz);
  recording.frames.reserve(frame_count);
  for (int64_t k = 0; k < frame_count; ++k) {
    motion::Frame frame;
    frame.capture_time_us = motion::UniformTimeUs(k, options.rate_hz);
    absl::StatusOr<motion::Positions> positions_m =
        PositionsOf(PoseAt(*parameters, frame.capture_time_s()), recording.skeleton);
    if (!positions_m.ok()) return positions_m.status();
    frame.positions_m = *std::move(positions_m);
    frame.confidence = Eigen::VectorXd::Ones(recording.skeleton.joint_count());
    recording.frames.push_back(std::move(frame));
  }
  return recording;
}

}  // namespace mocap::synth
