// What mocap-refine-server's main() checks on its command line before it
// starts: a help request (answered with this binary's flags, exit 0) and the
// HOST:PORT flags (port in 1-65535, or 0 where any free port will do).
//
//   if (mocap::server::HelpRequested(argc, argv)) {
//     std::fputs(mocap::server::FlagsHelp("mocap-refine-server [flags]: ...").c_str(), stdout);
//     return 0;
//   }
//   absl::Status ok = CheckListenAddress("listen", "127.0.0.1:99999", /*port_zero_ok=*/true);
//   // INVALID_ARGUMENT "--listen 127.0.0.1:99999: port 99999 is outside 1-65535"
#ifndef MOCAP_SERVER_COMMAND_LINE_H_
#define MOCAP_SERVER_COMMAND_LINE_H_

#include <string>

#include "absl/status/status.h"
#include "absl/strings/string_view.h"

namespace mocap::server {

// Whether argv asks for help: --help, -help, -h or --helpshort.
bool HelpRequested(int argc, char** argv);

// OK when every --flag of argv is one abseil knows (as `name` or, for a bool,
// `noname`); INVALID_ARGUMENT "unknown flag --lisen (did you mean --listen?
// see --help)" otherwise, the suggestion among the flags of server/main.cc.
absl::Status CheckFlagNames(int argc, char** argv);

// `usage`, then every flag defined in server/main.cc: name, default, help.
std::string FlagsHelp(absl::string_view usage);

// OK for HOST:PORT with PORT in 1-65535 (0 too when port_zero_ok: any free
// port); INVALID_ARGUMENT naming --flag and the address otherwise.
absl::Status CheckListenAddress(absl::string_view flag, absl::string_view address,
                                bool port_zero_ok);

// CheckListenAddress of --listen, and of --health_listen and
// --metrics_address unless empty (none); port 0 is any free port.
absl::Status CheckListenFlags(absl::string_view listen, absl::string_view health_listen,
                              absl::string_view metrics_address);

}  // namespace mocap::server

#endif  // MOCAP_SERVER_COMMAND_LINE_H_
