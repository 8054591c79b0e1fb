// mocap-refine: the command-line client. `mocap-refine help` lists the
// subcommands; `mocap-refine SUBCOMMAND --help` shows a subcommand's flags.
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "client/cli/commands.h"
#include "client/cli/flags.h"

namespace mocap::cli {
namespace {

const std::vector<Command>& Commands() {
  static const auto* const kCommands = new std::vector<Command>{
      {"refine", "refines recordings in process: positions, angles, report, quality numbers",
       RunRefine},
      {"skeletons", "lists the built-in skeletons: joints, bones, angles", RunSkeletons},
      {"convert", "loads a recording spec, optionally adds noise, writes CSV/TRC", RunConvert},
      {"eval", "evaluates methods offline against the truth (the paper's tables)", RunEval},
      {"tune", "searches method parameters on named clips, writes a --params file", RunTune},
      {"stream", "streams a recording through mocap-refine-server, reports latency and errors",
       RunStream},
      {"loadtest", "many simulated stations against a local server: latency, loss, capacity",
       RunLoadtest},
  };
  return *kCommands;
}

void PrintHelp(std::FILE* out) {
  std::fprintf(out, "usage: mocap-refine SUBCOMMAND [flags]\n\nsubcommands:\n");
  for (const Command& command : Commands()) {
    std::fprintf(out, "  %-10s %s\n", command.name, command.summary);
  }
  std::fprintf(out, "\n`mocap-refine SUBCOMMAND --help` lists its flags.\n");
}

}  // namespace
}  // namespace mocap::cli

int main(int argc, char** argv) {
  using mocap::cli::Commands;
  if (argc < 2 || std::strcmp(argv[1], "help") == 0 || std::strcmp(argv[1], "--help") == 0) {
    mocap::cli::PrintHelp(argc < 2 ? stderr : stdout);
    return argc < 2 ? 2 : 0;
  }
  for (const mocap::cli::Command& command : Commands()) {
    if (std::strcmp(argv[1], command.name) == 0) return command.run(argc - 1, argv + 1);
  }
  std::vector<std::string> names;
  for (const mocap::cli::Command& command : Commands()) names.emplace_back(command.name);
  const std::string nearest = mocap::cli::Nearest(argv[1], names);
  std::fprintf(stderr, "mocap-refine: unknown subcommand '%s'%s\n\n", argv[1],
               nearest.empty() ? "" : (" (did you mean " + nearest + "?)").c_str());
  mocap::cli::PrintHelp(stderr);
  return 2;
}
