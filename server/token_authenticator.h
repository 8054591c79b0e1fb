// TokenAuthenticator: bearer-token check for the `authorization` metadata.
//
// The tokens file holds one token per line; blank lines and lines starting
// with '#' are skipped, surrounding whitespace is trimmed. A call is let in
// when its metadata is exactly "Bearer <token>" for one of them. The
// comparison takes the same time whichever byte differs and whichever token
// matches (every token is compared in full), so the timing of a reply says
// nothing about the tokens. Tokens are never logged or put in a message.
//
//   absl::StatusOr<TokenAuthenticator> auth = TokenAuthenticator::FromFile("tokens.txt");
//   absl::Status ok = auth->Check("Bearer s3cr3t");   // OK or UNAUTHENTICATED
#ifndef MOCAP_SERVER_TOKEN_AUTHENTICATOR_H_
#define MOCAP_SERVER_TOKEN_AUTHENTICATOR_H_

#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace mocap::server {

class TokenAuthenticator final {
 public:
  // Copyable and movable value.
  TokenAuthenticator() = default;

  // NOT_FOUND when the file cannot be read; INVALID_ARGUMENT when it holds
  // no token or a token with whitespace inside.
  static absl::StatusOr<TokenAuthenticator> FromFile(const std::string& path);
  // The same rules on tokens given directly.
  static absl::StatusOr<TokenAuthenticator> FromTokens(std::vector<std::string> tokens);

  // header: the value of the `authorization` metadata, nullopt when absent.
  // UNAUTHENTICATED (without echoing the value) unless it carries a token.
  absl::Status Check(std::optional<absl::string_view> header) const;

  int token_count() const { return static_cast<int>(tokens_.size()); }

 private:
  std::vector<std::string> tokens_;
};

// Equality of two byte strings in time that depends only on their lengths.
bool ConstantTimeEquals(absl::string_view a, absl::string_view b);

}  // namespace mocap::server

#endif  // MOCAP_SERVER_TOKEN_AUTHENTICATOR_H_
