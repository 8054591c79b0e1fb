#include "server/token_authenticator.h"

#include <cstdio>
#include <fstream>
#include <string>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/eigen_matchers.h"

namespace mocap::server {
namespace {

using ::mocap::testing::IsOk;
using ::mocap::testing::StatusIs;
using ::testing::HasSubstr;
using ::testing::Not;

std::string WriteTemp(const std::string& name, const std::string& contents) {
  const std::string path = ::testing::TempDir() + "/" + name;
  std::ofstream(path) << contents;
  return path;
}

TEST(ConstantTimeEquals, ComparesWholeStrings) {
  EXPECT_TRUE(ConstantTimeEquals("abc", "abc"));
  EXPECT_TRUE(ConstantTimeEquals("", ""));
  EXPECT_FALSE(ConstantTimeEquals("abc", "abd"));
  EXPECT_FALSE(ConstantTimeEquals("abc", "ab"));  // prefix
  EXPECT_FALSE(ConstantTimeEquals("ab", "abc"));
  EXPECT_FALSE(ConstantTimeEquals("abc", std::string("abc\0", 4)));  // trailing NUL counts
}

TEST(TokenAuthenticator, AcceptsEachTokenOfTheFileAsBearer) {
  const std::string path = WriteTemp("tokens_ok.txt", "# station tokens\n  alpha-1  \n\nbeta_2\n");
  absl::StatusOr<TokenAuthenticator> auth = TokenAuthenticator::FromFile(path);
  ASSERT_THAT(auth.status(), IsOk());
  EXPECT_EQ(auth->token_count(), 2);
  EXPECT_THAT(auth->Check("Bearer alpha-1"), IsOk());
  EXPECT_THAT(auth->Check("Bearer beta_2"), IsOk());
}

TEST(TokenAuthenticator, RefusesMissingWrongAndMalformedHeaders) {
  absl::StatusOr<TokenAuthenticator> auth = TokenAuthenticator::FromTokens({"s3cret"});
  ASSERT_THAT(auth.status(), IsOk());
  EXPECT_THAT(auth->Check(std::nullopt),
              StatusIs(absl::StatusCode::kUnauthenticated, HasSubstr("missing")));
  EXPECT_THAT(auth->Check("Bearer wrong"),
              StatusIs(absl::StatusCode::kUnauthenticated, ::testing::_));
  EXPECT_THAT(auth->Check("Bearer s3cre"),
              StatusIs(absl::StatusCode::kUnauthenticated, ::testing::_));
  EXPECT_THAT(auth->Check("Bearer s3cret "),
              StatusIs(absl::StatusCode::kUnauthenticated, ::testing::_));
  EXPECT_THAT(auth->Check("s3cret"), StatusIs(absl::StatusCode::kUnauthenticated, ::testing::_));
  EXPECT_THAT(auth->Check("Basic s3cret"),
              StatusIs(absl::StatusCode::kUnauthenticated, ::testing::_));
  EXPECT_THAT(auth->Check(""), StatusIs(absl::StatusCode::kUnauthenticated, ::testing::_));
}

TEST(TokenAuthenticator, NeverEchoesTheTokenInItsMessages) {
  absl::StatusOr<TokenAuthenticator> auth = TokenAuthenticator::FromTokens({"s3cret"});
  ASSERT_THAT(auth.status(), IsOk());
  const absl::Status refused = auth->Check("Bearer guessed-value");
  EXPECT_THAT(std::string(refused.message()), Not(HasSubstr("guessed-value")));
  EXPECT_THAT(std::string(refused.message()), Not(HasSubstr("s3cret")));
}

TEST(TokenAuthenticator, BadFilesAreErrors) {
  EXPECT_THAT(TokenAuthenticator::FromFile(::testing::TempDir() + "/no_such_tokens.txt").status(),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("no_such_tokens.txt")));
  EXPECT_THAT(TokenAuthenticator::FromFile(WriteTemp("tokens_empty.txt", "# none\n\n")).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("no token")));
  EXPECT_THAT(TokenAuthenticator::FromFile(WriteTemp("tokens_space.txt", "two words\n")).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("whitespace")));
}

}  // namespace
}  // namespace mocap::server
