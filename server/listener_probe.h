// ProbeListener: whether a gRPC port's process takes a new connection, asked
// from outside its accept loop (the server's listener check, refiner_server.h).
// A TCP connect alone proves nothing: the kernel completes it into the listen
// backlog even when gRPC has stopped accepting (gRPC 1.51 ends its accept
// loop for good at its first EMFILE). So the server must answer:
//   plaintext  the HTTP/2 client preface is sent; any answer (its SETTINGS,
//              a close, a reset) within the timeout counts
//   TLS        a TLS handshake (OpenSSL, ALPN "h2", no certificate
//              verification: the server's handshake messages are the answer);
//              completed, the preface follows so that gRPC sees a normal
//              client that leaves. With mutual TLS the probe stops when the
//              server asks for its certificate (that request is the answer)
//              and sends none: gRPC then sees a peer that left mid-handshake
//              rather than a certificate that failed verification, which it
//              logs as an error on every check. A handshake the server ends
//              with an alert after sending something still counts
// Each step waits at most `timeout`.
//
//   ListenerProbe probe{"127.0.0.1", 50051};
//   probe.tls = true;
//   bool alive = ProbeListener(probe);
#ifndef MOCAP_SERVER_LISTENER_PROBE_H_
#define MOCAP_SERVER_LISTENER_PROBE_H_

#include <string>

#include "absl/time/time.h"

namespace mocap::server {

struct ListenerProbe {
  std::string host;  // numeric IPv4 or IPv6 address (a name is not probed: true)
  int port = 0;
  bool tls = false;
  absl::Duration timeout = absl::Seconds(2);
};

// True when the listener answered as above. Never throws; out of
// descriptors is false (the listener is out of them too).
bool ProbeListener(const ListenerProbe& probe);

}  // namespace mocap::server

#endif  // MOCAP_SERVER_LISTENER_PROBE_H_
