#include "core/skeleton/builtin.h"

#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"

namespace mocap::skeleton {
namespace {

// Joint name and parent name ("" for the root), in the order stations send.
using JointList = std::vector<std::pair<std::string, std::string>>;

Skeleton Build(const std::string& name, const JointList& joints) {
  std::vector<std::string> names;
  for (const auto& joint : joints) names.push_back(joint.first);
  std::vector<int> parents;
  for (const auto& joint : joints) {
    int parent = kNoParent;
    for (int j = 0; j < static_cast<int>(names.size()); ++j) {
      if (names[j] == joint.second) parent = j;
    }
    parents.push_back(parent);
  }
  absl::StatusOr<Skeleton> skeleton = Skeleton::Create(name, std::move(names), std::move(parents));
  // The tables below are fixed; a failure here is a bug in them.
  if (!skeleton.ok()) std::abort();
  return *std::move(skeleton);
}

AngleDefinition UpperAngle(const Skeleton& s, const char* name, AngleKind kind, Side side,
                           const char* proximal, const char* middle, const char* distal) {
  AngleDefinition angle;
  angle.name = name;
  angle.kind = kind;
  angle.side = side;
  angle.proximal = s.FindJoint(proximal);
  angle.middle = middle[0] ? s.FindJoint(middle) : kNoJoint;
  angle.distal = s.FindJoint(distal);
  return angle;
}

// Lower-limb angles plus elbows and trunk for full-body skeletons.
void AddAngles(Skeleton& s, const char* left_hip, const char* right_hip, const char* spine,
               const char* left_knee, const char* right_knee, const char* left_ankle,
               const char* right_ankle, const char* shoulder_names[2], const char* elbow_names[2],
               const char* wrist_names[2], const char* trunk_base, const char* trunk_top) {
  std::vector<AngleDefinition> angles = LowerLimbAngles(s, left_hip, right_hip, spine, left_knee,
                                                        right_knee, left_ankle, right_ankle);
  if (shoulder_names != nullptr) {
    angles.push_back(UpperAngle(s, "left_elbow_flexion", AngleKind::kElbowFlexion, Side::kLeft,
                                shoulder_names[0], elbow_names[0], wrist_names[0]));
    angles.push_back(UpperAngle(s, "right_elbow_flexion", AngleKind::kElbowFlexion, Side::kRight,
                                shoulder_names[1], elbow_names[1], wrist_names[1]));
  }
  if (trunk_base != nullptr) {
    for (auto [angle_name, kind] :
         {std::pair{"trunk_flexion", AngleKind::kTrunkFlexion},
          std::pair{"trunk_lateral_flexion", AngleKind::kTrunkLateralFlexion}}) {
      AngleDefinition angle =
          UpperAngle(s, angle_name, kind, Side::kCentre, trunk_base, "", trunk_top);
      angle.left_hip = s.FindJoint(left_hip);
      angle.right_hip = s.FindJoint(right_hip);
      angles.push_back(angle);
    }
  }
  if (!s.SetAngles(std::move(angles)).ok()) std::abort();
}

Skeleton Cmu21() {
  Skeleton s = Build("cmu21", {{"Hips", ""},
                               {"LeftUpLeg", "Hips"},
                               {"LeftLeg", "LeftUpLeg"},
                               {"LeftFoot", "LeftLeg"},
                               {"LeftToeBase", "LeftFoot"},
                               {"RightUpLeg", "Hips"},
                               {"RightLeg", "RightUpLeg"},
                               {"RightFoot", "RightLeg"},
                               {"RightToeBase", "RightFoot"},
                               {"Spine", "Hips"},
                               {"Spine1", "Spine"},
                               {"Neck1", "Spine1"},
                               {"Head", "Neck1"},
                               {"LeftArm", "Spine1"},
                               {"LeftForeArm", "LeftArm"},
                               {"LeftHand", "LeftForeArm"},
                               {"LeftHandIndex1", "LeftHand"},
                               {"RightArm", "Spine1"},
                               {"RightForeArm", "RightArm"},
                               {"RightHand", "RightForeArm"},
                               {"RightHandIndex1", "RightHand"}});
  const char* shoulders[2] = {"LeftArm", "RightArm"};
  const char* elbows[2] = {"LeftForeArm", "RightForeArm"};
  const char* wrists[2] = {"LeftHand", "RightHand"};
  AddAngles(s, "LeftUpLeg", "RightUpLeg", "Spine", "LeftLeg", "RightLeg", "LeftFoot", "RightFoot",
            shoulders, elbows, wrists, "Hips", "Neck1");
  return s;
}

Skeleton Lower6() {
  Skeleton s = Build("lower6", {{"LeftHip", ""},
                                {"LeftKnee", "LeftHip"},
                                {"LeftAnkle", "LeftKnee"},
                                {"RightHip", "LeftHip"},
                                {"RightKnee", "RightHip"},
                                {"RightAnkle", "RightKnee"}});
  AddAngles(s, "LeftHip", "RightHip", "", "LeftKnee", "RightKnee", "LeftAnkle", "RightAnkle",
            nullptr, nullptr, nullptr, nullptr, nullptr);
  return s;
}

// Depth-sensor skeletons put a straight knee a few degrees off the thigh's
// line sideways; their knee flexion is read in the sagittal plane (A7s).
void UseSagittalKnees(Skeleton& s) {
  std::vector<AngleDefinition> angles = s.angles();
  for (AngleDefinition& angle : angles) angle.sagittal = angle.kind == AngleKind::kKneeFlexion;
  if (!s.SetAngles(std::move(angles)).ok()) std::abort();
}

// Hip flexion of kinect_v2 as defined by (A5) with β = 0 reads about −15° in
// upright standing: −14.8° on the Vicon joint centres of UI-PRMD subject 1's
// standing trials (m07–m10, episode 2, the first 0.2 s, both sides), −14.1°
// on their Kinect. β = 15° makes standing read ≈ 0 (docs/angles.md).
constexpr double kKinectV2HipFlexionOffsetDeg = 15.0;

Skeleton KinectV2() {
  // Kinect for Windows SDK 2.0 JointType enumeration, 0..24.
  Skeleton s = Build("kinect_v2", {{"SpineBase", ""},
                                   {"SpineMid", "SpineBase"},
                                   {"Neck", "SpineShoulder"},
                                   {"Head", "Neck"},
                                   {"ShoulderLeft", "SpineShoulder"},
                                   {"ElbowLeft", "ShoulderLeft"},
                                   {"WristLeft", "ElbowLeft"},
                                   {"HandLeft", "WristLeft"},
                                   {"ShoulderRight", "SpineShoulder"},
                                   {"ElbowRight", "ShoulderRight"},
                                   {"WristRight", "ElbowRight"},
                                   {"HandRight", "WristRight"},
                                   {"HipLeft", "SpineBase"},
                                   {"KneeLeft", "HipLeft"},
                                   {"AnkleLeft", "KneeLeft"},
                                   {"FootLeft", "AnkleLeft"},
                                   {"HipRight", "SpineBase"},
                                   {"KneeRight", "HipRight"},
                                   {"AnkleRight", "KneeRight"},
                                   {"FootRight", "AnkleRight"},
                                   {"SpineShoulder", "SpineMid"},
                                   {"HandTipLeft", "HandLeft"},
                                   {"ThumbLeft", "WristLeft"},
                                   {"HandTipRight", "HandRight"},
                                   {"ThumbRight", "WristRight"}});
  const char* shoulders[2] = {"ShoulderLeft", "ShoulderRight"};
  const char* elbows[2] = {"ElbowLeft", "ElbowRight"};
  const char* wrists[2] = {"WristLeft", "WristRight"};
  AddAngles(s, "HipLeft", "HipRight", "SpineMid", "KneeLeft", "KneeRight", "AnkleLeft",
            "AnkleRight", shoulders, elbows, wrists, "SpineBase", "SpineShoulder");
  UseSagittalKnees(s);
  std::vector<AngleDefinition> angles = s.angles();
  for (AngleDefinition& angle : angles) {
    if (angle.kind == AngleKind::kHipFlexion)
      angle.flexion_offset_deg = kKinectV2HipFlexionOffsetDeg;
  }
  if (!s.SetAngles(std::move(angles)).ok()) std::abort();
  return s;
}

Skeleton AzureKinect() {
  // Azure Kinect Body Tracking SDK k4abt_joint_id_t, 0..31.
  Skeleton s = Build("azure_kinect", {{"PELVIS", ""},
                                      {"SPINE_NAVEL", "PELVIS"},
                                      {"SPINE_CHEST", "SPINE_NAVEL"},
                                      {"NECK", "SPINE_CHEST"},
                                      {"CLAVICLE_LEFT", "SPINE_CHEST"},
                                      {"SHOULDER_LEFT", "CLAVICLE_LEFT"},
                                      {"ELBOW_LEFT", "SHOULDER_LEFT"},
                                      {"WRIST_LEFT", "ELBOW_LEFT"},
                                      {"HAND_LEFT", "WRIST_LEFT"},
                                      {"HANDTIP_LEFT", "HAND_LEFT"},
                                      {"THUMB_LEFT", "WRIST_LEFT"},
                                      {"CLAVICLE_RIGHT", "SPINE_CHEST"},
                                      {"SHOULDER_RIGHT", "CLAVICLE_RIGHT"},
                                      {"ELBOW_RIGHT", "SHOULDER_RIGHT"},
                                      {"WRIST_RIGHT", "ELBOW_RIGHT"},
                                      {"HAND_RIGHT", "WRIST_RIGHT"},
                                      {"HANDTIP_RIGHT", "HAND_RIGHT"},
                                      {"THUMB_RIGHT", "WRIST_RIGHT"},
                                      {"HIP_LEFT", "PELVIS"},
                                      {"KNEE_LEFT", "HIP_LEFT"},
                                      {"ANKLE_LEFT", "KNEE_LEFT"},
                                      {"FOOT_LEFT", "ANKLE_LEFT"},
                                      {"HIP_RIGHT", "PELVIS"},
                                      {"KNEE_RIGHT", "HIP_RIGHT"},
                                      {"ANKLE_RIGHT", "KNEE_RIGHT"},
                                      {"FOOT_RIGHT", "ANKLE_RIGHT"},
                                      {"HEAD", "NECK"},
                                      {"NOSE", "HEAD"},
                                      {"EYE_LEFT", "HEAD"},
                                      {"EAR_LEFT", "HEAD"},
                                      {"EYE_RIGHT", "HEAD"},
                                      {"EAR_RIGHT", "HEAD"}});
  const char* shoulders[2] = {"SHOULDER_LEFT", "SHOULDER_RIGHT"};
  const char* elbows[2] = {"ELBOW_LEFT", "ELBOW_RIGHT"};
  const char* wrists[2] = {"WRIST_LEFT", "WRIST_RIGHT"};
  AddAngles(s, "HIP_LEFT", "HIP_RIGHT", "SPINE_NAVEL", "KNEE_LEFT", "KNEE_RIGHT", "ANKLE_LEFT",
            "ANKLE_RIGHT", shoulders, elbows, wrists, "PELVIS", "NECK");
  UseSagittalKnees(s);
  return s;
}

// (target joint, source joint) pairs for each supported map.
using NamePairs = std::vector<std::pair<std::string, std::string>>;

const NamePairs* FindMapTable(absl::string_view source, absl::string_view target) {
  static const auto* const kKinectV2ToLower6 = new NamePairs{
      {"LeftHip", "HipLeft"},   {"LeftKnee", "KneeLeft"},   {"LeftAnkle", "AnkleLeft"},
      {"RightHip", "HipRight"}, {"RightKnee", "KneeRight"}, {"RightAnkle", "AnkleRight"}};
  static const auto* const kAzureToLower6 = new NamePairs{
      {"LeftHip", "HIP_LEFT"},   {"LeftKnee", "KNEE_LEFT"},   {"LeftAnkle", "ANKLE_LEFT"},
      {"RightHip", "HIP_RIGHT"}, {"RightKnee", "KNEE_RIGHT"}, {"RightAnkle", "ANKLE_RIGHT"}};
  static const auto* const kCmu21ToLower6 = new NamePairs{
      {"LeftHip", "LeftUpLeg"},   {"LeftKnee", "LeftLeg"},   {"LeftAnkle", "LeftFoot"},
      {"RightHip", "RightUpLeg"}, {"RightKnee", "RightLeg"}, {"RightAnkle", "RightFoot"}};
  static const auto* const kKinectV2ToCmu21 = new NamePairs{{"Hips", "SpineBase"},
                                                            {"LeftUpLeg", "HipLeft"},
                                                            {"LeftLeg", "KneeLeft"},
                                                            {"LeftFoot", "AnkleLeft"},
                                                            {"LeftToeBase", "FootLeft"},
                                                            {"RightUpLeg", "HipRight"},
                                                            {"RightLeg", "KneeRight"},
                                                            {"RightFoot", "AnkleRight"},
                                                            {"RightToeBase", "FootRight"},
                                                            {"Spine", "SpineMid"},
                                                            {"Spine1", "SpineShoulder"},
                                                            {"Neck1", "Neck"},
                                                            {"Head", "Head"},
                                                            {"LeftArm", "ShoulderLeft"},
                                                            {"LeftForeArm", "ElbowLeft"},
                                                            {"LeftHand", "WristLeft"},
                                                            {"LeftHandIndex1", "HandLeft"},
                                                            {"RightArm", "ShoulderRight"},
                                                            {"RightForeArm", "ElbowRight"},
                                                            {"RightHand", "WristRight"},
                                                            {"RightHandIndex1", "HandRight"}};
  static const auto* const kAzureToCmu21 = new NamePairs{{"Hips", "PELVIS"},
                                                         {"LeftUpLeg", "HIP_LEFT"},
                                                         {"LeftLeg", "KNEE_LEFT"},
                                                         {"LeftFoot", "ANKLE_LEFT"},
                                                         {"LeftToeBase", "FOOT_LEFT"},
                                                         {"RightUpLeg", "HIP_RIGHT"},
                                                         {"RightLeg", "KNEE_RIGHT"},
                                                         {"RightFoot", "ANKLE_RIGHT"},
                                                         {"RightToeBase", "FOOT_RIGHT"},
                                                         {"Spine", "SPINE_NAVEL"},
                                                         {"Spine1", "SPINE_CHEST"},
                                                         {"Neck1", "NECK"},
                                                         {"Head", "HEAD"},
                                                         {"LeftArm", "SHOULDER_LEFT"},
                                                         {"LeftForeArm", "ELBOW_LEFT"},
                                                         {"LeftHand", "WRIST_LEFT"},
                                                         {"LeftHandIndex1", "HAND_LEFT"},
                                                         {"RightArm", "SHOULDER_RIGHT"},
                                                         {"RightForeArm", "ELBOW_RIGHT"},
                                                         {"RightHand", "WRIST_RIGHT"},
                                                         {"RightHandIndex1", "HAND_RIGHT"}};
  if (target == "lower6") {
    if (source == "kinect_v2") return kKinectV2ToLower6;
    if (source == "azure_kinect") return kAzureToLower6;
    if (source == "cmu21") return kCmu21ToLower6;
  }
  if (target == "cmu21") {
    if (source == "kinect_v2") return kKinectV2ToCmu21;
    if (source == "azure_kinect") return kAzureToCmu21;
  }
  return nullptr;
}

}  // namespace

absl::StatusOr<Skeleton> BuiltIn(absl::string_view name) {
  if (name == "cmu21") return Cmu21();
  if (name == "lower6") return Lower6();
  if (name == "kinect_v2") return KinectV2();
  if (name == "azure_kinect") return AzureKinect();
  return absl::NotFoundError(
      absl::StrCat("unknown skeleton '", name, "'; known: ", absl::StrJoin(BuiltInNames(), ", ")));
}

std::vector<std::string> BuiltInNames() { return {"cmu21", "lower6", "kinect_v2", "azure_kinect"}; }

absl::StatusOr<JointMap> MakeJointMap(
    const Skeleton& source, const Skeleton& target,
    const std::vector<std::pair<std::string, std::string>>& target_to_source) {
  JointMap map{source.name(), target.name(), std::vector<int>(target.joint_count(), kNoJoint)};
  for (const auto& [target_name, source_name] : target_to_source) {
    const int t = target.FindJoint(target_name);
    const int s = source.FindJoint(source_name);
    if (t == kNoJoint || s == kNoJoint) {
      return absl::InvalidArgumentError(
          absl::StrCat("joint map ", source.name(), " -> ", target.name(), ": unknown joint '",
                       t == kNoJoint ? target_name : source_name, "'"));
    }
    map.source_joint[t] = s;
  }
  return map;
}

absl::StatusOr<JointMap> BuiltInMap(absl::string_view source, absl::string_view target) {
  const NamePairs* table = FindMapTable(source, target);
  if (table == nullptr) {
    return absl::NotFoundError(
        absl::StrCat("no built-in joint map from '", source, "' to '", target, "'"));
  }
  absl::StatusOr<Skeleton> from = BuiltIn(source);
  absl::StatusOr<Skeleton> to = BuiltIn(target);
  if (!from.ok()) return from.status();
  if (!to.ok()) return to.status();
  return MakeJointMap(*from, *to, *table);
}

}  // namespace mocap::skeleton
