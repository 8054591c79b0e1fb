// Helpers for tests that run the project's programs: a whole file as text,
// and a shell command with its output captured in files.
//
//   const int code = RunCaptured("ls /", dir + "/ls.out");  // stderr in ls.out.err
//   EXPECT_EQ(code, 0) << ReadWholeFile(dir + "/ls.out.err");
//   RunCli("eval --input synthetic:1", out);  // where MOCAP_CLI_BINARY is defined
#ifndef MOCAP_TESTS_TESTING_COMMAND_LINE_H_
#define MOCAP_TESTS_TESTING_COMMAND_LINE_H_

#include <sys/wait.h>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

namespace mocap::testing {

// The file's bytes; empty when it cannot be read.
inline std::string ReadWholeFile(const std::string& path) {
  std::ifstream file(path, std::ios::binary);
  std::ostringstream contents;
  contents << file.rdbuf();
  return contents.str();
}

// Runs `command` through the shell with stdout in out_path and stderr in
// out_path + ".err"; its exit code, or -1 when it did not exit normally.
inline int RunCaptured(const std::string& command, const std::string& out_path) {
  const std::string line = command + " >" + out_path + " 2>" + out_path + ".err";
  const int status = std::system(line.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

#ifdef MOCAP_CLI_BINARY
// `mocap-refine <args>`, as RunCaptured.
inline int RunCli(const std::string& args, const std::string& out_path) {
  return RunCaptured(std::string(MOCAP_CLI_BINARY) + " " + args, out_path);
}
#endif

}  // namespace mocap::testing

#endif  // MOCAP_TESTS_TESTING_COMMAND_LINE_H_
