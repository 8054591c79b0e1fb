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

int RunConvert(int argc, char** argv);    // convert_command.cc
int RunEval(int argc, char** argv);       // eval_command.cc
int RunTune(int argc, char** argv);       // tune_command.cc
int RunStream(int argc, char** argv);     // stream_command.cc
int RunLoadtest(int argc, char** argv);   // loadtest_command.cc
int RunRefine(int argc, char** argv);     // refine_command.cc
int RunSkeletons(int argc, char** argv);  // skeletons_command.cc

}  // namespace mocap::cli

#endif  // MOCAP_CLIENT_CLI_COMMANDS_H_
