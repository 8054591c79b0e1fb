// mocap_attack_mix: the attacks of hostile_process_test.cc, all at once and
// for a bounded time, against a running mocap-refine-server on loopback; for
// scripts/attack_mix_benchmark, which measures a well-behaved load beside it
// (docs/reliability.md, "Under a mix of attacks"). Not a test: it asserts
// nothing and prints, as one JSON line, how many times each attack was made
// and how the server answered.
//
//   mocap_attack_mix --port 50051 --metrics_port 9464 --duration_s 30
//
// The attacks (each on connections of its own):
//   silent      --silent_streams (128 = the per-connection cap) streams on one
//               connection that never send SessionOpen, reopened as the server
//               ends them (--open_timeout_s)
//   stalled     --stalled sessions of the largest set-up the defaults admit
//               (cmu21, `default`, --stalled_lag_ms at 30 Hz, a checkpoint
//               every 64 frames) that write frames and never read
//   huge_name   a SessionOpen with a 900 kB skeleton name, every 100 ms
//   cut         a session through a TCP relay, 10 frames, the relay cut, every 200 ms
//   idle_metrics  3 idle TCP connections to /metrics, renewed every second
//   forged      a resume from a forged checkpoint (a pending input 2⁶⁴ − 1), every 100 ms
//   absurd_rate a SessionOpen at 4·10⁸ Hz with 5 s of lag, every 100 ms
// Bounds: --duration_s ≤ 600, every call has a deadline ≤ the run's end + 15 s.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/string_view.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/clock.h"
#include "grpcpp/client_context.h"
#include "grpcpp/create_channel.h"
#include "grpcpp/security/credentials.h"
#include "grpcpp/support/channel_arguments.h"
#include "mocap/refine/v1/refiner.grpc.pb.h"
#include "proto/wire/session_config.h"
#include "server/checkpoint_state.h"
#include "server/session.h"
#include "tests/server/tcp_proxy.h"
#include "tests/server/test_server.h"

namespace mocap::testing {
namespace {

using Stream = grpc::ClientReaderWriter<v1::RefineRequest, v1::RefineResponse>;

struct Args {
  int port = 0;
  int metrics_port = 0;
  double duration_s = 30.0;
  int silent_streams = 128;
  int stalled = 4;
  int stalled_lag_ms = 4800;
};

// Counts of outcomes per attack: "attack.STATUS_CODE" -> n.
class Tally {
 public:
  void Add(const std::string& attack, const std::string& outcome) {
    absl::MutexLock lock(&mutex_);
    ++counts_[absl::StrCat(attack, ".", outcome)];
  }
  void Add(const std::string& attack, const grpc::Status& status) {
    Add(attack, absl::StrCat(status.error_code()));
  }
  std::string Json() {
    absl::MutexLock lock(&mutex_);
    std::vector<std::string> fields;
    for (const auto& [key, count] : counts_)
      fields.push_back(absl::StrCat("\"", key, "\":", count));
    return absl::StrCat("{", absl::StrJoin(fields, ","), "}");
  }

 private:
  absl::Mutex mutex_;
  std::map<std::string, int> counts_ ABSL_GUARDED_BY(mutex_);
};

std::shared_ptr<grpc::Channel> OwnChannel(int port) {
  grpc::ChannelArguments args;
  args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
  return grpc::CreateCustomChannel(absl::StrCat("127.0.0.1:", port),
                                   grpc::InsecureChannelCredentials(), args);
}

// A fresh lower6 session's checkpoint with a pending input 2⁶⁴ − 1, resealed
// without a key (what a client can forge).
std::string ForgedCheckpoint() {
  server::Session session(server::Session::Options{});
  std::vector<v1::RefineResponse> out;
  if (!session.Handle(BareOpenRequest("lower6", 30.0, 0, pipeline::Method::kKalman), 0, out).ok())
    return "";
  out.clear();
  session.AppendCheckpoint(out);
  if (out.size() != 1) return "";
  absl::StatusOr<server::CheckpointState> state =
      server::DecodeCheckpointState(out[0].checkpoint().state());
  if (!state.ok()) return "";
  state->pending.push_back({std::numeric_limits<uint64_t>::max(), ""});
  return server::EncodeCheckpointState(*state);
}

int IdleConnection(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(static_cast<uint16_t>(port));
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (fd < 0 || ::connect(fd, reinterpret_cast<sockaddr*>(&address), sizeof(address)) != 0) {
    if (fd >= 0) ::close(fd);
    return -1;
  }
  return fd;
}

bool ParseArgs(int argc, char** argv, Args& args) {
  for (int k = 1; k + 1 < argc; k += 2) {
    const absl::string_view name = argv[k];
    const absl::string_view value = argv[k + 1];
    int number = 0;
    double seconds = 0.0;
    if (name == "--duration_s" && absl::SimpleAtod(value, &seconds)) {
      args.duration_s = seconds;
    } else if (absl::SimpleAtoi(value, &number) &&
               (name == "--port" || name == "--metrics_port" || name == "--silent_streams" ||
                name == "--stalled" || name == "--stalled_lag_ms")) {
      (name == "--port"             ? args.port
       : name == "--metrics_port"   ? args.metrics_port
       : name == "--silent_streams" ? args.silent_streams
       : name == "--stalled"        ? args.stalled
                                    : args.stalled_lag_ms) = number;
    } else {
      std::fprintf(stderr, "mocap_attack_mix: unknown flag or bad value: %s %s\n", argv[k],
                   argv[k + 1]);
      return false;
    }
  }
  if (argc % 2 != 1) {
    std::fprintf(stderr, "mocap_attack_mix: flags come as --name value pairs\n");
    return false;
  }
  const bool valid = args.port > 0 && args.port < 65536 && args.metrics_port >= 0 &&
                     args.metrics_port < 65536 && args.duration_s > 0 && args.duration_s <= 600 &&
                     args.silent_streams >= 0 && args.silent_streams <= 1024 && args.stalled >= 0 &&
                     args.stalled <= 256 && args.stalled_lag_ms >= 0 && args.stalled_lag_ms <= 5000;
  if (!valid) {
    std::fprintf(stderr,
                 "mocap_attack_mix: --port in (0, 65536), --metrics_port in [0, 65536) (0 = no "
                 "/metrics attack), --duration_s in (0, 600], --silent_streams in [0, 1024], "
                 "--stalled in [0, 256], --stalled_lag_ms in [0, 5000]\n");
  }
  return valid;
}

int Run(const Args& args) {
  const auto end = std::chrono::system_clock::now() +
                   std::chrono::milliseconds(static_cast<int64_t>(args.duration_s * 1000));
  const auto call_deadline = end + std::chrono::seconds(15);
  auto running = [&] { return std::chrono::system_clock::now() < end; };
  Tally tally;
  std::vector<std::thread> threads;
  // Repeats `attack` every `period` until the end.
  auto every = [&](absl::Duration period, std::function<void()> attack) {
    threads.emplace_back([&running, period, attack = std::move(attack)] {
      while (running()) {
        attack();
        absl::SleepFor(period);
      }
    });
  };

  // Silent streams, all on one connection.
  auto silent_channel = OwnChannel(args.port);
  auto silent_stub = v1::Refiner::NewStub(silent_channel);
  for (int k = 0; k < args.silent_streams; ++k) {
    threads.emplace_back([&] {
      while (running()) {
        grpc::ClientContext context;
        context.set_deadline(call_deadline);
        std::unique_ptr<Stream> stream = silent_stub->Refine(&context);
        // Nothing is sent; the server's open timeout (or the end) ends it.
        std::atomic<bool> finished{false};
        std::thread cancel_at_end([&] {
          while (running() && !finished.load()) absl::SleepFor(absl::Milliseconds(100));
          if (!finished.load()) context.TryCancel();
        });
        const grpc::Status status = stream->Finish();
        finished.store(true);
        cancel_at_end.join();
        tally.Add("silent", status);
      }
    });
  }

  // Stalled readers of the largest admitted session.
  const std::vector<v1::Frame> cmu21 = WalkFrames("cmu21", 2.0, 30.0, 31);
  std::vector<std::unique_ptr<grpc::ClientContext>> stalled_contexts;
  for (int k = 0; k < args.stalled; ++k) {
    stalled_contexts.push_back(std::make_unique<grpc::ClientContext>());
    stalled_contexts.back()->set_deadline(call_deadline);
  }
  for (int k = 0; k < args.stalled; ++k) {
    grpc::ClientContext* context = stalled_contexts[k].get();
    threads.emplace_back([&, context] {
      auto stub = v1::Refiner::NewStub(OwnChannel(args.port));
      std::unique_ptr<Stream> stream = stub->Refine(context);
      stream->Write(BareOpenRequest("cmu21", 30.0, static_cast<uint32_t>(args.stalled_lag_ms),
                                    pipeline::Method::kDefault, 64));
      for (int n = 0; n < 1'000'000 && running(); ++n) {
        v1::Frame frame = cmu21[n % cmu21.size()];
        frame.set_sequence(n + 1);
        frame.set_capture_time_us(33333LL * n);
        if (!stream->Write(FrameRequest(frame))) break;  // blocks once the server stops reading
      }
      tally.Add("stalled", stream->Finish());
    });
  }
  std::thread stall_ender([&] {
    while (running()) absl::SleepFor(absl::Milliseconds(100));
    for (auto& context : stalled_contexts) context->TryCancel();
  });

  auto stub = v1::Refiner::NewStub(OwnChannel(args.port));
  every(absl::Milliseconds(100), [&] {
    tally.Add("huge_name", OpenOnce(*stub,
                                    BareOpenRequest(std::string(900'000, 'x'), 30.0, 0,
                                                    pipeline::Method::kKalman),
                                    call_deadline));
  });
  every(absl::Milliseconds(100), [&] {
    tally.Add("absurd_rate",
              OpenOnce(*stub, BareOpenRequest("cmu21", 4e8, 5000, pipeline::Method::kDefault),
                       call_deadline));
  });
  const std::string forged = ForgedCheckpoint();
  every(absl::Milliseconds(100), [&] {
    v1::RefineRequest open = BareOpenRequest("lower6", 30.0, 0, pipeline::Method::kKalman);
    open.mutable_open()->set_resume_checkpoint(forged);
    tally.Add("forged", OpenOnce(*stub, open, call_deadline));
  });

  TcpProxy proxy(args.port);
  const std::vector<v1::Frame> lower6 = WalkFrames("lower6", 1.0, 30.0, 9);
  every(absl::Milliseconds(200), [&] {
    if (proxy.port() == 0) return;
    auto cut_stub = v1::Refiner::NewStub(OwnChannel(proxy.port()));
    grpc::ClientContext context;
    context.set_deadline(call_deadline);
    std::unique_ptr<Stream> stream = cut_stub->Refine(&context);
    v1::RefineResponse response;
    bool ok = stream->Write(BareOpenRequest("lower6", 30.0, 0, pipeline::Method::kKalman)) &&
              stream->Read(&response);
    for (int k = 0; ok && k < 10; ++k) {
      ok = stream->Write(FrameRequest(lower6[k])) && stream->Read(&response);
    }
    proxy.Cut();
    while (stream->Read(&response)) {
    }
    tally.Add("cut", stream->Finish());
  });

  if (args.metrics_port > 0) {
    threads.emplace_back([&] {
      std::vector<int> idle;
      while (running()) {
        for (int fd : idle) ::close(fd);
        idle.clear();
        for (int k = 0; k < 3; ++k) {
          const int fd = IdleConnection(args.metrics_port);
          tally.Add("idle_metrics", fd >= 0 ? "connected" : "refused");
          if (fd >= 0) idle.push_back(fd);
        }
        absl::SleepFor(absl::Seconds(1));
      }
      for (int fd : idle) ::close(fd);
    });
  }

  for (std::thread& thread : threads) thread.join();
  stall_ender.join();
  std::printf("%s\n", tally.Json().c_str());
  return 0;
}

}  // namespace
}  // namespace mocap::testing

int main(int argc, char** argv) {
  mocap::testing::Args args;
  if (!mocap::testing::ParseArgs(argc, argv, args)) return 2;
  return mocap::testing::Run(args);
}
