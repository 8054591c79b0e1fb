#include "client/lib/refiner_client.h"

#include <chrono>
#include <cmath>
#include <fstream>
#include <sstream>
#include <utility>

#include "absl/algorithm/container.h"
#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "grpc/grpc.h"
#include "grpcpp/create_channel.h"
#include "grpcpp/security/credentials.h"
#include "grpcpp/support/channel_arguments.h"
#include "proto/wire/frame_conversion.h"
#include "proto/wire/session_config.h"
#include "proto/wire/status_conversion.h"

namespace mocap::client {
namespace {

absl::StatusOr<std::string> ReadFile(const std::string& path, absl::string_view what) {
  std::ifstream file(path, std::ios::binary);
  if (!file) return absl::NotFoundError(absl::StrCat(what, ": cannot read '", path, "'"));
  std::ostringstream contents;
  contents << file.rdbuf();
  return contents.str();
}

// A hint for the codes a station operator can act on.
absl::string_view Hint(absl::StatusCode code) {
  switch (code) {
    case absl::StatusCode::kUnauthenticated:
      return " (check the token or the client certificate)";
    case absl::StatusCode::kUnavailable:
      return " (is the server running and reachable? a draining server asks to reconnect)";
    case absl::StatusCode::kResourceExhausted:
      return " (the server is at its session limit or the message is too large)";
    case absl::StatusCode::kDeadlineExceeded:
      return " (timed out)";
    default:
      return "";
  }
}

}  // namespace

absl::Status CheckServerAddress(absl::string_view address) {
  if (address.empty()) return absl::InvalidArgumentError("server: HOST:PORT is needed");
  // gRPC target URIs (unix:, dns:///, ipv4:...) and bracketed IPv6 without
  // a port are gRPC's to judge; HOST:DIGITS is ours.
  if (absl::StartsWith(address, "unix:") || absl::StrContains(address, "://")) {
    return absl::OkStatus();
  }
  const size_t colon = address.rfind(':');
  if (colon == absl::string_view::npos) {
    return absl::InvalidArgumentError(
        absl::StrCat("server '", address, "': expected HOST:PORT (no port given)"));
  }
  const absl::string_view port = address.substr(colon + 1);
  if (port.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat("server '", address, "': expected HOST:PORT (the port is empty)"));
  }
  if (!absl::c_all_of(port, [](char c) { return absl::ascii_isdigit(c); })) {
    return absl::OkStatus();
  }
  int value = 0;
  if (port.size() > 5 || !absl::SimpleAtoi(port, &value) || value < 1 || value > 65535) {
    return absl::InvalidArgumentError(
        absl::StrCat("server '", address, "': port ", port, " is outside 1-65535"));
  }
  return absl::OkStatus();
}

absl::Status ConnectionOptions::Validate() const {
  if (absl::Status address = CheckServerAddress(server); !address.ok()) return address;
  if (tls_cert_file.empty() != tls_key_file.empty()) {
    return absl::InvalidArgumentError("tls_cert and tls_key: give both or neither");
  }
  if (!tls_cert_file.empty() && tls_ca_file.empty()) {
    return absl::InvalidArgumentError(
        "tls_cert: a client certificate needs TLS; give tls_ca (the server's CA) too");
  }
  if (!std::isfinite(connect_timeout_s) || connect_timeout_s <= 0.0) {
    return absl::InvalidArgumentError("connect_timeout_s: must be a positive number of seconds");
  }
  for (char c : token) {
    if (c == '\r' || c == '\n' || c == ' ') {
      return absl::InvalidArgumentError("token: must not contain spaces or line breaks");
    }
  }
  return absl::OkStatus();
}

RefinerClient::RefinerClient(ConnectionOptions options, std::shared_ptr<grpc::Channel> channel)
    : options_(std::move(options)),
      channel_(std::move(channel)),
      stub_(v1::Refiner::NewStub(channel_)) {}

absl::StatusOr<std::unique_ptr<RefinerClient>> RefinerClient::Connect(
    const ConnectionOptions& options) {
  if (absl::Status valid = options.Validate(); !valid.ok()) return valid;
  std::shared_ptr<grpc::ChannelCredentials> credentials = grpc::InsecureChannelCredentials();
  grpc::ChannelArguments arguments;
  if (options.own_connection) arguments.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
  if (!options.tls_ca_file.empty()) {
    grpc::SslCredentialsOptions ssl;
    absl::StatusOr<std::string> ca = ReadFile(options.tls_ca_file, "tls_ca");
    if (!ca.ok()) return ca.status();
    ssl.pem_root_certs = *ca;
    if (!options.tls_cert_file.empty()) {
      absl::StatusOr<std::string> cert = ReadFile(options.tls_cert_file, "tls_cert");
      if (!cert.ok()) return cert.status();
      absl::StatusOr<std::string> key = ReadFile(options.tls_key_file, "tls_key");
      if (!key.ok()) return key.status();
      ssl.pem_cert_chain = *cert;
      ssl.pem_private_key = *key;
    }
    credentials = grpc::SslCredentials(ssl);
    if (!options.tls_server_name.empty()) {
      arguments.SetSslTargetNameOverride(options.tls_server_name);
    }
  }
  std::shared_ptr<grpc::Channel> channel =
      grpc::CreateCustomChannel(options.server, credentials, arguments);
  const auto deadline =
      std::chrono::system_clock::now() +
      std::chrono::milliseconds(static_cast<int64_t>(options.connect_timeout_s * 1000.0));
  if (!channel->WaitForConnected(deadline)) {
    return absl::UnavailableError(absl::StrCat(
        "cannot connect to mocap-refine-server at ", options.server, " within ",
        options.connect_timeout_s, " s",
        options.tls_ca_file.empty() ? " (plaintext; does the server expect TLS?)"
                                    : " (TLS: check the CA, the server name and the port)"));
  }
  return std::unique_ptr<RefinerClient>(new RefinerClient(options, std::move(channel)));
}

void RefinerClient::PrepareContext(grpc::ClientContext& context) const {
  if (!options_.token.empty()) context.AddMetadata("authorization", "Bearer " + options_.token);
}

absl::StatusOr<v1::DescribeSkeletonsResponse> RefinerClient::DescribeSkeletons(
    const std::string& name) {
  grpc::ClientContext context;
  PrepareContext(context);
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
  v1::DescribeSkeletonsRequest request;
  request.set_name(name);
  v1::DescribeSkeletonsResponse response;
  const grpc::Status status = stub_->DescribeSkeletons(&context, request, &response);
  if (!status.ok()) {
    const absl::Status error = wire::FromGrpcStatus(status);
    return absl::Status(error.code(),
                        absl::StrCat("server ", options_.server,
                                     ": DescribeSkeletons: ", error.message(), Hint(error.code())));
  }
  return response;
}

absl::StatusOr<std::unique_ptr<ClientSession>> RefinerClient::Open(const SessionOptions& options,
                                                                   ResponseCallback callback) {
  return Open(wire::SessionOpenToProto(options.skeleton, options.refiner,
                                       options.checkpoint_interval_frames, options.sensor),
              std::move(callback));
}

absl::StatusOr<std::unique_ptr<ClientSession>> RefinerClient::Open(const v1::SessionOpen& open,
                                                                   ResponseCallback callback) {
  std::unique_ptr<ClientSession> session(new ClientSession(options_.server, std::move(callback)));
  PrepareContext(session->context_);
  session->stream_ = stub_->Refine(&session->context_);
  v1::RefineRequest request;
  *request.mutable_open() = open;
  v1::RefineResponse first;
  // A refused open shows up as a failed write or read; Finish has the reason.
  if (!session->stream_->Write(request) || !session->stream_->Read(&first)) {
    const grpc::Status status = session->stream_->Finish();
    {
      absl::MutexLock lock(&session->mutex_);
      session->ended_ = true;
    }
    if (status.ok()) {
      return absl::InternalError(
          absl::StrCat("server ", options_.server, ": the stream ended before the session opened"));
    }
    return session->Describe(status, "opening the session");
  }
  if (!first.has_opened()) {
    session->Cancel();
    return absl::InternalError(
        absl::StrCat("server ", options_.server,
                     ": answered SessionOpen with something other than SessionOpened"));
  }
  session->opened_ = first.opened();
  session->reader_ = std::thread([raw = session.get()] { raw->ReadLoop(); });
  return session;
}

ClientSession::ClientSession(std::string server, ResponseCallback callback)
    : server_(std::move(server)), callback_(std::move(callback)) {}

ClientSession::~ClientSession() {
  bool ended = false;
  {
    absl::MutexLock lock(&mutex_);
    ended = ended_;
  }
  if (!ended) context_.TryCancel();
  if (reader_.joinable()) reader_.join();
}

absl::Status SessionError(absl::string_view server, const grpc::Status& status,
                          absl::string_view what) {
  const absl::Status error = wire::FromGrpcStatus(status);
  return absl::Status(error.code(), absl::StrCat("server ", server, ": ", what, ": ",
                                                 absl::StatusCodeToString(error.code()), ": ",
                                                 error.message(), Hint(error.code())));
}

absl::Status ClientSession::Describe(const grpc::Status& status, absl::string_view what) const {
  return SessionError(server_, status, what);
}

void ClientSession::ReadLoop() {
  v1::RefineResponse response;
  while (stream_->Read(&response)) {
    if (callback_) {
      callback_(response);
    } else {
      absl::MutexLock lock(&mutex_);
      queue_.push_back(std::move(response));
    }
    response.Clear();
  }
  grpc::Status status;
  {
    absl::MutexLock lock(&write_mutex_);
    status = stream_->Finish();
  }
  absl::MutexLock lock(&mutex_);
  final_status_ = status.ok() ? absl::OkStatus() : Describe(status, "session");
  ended_ = true;
}

absl::Status ClientSession::Send(uint64_t sequence, const motion::Frame& frame) {
  return Send(wire::FrameToProto(sequence, frame));
}

absl::Status ClientSession::Send(const v1::Frame& frame) {
  v1::RefineRequest request;
  *request.mutable_frame() = frame;
  {
    absl::MutexLock lock(&write_mutex_);
    if (!writes_done_ && stream_->Write(request)) return absl::OkStatus();
  }
  // The stream has ended (or was closed): report why once the reader knows.
  if (reader_.joinable()) {
    absl::MutexLock lock(&mutex_);
    mutex_.Await(absl::Condition(&ended_));
    if (!final_status_.ok()) return final_status_;
  }
  return absl::FailedPreconditionError(absl::StrCat(
      "server ", server_, ": the session has ended; frame ", frame.sequence(), " was not sent"));
}

std::optional<v1::RefineResponse> ClientSession::Next() {
  absl::MutexLock lock(&mutex_);
  auto ready = [this]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mutex_) { return !queue_.empty() || ended_; };
  mutex_.Await(absl::Condition(&ready));
  if (queue_.empty()) return std::nullopt;
  v1::RefineResponse response = std::move(queue_.front());
  queue_.pop_front();
  return response;
}

absl::Status ClientSession::Close() {
  {
    absl::MutexLock lock(&write_mutex_);
    if (!writes_done_) {
      writes_done_ = true;
      stream_->WritesDone();
    }
  }
  if (reader_.joinable()) reader_.join();
  absl::MutexLock lock(&mutex_);
  return final_status_;
}

void ClientSession::Cancel() { context_.TryCancel(); }

}  // namespace mocap::client
