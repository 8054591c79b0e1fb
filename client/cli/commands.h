// The subcommands of mocap-refine. Each takes argv with argv[0] = its name and
// returns the process exit code (0 ok, 1 failure, 2 bad usage).
#ifndef MOCAP_CLIENT_CLI_COMMANDS_H_
#define MOCAP_CLIENT_CLI_COMMANDS_H_

namespace mocap::cli {

struct Command {
  const char* name;
  const char* summary;
  int (*run)(int argc, char** argv);
};

}  // namespace mocap::cli

#endif  // MOCAP_CLIENT_CLI_COMMANDS_H_
