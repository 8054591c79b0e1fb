// mocap-refine loadtest: many capture stations against one mocap-refine-server
// on this machine, to size a deployment.
//
//   mocap-refine loadtest --server 127.0.0.1:50051 --input synthetic:20 --rate 30
//       --sessions 200 --ramp_s 5 --duration_s 30 --method default --server_pid 1234
//       --json load.json
//   mocap-refine loadtest ... --find_max --p99_ms 10     # the largest sustainable count
//
// Session i opens at ramp_s·i/N, replays the recording from its own offset
// (frame i·K/N), looping (the capture times keep increasing across loops), and
// sends each frame at its intended time: session start + the frame's capture
// time offset. The load is open-loop: a frame's latency runs from its intended
// send time (not from when a busy sender got to it, so a slow server cannot
// hide behind a slow client) to the arrival of its result, matched by
// sequence number. Sessions are client::AsyncSession (gRPC's completion-
// queue API): --sender_threads event loops each own a completion queue and
// their stations' sessions, and one wake-up both sends what is due and
// handles what has arrived, so N sessions need no thread each and no
// completion crosses threads. A session whose stream
// breaks (server killed or draining) reconnects to the same or the next
// server of --server a,b,... with backoff, resumes from its last checkpoint
// and resends the frames after it; each sequence is counted once. Bounded: at
// most kMaxSessions sessions, kMaxDurationS seconds, loopback servers only.
#include <sys/types.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <queue>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/synchronization/mutex.h"
#include "client/cli/commands.h"
#include "client/cli/evaluation.h"
#include "client/cli/flags.h"
#include "client/cli/json_writer.h"
#include "client/cli/recording_flags.h"
#include "client/cli/streaming_flags.h"
#include "client/lib/async_session.h"
#include "client/lib/refiner_client.h"
#include "client/lib/resuming_session.h"
#include "core/io/text_file.h"
#include "core/skeleton/builtin.h"
#include "grpc/support/time.h"
#include "grpcpp/completion_queue.h"
#include "proto/wire/session_config.h"

namespace mocap::cli {
namespace {

using Clock = std::chrono::steady_clock;
namespace v1 = ::mocap::refine::v1;

constexpr int kMaxSessions = 5000;        // sessions per step
constexpr double kMaxDurationS = 3600.0;  // duration_s and ramp_s, each
constexpr int kMaxSenderThreads = 64;
// Connections per server: 32 carried 500 sessions on the 2-core machine with
// the least CPU on both sides and the lowest p99 of 16/32/64/128
// (docs/benchmarks.md, "Connections, fourth wave").
constexpr int kDefaultConnections = 32;

int Fail(const absl::Status& status) {
  std::fprintf(stderr, "mocap-refine loadtest: %s\n", std::string(status.message()).c_str());
  return status.code() == absl::StatusCode::kInvalidArgument ? 2 : 1;
}

// Loopback only: the load must not leave the machine.
absl::Status CheckLoopback(const std::string& server) {
  std::string host = server.substr(0, server.rfind(':'));
  if (absl::StartsWith(host, "ipv4:")) host = host.substr(5);
  if (absl::StartsWith(host, "ipv6:")) host = host.substr(5);
  if (host == "localhost" || host == "[::1]" || absl::StartsWith(host, "127.")) {
    return absl::OkStatus();
  }
  return absl::InvalidArgumentError(
      absl::StrCat("--server ", server,
                   ": loadtest only targets a server on this machine (127.x, localhost, "
                   "[::1])"));
}

// The server process as /proc shows it (Linux): CPU seconds used and RSS.
struct ProcessSample {
  double cpu_s = 0.0;
  double rss_mb = 0.0;
  Clock::time_point at;
};

std::optional<ProcessSample> SampleProcess(int64_t pid) {
  ProcessSample sample;
  sample.at = Clock::now();
  std::ifstream stat(absl::StrCat("/proc/", pid, "/stat"));
  std::string line;
  if (!stat || !std::getline(stat, line)) return std::nullopt;
  // Fields after the parenthesised command name: state is field 3, utime 14, stime 15.
  const size_t close = line.rfind(')');
  if (close == std::string::npos) return std::nullopt;
  std::vector<std::string> fields = absl::StrSplit(line.substr(close + 2), ' ');
  double utime = 0, stime = 0;
  if (fields.size() < 13 || !absl::SimpleAtod(fields[11], &utime) ||
      !absl::SimpleAtod(fields[12], &stime)) {
    return std::nullopt;
  }
  sample.cpu_s = (utime + stime) / static_cast<double>(sysconf(_SC_CLK_TCK));
  std::ifstream status(absl::StrCat("/proc/", pid, "/status"));
  while (std::getline(status, line)) {
    if (absl::StartsWith(line, "VmRSS:")) {
      std::vector<std::string> parts = absl::StrSplit(line, ' ', absl::SkipEmpty());
      double kib = 0;
      if (parts.size() >= 2 && absl::SimpleAtod(parts[1], &kib)) sample.rss_mb = kib / 1024.0;
    }
  }
  return sample;
}

struct LoadConfig {
  int sessions = 10;
  double ramp_s = 2.0;
  double duration_s = 10.0;
  int sender_threads = 1;  // event loops
  int64_t server_pid = 0;  // 0: no server CPU/RSS
  bool progress = true;
  int max_reconnects = 20;  // attempts per break, cycling through the servers
};

// The servers of --server a,b,...: `connections` channels (TCP connections)
// each, connected on first use (a server that is down at the start may come
// up later). Stations spread over the connections as stations of a clinic
// would (each its own); one connection for hundreds of sessions would make
// its single HTTP/2 transport the bottleneck.
class Servers {
 public:
  Servers(client::ConnectionOptions connection, std::vector<std::string> addresses, int connections)
      : connection_(std::move(connection)),
        addresses_(std::move(addresses)),
        connections_(std::max(1, connections)) {
    clients_.resize(addresses_.size() * static_cast<size_t>(connections_));
  }
  size_t size() const { return addresses_.size(); }
  int connections() const { return connections_; }
  // The channel `slot` (taken modulo the connection count) to server `index`,
  // connecting if needed (connect_timeout_s).
  absl::StatusOr<client::RefinerClient*> Get(size_t index, int slot, double connect_timeout_s) {
    const size_t at =
        index * static_cast<size_t>(connections_) + static_cast<size_t>(slot % connections_);
    absl::MutexLock lock(&mutex_);
    if (clients_[at] == nullptr) {
      client::ConnectionOptions options = connection_;
      options.server = addresses_[index];
      options.connect_timeout_s = connect_timeout_s;
      options.own_connection = true;
      absl::StatusOr<std::unique_ptr<client::RefinerClient>> connected =
          client::RefinerClient::Connect(options);
      if (!connected.ok()) return connected.status();
      clients_[at] = *std::move(connected);
    }
    return clients_[at].get();
  }

 private:
  const client::ConnectionOptions connection_;
  const std::vector<std::string> addresses_;
  const int connections_;
  absl::Mutex mutex_;
  std::vector<std::unique_ptr<client::RefinerClient>> clients_ ABSL_GUARDED_BY(mutex_);
};

// The replay of one recording: frame k of a station (1-based sequence) and its
// intended time offset from the station's start.
class Replay {
 public:
  explicit Replay(const motion::Recording& recording) : recording_(recording) {
    const auto& frames = recording.frames;
    const int64_t step_us =
        frames.size() > 1 ? (frames.back().capture_time_us - frames.front().capture_time_us) /
                                static_cast<int64_t>(frames.size() - 1)
                          : static_cast<int64_t>(1e6 / std::max(1.0, recording.nominal_rate_hz));
    period_us_ = frames.back().capture_time_us - frames.front().capture_time_us + step_us;
  }
  int frame_count() const { return recording_.frame_count(); }
  // Capture time of the station's sequence-th frame, relative to its first one.
  int64_t OffsetUs(int offset, uint64_t sequence) const {
    const int64_t n = static_cast<int64_t>(offset) + static_cast<int64_t>(sequence) - 1;
    const int64_t k = n % frame_count();
    const int64_t loop = n / frame_count();
    return recording_.frames[k].capture_time_us + loop * period_us_ -
           recording_.frames[offset].capture_time_us;
  }
  // The frame to send, its capture time continuing across loops.
  void Fill(int offset, uint64_t sequence, motion::Frame& out) const {
    const int64_t n = static_cast<int64_t>(offset) + static_cast<int64_t>(sequence) - 1;
    const motion::Frame& source = recording_.frames[n % frame_count()];
    out.positions_m = source.positions_m;
    out.confidence = source.confidence;
    out.capture_time_us = recording_.frames[offset].capture_time_us + OffsetUs(offset, sequence);
  }

 private:
  const motion::Recording& recording_;
  int64_t period_us_ = 0;
};

struct LoadResult {
  int sessions = 0;
  int admitted = 0;
  int rejected = 0;
  int64_t sent = 0;
  int64_t received = 0;
  int64_t lost = 0;
  int64_t unexpected = 0;
  int reconnects = 0;
  double throughput_fps = 0.0;
  double offered_fps = 0.0;           // what the stations meant to send
  std::vector<double> latency_ms;     // sorted
  std::vector<double> processing_us;  // sorted
  std::map<std::string, int> status_codes;
  std::optional<double> server_cpu_percent;
  std::optional<double> server_rss_mb;
  std::optional<double> client_cpu_percent;  // this process, same window as the server's

  double LatencyP(double p) const { return Percentile(latency_ms, p); }
};

class EventLoop;

// One simulated station, owned by one EventLoop's thread: its session(s),
// sequences, samples and checkpoint are touched only there (the progress
// line reads the atomics); the results are read after the loops joined.
struct Station final : client::AsyncSession::Listener {
  enum class Phase { kWaiting, kOpening, kOpen, kReconnecting, kDone };
  int index = 0;
  int offset = 0;  // first frame index
  Clock::time_point start;
  EventLoop* loop = nullptr;
  std::unique_ptr<client::AsyncSession> session;
  std::vector<std::unique_ptr<client::AsyncSession>> retired;  // ended, freed with the loop
  Phase phase = Phase::kWaiting;
  size_t server_index = 0;
  uint64_t next_sequence = 1;
  bool open = false;     // the first open succeeded
  bool closing = false;  // every frame is sent: half-close once open
  bool done = false;
  int attempt = 0;  // reconnection attempts in the current break
  int reconnects = 0;
  std::mt19937_64 jitter;  // backoff jitter, seeded per station
  std::vector<float> latency_ms;
  std::vector<float> processing_us;
  int64_t unexpected = 0;            // results for sequences never sent
  uint64_t delivered = 0;            // highest result sequence counted
  std::string checkpoint;            // the last Checkpoint.state
  uint64_t checkpoint_sequence = 0;  // its last_sequence
  std::atomic<int64_t> sent{0};
  std::atomic<uint64_t> sent_bound{1};  // one above the last sequence sent
  std::atomic<int64_t> received{0};
  absl::Status status;  // the Open or Close status

  void OnOpened(client::AsyncSession& session, const v1::SessionOpened& opened) override;
  void OnResponse(client::AsyncSession& session, const v1::RefineResponse& response) override;
  void OnEnded(client::AsyncSession& session, const absl::Status& status) override;
};

// One thread's share of the stations on its own completion queue: the
// thread waits in AsyncNext until the next frame is due, so the same wake-up
// that sends also handles whatever completions (results, write
// acknowledgements) arrived meanwhile, and no completion crosses threads.
// AsyncNext's timer has millisecond resolution: a frame leaves within about
// a millisecond after its intended time, and that delay counts in its
// latency. Breaks are resumed as before: the same server at once, then the
// next ones with bounded exponential backoff and jitter, opening with the
// last checkpoint and resending the frames after it (each sequence is
// counted once). Frames that fall due during a break are counted as sent at
// their time and go out with the resend.
class EventLoop {
 public:
  EventLoop(Servers& servers, const v1::SessionOpen& open, const Replay& replay,
            const LoadConfig& config, Clock::time_point end)
      : servers_(servers), open_(open), replay_(replay), config_(config), end_(end) {}
  EventLoop(const EventLoop&) = delete;
  EventLoop& operator=(const EventLoop&) = delete;

  void Add(Station* station) {
    station->loop = this;
    stations_.push_back(station);
  }

  // Runs until every station has closed (or, 30 s after the end, been
  // cancelled); returns when the last one finished.
  Clock::time_point Run() {
    for (Station* station : stations_) Schedule(station->start, station, Kind::kOpen);
    remaining_ = static_cast<int>(stations_.size());
    const Clock::time_point give_up = end_ + std::chrono::seconds(30);
    while (remaining_ > 0) {
      Clock::time_point now = Clock::now();
      while (!heap_.empty() && heap_.top().at <= now) {
        const Due due = heap_.top();
        heap_.pop();
        Fire(due, now);
      }
      if (remaining_ == 0) break;
      if (now >= give_up && !gave_up_) GiveUp();
      Clock::time_point wake = now + std::chrono::milliseconds(100);
      if (!heap_.empty()) wake = std::min(wake, heap_.top().at);
      void* tag = nullptr;
      bool ok = false;
      grpc::CompletionQueue::NextStatus next = cq_.AsyncNext(&tag, &ok, Deadline(wake));
      // Everything that has arrived, then back to the sends (bounded, so a
      // flood of completions cannot starve a due frame for long).
      for (int handled = 1; next == grpc::CompletionQueue::GOT_EVENT; ++handled) {
        client::AsyncSession::Dispatch(tag, ok);
        if (handled == kMaxEventsPerWake) break;
        next = cq_.AsyncNext(&tag, &ok, gpr_time_0(GPR_CLOCK_MONOTONIC));
      }
      if (next == grpc::CompletionQueue::SHUTDOWN) break;
    }
    const Clock::time_point finished = Clock::now();
    // Every stream has ended; the operations still out come back before
    // Next reports the shutdown, then the sessions can go.
    cq_.Shutdown();
    void* tag = nullptr;
    bool ok = false;
    while (cq_.Next(&tag, &ok)) client::AsyncSession::Dispatch(tag, ok);
    for (Station* station : stations_) {
      station->session.reset();
      station->retired.clear();
    }
    return finished;
  }

  int64_t OffsetUs(const Station& station, uint64_t sequence) const {
    return replay_.OffsetUs(station.offset, sequence);
  }

  void Opened(Station& station) {
    station.phase = Station::Phase::kOpen;
    if (!station.open) {
      station.open = true;
      // The station's clock starts once the server has answered: the
      // opening round trip is not charged to its first frame.
      station.start = Clock::now();
      Schedule(station.start + std::chrono::microseconds(replay_.OffsetUs(station.offset, 1)),
               &station, Kind::kSend);
      return;
    }
    // Resumed: resend what the checkpoint does not hold.
    ++station.reconnects;
    station.attempt = 0;
    for (uint64_t sequence = station.checkpoint_sequence + 1; sequence < station.next_sequence;
         ++sequence) {
      replay_.Fill(station.offset, sequence, scratch_);
      station.session->Send(sequence, scratch_);
    }
    if (station.closing) station.session->Close();
  }

  void Ended(Station& station, const absl::Status& status) {
    station.retired.push_back(std::move(station.session));  // freed after the loop
    if (station.phase == Station::Phase::kDone) return;
    if (gave_up_) return Finish(station, status);
    if (station.phase == Station::Phase::kOpen && status.ok()) {
      return Finish(station, station.closing
                                 ? absl::OkStatus()
                                 : absl::InternalError("the server ended the session early"));
    }
    if (!station.open || !client::IsRetryable(status.code())) return Finish(station, status);
    if (station.phase == Station::Phase::kOpen) {
      station.attempt = 0;  // a new break: the same server at once
      station.phase = Station::Phase::kReconnecting;
      Schedule(Clock::now(), &station, Kind::kOpen);
      return;
    }
    Retry(station, status);  // a resume attempt failed
  }

 private:
  static constexpr int kMaxEventsPerWake = 256;
  enum class Kind { kOpen, kSend };
  struct Due {
    Clock::time_point at;
    Station* station;
    Kind kind;
    bool operator>(const Due& other) const { return at > other.at; }
  };

  static gpr_timespec Deadline(Clock::time_point at) {
    const int64_t ns =
        std::chrono::duration_cast<std::chrono::nanoseconds>(at - Clock::now()).count();
    return gpr_time_add(gpr_now(GPR_CLOCK_MONOTONIC),
                        gpr_time_from_nanos(std::max<int64_t>(0, ns), GPR_TIMESPAN));
  }

  void Schedule(Clock::time_point at, Station* station, Kind kind) {
    heap_.push({at, station, kind});
  }

  void Fire(const Due& due, Clock::time_point now) {
    Station& station = *due.station;
    if (station.phase == Station::Phase::kDone) return;
    if (due.kind == Kind::kOpen) {
      if (station.phase == Station::Phase::kWaiting ||
          station.phase == Station::Phase::kReconnecting) {
        OpenSession(station);
      }
      return;
    }
    // A frame is due: it counts as sent now; it goes out now unless the
    // stream is being resumed (then with the resend).
    const uint64_t sequence = station.next_sequence;
    station.sent_bound.store(sequence + 1, std::memory_order_release);
    if (station.phase == Station::Phase::kOpen && station.session != nullptr) {
      replay_.Fill(station.offset, sequence, scratch_);
      station.session->Send(sequence, scratch_);
    }
    ++station.next_sequence;
    station.sent.fetch_add(1, std::memory_order_relaxed);
    const Clock::time_point next = station.start + std::chrono::microseconds(replay_.OffsetUs(
                                                       station.offset, station.next_sequence));
    if (next < end_) {
      Schedule(next, &station, Kind::kSend);
    } else {
      station.closing = true;
      if (station.phase == Station::Phase::kOpen && station.session != nullptr) {
        station.session->Close();
      }
    }
    (void)now;
  }

  void OpenSession(Station& station) {
    const bool first = !station.open;
    absl::StatusOr<client::RefinerClient*> client =
        servers_.Get(station.server_index, station.index,
                     /*connect_timeout_s=*/first ? 10.0 : 1.0);
    if (!client.ok()) {
      if (first) return Finish(station, client.status());
      return Retry(station, client.status());
    }
    v1::SessionOpen open = open_;
    if (!first && !station.checkpoint.empty()) open.set_resume_checkpoint(station.checkpoint);
    station.phase = Station::Phase::kOpening;
    station.session = client::AsyncSession::Start(**client, &cq_, open, &station);
  }

  // The next attempt of a resume, after a wait, on the next server.
  void Retry(Station& station, const absl::Status& why) {
    if (++station.attempt >= config_.max_reconnects) return Finish(station, why);
    const double wait_s =
        std::min(1.0, 0.05 * std::pow(2.0, station.attempt - 1)) *
        (1.0 - 0.5 * std::uniform_real_distribution<double>(0.0, 1.0)(station.jitter));
    station.server_index = (station.server_index + 1) % servers_.size();
    station.phase = Station::Phase::kReconnecting;
    Schedule(Clock::now() +
                 std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(wait_s)),
             &station, Kind::kOpen);
  }

  void Finish(Station& station, const absl::Status& status) {
    station.status = status;
    station.phase = Station::Phase::kDone;
    station.done = true;
    --remaining_;
  }

  // 30 s after the end: cancel what is still open, give up on the rest.
  void GiveUp() {
    gave_up_ = true;
    for (Station* station : stations_) {
      if (station->phase == Station::Phase::kDone) continue;
      if (station->session != nullptr && !station->session->ended()) {
        station->session->Cancel();  // Ended finishes it
      } else {
        Finish(*station, absl::DeadlineExceededError("the session did not close in time"));
      }
    }
  }

  Servers& servers_;
  const v1::SessionOpen& open_;
  const Replay& replay_;
  const LoadConfig& config_;
  const Clock::time_point end_;
  grpc::CompletionQueue cq_;
  std::vector<Station*> stations_;
  std::priority_queue<Due, std::vector<Due>, std::greater<Due>> heap_;
  motion::Frame scratch_;
  int remaining_ = 0;
  bool gave_up_ = false;
};

void Station::OnOpened(client::AsyncSession& /*session*/, const v1::SessionOpened& /*opened*/) {
  loop->Opened(*this);
}

void Station::OnResponse(client::AsyncSession& /*session*/, const v1::RefineResponse& response) {
  if (response.has_checkpoint()) {
    checkpoint = response.checkpoint().state();
    checkpoint_sequence = response.checkpoint().last_sequence();
    return;
  }
  if (!response.has_result()) return;
  const Clock::time_point now = Clock::now();
  const uint64_t sequence = response.result().sequence();
  if (sequence < 1 || sequence >= sent_bound.load(std::memory_order_acquire)) {
    ++unexpected;
    return;
  }
  if (sequence <= delivered) return;  // re-sent after a resume: counted once
  delivered = sequence;
  const Clock::time_point intended =
      start + std::chrono::microseconds(loop->OffsetUs(*this, sequence));
  latency_ms.push_back(
      static_cast<float>(std::chrono::duration<double, std::milli>(now - intended).count()));
  processing_us.push_back(static_cast<float>(response.result().timing().processing_us()));
  received.fetch_add(1, std::memory_order_relaxed);
}

void Station::OnEnded(client::AsyncSession& /*session*/, const absl::Status& status) {
  loop->Ended(*this, status);
}

LoadResult RunLoad(Servers& servers, const client::SessionOptions& options,
                   const motion::Recording& recording, const LoadConfig& config) {
  const Replay replay(recording);
  const v1::SessionOpen open = wire::SessionOpenToProto(options.skeleton, options.refiner,
                                                        options.checkpoint_interval_frames);
  std::vector<std::unique_ptr<Station>> stations;
  for (int i = 0; i < config.sessions; ++i) {
    auto station = std::make_unique<Station>();
    station->index = i;
    station->offset = static_cast<int>(static_cast<int64_t>(i) * replay.frame_count() /
                                       std::max(1, config.sessions));
    station->jitter.seed(options.refiner.seed * 1000003u + static_cast<uint64_t>(i));
    const int64_t expected = static_cast<int64_t>(
        (config.duration_s + config.ramp_s) * std::max(1.0, recording.nominal_rate_hz) + 16);
    station->latency_ms.reserve(static_cast<size_t>(expected));
    station->processing_us.reserve(static_cast<size_t>(expected));
    stations.push_back(std::move(station));
  }
  const Clock::time_point begin = Clock::now() + std::chrono::milliseconds(100);
  const Clock::time_point end =
      begin + std::chrono::duration_cast<Clock::duration>(
                  std::chrono::duration<double>(config.ramp_s + config.duration_s));
  const Clock::time_point measured_from = begin + std::chrono::duration_cast<Clock::duration>(
                                                      std::chrono::duration<double>(config.ramp_s));
  for (auto& station : stations) {
    station->start =
        begin + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(
                    config.ramp_s * station->index / std::max(1, config.sessions)));
  }

  // One event loop per sender thread; a station goes to the loop of its
  // connection (slot index % connections), so each TCP connection is polled
  // by one thread only.
  std::vector<std::unique_ptr<EventLoop>> loops;
  for (int t = 0; t < config.sender_threads; ++t) {
    loops.push_back(std::make_unique<EventLoop>(servers, open, replay, config, end));
  }
  for (auto& station : stations) {
    const int slot = station->index % servers.connections();
    loops[static_cast<size_t>(slot % config.sender_threads)]->Add(station.get());
  }

  std::optional<ProcessSample> before;
  std::optional<ProcessSample> client_before;
  std::optional<ProcessSample> after;
  std::optional<ProcessSample> client_after;
  std::thread sampler([&] {
    std::this_thread::sleep_until(measured_from);
    client_before = SampleProcess(getpid());
    if (config.server_pid > 0) before = SampleProcess(config.server_pid);
    std::this_thread::sleep_until(end);
    client_after = SampleProcess(getpid());
    if (config.server_pid > 0) after = SampleProcess(config.server_pid);
  });
  std::thread progress;
  std::atomic<bool> finished{false};
  if (config.progress) {
    progress = std::thread([&] {
      Clock::time_point last = Clock::now();
      while (!finished.load()) {
        std::this_thread::sleep_for(std::chrono::milliseconds(200));
        if (Clock::now() - last < std::chrono::seconds(1)) continue;
        last = Clock::now();
        int64_t sent = 0, received = 0;
        int open = 0;
        for (auto& station : stations) {
          sent += station->sent.load(std::memory_order_relaxed);
          received += station->received.load(std::memory_order_relaxed);
          open += station->sent.load(std::memory_order_relaxed) > 0 ? 1 : 0;
        }
        std::fprintf(stderr, "\rloadtest: %d sessions sending, %lld sent, %lld received   ", open,
                     static_cast<long long>(sent), static_cast<long long>(received));
      }
    });
  }
  // The loops close their sessions once every frame is sent (the server
  // sends the remaining results first) and return when the last has ended.
  std::vector<Clock::time_point> finished_at(loops.size());
  std::vector<std::thread> threads;
  for (size_t t = 0; t < loops.size(); ++t) {
    threads.emplace_back([&, t] { finished_at[t] = loops[t]->Run(); });
  }
  for (std::thread& t : threads) t.join();
  sampler.join();
  Clock::time_point last_result = begin;
  for (const Clock::time_point at : finished_at) last_result = std::max(last_result, at);
  finished.store(true);
  if (progress.joinable()) {
    progress.join();
    std::fprintf(stderr, "\r%70s\r", "");
  }

  LoadResult result;
  result.sessions = config.sessions;
  for (auto& station : stations) {
    if (station->open) {
      ++result.admitted;
    } else {
      ++result.rejected;
    }
    ++result.status_codes[absl::StatusCodeToString(station->status.code())];
    result.sent += station->sent.load();
    result.received += station->received.load();
    result.unexpected += station->unexpected;
    result.reconnects += station->reconnects;
    result.latency_ms.insert(result.latency_ms.end(), station->latency_ms.begin(),
                             station->latency_ms.end());
    result.processing_us.insert(result.processing_us.end(), station->processing_us.begin(),
                                station->processing_us.end());
  }
  result.lost = result.sent - result.received;
  std::sort(result.latency_ms.begin(), result.latency_ms.end());
  std::sort(result.processing_us.begin(), result.processing_us.end());
  const double span_s = std::chrono::duration<double>(last_result - begin).count();
  result.throughput_fps = span_s > 0 ? static_cast<double>(result.received) / span_s : 0.0;
  result.offered_fps = result.admitted * std::max(1.0, recording.nominal_rate_hz);
  if (before && after && after->at > before->at) {
    result.server_cpu_percent = 100.0 * (after->cpu_s - before->cpu_s) /
                                std::chrono::duration<double>(after->at - before->at).count();
    result.server_rss_mb = after->rss_mb;
  }
  if (client_before && client_after && client_after->at > client_before->at) {
    result.client_cpu_percent =
        100.0 * (client_after->cpu_s - client_before->cpu_s) /
        std::chrono::duration<double>(client_after->at - client_before->at).count();
  }
  return result;
}

void PrintResult(const LoadResult& r) {
  std::printf("  %-26s %d admitted, %d rejected\n", "sessions", r.admitted, r.rejected);
  std::printf("  %-26s %lld sent, %lld received, %lld lost\n", "frames",
              static_cast<long long>(r.sent), static_cast<long long>(r.received),
              static_cast<long long>(r.lost));
  if (r.reconnects > 0) std::printf("  %-26s %d\n", "resumed after a break", r.reconnects);
  std::printf("  %-26s %s\n", "latency (ms)", LatencyLine(r.latency_ms).c_str());
  std::printf("  %-26s p50 %.0f  p99 %.0f\n", "server processing (us)",
              Percentile(r.processing_us, 50), Percentile(r.processing_us, 99));
  std::printf("  %-26s %.1f frames/s\n", "throughput", r.throughput_fps);
  std::string codes;
  for (const auto& [code, count] : r.status_codes) absl::StrAppend(&codes, code, " ", count, "  ");
  std::printf("  %-26s %s\n", "final status", codes.c_str());
  if (r.server_cpu_percent) {
    std::printf("  %-26s CPU %.0f%% (100%% = one core), RSS %.1f MB\n", "server",
                *r.server_cpu_percent, *r.server_rss_mb);
  }
  if (r.client_cpu_percent) {
    std::printf("  %-26s CPU %.0f%% (this load client)\n", "client", *r.client_cpu_percent);
  }
}

void ResultJson(JsonWriter& json, const LoadResult& r) {
  auto optional_number = [&json](const std::optional<double>& value) {
    json.Number(value.value_or(std::nan("")));  // NaN is written as null
  };
  json.Key("sessions").Number(r.sessions);
  json.Key("sessions_admitted").Number(r.admitted);
  json.Key("sessions_rejected").Number(r.rejected);
  json.Key("frames_sent").Number(static_cast<double>(r.sent));
  json.Key("frames_received").Number(static_cast<double>(r.received));
  json.Key("frames_lost").Number(static_cast<double>(r.lost));
  json.Key("frames_unexpected").Number(static_cast<double>(r.unexpected));
  json.Key("reconnects").Number(r.reconnects);
  json.Key("latency_ms");
  LatencyJson(json, r.latency_ms);
  json.Key("throughput_fps").Number(r.throughput_fps);
  json.Key("offered_fps").Number(r.offered_fps);
  json.Key("server_processing_us").BeginObject();
  json.Key("p50").Number(Percentile(r.processing_us, 50));
  json.Key("p99").Number(Percentile(r.processing_us, 99));
  json.EndObject();
  json.Key("status_codes").BeginObject();
  for (const auto& [code, count] : r.status_codes) json.Key(code).Number(count);
  json.EndObject();
  json.Key("server_cpu_percent");
  optional_number(r.server_cpu_percent);
  json.Key("server_rss_mb");
  optional_number(r.server_rss_mb);
  json.Key("client_cpu_percent");
  optional_number(r.client_cpu_percent);
}

// A step of --find_max passes when every session was admitted and ended OK,
// no frame was lost, p99 is within the bound and results kept up with the
// offered rate.
bool Sustainable(const LoadResult& r, double p99_ms) {
  return r.rejected == 0 && r.lost == 0 && r.unexpected == 0 && !r.latency_ms.empty() &&
         r.LatencyP(99) <= p99_ms && r.status_codes.size() == 1 && r.status_codes.count("OK") == 1;
}

}  // namespace

int RunLoadtest(int argc, char** argv) {
  // As in the server: absl's lock-order checking (on in Debian's build) costs
  // ~3 % of this client's CPU under load, and the lock order here is fixed.
  absl::SetMutexDeadlockDetectionMode(absl::OnDeadlockCycle::kIgnore);
  FlagSet flags("loadtest",
                "Many simulated capture stations against one local mocap-refine-server.");
  AddConnectionFlags(flags);
  flags.Add("input", "SPEC",
            "recording spec: A.asf+M.amc (CMU), FILE.tsv (Kinect v2), synthetic[:S], ...",
            "synthetic:20");
  AddRecordingFlags(flags);
  flags.Add("rate", "HZ", "decimate the recording to this rate (0: native)", "0");
  flags.Add("method", "NAME", "refinement method (the eval names)", "default");
  flags.Add("seed", "N", "the sessions' seed", "1");
  flags.Add("sessions", "N", "concurrent sessions (with --find_max: the first step)", "10");
  flags.Add("ramp_s", "S", "open the sessions evenly over this long", "2");
  flags.Add("duration_s", "S", "then run all of them this long", "10");
  flags.Add("sender_threads", "N",
            "event-loop threads pacing the sends and handling the results (gRPC's epoll "
            "engine has one poller per process: more threads hand completions across)",
            "1");
  flags.Add("connections", "N", "TCP connections per server the sessions spread over",
            absl::StrCat(kDefaultConnections));
  flags.Add("max_reconnects", "N", "attempts to resume a broken session, cycling the servers",
            "20");
  flags.Add("server_pid", "PID", "the local server's process: CPU and RSS from /proc");
  flags.AddSwitch("find_max", "step the session count up to the largest sustainable one");
  flags.Add("p99_ms", "MS", "--find_max: the p99 latency bound", "10");
  flags.Add("max_sessions", "N", "--find_max: stop stepping here", "2000");
  flags.Add("json", "FILE", "the report as JSON");
  flags.AddSwitch("quiet", "no progress line");
  if (absl::Status parsed = flags.Parse(argc, argv); !parsed.ok()) return Fail(parsed);
  if (flags.help_requested()) {
    std::printf("%s", flags.Usage().c_str());
    return 0;
  }
  absl::StatusOr<std::optional<double>> rate = flags.GetDouble("rate");
  absl::StatusOr<std::optional<int64_t>> seed = flags.GetInt("seed");
  absl::StatusOr<std::optional<int64_t>> sessions = flags.GetInt("sessions");
  absl::StatusOr<std::optional<double>> ramp = flags.GetDouble("ramp_s");
  absl::StatusOr<std::optional<double>> duration = flags.GetDouble("duration_s");
  absl::StatusOr<std::optional<int64_t>> threads = flags.GetInt("sender_threads");
  absl::StatusOr<std::optional<int64_t>> pid = flags.GetInt("server_pid");
  absl::StatusOr<std::optional<double>> p99_ms = flags.GetDouble("p99_ms");
  absl::StatusOr<std::optional<int64_t>> max_sessions = flags.GetInt("max_sessions");
  absl::StatusOr<std::optional<int64_t>> max_reconnects = flags.GetInt("max_reconnects");
  absl::StatusOr<std::optional<int64_t>> connections = flags.GetInt("connections");
  for (const absl::Status& s :
       {rate.status(), seed.status(), sessions.status(), ramp.status(), duration.status(),
        threads.status(), pid.status(), p99_ms.status(), max_sessions.status(),
        max_reconnects.status(), connections.status()}) {
    if (!s.ok()) return Fail(s);
  }
  LoadConfig config;
  config.sessions = static_cast<int>(sessions->value_or(10));
  config.ramp_s = ramp->value_or(2.0);
  config.duration_s = duration->value_or(10.0);
  config.sender_threads = static_cast<int>(threads->value_or(1));
  config.max_reconnects = static_cast<int>(max_reconnects->value_or(20));
  if (connections->value_or(kDefaultConnections) < 1 ||
      connections->value_or(kDefaultConnections) > 1024) {
    return Fail(absl::InvalidArgumentError("--connections: must be in [1, 1024]"));
  }
  if (config.max_reconnects < 1 || config.max_reconnects > 1000) {
    return Fail(absl::InvalidArgumentError("--max_reconnects: must be in [1, 1000]"));
  }
  config.server_pid = pid->value_or(0);
  config.progress = !flags.Switch("quiet");
  const int max_count = static_cast<int>(max_sessions->value_or(2000));
  if (config.sessions < 1 || config.sessions > kMaxSessions || max_count < 1 ||
      max_count > kMaxSessions) {
    return Fail(absl::InvalidArgumentError(
        absl::StrCat("--sessions and --max_sessions: must be in [1, ", kMaxSessions, "]")));
  }
  if (!(config.ramp_s >= 0 && config.ramp_s <= kMaxDurationS && config.duration_s > 0 &&
        config.duration_s <= kMaxDurationS)) {
    return Fail(absl::InvalidArgumentError(absl::StrCat(
        "--ramp_s in [0, ", kMaxDurationS, "], --duration_s in (0, ", kMaxDurationS, "] seconds")));
  }
  if (config.sender_threads < 1 || config.sender_threads > kMaxSenderThreads) {
    return Fail(absl::InvalidArgumentError(
        absl::StrCat("--sender_threads: must be in [1, ", kMaxSenderThreads, "]")));
  }
  absl::StatusOr<pipeline::MethodChoice> method = pipeline::ParseMethodName(*flags.Get("method"));
  if (!method.ok()) return Fail(method.status());
  absl::StatusOr<client::ConnectionOptions> connection = ConnectionFromFlags(flags);
  if (!connection.ok()) return Fail(connection.status());
  const std::vector<std::string> addresses = client::SplitServers(connection->server);
  if (addresses.empty()) return Fail(absl::InvalidArgumentError("--server: no server given"));
  for (const std::string& address : addresses) {
    if (absl::Status loopback = CheckLoopback(address); !loopback.ok()) return Fail(loopback);
  }

  EvalSetup setup;
  setup.inputs = {*flags.Get("input")};
  setup.rate_hz = rate->value_or(0.0);
  setup.seed = static_cast<uint64_t>(seed->value_or(1));
  absl::StatusOr<io::LoadOptions> load = ReadRecordingFlags(flags);
  if (!load.ok()) return Fail(load.status());
  setup.load = *std::move(load);
  absl::StatusOr<std::vector<EvalCase>> cases = PrepareCases(setup);
  if (!cases.ok()) return Fail(cases.status());
  const EvalCase& input = cases->front();
  const motion::Recording& recording = input.noisy;
  if (!skeleton::BuiltIn(recording.skeleton.name()).ok() || recording.frame_count() < 2) {
    return Fail(absl::InvalidArgumentError(
        absl::StrCat(input.spec, ": needs a built-in skeleton (has '", recording.skeleton.name(),
                     "') and at least 2 frames")));
  }
  const client::SessionOptions options = SessionOptionsFor(input, *method, setup.seed, 0);

  // Sessions start on the first server; the others take over after a break.
  Servers servers(*connection, addresses,
                  static_cast<int>(connections->value_or(kDefaultConnections)));
  if (absl::StatusOr<client::RefinerClient*> first =
          servers.Get(0, 0, connection->connect_timeout_s);
      !first.ok()) {
    return Fail(first.status());
  }

  std::printf("loadtest of %s: %s (%s, %d frames, %.6g Hz), method %s\n",
              connection->server.c_str(), input.spec.c_str(), recording.skeleton.name().c_str(),
              recording.frame_count(), recording.nominal_rate_hz,
              pipeline::MethodName(*method).c_str());

  JsonWriter json;
  json.BeginObject();
  json.Key("input").String(input.spec);
  json.Key("skeleton").String(recording.skeleton.name());
  json.Key("rate_hz").Number(recording.nominal_rate_hz);
  json.Key("method").String(pipeline::MethodName(*method));
  json.Key("ramp_s").Number(config.ramp_s);
  json.Key("duration_s").Number(config.duration_s);

  if (!flags.Switch("find_max")) {
    const LoadResult result = RunLoad(servers, options, recording, config);
    std::printf("%d sessions, ramp %.3g s, then %.3g s:\n", config.sessions, config.ramp_s,
                config.duration_s);
    PrintResult(result);
    ResultJson(json, result);
  } else {
    // Double the count until a step fails, then bisect between the last
    // passing and the first failing count until they are within 10 %.
    const double bound_ms = p99_ms->value_or(10.0);
    int passing = 0;
    std::optional<int> failing;
    std::optional<LoadResult> best;
    std::vector<std::pair<int, bool>> steps;
    int count = std::min(config.sessions, max_count);
    while (true) {
      LoadConfig step = config;
      step.sessions = count;
      const LoadResult result = RunLoad(servers, options, recording, step);
      const bool ok = Sustainable(result, bound_ms);
      steps.emplace_back(count, ok);
      std::printf("step: %d sessions: %s (p99 %.2f ms, lost %lld, rejected %d)\n", count,
                  ok ? "sustained" : "not sustained", result.LatencyP(99),
                  static_cast<long long>(result.lost), result.rejected);
      std::fflush(stdout);
      if (ok) {
        passing = count;
        best = result;
      } else {
        failing = count;
      }
      int next;
      if (!failing) {
        if (count >= max_count) break;
        next = std::min(max_count, count * 2);
      } else {
        if (*failing - passing <= std::max(1, passing / 10)) break;
        next = (passing + *failing) / 2;
      }
      count = next;
      std::this_thread::sleep_for(std::chrono::seconds(1));  // let the server settle
    }
    std::printf("largest sustainable: %d sessions (p99 <= %.3g ms, no frame lost)\n", passing,
                bound_ms);
    if (best) PrintResult(*best);
    json.Key("find_max").BeginObject();
    json.Key("p99_ms").Number(bound_ms);
    json.Key("max_sustainable_sessions").Number(passing);
    json.Key("steps").BeginArray();
    for (const auto& [n, ok] : steps) {
      json.BeginObject();
      json.Key("sessions").Number(n);
      json.Key("sustained").Bool(ok);
      json.EndObject();
    }
    json.EndArray();
    json.EndObject();
    if (best) ResultJson(json, *best);
  }
  json.EndObject();
  if (flags.Has("json")) {
    if (absl::Status written = io::WriteTextFile(*flags.Get("json"), json.Take() + "\n");
        !written.ok())
      return Fail(written);
  }
  return 0;
}

}  // namespace mocap::cli
