#include "tests/server/test_certificates.h"

#include <cstdlib>
#include <fstream>

#include "absl/strings/str_cat.h"

namespace mocap::testing {
namespace {

absl::Status Run(const std::string& command) {
  const std::string quiet = absl::StrCat(command, " >/dev/null 2>&1");
  if (std::system(quiet.c_str()) != 0) {
    return absl::FailedPreconditionError(absl::StrCat("openssl failed: ", command));
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<TestCertificates> MakeTestCertificates(const std::string& dir) {
  if (absl::Status made = Run(absl::StrCat("mkdir -p '", dir, "'")); !made.ok()) return made;
  const std::string key_options = "-newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes";
  TestCertificates certs;
  certs.ca_cert = dir + "/ca.pem";
  certs.server_cert = dir + "/server.pem";
  certs.server_key = dir + "/server.key";
  certs.client_cert = dir + "/client.pem";
  certs.client_key = dir + "/client.key";
  certs.other_ca_cert = dir + "/other_ca.pem";
  std::ofstream(dir + "/server.ext")
      << "subjectAltName=DNS:localhost,IP:127.0.0.1\nextendedKeyUsage=serverAuth\n";
  std::ofstream(dir + "/client.ext") << "extendedKeyUsage=clientAuth\n";
  for (const std::string& ca : {std::string("ca"), std::string("other_ca")}) {
    if (absl::Status status = Run(absl::StrCat("openssl req -x509 ", key_options, " -keyout '", dir,
                                               "/", ca, ".key' -out '", dir, "/", ca,
                                               ".pem' -days 2 -subj /CN=mocap-test-", ca));
        !status.ok()) {
      return status;
    }
  }
  for (const std::string& who : {std::string("server"), std::string("client")}) {
    const std::string base = absl::StrCat(dir, "/", who);
    const std::string cn = who == "server" ? "localhost" : "mocap-test-station";
    if (absl::Status status = Run(absl::StrCat("openssl req ", key_options, " -keyout '", base,
                                               ".key' -out '", base, ".csr' -subj /CN=", cn));
        !status.ok()) {
      return status;
    }
    if (absl::Status status = Run(absl::StrCat(
            "openssl x509 -req -in '", base, ".csr' -CA '", certs.ca_cert, "' -CAkey '", dir,
            "/ca.key' -CAcreateserial -out '", base, ".pem' -days 2 -extfile '", base, ".ext'"));
        !status.ok()) {
      return status;
    }
  }
  return certs;
}

}  // namespace mocap::testing
