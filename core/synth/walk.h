// Walk: a synthetic walking capture, the embedded default that the demo and
// the tests can always use when no real recording is at hand.
//
// A parametric gait cycle of joint angles drives the forward kinematics of a
// body whose segment lengths are fixed fractions of the body height H (Winter,
// "Biomechanics and Motor Control of Human Movement", segment-length chart):
//
//   hip-joint height 0.530 H = thigh 0.245 H + shank 0.246 H + ankle 0.039 H,
//   shoulder width 0.259 H, upper arm 0.186 H, forearm 0.146 H,
//   and the trunk and foot values of kBody in walk.cc.
//
// Gait phase of the left leg φ = frac(φ0 + t·cadence/120) (0 = left heel
// strike; one stride = two steps, cadence in steps/min); the right leg runs at
// φ + 1/2. Angles in degrees; (W1)-(W3) are periodic C¹ cubic Hermite curves
// (W0, Catmull–Rom tangents) through key points of normal gait (Perry; Winter):
//
//   (W1) hip flexion in the pelvis frame: 30 at heel strike, −10 at 50 %,
//        31 at 87 %                                       (+30 … −10)
//   (W2) knee flexion: 3 at heel strike, 17 at 14 % (stance hump), 5 at 38 %,
//        15 at 50 %, 42 at toe-off (62 %), 60 at 72 % (swing hump), 6 at 95 %
//   (W3) ankle dorsiflexion: −6 at 7 %, +10 at 43 %, −18 at 62 %, ~0 in swing
//   (W4) pelvis: constant anterior tilt 8°, rotation −4·cos 2πφ about the
//        vertical, obliquity 3·sin 2πφ (the swing side drops); thorax
//        counter-rotates by half the pelvis rotation and leans 4 + cos 4πφ
//        forward. The thighs follow the heading; their pitch from the
//        vertical is θ_h − 8° (+22 … −18), so both feet reach the floor at
//        heel strike and toe-off.
//   (W5) shoulder flexion 3 − 15·cos 2πφ (the arm swings against the leg of
//        its side), 6° abduction, elbow flexion 22 − 8·cos 2πφ
//   (W6) root: z = v·t forward, x = 0.012 H·sin 2πφ sway toward the stance
//        leg, and y chosen each frame so that the lowest contact point (the
//        heels, 0.039 H below and 0.035 H behind the ankles, and the toe
//        bases) touches y = 0; the vertical bob (~4 cm) follows from the legs.
//
// Axes: right-handed, y up, z forward (the walking direction), x to the
// walker's LEFT. (With x to the right and z forward the axes would be
// left-handed and the pelvis frame of algorithms.md §5.2, x_p = y_p × z_p,
// would point backwards.) Metres, seconds. Every joint is placed as parent +
// R_segment·offset, so bone lengths are constant to rounding. The model is
// kinematic: stance feet are not pinned to the floor and slide a little.
//
// Seeded variation: speed, cadence and body height are drawn once per
// recording, uniformly in [value − spread, value + spread], from a
// std::mt19937_64 seeded with options.seed, and so is the start phase φ0.
//
//   WalkOptions options;
//   options.skeleton = "lower6";
//   absl::StatusOr<motion::Recording> walk = Walk(options);  // 1200 frames at 120 Hz
#ifndef MOCAP_CORE_SYNTH_WALK_H_
#define MOCAP_CORE_SYNTH_WALK_H_

#include <cstdint>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/motion/motion.h"

namespace mocap::synth {

struct WalkOptions {
  std::string skeleton = "cmu21";  // "cmu21" (all 21 joints) or "lower6" (hips, knees, ankles)
  double duration_s = 10.0;        // seconds; frame count = round(duration_s · rate_hz)
  double rate_hz = 120.0;          // frames per second
  uint64_t seed = 1;               // seeds the variation below

  double speed_m_per_s = 1.3;                 // mean forward walking speed, m/s
  double speed_spread_m_per_s = 0.1;          // speed drawn uniformly within ± this, m/s
  double cadence_steps_per_min = 110.0;       // mean cadence, steps per minute (2 steps = 1 stride)
  double cadence_spread_steps_per_min = 5.0;  // cadence drawn uniformly within ± this, steps/min
  double body_height_m = 1.75;                // mean body height H, metres
  double body_height_spread_m = 0.08;         // H drawn uniformly within ± this, metres

  // INVALID_ARGUMENT unless: skeleton is "cmu21" or "lower6"; duration and
  // rate positive and finite with 1 ≤ frames ≤ 10^7; every spread in
  // [0, value); speed ≤ 3 m/s; cadence in [40, 200] steps/min; height in
  // [0.5, 2.5] m (after the spread).
  absl::Status Validate() const;
};

// The values one recording was drawn with (what the seed picked).
struct WalkParameters {
  double speed_m_per_s = 0.0;          // forward speed of the root, m/s
  double cadence_steps_per_min = 0.0;  // steps per minute
  double body_height_m = 0.0;          // H, metres
  double start_phase = 0.0;            // φ0 of the left leg at t = 0, in [0, 1)
};

// The parameters Walk(options) uses; errors as options.Validate().
absl::StatusOr<WalkParameters> DrawWalkParameters(const WalkOptions& options);

// Bone lengths of the walker's body on the chosen skeleton, in bone order,
// metres: what every frame of Walk(options) has. Errors as options.Validate().
absl::StatusOr<Eigen::VectorXd> WalkBoneLengths(const WalkOptions& options);

// The walk: round(duration_s · rate_hz) frames, capture_time_us =
// motion::UniformTimeUs(k, rate_hz) (the pose is computed at that rounded
// time), confidence 1, nominal_rate_hz = rate_hz, source "synthetic:<seconds>".
// Errors as options.Validate().
absl::StatusOr<motion::Recording> Walk(const WalkOptions& options);

}  // namespace mocap::synth

#endif  // MOCAP_CORE_SYNTH_WALK_H_
