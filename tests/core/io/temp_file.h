// Test helper: writes a small text file under a folder of this test process
// and returns its path, for readers that take file names. The folder
// (TempDir()/mocap_io_<pid>/) keeps concurrent test processes apart and is
// removed when the process ends.
//
//   std::string path = WriteTempFile("chain.bvh", "HIERARCHY\nROOT A\n...");
//   std::string bad = ReplacedOnce(kChain, "Frames: 2", "Frames: 1");  // a broken variant
#ifndef MOCAP_TESTS_CORE_IO_TEMP_FILE_H_
#define MOCAP_TESTS_CORE_IO_TEMP_FILE_H_

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <system_error>
#include <utility>

#include "core/motion/motion.h"
#include "gtest/gtest.h"

namespace mocap::io {

// The process's folder, created on first use and removed at exit.
inline const std::string& TempFolder() {
  struct Folder {
    Folder() : path(::testing::TempDir() + "mocap_io_" + std::to_string(::getpid()) + "/") {
      std::filesystem::create_directories(path);
    }
    ~Folder() {
      std::error_code ignored;
      std::filesystem::remove_all(path, ignored);
    }
    std::string path;
  };
  static const Folder folder;
  return folder.path;
}

inline std::string TempPath(const std::string& name) { return TempFolder() + name; }

inline std::string WriteTempFile(const std::string& name, const std::string& contents) {
  const std::string path = TempPath(name);
  std::ofstream(path, std::ios::binary | std::ios::trunc) << contents;
  return path;
}

// `text` with the first `from` replaced by `to`; a test failure when `from`
// is not there (the variant would silently equal the original).
inline std::string ReplacedOnce(std::string text, const std::string& from, const std::string& to) {
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

// The frames of `take` repeated (cyclically) to `frames` frames at 30 Hz:
// a recording larger than a writer's buffer from a small one.
inline motion::Recording Repeated(const motion::Recording& take, int frames) {
  motion::Recording large = take;
  large.frames.clear();
  for (int k = 0; k < frames; ++k) {
    motion::Frame frame = take.frames[k % take.frames.size()];
    frame.capture_time_us = k * int64_t{33333};
    large.frames.push_back(std::move(frame));
  }
  return large;
}

}  // namespace mocap::io

#endif  // MOCAP_TESTS_CORE_IO_TEMP_FILE_H_
