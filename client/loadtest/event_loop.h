// Station and EventLoop: the load generator's simulated capture stations and
// the threads that drive them.
//
// An EventLoop owns one completion queue and its share of the stations, each
// a client::AsyncSession. Its thread waits in AsyncNext until the next frame
// is due, so the wake-up that sends also handles the completions (results,
// write acknowledgements) that arrived meanwhile, and no completion crosses
// threads. A station's clock starts once the server has answered its
// SessionOpen; it sends its sequence-th frame at start + Replay::OffsetUs and
// half-closes when the next frame would fall after the end. A frame's
// latency runs from that intended time to its result's arrival, matched by
// sequence (open loop: a busy sender cannot hide a slow server).
//
// A stream that breaks with a retryable code is resumed as
// client::ResumePolicy says: the same server at once, then the next ones
// after its backoff, opening with the last checkpoint and resending the
// frames after it; each sequence is counted once.
//
//   EventLoop loop(servers, open, replay, config, end);
//   loop.Add(&station);                               // before Run
//   std::thread thread([&] { finished = loop.Run(); });
#ifndef MOCAP_CLIENT_LOADTEST_EVENT_LOOP_H_
#define MOCAP_CLIENT_LOADTEST_EVENT_LOOP_H_

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <queue>
#include <random>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "client/lib/async_session.h"
#include "client/loadtest/load_config.h"
#include "client/loadtest/replay.h"
#include "client/loadtest/servers.h"
#include "grpcpp/completion_queue.h"

namespace mocap::loadtest {

namespace v1 = ::mocap::refine::v1;
using Clock = std::chrono::steady_clock;

class EventLoop;

// One simulated station, owned by one EventLoop's thread: its session(s),
// sequences, samples and checkpoint are touched only there (a progress line
// may read the atomics); the results are read after the loops joined.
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
  int attempt = 0;  // resume attempts in the current break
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

class EventLoop final {
 public:
  // Every reference must outlive the loop; `end` is when the stations stop
  // sending.
  EventLoop(Servers& servers, const v1::SessionOpen& open, const Replay& replay,
            const LoadConfig& config, Clock::time_point end)
      : servers_(servers), open_(open), replay_(replay), config_(config), end_(end) {}
  EventLoop(const EventLoop&) = delete;
  EventLoop& operator=(const EventLoop&) = delete;

  // Gives the station to this loop (before Run).
  void Add(Station* station);

  // Runs until every station has closed (or, 30 s after the end, been
  // cancelled); returns when the last one finished.
  Clock::time_point Run();

  // What the stations' listeners call, on this loop's thread.
  int64_t OffsetUs(const Station& station, uint64_t sequence) const {
    return replay_.OffsetUs(station.offset, sequence);
  }
  void Opened(Station& station);
  void Ended(Station& station, const absl::Status& status);

 private:
  static constexpr int kMaxEventsPerWake = 256;
  enum class Kind { kOpen, kSend };
  struct Due {
    Clock::time_point at;
    Station* station;
    Kind kind;
    bool operator>(const Due& other) const { return at > other.at; }
  };

  void Schedule(Clock::time_point at, Station* station, Kind kind);
  void Fire(const Due& due);
  void OpenSession(Station& station);
  void Retry(Station& station, const absl::Status& why);
  void Finish(Station& station, const absl::Status& status);
  void GiveUp();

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

}  // namespace mocap::loadtest

#endif  // MOCAP_CLIENT_LOADTEST_EVENT_LOOP_H_
