#include "client/loadtest/event_loop.h"

#include <algorithm>
#include <utility>

#include "client/lib/resume_policy.h"
#include "grpc/support/time.h"

namespace mocap::loadtest {
namespace {

gpr_timespec Deadline(Clock::time_point at) {
  const int64_t ns =
      std::chrono::duration_cast<std::chrono::nanoseconds>(at - Clock::now()).count();
  return gpr_time_add(gpr_now(GPR_CLOCK_MONOTONIC),
                      gpr_time_from_nanos(std::max<int64_t>(0, ns), GPR_TIMESPAN));
}

}  // namespace

void EventLoop::Add(Station* station) {
  station->loop = this;
  stations_.push_back(station);
}

// AsyncNext's timer has millisecond resolution: a frame leaves within about a
// millisecond after its intended time, and that delay counts in its latency.
Clock::time_point EventLoop::Run() {
  for (Station* station : stations_) Schedule(station->start, station, Kind::kOpen);
  remaining_ = static_cast<int>(stations_.size());
  const Clock::time_point give_up = end_ + std::chrono::seconds(30);
  while (remaining_ > 0) {
    Clock::time_point now = Clock::now();
    while (!heap_.empty() && heap_.top().at <= now) {
      const Due due = heap_.top();
      heap_.pop();
      Fire(due);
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

void EventLoop::Opened(Station& station) {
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

void EventLoop::Ended(Station& station, const absl::Status& status) {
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
    station.attempt = 0;  // a new break: attempt 0, the same server at once
    station.phase = Station::Phase::kReconnecting;
    Schedule(Clock::now(), &station, Kind::kOpen);
    return;
  }
  Retry(station, status);  // a resume attempt failed
}

void EventLoop::Schedule(Clock::time_point at, Station* station, Kind kind) {
  heap_.push({at, station, kind});
}

void EventLoop::Fire(const Due& due) {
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
  // stream is being resumed (then with the resend). Frames that fall due
  // during a break are counted at their time too.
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
}

void EventLoop::OpenSession(Station& station) {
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

// The next attempt of a resume, after the policy's wait, on the next server.
void EventLoop::Retry(Station& station, const absl::Status& why) {
  if (++station.attempt >= config_.resume.max_attempts) return Finish(station, why);
  const double wait_s = config_.resume.WaitS(station.attempt, station.jitter);
  station.server_index = (station.server_index + 1) % servers_.size();
  station.phase = Station::Phase::kReconnecting;
  Schedule(Clock::now() +
               std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(wait_s)),
           &station, Kind::kOpen);
}

void EventLoop::Finish(Station& station, const absl::Status& status) {
  station.status = status;
  station.phase = Station::Phase::kDone;
  station.done = true;
  --remaining_;
}

// 30 s after the end: cancel what is still open, give up on the rest.
void EventLoop::GiveUp() {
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

}  // namespace mocap::loadtest
