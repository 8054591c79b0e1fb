#include "server/token_authenticator.h"

#include <fstream>
#include <sstream>
#include <utility>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"

namespace mocap::server {

bool ConstantTimeEquals(absl::string_view a, absl::string_view b) {
  // Walk the longer string in full; a length mismatch is folded in at the end.
  const size_t length = a.size() > b.size() ? a.size() : b.size();
  unsigned char difference = a.size() == b.size() ? 0 : 1;
  for (size_t i = 0; i < length; ++i) {
    const unsigned char x = i < a.size() ? static_cast<unsigned char>(a[i]) : 0;
    const unsigned char y = i < b.size() ? static_cast<unsigned char>(b[i]) : 0;
    difference |= static_cast<unsigned char>(x ^ y);
  }
  return difference == 0;
}

absl::StatusOr<TokenAuthenticator> TokenAuthenticator::FromTokens(std::vector<std::string> tokens) {
  if (tokens.empty()) return absl::InvalidArgumentError("bearer tokens: no token given");
  for (size_t i = 0; i < tokens.size(); ++i) {
    for (char c : tokens[i]) {
      if (absl::ascii_isspace(static_cast<unsigned char>(c)) ||
          absl::ascii_iscntrl(static_cast<unsigned char>(c))) {
        return absl::InvalidArgumentError(absl::StrCat(
            "bearer tokens: token ", i + 1, " contains whitespace or a control character"));
      }
    }
  }
  TokenAuthenticator authenticator;
  authenticator.tokens_ = std::move(tokens);
  return authenticator;
}

absl::StatusOr<TokenAuthenticator> TokenAuthenticator::FromFile(const std::string& path) {
  std::ifstream file(path);
  if (!file) return absl::NotFoundError(absl::StrCat("bearer tokens: cannot read '", path, "'"));
  std::vector<std::string> tokens;
  std::string line;
  while (std::getline(file, line)) {
    absl::string_view token = absl::StripAsciiWhitespace(line);
    if (token.empty() || token.front() == '#') continue;
    tokens.emplace_back(token);
  }
  absl::StatusOr<TokenAuthenticator> authenticator = FromTokens(std::move(tokens));
  if (!authenticator.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat("'", path, "': ", authenticator.status().message()));
  }
  return authenticator;
}

absl::Status TokenAuthenticator::Check(std::optional<absl::string_view> header) const {
  constexpr absl::string_view kScheme = "Bearer ";
  if (!header.has_value()) {
    return absl::UnauthenticatedError("missing 'authorization: Bearer <token>' metadata");
  }
  if (!absl::StartsWith(*header, kScheme)) {
    return absl::UnauthenticatedError("the authorization metadata is not a Bearer token");
  }
  const absl::string_view presented = header->substr(kScheme.size());
  bool match = false;
  for (const std::string& token : tokens_) match |= ConstantTimeEquals(presented, token);
  if (!match) return absl::UnauthenticatedError("the bearer token is not valid");
  return absl::OkStatus();
}

}  // namespace mocap::server
