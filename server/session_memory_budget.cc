#include "server/session_memory_budget.h"

#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace mocap::server {

int64_t SessionCharge(int64_t worst_case_checkpoint_bytes, int64_t inbox_bytes,
                      int64_t outbox_bytes, int64_t http2_stream_window_bytes) {
  return 3 * worst_case_checkpoint_bytes + inbox_bytes + outbox_bytes +
         2 * http2_stream_window_bytes + kSessionOverheadBytes;
}

SessionMemoryBudget::Reservation::Reservation(Reservation&& other) noexcept
    : budget_(std::exchange(other.budget_, nullptr)), bytes_(std::exchange(other.bytes_, 0)) {}

SessionMemoryBudget::Reservation& SessionMemoryBudget::Reservation::operator=(
    Reservation&& other) noexcept {
  if (this != &other) {
    Release();
    budget_ = std::exchange(other.budget_, nullptr);
    bytes_ = std::exchange(other.bytes_, 0);
  }
  return *this;
}

SessionMemoryBudget::Reservation::~Reservation() { Release(); }

void SessionMemoryBudget::Reservation::Release() {
  if (budget_ != nullptr) budget_->Return(bytes_);
  budget_ = nullptr;
  bytes_ = 0;
}

SessionMemoryBudget::SessionMemoryBudget(int64_t budget_bytes,
                                         std::function<void(int64_t)> on_change)
    : budget_bytes_(budget_bytes), on_change_(std::move(on_change)) {}

absl::StatusOr<SessionMemoryBudget::Reservation> SessionMemoryBudget::Reserve(int64_t bytes) {
  absl::MutexLock lock(&mutex_);
  if (bytes < 0 || bytes > budget_bytes_ - reserved_) {
    return absl::ResourceExhaustedError(absl::StrCat(
        "the session may hold up to ", bytes, " bytes, and the server's open sessions hold ",
        reserved_, " of its ", budget_bytes_,
        "-byte session memory budget (--session_memory_budget_bytes): try another replica, "
        "later, or a smaller set-up (shorter lag_ms, lower nominal_rate_hz)"));
  }
  reserved_ += bytes;
  if (on_change_) on_change_(reserved_);
  return Reservation(this, bytes);
}

int64_t SessionMemoryBudget::reserved_bytes() const {
  absl::MutexLock lock(&mutex_);
  return reserved_;
}

void SessionMemoryBudget::Return(int64_t bytes) {
  absl::MutexLock lock(&mutex_);
  reserved_ -= bytes;
  if (on_change_) on_change_(reserved_);
}

}  // namespace mocap::server
