// What the readers of user files share: length units by name, a joint map
// file naming which skeleton joint each file column (or TRC marker) holds,
// and the check that refuses units that make a body absurd.
//
// A joint map file (--joint_map) is CSV, one `column_name,joint` per line; a
// first line `column_name,joint` is a header, `#` starts a comment:
//
//   column_name,joint
//   RHip,RightUpLeg
//   RKnee,RightLeg
//
//   absl::StatusOr<double> scale = UnitsToMetres("mm");          // 0.001
//   absl::StatusOr<ColumnMap> map = ReadColumnMap("pose2sim.csv");
//   map->JointFor("RKnee");                                      // "RightLeg"
#ifndef MOCAP_CORE_IO_COLUMN_MAP_H_
#define MOCAP_CORE_IO_COLUMN_MAP_H_

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "core/motion/motion.h"
#include "core/skeleton/skeleton.h"

namespace mocap::io {

// Metres per unit for "m", "cm", "mm" (also "meters", "millimeters",
// "centimeters", any case); INVALID_ARGUMENT naming the accepted units otherwise.
absl::StatusOr<double> UnitsToMetres(absl::string_view units);

class ColumnMap final {
 public:
  struct Entry {
    std::string column;
    std::string joint;
    int line = 0;  // in the map file
  };
  ColumnMap() = default;

  // INVALID_ARGUMENT "PATH:LINE: problem" for a line that is not two
  // non-empty fields or a column named twice; NOT_FOUND for a missing file.
  static absl::StatusOr<ColumnMap> Read(const std::string& path);
  static absl::StatusOr<ColumnMap> Parse(const std::string& path, std::string text);

  bool empty() const { return entries_.empty(); }
  const std::vector<Entry>& entries() const { return entries_; }
  const std::string& path() const { return path_; }
  // The joint the column holds, or "" when the map does not name it.
  std::string JointFor(absl::string_view column) const;
  // INVALID_ARGUMENT "PATH:LINE: joint 'X' is not a joint of SKELETON" for
  // the first entry whose joint the skeleton lacks.
  absl::Status CheckJoints(const skeleton::Skeleton& skeleton) const;

 private:
  std::string path_;
  std::vector<Entry> entries_;
};

// The longest plausible human bone, metres (a femur is about 0.5 m).
inline constexpr double kMaxPlausibleBoneM = 2.5;

// INVALID_ARGUMENT "SOURCE: bone 'A-B' is N m long (median over the frames);
// the units look wrong (--units m|cm|mm)" when a bone's median length exceeds
// kMaxPlausibleBoneM (a file in millimetres read as metres makes a femur
// hundreds of metres long), or when every bone's median is under 1 mm while
// the joints are apart (metres read as millimetres).
absl::Status CheckPlausibleUnits(const motion::Recording& recording);

}  // namespace mocap::io

#endif  // MOCAP_CORE_IO_COLUMN_MAP_H_
