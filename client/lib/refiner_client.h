// mocap_client: what a capture station links to stream frames to
// mocap-refine-server and get refined skeletons back.
//
// A RefinerClient is one channel to a server (plaintext, TLS or mutual TLS,
// with an optional bearer token). Open starts a capture session: it sends the
// SessionOpen and returns once the server has answered with SessionOpened.
// Then Send frames as the sensor delivers them (Send blocks while the server
// pushes back) and receive results either through a callback (called on the
// session's reader thread, in order) or from a queue (Next). Close ends the
// session and returns the server's final status. Every error is an
// absl::Status whose message names the server and says what failed.
//
//   ConnectionOptions connection;                 // .server = "127.0.0.1:50051"
//   auto client = RefinerClient::Connect(connection);
//   auto session = (*client)->Open(SessionOptions{}, [](const v1::RefineResponse& r) { ... });
//   (*session)->Send(/*sequence=*/1, frame);      // ... for every frame
//   absl::Status status = (*session)->Close();
//
// Checkpoint messages reach the callback like results; ResumingSession
// (resuming_session.h) reconnects and resumes after a broken stream, and
// AsyncSession (async_session.h) runs many sessions on a completion queue
// without a thread each.
#ifndef MOCAP_CLIENT_LIB_REFINER_CLIENT_H_
#define MOCAP_CLIENT_LIB_REFINER_CLIENT_H_

#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <thread>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "core/motion/motion.h"
#include "core/pipeline/refiner.h"
#include "grpcpp/channel.h"
#include "grpcpp/client_context.h"
#include "grpcpp/support/sync_stream.h"
#include "mocap/refine/v1/refiner.grpc.pb.h"

namespace mocap::client {

namespace v1 = ::mocap::refine::v1;

struct ConnectionOptions {
  std::string server = "127.0.0.1:50051";  // HOST:PORT of mocap-refine-server
  std::string token;          // bearer token sent as "authorization: Bearer ..."; empty = none
  std::string tls_ca_file;    // PEM CA bundle that signed the server's certificate; enables TLS
  std::string tls_cert_file;  // PEM client certificate (mutual TLS), with tls_key_file
  std::string tls_key_file;   // PEM client private key
  // The name the server certificate must carry when it differs from the
  // host in `server` (e.g. "localhost" when connecting to 127.0.0.1).
  std::string tls_server_name;
  double connect_timeout_s = 10.0;  // Connect fails with UNAVAILABLE after this long, seconds
  // A TCP connection of this client's own. false: gRPC shares one connection
  // among every client of the process with the same server and options.
  bool own_connection = false;

  // INVALID_ARGUMENT naming the field.
  absl::Status Validate() const;
};

// INVALID_ARGUMENT unless `address` is HOST:PORT with a port in 1-65535
// (gRPC target URIs such as unix:PATH or dns:///HOST:PORT pass unchecked).
absl::Status CheckServerAddress(absl::string_view address);

// What Open sends besides the frames: a built-in skeleton and the refiner's
// options (method, bone lengths, seed, nominal rate, lag).
struct SessionOptions {
  std::string skeleton = "cmu21";
  pipeline::Options refiner;                // only the fields SessionOpen carries are sent
  uint32_t checkpoint_interval_frames = 0;  // 0 = the server's default
  std::string sensor;                       // SessionOpen.sensor; empty = the skeleton's own
};

// Called for every response after SessionOpened (results, checkpoints, the
// summary), on the session's reader thread, in the order the server sent
// them. It should return quickly: while it runs no further response is read,
// and a slow callback pushes back on the server (and then on Send).
using ResponseCallback = std::function<void(const v1::RefineResponse& response)>;

class ClientSession;
class AsyncSession;

// The error for a stream that failed: names the server, what failed and the
// code, with a hint for the codes an operator can act on.
absl::Status SessionError(absl::string_view server, const grpc::Status& status,
                          absl::string_view what);

class RefinerClient final {
 public:
  // Not copyable or movable (sessions point at the channel).
  RefinerClient(const RefinerClient&) = delete;
  RefinerClient& operator=(const RefinerClient&) = delete;

  // Creates the channel and waits until it is connected. INVALID_ARGUMENT for
  // bad options, NOT_FOUND for unreadable certificate files, UNAVAILABLE when
  // the server cannot be reached in time.
  static absl::StatusOr<std::unique_ptr<RefinerClient>> Connect(const ConnectionOptions& options);

  // The server's built-in skeletons (one by name, or all) and method names.
  absl::StatusOr<v1::DescribeSkeletonsResponse> DescribeSkeletons(const std::string& name = "");

  // Opens a session; the server's refusal (bad options, too many sessions,
  // token, draining) comes back as the error. callback empty: queue mode
  // (ClientSession::Next).
  absl::StatusOr<std::unique_ptr<ClientSession>> Open(const SessionOptions& options,
                                                      ResponseCallback callback = nullptr);
  absl::StatusOr<std::unique_ptr<ClientSession>> Open(const v1::SessionOpen& open,
                                                      ResponseCallback callback = nullptr);

  const std::string& server() const { return options_.server; }

 private:
  friend class AsyncSession;  // opens its stream on stub_
  RefinerClient(ConnectionOptions options, std::shared_ptr<grpc::Channel> channel);
  void PrepareContext(grpc::ClientContext& context) const;

  const ConnectionOptions options_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::Refiner::Stub> stub_;
};

// One open capture session. Send may be called from one thread while
// responses arrive on the reader thread; Close, Cancel and the destructor
// from the sending thread.
class ClientSession final {
 public:
  // Not copyable or movable (the reader thread points at it).
  ClientSession(const ClientSession&) = delete;
  ClientSession& operator=(const ClientSession&) = delete;
  // Cancels the stream if it was not closed, and joins the reader thread.
  ~ClientSession();

  // The server's description of the session (joint, bone and angle order,
  // resolved options, session id).
  const v1::SessionOpened& opened() const { return opened_; }

  // Sends one frame (positions as float, confidence omitted when all 1).
  // Blocks while the server pushes back. Once the stream has ended, returns
  // its final status (an error; FAILED_PRECONDITION if the server ended it OK
  // or after Close).
  absl::Status Send(uint64_t sequence, const motion::Frame& frame);
  absl::Status Send(const v1::Frame& frame);

  // Queue mode only: the next response, waiting for it; nullopt once the
  // stream has ended and every response was taken.
  std::optional<v1::RefineResponse> Next();

  // Half-closes, waits until the server has sent everything (the lagged
  // results and the SessionSummary go to the callback or the queue) and
  // returns the final status. Idempotent.
  absl::Status Close();
  // Ends the stream now (the server sees a cancellation).
  void Cancel();

 private:
  friend class RefinerClient;
  ClientSession(std::string server, ResponseCallback callback);
  void ReadLoop();
  absl::Status Describe(const grpc::Status& status, absl::string_view what) const;

  const std::string server_;
  const ResponseCallback callback_;
  grpc::ClientContext context_;
  std::unique_ptr<grpc::ClientReaderWriter<v1::RefineRequest, v1::RefineResponse>> stream_;
  v1::SessionOpened opened_;
  std::thread reader_;

  absl::Mutex write_mutex_;  // Write, WritesDone and Finish one at a time
  bool writes_done_ ABSL_GUARDED_BY(write_mutex_) = false;

  absl::Mutex mutex_;
  std::deque<v1::RefineResponse> queue_ ABSL_GUARDED_BY(mutex_);
  bool ended_ ABSL_GUARDED_BY(mutex_) = false;  // the reader saw the end and the status
  absl::Status final_status_ ABSL_GUARDED_BY(mutex_);
};

}  // namespace mocap::client

#endif  // MOCAP_CLIENT_LIB_REFINER_CLIENT_H_
