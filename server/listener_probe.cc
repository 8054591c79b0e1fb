#include "server/listener_probe.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <openssl/err.h>
#include <openssl/ssl.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <memory>

#include "absl/time/clock.h"

namespace mocap::server {
namespace {

constexpr char kPreface[] = "PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n";
constexpr int kPrefaceBytes = sizeof(kPreface) - 1;

// Milliseconds left until deadline, at least 0.
int MillisecondsLeft(absl::Time deadline) {
  const int64_t left = absl::ToInt64Milliseconds(deadline - absl::Now());
  return left > 0 ? static_cast<int>(left) : 0;
}

// Waits for `events` on fd until deadline; true if they came.
bool WaitFor(int fd, short events, absl::Time deadline) {
  pollfd waiting{fd, events, 0};
  int ready = 0;
  do {
    ready = poll(&waiting, 1, MillisecondsLeft(deadline));
  } while (ready < 0 && errno == EINTR);
  return ready == 1;
}

// A non-blocking TCP connection to the probe's address; -1 on failure.
int Connect(const ListenerProbe& probe, absl::Time deadline, bool* skip) {
  *skip = false;
  const bool v6 = probe.host.find(':') != std::string::npos;
  sockaddr_storage address{};
  socklen_t length = 0;
  if (v6) {
    auto* in6 = reinterpret_cast<sockaddr_in6*>(&address);
    in6->sin6_family = AF_INET6;
    in6->sin6_port = htons(static_cast<uint16_t>(probe.port));
    if (inet_pton(AF_INET6, probe.host.c_str(), &in6->sin6_addr) != 1) *skip = true;
    length = sizeof(sockaddr_in6);
  } else {
    auto* in4 = reinterpret_cast<sockaddr_in*>(&address);
    in4->sin_family = AF_INET;
    in4->sin_port = htons(static_cast<uint16_t>(probe.port));
    if (inet_pton(AF_INET, probe.host.c_str(), &in4->sin_addr) != 1) *skip = true;
    length = sizeof(sockaddr_in);
  }
  if (*skip) return -1;
  const int fd = socket(v6 ? AF_INET6 : AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd < 0) return -1;
  if (connect(fd, reinterpret_cast<sockaddr*>(&address), length) == 0) return fd;
  int error = 0;
  socklen_t error_length = sizeof(error);
  if (errno == EINPROGRESS && WaitFor(fd, POLLOUT, deadline) &&
      getsockopt(fd, SOL_SOCKET, SO_ERROR, &error, &error_length) == 0 && error == 0) {
    return fd;
  }
  close(fd);
  return -1;
}

bool PlaintextAnswers(int fd, absl::Time deadline) {
  const ssize_t sent = send(fd, kPreface, kPrefaceBytes, MSG_NOSIGNAL);
  pollfd reading{fd, POLLIN, 0};
  return sent == kPrefaceBytes && poll(&reading, 1, MillisecondsLeft(deadline)) == 1 &&
         (reading.revents & (POLLIN | POLLHUP | POLLERR)) != 0;
}

struct SslCtxFree {
  void operator()(SSL_CTX* ctx) const { SSL_CTX_free(ctx); }
};
struct SslFree {
  void operator()(SSL* ssl) const { SSL_free(ssl); }
};

// Called when the server asks for a client certificate (mutual TLS): its
// first flight has arrived, so it accepted the connection. -1 suspends the
// handshake (SSL_ERROR_WANT_X509_LOOKUP): no certificate is sent, so gRPC
// sees a peer that left mid-handshake, not one that failed verification
// (which it logs as an error).
int StopAtCertificateRequest(SSL* /*ssl*/, X509** /*certificate*/, EVP_PKEY** /*key*/) {
  return -1;
}

// The TLS handshake (then the preface) on a connected fd.
bool TlsAnswers(int fd, absl::Time deadline) {
  std::unique_ptr<SSL_CTX, SslCtxFree> ctx(SSL_CTX_new(TLS_client_method()));
  if (ctx == nullptr) return true;  // not the listener's fault: do not report it
  SSL_CTX_set_verify(ctx.get(), SSL_VERIFY_NONE, nullptr);
  static constexpr unsigned char kAlpn[] = {2, 'h', '2'};
  SSL_CTX_set_alpn_protos(ctx.get(), kAlpn, sizeof(kAlpn));
  SSL_CTX_set_client_cert_cb(ctx.get(), StopAtCertificateRequest);
  std::unique_ptr<SSL, SslFree> ssl(SSL_new(ctx.get()));
  if (ssl == nullptr || SSL_set_fd(ssl.get(), fd) != 1) return true;
  for (;;) {
    const int done = SSL_connect(ssl.get());
    if (done == 1) break;
    const int error = SSL_get_error(ssl.get(), done);
    if (error == SSL_ERROR_WANT_X509_LOOKUP) {  // mutual TLS: the server asked for a certificate
      ERR_clear_error();
      return true;
    }
    const bool more = (error == SSL_ERROR_WANT_READ && WaitFor(fd, POLLIN, deadline)) ||
                      (error == SSL_ERROR_WANT_WRITE && WaitFor(fd, POLLOUT, deadline));
    if (!more) {
      // Ended by the server after it sent something (an alert, e.g. no
      // client certificate): it accepted the connection.
      const bool answered = BIO_number_read(SSL_get_rbio(ssl.get())) > 0;
      ERR_clear_error();
      return answered;
    }
  }
  // gRPC then expects the preface; its SETTINGS are read best effort.
  if (SSL_write(ssl.get(), kPreface, kPrefaceBytes) == kPrefaceBytes) {
    char buffer[64];
    for (;;) {
      const int got = SSL_read(ssl.get(), buffer, sizeof(buffer));
      if (got > 0) break;
      const int error = SSL_get_error(ssl.get(), got);
      if (!(error == SSL_ERROR_WANT_READ && WaitFor(fd, POLLIN, deadline))) break;
    }
  }
  SSL_shutdown(ssl.get());
  ERR_clear_error();
  return true;
}

}  // namespace

bool ProbeListener(const ListenerProbe& probe) {
  const absl::Time deadline = absl::Now() + probe.timeout;
  bool skip = false;
  const int fd = Connect(probe, deadline, &skip);
  if (skip) return true;
  if (fd < 0) return false;
  // Each step gets its own timeout from here.
  const absl::Time answer_deadline = absl::Now() + probe.timeout;
  const bool answered =
      probe.tls ? TlsAnswers(fd, answer_deadline) : PlaintextAnswers(fd, answer_deadline);
  close(fd);
  return answered;
}

}  // namespace mocap::server
