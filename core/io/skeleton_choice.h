// SkeletonChoice: which joint set a motion-capture file reader returns.
//
//   kCmu21  the built-in "cmu21" skeleton (core/skeleton/builtin.h), 21 joints,
//           the set the paper evaluates on; readers map the file's joints to it.
//   kFull   every joint of the file, named as in the file.
//
//   AsfAmcOptions options;
//   options.skeleton = SkeletonChoice::kFull;  // 31 ASF bones + root
#ifndef MOCAP_CORE_IO_SKELETON_CHOICE_H_
#define MOCAP_CORE_IO_SKELETON_CHOICE_H_

namespace mocap::io {

enum class SkeletonChoice {
  kCmu21,  // map to BuiltIn("cmu21")
  kFull,   // the file's own joints
};

}  // namespace mocap::io

#endif  // MOCAP_CORE_IO_SKELETON_CHOICE_H_
