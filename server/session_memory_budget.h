// SessionMemoryBudget: the bytes all open sessions of a server may hold
// together, and what one session is charged against it. A session reserves
// its charge when it opens (a SessionOpen that would exceed the budget is
// refused with RESOURCE_EXHAUSTED naming it) and gives it back when it ends,
// so with every slot taken by clients that never read, the sessions hold at
// most the budget (docs/reliability.md has the numbers behind the default).
//
// The charge is what a session can hold at worst (SessionCharge):
//   3 · C + inbox_bytes + outbox_bytes + 2 · W + kSessionOverheadBytes
// with C its worst-case checkpoint (Session::WorstCaseCheckpointBytes; its
// refiner state is about as large, a checkpoint can be held once more in the
// outbox beyond its byte bound, as one message always fits, and once in
// gRPC's send buffer while it is written), the inbox and outbox byte bounds,
// and W the per-stream HTTP/2 window (data received beyond the inbox, sent
// beyond the outbox).
//
//   SessionMemoryBudget budget(400 << 20);
//   absl::StatusOr<SessionMemoryBudget::Reservation> held = budget.Reserve(3 << 20);
//   // ... the session runs; `held` returns the bytes when destroyed
#ifndef MOCAP_SERVER_SESSION_MEMORY_BUDGET_H_
#define MOCAP_SERVER_SESSION_MEMORY_BUDGET_H_

#include <cstdint>
#include <functional>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"

namespace mocap::server {

// What a session costs beyond its buffers and state: its Session, stream and
// reactor objects, the refiner's working memory, gRPC's call (an estimate).
inline constexpr int64_t kSessionOverheadBytes = 64 << 10;

// The charge above; every argument in bytes, none negative.
int64_t SessionCharge(int64_t worst_case_checkpoint_bytes, int64_t inbox_bytes,
                      int64_t outbox_bytes, int64_t http2_stream_window_bytes);

class SessionMemoryBudget final {
 public:
  // Bytes held for one session until destroyed; movable, not copyable.
  class Reservation final {
   public:
    Reservation() = default;
    Reservation(Reservation&& other) noexcept;
    Reservation& operator=(Reservation&& other) noexcept;
    Reservation(const Reservation&) = delete;
    Reservation& operator=(const Reservation&) = delete;
    ~Reservation();

    int64_t bytes() const { return bytes_; }

   private:
    friend class SessionMemoryBudget;
    Reservation(SessionMemoryBudget* budget, int64_t bytes) : budget_(budget), bytes_(bytes) {}
    void Release();

    SessionMemoryBudget* budget_ = nullptr;
    int64_t bytes_ = 0;
  };

  // Not copyable or movable: reservations point at it.
  SessionMemoryBudget(const SessionMemoryBudget&) = delete;
  SessionMemoryBudget& operator=(const SessionMemoryBudget&) = delete;

  // budget_bytes > 0. on_change (may be empty) gets the bytes reserved after
  // every change; it runs under the budget's lock, so it must be cheap.
  explicit SessionMemoryBudget(int64_t budget_bytes,
                               std::function<void(int64_t reserved_bytes)> on_change = {});

  // `bytes` reserved, or RESOURCE_EXHAUSTED naming the budget
  // (--session_memory_budget_bytes), what is reserved and what was asked.
  absl::StatusOr<Reservation> Reserve(int64_t bytes);

  int64_t budget_bytes() const { return budget_bytes_; }
  int64_t reserved_bytes() const;

 private:
  void Return(int64_t bytes);

  const int64_t budget_bytes_;
  const std::function<void(int64_t)> on_change_;
  mutable absl::Mutex mutex_;
  int64_t reserved_ ABSL_GUARDED_BY(mutex_) = 0;
};

}  // namespace mocap::server

#endif  // MOCAP_SERVER_SESSION_MEMORY_BUDGET_H_
