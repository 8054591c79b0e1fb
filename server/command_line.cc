#include "server/command_line.h"

#include <algorithm>
#include <cstdint>
#include <vector>

#include "absl/flags/commandlineflag.h"
#include "absl/flags/reflection.h"
#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/strip.h"
#include "client/cli/flags.h"

namespace mocap::server {

bool HelpRequested(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    const absl::string_view argument = argv[i];
    if (argument == "--") break;
    if (argument == "--help" || argument == "-help" || argument == "-h" ||
        argument == "--helpshort") {
      return true;
    }
  }
  return false;
}

namespace {

// The flags server/main.cc defines, by name.
std::vector<const absl::CommandLineFlag*> ServerFlags() {
  std::vector<const absl::CommandLineFlag*> flags;
  for (const auto& [name, flag] : absl::GetAllFlags()) {
    if (absl::EndsWith(flag->Filename(), "server/main.cc")) flags.push_back(flag);
  }
  return flags;
}

}  // namespace

absl::Status CheckFlagNames(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    absl::string_view argument = argv[i];
    if (argument == "--") break;
    if (!absl::ConsumePrefix(&argument, "-")) continue;  // a value
    absl::ConsumePrefix(&argument, "-");
    const std::string name(argument.substr(0, argument.find('=')));
    if (name.empty() || absl::FindCommandLineFlag(name) != nullptr) continue;
    if (absl::StartsWith(name, "no") && absl::FindCommandLineFlag(name.substr(2)) != nullptr) {
      continue;
    }
    std::vector<std::string> known;
    for (const absl::CommandLineFlag* flag : ServerFlags()) known.emplace_back(flag->Name());
    const std::string nearest = cli::Nearest(name, known);
    return absl::InvalidArgumentError(absl::StrCat(
        "unknown flag --", name,
        nearest.empty() ? std::string(" (see --help)")
                        : absl::StrCat(" (did you mean --", nearest, "? see --help)")));
  }
  return absl::OkStatus();
}

std::string FlagsHelp(absl::string_view usage) {
  std::vector<const absl::CommandLineFlag*> flags = ServerFlags();
  std::sort(flags.begin(), flags.end(),
            [](const absl::CommandLineFlag* a, const absl::CommandLineFlag* b) {
              return a->Name() < b->Name();
            });
  std::string help = absl::StrCat("usage: ", usage, "\n\nflags:\n");
  for (const absl::CommandLineFlag* flag : flags) {
    const std::string default_value = flag->DefaultValue();
    absl::StrAppend(&help, "  --", flag->Name(), "=",
                    default_value.empty() ? "\"\"" : default_value, "\n      ", flag->Help(), "\n");
  }
  absl::StrAppend(&help, "\n--helpfull lists the flags of the libraries too (gRPC, abseil).\n");
  return help;
}

absl::Status CheckListenAddress(absl::string_view flag, absl::string_view address,
                                bool port_zero_ok) {
  auto error = [&](absl::string_view problem) {
    return absl::InvalidArgumentError(absl::StrCat("--", flag, " ", address, ": ", problem));
  };
  const size_t colon = address.rfind(':');
  if (colon == absl::string_view::npos || colon == 0) {
    return error("expected HOST:PORT, e.g. 127.0.0.1:50051");
  }
  const absl::string_view port = address.substr(colon + 1);
  if (port.empty() ||
      !std::all_of(port.begin(), port.end(), [](char c) { return absl::ascii_isdigit(c); })) {
    return error(absl::StrCat("the port '", port, "' is not a number"));
  }
  int64_t value = 0;
  const bool parsed = absl::SimpleAtoi(port, &value);  // fails only beyond int64
  const int64_t lowest = port_zero_ok ? 0 : 1;
  if (!parsed || value < lowest || value > 65535) {
    return error(absl::StrCat("port ", port, " is outside ", lowest, "-65535",
                              port_zero_ok ? " (0: any free port)" : ""));
  }
  return absl::OkStatus();
}

absl::Status CheckListenFlags(absl::string_view listen, absl::string_view health_listen,
                              absl::string_view metrics_address) {
  if (absl::Status valid = CheckListenAddress("listen", listen, true); !valid.ok()) return valid;
  if (!health_listen.empty()) {
    if (absl::Status valid = CheckListenAddress("health_listen", health_listen, true); !valid.ok())
      return valid;
  }
  if (!metrics_address.empty()) {
    return CheckListenAddress("metrics_address", metrics_address, true);
  }
  return absl::OkStatus();
}

}  // namespace mocap::server
