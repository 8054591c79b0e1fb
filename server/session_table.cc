#include "server/session_table.h"

#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace mocap::server {

SessionTable::SessionTable(int max_sessions, std::string id_prefix)
    : max_sessions_(max_sessions), id_prefix_(std::move(id_prefix)) {}

absl::StatusOr<std::string> SessionTable::Reserve() {
  absl::MutexLock lock(&mutex_);
  if (draining_) {
    return absl::UnavailableError("the server is draining; connect to another replica");
  }
  if (static_cast<int>(sessions_.size()) >= max_sessions_) {
    return absl::ResourceExhaustedError(
        absl::StrCat("the server has its maximum of ", max_sessions_, " open sessions"));
  }
  std::string session_id = absl::StrCat(id_prefix_, "-", next_session_++);
  sessions_.emplace(session_id, std::weak_ptr<SessionStream>());
  return session_id;
}

void SessionTable::Attach(const std::string& session_id, std::shared_ptr<SessionStream> stream) {
  absl::MutexLock lock(&mutex_);
  auto found = sessions_.find(session_id);
  if (found == sessions_.end()) return;
  found->second = stream;
  // Drain began between reservation and now: this stream drains too. The
  // stream's own mutex is never held while ours is taken, so this is safe.
  if (draining_) stream->RequestDrain();
}

void SessionTable::Remove(const std::string& session_id) {
  absl::MutexLock lock(&mutex_);
  sessions_.erase(session_id);
}

int SessionTable::StartDrain() {
  std::vector<std::shared_ptr<SessionStream>> streams;
  {
    absl::MutexLock lock(&mutex_);
    draining_ = true;
    for (const auto& [id, weak] : sessions_) {
      if (std::shared_ptr<SessionStream> stream = weak.lock()) streams.push_back(std::move(stream));
    }
  }
  for (const std::shared_ptr<SessionStream>& stream : streams) stream->RequestDrain();
  return static_cast<int>(streams.size());
}

std::vector<std::shared_ptr<SessionStream>> SessionTable::Streams() const {
  std::vector<std::shared_ptr<SessionStream>> streams;
  absl::MutexLock lock(&mutex_);
  for (const auto& [id, weak] : sessions_) {
    if (std::shared_ptr<SessionStream> stream = weak.lock()) streams.push_back(std::move(stream));
  }
  return streams;
}

bool SessionTable::WaitUntilEmpty(absl::Time deadline) {
  absl::MutexLock lock(&mutex_);
  auto empty = [this]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mutex_) { return sessions_.empty(); };
  return mutex_.AwaitWithDeadline(absl::Condition(&empty), deadline);
}

int SessionTable::size() const {
  absl::MutexLock lock(&mutex_);
  return static_cast<int>(sessions_.size());
}

}  // namespace mocap::server
