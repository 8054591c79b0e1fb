// SessionTable: a service's open sessions by id, with the admission and
// drain rules on them. No gRPC in here: RefinerService owns one and its
// reactors reserve, attach and remove; the tests (also under TSan) drive it
// from several threads with real SessionStreams on fake transports.
//
// A call reserves its slot before its stream exists (Reserve: refused while
// draining or at max_sessions), attaches the stream once it is made (Attach:
// a drain that began in between reaches it too) and frees the slot when gRPC
// is done with the call (Remove). The table holds the streams weakly: a
// stream lives as long as its reactor. Thread-safe; the table's mutex is
// taken while a stream's RequestDrain runs (Attach), never the other way
// round, so streams must not call into the table.
//
//   SessionTable table(/*max_sessions=*/256, /*id_prefix=*/"1a2b3c4d");
//   absl::StatusOr<std::string> id = table.Reserve();  // "1a2b3c4d-1"
//   table.Attach(*id, stream);
//   ...
//   table.StartDrain();                                // each stream drains
//   table.WaitUntilEmpty(absl::Now() + absl::Seconds(10));
#ifndef MOCAP_SERVER_SESSION_TABLE_H_
#define MOCAP_SERVER_SESSION_TABLE_H_

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/container/flat_hash_map.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "server/session_stream.h"

namespace mocap::server {

class SessionTable final {
 public:
  // Not copyable or movable: reactors point at their service's table.
  SessionTable(const SessionTable&) = delete;
  SessionTable& operator=(const SessionTable&) = delete;

  // Ids are "<id_prefix>-<n>", n = 1, 2, ... in reservation order.
  SessionTable(int max_sessions, std::string id_prefix);

  // A new session's id, its slot reserved; UNAVAILABLE once StartDrain was
  // called, RESOURCE_EXHAUSTED while max_sessions slots are taken.
  absl::StatusOr<std::string> Reserve();
  // The stream of a reserved id (ignored if the id is not reserved); drains
  // it at once if StartDrain was called since the reservation.
  void Attach(const std::string& session_id, std::shared_ptr<SessionStream> stream);
  // Frees the slot (ignored if the id is not reserved).
  void Remove(const std::string& session_id);

  // Refuses reservations from now on and asks every attached stream to
  // drain; returns how many it asked.
  int StartDrain();
  // The attached streams still alive (for timeout checks).
  std::vector<std::shared_ptr<SessionStream>> Streams() const;
  // True once no slot is taken (false if the deadline passed first).
  bool WaitUntilEmpty(absl::Time deadline);
  // Slots taken: reserved, attached or not.
  int size() const;

 private:
  const int max_sessions_;
  const std::string id_prefix_;

  mutable absl::Mutex mutex_;
  bool draining_ ABSL_GUARDED_BY(mutex_) = false;
  uint64_t next_session_ ABSL_GUARDED_BY(mutex_) = 1;
  // An empty pointer: reserved, not attached yet.
  absl::flat_hash_map<std::string, std::weak_ptr<SessionStream>> sessions_ ABSL_GUARDED_BY(mutex_);
};

}  // namespace mocap::server

#endif  // MOCAP_SERVER_SESSION_TABLE_H_
