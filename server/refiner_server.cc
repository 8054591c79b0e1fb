#include "server/refiner_server.h"

#include <algorithm>
#include <cmath>
#include <exception>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "grpcpp/ext/proto_server_reflection_plugin.h"
#include "grpcpp/health_check_service_interface.h"
#include "grpcpp/security/server_credentials.h"
#include "grpcpp/server_builder.h"
#include "server/checkpoint_state.h"
#include "server/listener_probe.h"

namespace mocap::server {
namespace {

constexpr char kServiceName[] = "mocap.refine.v1.Refiner";
// After every session has finished, how long Shutdown waits for the rest.
constexpr absl::Duration kShutdownGrace = absl::Milliseconds(500);

absl::StatusOr<std::string> ReadFile(const std::string& path, absl::string_view what) {
  std::ifstream file(path, std::ios::binary);
  if (!file) return absl::NotFoundError(absl::StrCat(what, ": cannot read '", path, "'"));
  std::ostringstream contents;
  contents << file.rdbuf();
  return contents.str();
}

}  // namespace

absl::Status ServerOptions::Validate() const {
  auto positive = [](int value, absl::string_view name) {
    return value > 0
               ? absl::OkStatus()
               : absl::InvalidArgumentError(absl::StrCat(name, ": must be positive, got ", value));
  };
  if (listen_address.empty()) return absl::InvalidArgumentError("listen: an address is needed");
  if (workers < 0)
    return absl::InvalidArgumentError(absl::StrCat("workers: must be >= 0, got ", workers));
  if (completion_queue_threads < 0 || completion_queue_threads > 64) {
    return absl::InvalidArgumentError(
        absl::StrCat("completion_queue_threads: must be in [0, 64] (0 = callback API), got ",
                     completion_queue_threads));
  }
  for (const auto& [value, name] :
       {std::pair<int, absl::string_view>{max_sessions, "max_sessions"},
        {inbox_capacity, "inbox_capacity"},
        {outbox_capacity, "outbox_capacity"},
        {max_message_bytes, "max_message_bytes"},
        {inbox_bytes, "inbox_bytes"},
        {outbox_bytes, "outbox_bytes"},
        {max_checkpoint_bytes_per_frame, "max_checkpoint_bytes_per_frame"},
        {max_checkpoint_bytes, "max_checkpoint_bytes"},
        {max_streams_per_connection, "max_streams_per_connection"},
        {http2_stream_window_bytes, "http2_stream_window_bytes"},
        {metrics_threads, "metrics_threads"}}) {
    if (absl::Status status = positive(value, name); !status.ok()) return status;
  }
  if (!std::isfinite(max_abs_coordinate_m) || max_abs_coordinate_m <= 0.0) {
    return absl::InvalidArgumentError("max_abs_coordinate_m: must be a positive distance");
  }
  for (const auto& [value, name] :
       {std::pair<double, absl::string_view>{open_timeout_s, "open_timeout_s"},
        {idle_timeout_s, "idle_timeout_s"}}) {
    if (!std::isfinite(value) || value < 0.0 || value > 86400.0) {
      return absl::InvalidArgumentError(
          absl::StrCat(name, ": must be in [0, 86400] seconds (0 = never), got ", value));
    }
  }
  for (const auto& [value, name] :
       {std::pair<double, absl::string_view>{keepalive_time_s, "keepalive_time_s"},
        {keepalive_timeout_s, "keepalive_timeout_s"},
        {metrics_request_timeout_s, "metrics_request_timeout_s"},
        {max_connection_idle_s, "max_connection_idle_s"},
        {handshake_timeout_s, "handshake_timeout_s"}}) {
    if (!std::isfinite(value) || value < 1.0 || value > 86400.0) {
      return absl::InvalidArgumentError(
          absl::StrCat(name, ": must be in [1, 86400] seconds, got ", value));
    }
  }
  if (absl::Status valid = FrameRateBound::Options{frame_rate_factor, frame_burst_s}.Validate();
      !valid.ok()) {
    return valid;
  }
  if (session_memory_budget_bytes < 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "session_memory_budget_bytes: must be >= 0 (0 = none), got ", session_memory_budget_bytes));
  }
  if (!std::isfinite(listener_check_interval_s) || listener_check_interval_s < 0.0 ||
      listener_check_interval_s > 3600.0) {
    return absl::InvalidArgumentError("listener_check_interval_s: must be in [0, 3600] seconds");
  }
  if (!std::isfinite(drain_timeout_s) || drain_timeout_s < 0.0) {
    return absl::InvalidArgumentError("drain_timeout_s: must be >= 0 seconds");
  }
  if (tls_cert_file.empty() != tls_key_file.empty()) {
    return absl::InvalidArgumentError("tls_cert and tls_key: give both or neither");
  }
  if (!tls_client_ca_file.empty() && tls_cert_file.empty()) {
    return absl::InvalidArgumentError("tls_client_ca: needs tls_cert and tls_key (mutual TLS)");
  }
  if (absl::StatusOr<pipeline::MethodChoice> method = pipeline::ParseMethodName(default_method);
      !method.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("default_method: ", method.status().message()));
  }
  return absl::OkStatus();
}

RefinerServer::RefinerServer(const ServerOptions& options, JsonLogger* logger,
                             ServiceOptions service_options)
    : options_(options),
      logger_(logger),
      pool_(options.workers),
      service_(std::make_unique<RefinerService>(std::move(service_options), &pool_, &metrics_,
                                                logger)) {}

RefinerServer::~RefinerServer() { Drain(); }

absl::StatusOr<std::unique_ptr<RefinerServer>> RefinerServer::Start(const ServerOptions& options,
                                                                    JsonLogger* logger) {
  if (absl::Status valid = options.Validate(); !valid.ok()) return valid;

  ServiceOptions service_options;
  service_options.max_sessions = options.max_sessions;
  service_options.inbox_capacity = options.inbox_capacity;
  service_options.outbox_capacity = options.outbox_capacity;
  service_options.inbox_bytes = options.inbox_bytes;
  service_options.outbox_bytes = options.outbox_bytes;
  service_options.max_message_bytes = options.max_message_bytes;
  service_options.max_checkpoint_bytes_per_frame = options.max_checkpoint_bytes_per_frame;
  service_options.max_checkpoint_bytes = options.max_checkpoint_bytes;
  auto timeout = [](double seconds) {
    return seconds > 0.0 ? absl::Seconds(seconds) : absl::InfiniteDuration();
  };
  service_options.open_timeout = timeout(options.open_timeout_s);
  service_options.idle_timeout = timeout(options.idle_timeout_s);
  service_options.run_cheap_inline = options.inline_cheap_sessions;
  service_options.frame_rate = {options.frame_rate_factor, options.frame_burst_s};
  service_options.session_memory_budget_bytes = options.session_memory_budget_bytes;
  service_options.http2_stream_window_bytes = options.http2_stream_window_bytes;
  service_options.defaults.method = *pipeline::ParseMethodName(options.default_method);
  service_options.defaults.checkpoint_interval_frames = options.checkpoint_interval_frames;
  service_options.limits.max_abs_coordinate_m = options.max_abs_coordinate_m;
  if (!options.checkpoint_key_file.empty()) {
    absl::StatusOr<std::string> key = ReadFile(options.checkpoint_key_file, "checkpoint_key_file");
    if (!key.ok()) return key.status();
    while (!key->empty() && (key->back() == '\n' || key->back() == '\r')) key->pop_back();
    if (key->size() < kMinCheckpointKeyBytes) {
      return absl::InvalidArgumentError(
          absl::StrCat("checkpoint_key_file: the key has ", key->size(), " bytes, at least ",
                       kMinCheckpointKeyBytes, " are needed (e.g. openssl rand -base64 48)"));
    }
    service_options.checkpoint_key = *std::move(key);
  } else {
    logger->Warning("checkpoints_unauthenticated", "",
                    {{"message",
                      "no --checkpoint_key_file: a client can forge checkpoints; give "
                      "every replica the same key"}});
  }
  if (!options.auth_tokens_file.empty()) {
    absl::StatusOr<TokenAuthenticator> tokens =
        TokenAuthenticator::FromFile(options.auth_tokens_file);
    if (!tokens.ok()) return tokens.status();
    service_options.tokens = *std::move(tokens);
  }

  const bool tls = !options.tls_cert_file.empty();
  std::shared_ptr<grpc::ServerCredentials> credentials = grpc::InsecureServerCredentials();
  if (tls) {
    absl::StatusOr<std::string> cert = ReadFile(options.tls_cert_file, "tls_cert");
    if (!cert.ok()) return cert.status();
    absl::StatusOr<std::string> key = ReadFile(options.tls_key_file, "tls_key");
    if (!key.ok()) return key.status();
    grpc::SslServerCredentialsOptions ssl(GRPC_SSL_DONT_REQUEST_CLIENT_CERTIFICATE);
    if (!options.tls_client_ca_file.empty()) {
      absl::StatusOr<std::string> ca = ReadFile(options.tls_client_ca_file, "tls_client_ca");
      if (!ca.ok()) return ca.status();
      ssl.pem_root_certs = *ca;
      ssl.client_certificate_request = GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY;
    }
    ssl.pem_key_cert_pairs.push_back({*key, *cert});

    credentials = grpc::SslServerCredentials(ssl);
    service_options.require_tls = !options.health_listen_address.empty();
  } else if (service_options.tokens.has_value()) {
    logger->Warning("plaintext_tokens", "",
                    {{"message", "bearer tokens over plaintext: use TLS unless a mesh encrypts"}});
  }

  std::unique_ptr<RefinerServer> server(
      new RefinerServer(options, logger, std::move(service_options)));

  if (!options.metrics_address.empty()) {
    try {
      // Several threads and a short request timeout: an idle connection holds
      // one civetweb worker until the timeout (30 s by default), so with one
      // thread a single idle peer blocked every scrape.
      server->exposer_ = std::make_unique<prometheus::Exposer>(std::vector<std::string>{
          "listening_ports", options.metrics_address, "num_threads",
          std::to_string(options.metrics_threads), "request_timeout_ms",
          std::to_string(static_cast<int>(options.metrics_request_timeout_s * 1000.0))});
    } catch (const std::exception& error) {
      return absl::UnavailableError(absl::StrCat("metrics_address: cannot listen on '",
                                                 options.metrics_address, "': ", error.what()));
    }
    server->exposer_->RegisterCollectable(server->metrics_.registry());
    const std::vector<int> ports = server->exposer_->GetListeningPorts();
    server->metrics_port_ = ports.empty() ? 0 : ports.front();
  }

  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  builder.AddListeningPort(options.listen_address, credentials, &server->port_);
  if (!options.health_listen_address.empty()) {
    builder.AddListeningPort(options.health_listen_address, grpc::InsecureServerCredentials(),
                             &server->health_port_);
  }
  if (options.completion_queue_threads > 0) {
    server->completion_queues_ = std::make_unique<CompletionQueueServer>(
        server->service_.get(), options.completion_queue_threads, logger);
    server->completion_queues_->AddTo(builder);
  } else {
    builder.RegisterService(server->service_.get());
  }
  builder.SetMaxReceiveMessageSize(options.max_message_bytes);
  builder.SetMaxSendMessageSize(options.max_message_bytes);
  // Silent peers: pings find half-open connections (gRPC's default waits
  // 2 h), on idle connections too; clients may ping every 10 s.
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIME_MS,
                             static_cast<int>(options.keepalive_time_s * 1000.0));
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIMEOUT_MS,
                             static_cast<int>(options.keepalive_timeout_s * 1000.0));
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 1);
  builder.AddChannelArgument(GRPC_ARG_HTTP2_MIN_RECV_PING_INTERVAL_WITHOUT_DATA_MS, 10000);
  // One connection cannot hold every session slot; beyond the cap gRPC
  // queues the client's new streams on its side.
  builder.AddChannelArgument(GRPC_ARG_MAX_CONCURRENT_STREAMS, options.max_streams_per_connection);
  // Idle and never-finished connections give their descriptor back.
  builder.AddChannelArgument(GRPC_ARG_MAX_CONNECTION_IDLE_MS,
                             static_cast<int>(options.max_connection_idle_s * 1000.0));
  builder.AddChannelArgument(GRPC_ARG_SERVER_HANDSHAKE_TIMEOUT_MS,
                             static_cast<int>(options.handshake_timeout_s * 1000.0));
  // A fixed per-stream receive window instead of one grown by BDP probing
  // (several MB per stalled stream on loopback).
  builder.AddChannelArgument(GRPC_ARG_HTTP2_BDP_PROBE, 0);
  builder.AddChannelArgument(GRPC_ARG_HTTP2_STREAM_LOOKAHEAD_BYTES,
                             options.http2_stream_window_bytes);
  server->server_ = builder.BuildAndStart();
  if (server->server_ == nullptr || server->port_ == 0 ||
      (!options.health_listen_address.empty() && server->health_port_ == 0)) {
    return absl::UnavailableError(
        absl::StrCat("cannot listen on '", options.listen_address, "'",
                     options.health_listen_address.empty()
                         ? ""
                         : absl::StrCat(" and '", options.health_listen_address, "'")));
  }
  if (server->completion_queues_ != nullptr) server->completion_queues_->Start();
  server->server_->GetHealthCheckService()->SetServingStatus(kServiceName, true);
  if (options.listener_check_interval_s > 0.0) {
    absl::MutexLock lock(&server->listener_check_mutex_);
    server->listener_check_ = std::thread([raw = server.get()] { raw->CheckListenerLoop(); });
  }

  logger->Info("server_started", "",
               {{"listen", options.listen_address},
                {"port", server->port_},
                {"health_port", server->health_port_},
                {"metrics_port", server->metrics_port_},
                {"workers", server->pool_.thread_count()},
                {"inline_cheap_sessions", options.inline_cheap_sessions},
                {"completion_queue_threads", options.completion_queue_threads},
                {"max_sessions", options.max_sessions},
                {"max_message_bytes", options.max_message_bytes},
                {"max_checkpoint_bytes", options.max_checkpoint_bytes},
                {"open_timeout_s", options.open_timeout_s},
                {"idle_timeout_s", options.idle_timeout_s},
                {"max_streams_per_connection", options.max_streams_per_connection},
                {"frame_rate_factor", options.frame_rate_factor},
                {"frame_burst_s", options.frame_burst_s},
                {"session_memory_budget_bytes", options.session_memory_budget_bytes},
                {"tls", tls},
                {"mutual_tls", !options.tls_client_ca_file.empty()},
                {"tokens", !options.auth_tokens_file.empty()},
                {"checkpoint_key", !options.checkpoint_key_file.empty()},
                {"default_method", options.default_method}});
  return server;
}

bool RefinerServer::ListenerAccepts() const {
  // The listen address's host, or loopback for a wildcard one.
  ListenerProbe probe;
  probe.host = options_.listen_address.substr(0, options_.listen_address.rfind(':'));
  if (probe.host.size() >= 2 && probe.host.front() == '[') {
    probe.host = probe.host.substr(1, probe.host.size() - 2);
  }
  if (probe.host.empty() || probe.host == "0.0.0.0" || probe.host == "::" ||
      probe.host == "localhost") {
    probe.host = "127.0.0.1";
  }
  probe.port = port_;
  probe.tls = !options_.tls_cert_file.empty();
  return ProbeListener(probe);
}

void RefinerServer::CheckListenerLoop() {
  constexpr int kFailuresForNotServing = 3;
  int failures = 0;
  bool serving = true;
  for (;;) {
    {
      absl::MutexLock lock(&drain_mutex_);
      auto stop = [this]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(drain_mutex_) {
        return drain_start_.has_value();
      };
      if (drain_mutex_.AwaitWithTimeout(absl::Condition(&stop),
                                        absl::Seconds(options_.listener_check_interval_s))) {
        return;  // draining: health is NOT_SERVING for good
      }
    }
    failures = ListenerAccepts() ? 0 : failures + 1;
    const bool now_serving = failures < kFailuresForNotServing;
    if (now_serving == serving) continue;
    serving = now_serving;
    absl::MutexLock lock(&drain_mutex_);
    if (drain_start_.has_value()) return;
    server_->GetHealthCheckService()->SetServingStatus(serving);
    if (serving) {
      logger_->Info("listener_recovered", "", {{"port", port_}});
    } else {
      logger_->Error(
          "listener_not_accepting", "",
          {{"port", port_},
           {"failures", failures},
           {"message", "the gRPC port does not accept connections: health NOT_SERVING"}});
    }
  }
}

void RefinerServer::StartDrain() {
  absl::MutexLock lock(&drain_mutex_);
  if (drain_start_.has_value() || server_ == nullptr) return;
  drain_start_ = absl::Now();
  service_->StartDrain();
  server_->GetHealthCheckService()->Shutdown();  // NOT_SERVING from now on
}

void RefinerServer::Drain() {
  StartDrain();
  {
    // The check loop ends once a drain has started.
    absl::MutexLock lock(&listener_check_mutex_);
    if (listener_check_.joinable()) listener_check_.join();
  }
  absl::MutexLock lock(&drain_mutex_);
  if (drained_) return;
  drained_ = true;
  const absl::Time start = drain_start_.value_or(absl::Now());
  const absl::Time deadline = start + absl::Seconds(options_.drain_timeout_s);
  bool clean = true;
  if (server_ != nullptr) {
    clean = service_->WaitForSessions(deadline);
    // Every session has finished: what remains are short unary calls and
    // streams whose clients have not torn them down yet (they have their
    // status), so a short grace is enough; otherwise the drain deadline.
    const absl::Time shutdown_deadline =
        clean ? std::min(deadline, absl::Now() + kShutdownGrace) : deadline;
    server_->Shutdown(absl::ToChronoTime(shutdown_deadline));  // cancels what is still open
  }
  // The calls end through the queues and may still need the workers.
  if (completion_queues_ != nullptr) completion_queues_->Stop();
  pool_.Stop();
  exposer_.reset();
  if (server_ != nullptr) {
    logger_->Info("server_stopped", "",
                  {{"drain_seconds", absl::ToDoubleSeconds(absl::Now() - start)},
                   {"sessions_finished_in_time", clean}});
  }
}

}  // namespace mocap::server
