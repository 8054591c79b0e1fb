#include "client/cli/flags.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <utility>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/strip.h"

namespace mocap::cli {
namespace {

// Optimal string alignment distance: insertions, deletions, substitutions and
// transpositions of neighbours ("inptu" -> "input") cost 1.
size_t EditDistance(const std::string& a, const std::string& b) {
  std::vector<std::vector<size_t>> d(a.size() + 1, std::vector<size_t>(b.size() + 1));
  for (size_t i = 0; i <= a.size(); ++i) d[i][0] = i;
  for (size_t j = 0; j <= b.size(); ++j) d[0][j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    for (size_t j = 1; j <= b.size(); ++j) {
      d[i][j] = std::min(
          {d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1]) {
        d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
      }
    }
  }
  return d[a.size()][b.size()];
}

}  // namespace

FlagSet::FlagSet(std::string command, std::string summary)
    : command_(std::move(command)), summary_(std::move(summary)) {}

void FlagSet::Add(const std::string& name, const std::string& value_name, const std::string& help,
                  std::optional<std::string> default_value) {
  order_.push_back(name);
  definitions_[name] = Definition{value_name, help, std::move(default_value)};
}

void FlagSet::AddSwitch(const std::string& name, const std::string& help) {
  order_.push_back(name);
  definitions_[name] = Definition{"", help, std::nullopt};
}

absl::Status FlagSet::Parse(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    absl::string_view argument = argv[i];
    if (argument == "--help" || argument == "-h") {
      help_requested_ = true;
      continue;
    }
    if (!absl::ConsumePrefix(&argument, "--")) {
      return absl::InvalidArgumentError(
          absl::StrCat("unexpected argument '", argument, "' (flags start with --)"));
    }
    std::string name(argument);
    std::optional<std::string> value;
    if (const size_t equals = name.find('='); equals != std::string::npos) {
      value = name.substr(equals + 1);
      name.resize(equals);
    }
    auto definition = definitions_.find(name);
    if (definition == definitions_.end()) {
      const std::string nearest = NearestName(name);
      return absl::InvalidArgumentError(absl::StrCat(
          "unknown flag --", name,
          nearest.empty() ? std::string(" (see --help)")
                          : absl::StrCat(" (did you mean --", nearest, "? see --help)")));
    }
    if (definition->second.value_name.empty()) {
      if (value) {
        return absl::InvalidArgumentError(absl::StrCat("--", name, " takes no value"));
      }
      values_[name].push_back("");
      continue;
    }
    if (!value) {
      if (i + 1 >= argc) {
        return absl::InvalidArgumentError(
            absl::StrCat("--", name, " needs a value (", definition->second.value_name, ")"));
      }
      value = argv[++i];
    }
    values_[name].push_back(*value);
  }
  return absl::OkStatus();
}

std::string Nearest(const std::string& name, const std::vector<std::string>& candidates) {
  // A typo: at most a third of the name's letters wrong (and at least one
  // allowed); or the unknown name is a prefix of exactly one candidate.
  const size_t allowed = std::max<size_t>(1, name.size() / 3);
  std::string best;
  size_t best_distance = allowed + 1;
  std::vector<std::string> prefixed;
  for (const std::string& candidate : candidates) {
    const size_t distance = EditDistance(name, candidate);
    if (distance < best_distance) {
      best_distance = distance;
      best = candidate;
    }
    if (!name.empty() && candidate.compare(0, name.size(), name) == 0)
      prefixed.push_back(candidate);
  }
  if (!best.empty()) return best;
  return prefixed.size() == 1 ? prefixed.front() : "";
}

std::string FlagSet::NearestName(const std::string& name) const { return Nearest(name, order_); }

std::string FlagSet::Usage() const {
  std::string usage =
      absl::StrCat("usage: mocap-refine ", command_, " [flags]\n", summary_, "\n\n");
  for (const std::string& name : order_) {
    const Definition& definition = definitions_.at(name);
    std::string left = absl::StrCat("  --", name);
    if (!definition.value_name.empty()) absl::StrAppend(&left, " ", definition.value_name);
    if (left.size() < 30) left.resize(30, ' ');
    absl::StrAppend(&usage, left, " ", definition.help);
    if (definition.default_value)
      absl::StrAppend(&usage, " (default ", *definition.default_value, ")");
    absl::StrAppend(&usage, "\n");
  }
  absl::StrAppend(&usage,
                  "\nexit codes: 0 success, 1 I/O failure (a file or server that cannot be read "
                  "or written), 2 bad usage or bad input content\n");
  return usage;
}

bool FlagSet::Has(const std::string& name) const { return values_.count(name) > 0; }

std::optional<std::string> FlagSet::Get(const std::string& name) const {
  if (auto found = values_.find(name); found != values_.end()) return found->second.back();
  if (auto definition = definitions_.find(name); definition != definitions_.end()) {
    return definition->second.default_value;
  }
  return std::nullopt;
}

std::vector<std::string> FlagSet::All(const std::string& name) const {
  if (auto found = values_.find(name); found != values_.end()) return found->second;
  if (std::optional<std::string> value = Get(name)) return {*value};
  return {};
}

absl::StatusOr<std::optional<double>> FlagSet::GetDouble(const std::string& name) const {
  std::optional<std::string> text = Get(name);
  if (!text) return std::optional<double>();
  double value = 0.0;
  if (!absl::SimpleAtod(*text, &value) || !std::isfinite(value)) {
    return absl::InvalidArgumentError(
        absl::StrCat("--", name, " expects a number, got '", *text, "'"));
  }
  return std::optional<double>(value);
}

absl::StatusOr<std::optional<int64_t>> FlagSet::GetInt(const std::string& name) const {
  std::optional<std::string> text = Get(name);
  if (!text) return std::optional<int64_t>();
  int64_t value = 0;
  if (!absl::SimpleAtoi(*text, &value)) {
    return absl::InvalidArgumentError(
        absl::StrCat("--", name, " expects an integer, got '", *text, "'"));
  }
  return std::optional<int64_t>(value);
}

int ReportFailure(const std::string& command, const absl::Status& status) {
  std::fprintf(stderr, "mocap-refine %s: %s\n", command.c_str(),
               std::string(status.message()).c_str());
  return status.code() == absl::StatusCode::kInvalidArgument ? 2 : 1;
}

}  // namespace mocap::cli
