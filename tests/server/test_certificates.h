// Test certificates made on the spot with Debian's openssl command: a CA, a
// server certificate for localhost / 127.0.0.1 and a client certificate,
// all ECDSA P-256, signed by the CA, valid for two days.
//
//   absl::StatusOr<TestCertificates> certs = MakeTestCertificates(::testing::TempDir() + "/tls");
//   server_options.tls_cert_file = certs->server_cert;
#ifndef MOCAP_TESTS_SERVER_TEST_CERTIFICATES_H_
#define MOCAP_TESTS_SERVER_TEST_CERTIFICATES_H_

#include <string>

#include "absl/status/statusor.h"

namespace mocap::testing {

struct TestCertificates {
  std::string ca_cert;  // PEM paths
  std::string server_cert;
  std::string server_key;
  std::string client_cert;
  std::string client_key;
  std::string other_ca_cert;  // a CA that signed none of them
};

// Writes the files into dir (created); FAILED_PRECONDITION when openssl fails.
absl::StatusOr<TestCertificates> MakeTestCertificates(const std::string& dir);

}  // namespace mocap::testing

#endif  // MOCAP_TESTS_SERVER_TEST_CERTIFICATES_H_
