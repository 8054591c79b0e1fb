// Command-line flags of one mocap-refine subcommand.
//
// Each subcommand declares the flags it accepts with a help line; Parse reads
// `--name=value`, `--name value` and bare `--switch`, keeps repeated flags in
// order, and rejects unknown flags and missing values with a message naming
// the flag (and, for an unknown one, the nearest known flag: "did you mean
// --input?"). Messages do not repeat the command; ReportFailure prefixes it.
//
//   FlagSet flags("eval", "Evaluates methods offline on recordings.");
//   flags.Add("input", "SPEC", "recording spec; repeatable");
//   flags.AddSwitch("as_fast_as_possible", "do not pace by timestamps");
//   absl::Status parsed = flags.Parse(argc, argv);   // argv[0] is the subcommand
//   std::vector<std::string> inputs = flags.All("input");
#ifndef MOCAP_CLIENT_CLI_FLAGS_H_
#define MOCAP_CLIENT_CLI_FLAGS_H_

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace mocap::cli {

class FlagSet final {
 public:
  FlagSet(std::string command, std::string summary);

  // A flag taking a value; default_value is shown in the help and returned by
  // Get when the flag is absent.
  void Add(const std::string& name, const std::string& value_name, const std::string& help,
           std::optional<std::string> default_value = std::nullopt);
  // A flag without a value.
  void AddSwitch(const std::string& name, const std::string& help);

  // INVALID_ARGUMENT for unknown flags, missing values, positional arguments.
  // "--help" or "-h" sets help_requested().
  absl::Status Parse(int argc, char** argv);

  bool help_requested() const { return help_requested_; }
  std::string Usage() const;
  // The declared flag nearest to an unknown name (a typo or a unique
  // prefix); empty when none is close.
  std::string NearestName(const std::string& name) const;

  bool Has(const std::string& name) const;
  // The last value given, or the default; nullopt when neither exists.
  std::optional<std::string> Get(const std::string& name) const;
  std::vector<std::string> All(const std::string& name) const;
  bool Switch(const std::string& name) const { return Has(name); }

  // Typed reads of Get(name); INVALID_ARGUMENT naming the flag when the value
  // does not parse, nullopt when the flag is absent without default.
  absl::StatusOr<std::optional<double>> GetDouble(const std::string& name) const;
  absl::StatusOr<std::optional<int64_t>> GetInt(const std::string& name) const;

 private:
  struct Definition {
    std::string value_name;  // empty for switches
    std::string help;
    std::optional<std::string> default_value;
  };
  std::string command_;
  std::string summary_;
  std::vector<std::string> order_;
  std::map<std::string, Definition> definitions_;
  std::map<std::string, std::vector<std::string>> values_;
  bool help_requested_ = false;
};

// The candidate nearest to `name`: a typo (at most a third of its letters
// wrong) or a prefix of exactly one candidate; empty when none is close.
std::string Nearest(const std::string& name, const std::vector<std::string>& candidates);

// Prints "mocap-refine <command>: <message>" on stderr and returns the exit
// code: 2 for a bad argument (INVALID_ARGUMENT), 1 for anything else.
int ReportFailure(const std::string& command, const absl::Status& status);

}  // namespace mocap::cli

#endif  // MOCAP_CLIENT_CLI_FLAGS_H_
