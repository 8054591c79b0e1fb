// Makes absl::Mutex, absl::CondVar and absl::Notification visible to
// ThreadSanitizer in tests linked against Debian's uninstrumented abseil.
//
// Debian builds libabsl_synchronization without -fsanitize=thread, so TSan
// sees none of the happens-before edges its locks create and reports every
// field guarded by an absl::Mutex as a race (docs/reliability.md, "Sanitizer
// stages"). Compiled into a test executable of a TSan build, this file
// defines the public lock, wait and notify members itself: each calls the
// library's own definition (found with dlsym(RTLD_NEXT)) and tells TSan that
// an unlock releases and a lock acquires the mutex (__tsan_release and
// __tsan_acquire on its address). The executable's definitions take
// precedence over the shared library's, so every call from our code (inline
// MutexLock included) goes through them. Races on data that is accessed
// without the lock, or under a different lock, are still reported; lock-order
// (deadlock) checks are not done.
//
// Outside a TSan build the file is empty. Add it to a test's SOURCES:
//   mocap_test(server_base_test SOURCES ... tsan_absl_sync.cc DEPS mocap::server_base)
#if defined(__SANITIZE_THREAD__)  // GCC
#define MOCAP_TSAN_ABSL_SYNC 1
#elif defined(__has_feature)
#if __has_feature(thread_sanitizer)  // Clang
#define MOCAP_TSAN_ABSL_SYNC 1
#endif
#endif

#if defined(MOCAP_TSAN_ABSL_SYNC)

#include <dlfcn.h>
#include <sanitizer/tsan_interface.h>

#include <cstdio>
#include <cstdlib>
#include <string_view>

#include "absl/synchronization/mutex.h"
#include "absl/synchronization/notification.h"
#include "absl/time/time.h"

#define MOCAP_TSAN_STR2(x) #x
#define MOCAP_TSAN_STR(x) MOCAP_TSAN_STR2(x)
// The mangled names below spell abseil's inline namespace.
static_assert(ABSL_OPTION_USE_INLINE_NAMESPACE == 1 &&
                  std::string_view(MOCAP_TSAN_STR(ABSL_OPTION_INLINE_NAMESPACE_NAME)) == "debian3",
              "tsan_absl_sync.cc names the symbols of abseil's inline namespace debian3");

namespace {

// The shared library's definition of `name`, typed F; aborts if missing (the
// test would otherwise run without the annotations, or not at all).
template <typename F>
F Real(const char* name) {
  void* symbol = dlsym(RTLD_NEXT, name);
  if (symbol == nullptr) {
    std::fprintf(stderr, "tsan_absl_sync: %s not found in the abseil libraries\n", name);
    std::abort();
  }
  return reinterpret_cast<F>(symbol);
}

// Declares `real`, the library's definition, looked up on the first call.
#define MOCAP_REAL(type, name)               \
  static const auto real = Real<type>(name); \
  (void)0

// A waiting call's condition is evaluated inside abseil, always with the
// mutex held: by the waiting thread or by the thread unlocking it. Each
// evaluation acquires the wrapper (published by the waiter: the condition and
// the state of its lambda) and the mutex (what the condition reads was
// written under it), and releases the mutex after (the next holder's writes
// come after the condition's reads).
struct Acquiring {
  const absl::Condition* condition;
  absl::Mutex* mutex;
};
bool EvalAcquired(void* arg) {
  __tsan_acquire(arg);
  const auto* acquiring = static_cast<const Acquiring*>(arg);
  __tsan_acquire(acquiring->mutex);
  const bool met = acquiring->condition->Eval();
  __tsan_release(acquiring->mutex);  // the evaluation is part of a critical section
  return met;
}

// real(mutex, condition, rest...) with the condition wrapped (EvalAcquired);
// with holding (Await*: the caller holds the mutex), the mutex is released
// for TSan once the wrapper is published.
template <typename F, typename... Rest>
auto CallAcquiring(F real, absl::Mutex* mutex, bool holding, const absl::Condition& condition,
                   Rest... rest) {
  Acquiring acquiring{&condition, mutex};
  const absl::Condition wrapped(&EvalAcquired, &acquiring);
  __tsan_release(&acquiring);
  if (holding) __tsan_release(mutex);
  return real(mutex, wrapped, rest...);
}

// abseil's deadlock detection keeps a lock graph behind an internal spin
// lock that TSan cannot see either, while it does see the graph's memmove and
// mmap calls (it intercepts them): off, before main, so it reports nothing
// false. TSan does no lock-order checks through these annotations anyway.
const bool kDeadlockDetectionOff = [] {
  absl::SetMutexDeadlockDetectionMode(absl::OnDeadlockCycle::kIgnore);
  return true;
}();

}  // namespace

namespace absl {
ABSL_NAMESPACE_BEGIN

using MuFn = void (*)(Mutex*);
using MuTryFn = bool (*)(Mutex*);
using MuCondFn = void (*)(Mutex*, const Condition&);
using MuCondTimeoutFn = bool (*)(Mutex*, const Condition&, Duration);
using MuCondDeadlineFn = bool (*)(Mutex*, const Condition&, Time);

void Mutex::Lock() {
  MOCAP_REAL(MuFn, "_ZN4absl7debian35Mutex4LockEv");
  real(this);
  __tsan_acquire(this);
}
void Mutex::ReaderLock() {
  MOCAP_REAL(MuFn, "_ZN4absl7debian35Mutex10ReaderLockEv");
  real(this);
  __tsan_acquire(this);
}
void Mutex::Unlock() {
  MOCAP_REAL(MuFn, "_ZN4absl7debian35Mutex6UnlockEv");
  __tsan_release(this);
  real(this);
}
void Mutex::ReaderUnlock() {
  MOCAP_REAL(MuFn, "_ZN4absl7debian35Mutex12ReaderUnlockEv");
  __tsan_release(this);
  real(this);
}
bool Mutex::TryLock() {
  MOCAP_REAL(MuTryFn, "_ZN4absl7debian35Mutex7TryLockEv");
  const bool locked = real(this);
  if (locked) __tsan_acquire(this);
  return locked;
}
bool Mutex::ReaderTryLock() {
  MOCAP_REAL(MuTryFn, "_ZN4absl7debian35Mutex13ReaderTryLockEv");
  const bool locked = real(this);
  if (locked) __tsan_acquire(this);
  return locked;
}

// Await* hold the mutex on entry and on return and release it while waiting.
void Mutex::Await(const Condition& cond) {
  MOCAP_REAL(MuCondFn, "_ZN4absl7debian35Mutex5AwaitERKNS0_9ConditionE");
  CallAcquiring(real, this, /*holding=*/true, cond);
  __tsan_acquire(this);
}
bool Mutex::AwaitWithTimeout(const Condition& cond, Duration timeout) {
  MOCAP_REAL(MuCondTimeoutFn,
             "_ZN4absl7debian35Mutex16AwaitWithTimeoutERKNS0_9ConditionENS0_8DurationE");
  const bool met = CallAcquiring(real, this, /*holding=*/true, cond, timeout);
  __tsan_acquire(this);
  return met;
}
bool Mutex::AwaitWithDeadline(const Condition& cond, Time deadline) {
  MOCAP_REAL(MuCondDeadlineFn,
             "_ZN4absl7debian35Mutex17AwaitWithDeadlineERKNS0_9ConditionENS0_4TimeE");
  const bool met = CallAcquiring(real, this, /*holding=*/true, cond, deadline);
  __tsan_acquire(this);
  return met;
}

// LockWhen* return holding the mutex.
void Mutex::LockWhen(const Condition& cond) {
  MOCAP_REAL(MuCondFn, "_ZN4absl7debian35Mutex8LockWhenERKNS0_9ConditionE");
  CallAcquiring(real, this, /*holding=*/false, cond);
  __tsan_acquire(this);
}
void Mutex::ReaderLockWhen(const Condition& cond) {
  MOCAP_REAL(MuCondFn, "_ZN4absl7debian35Mutex14ReaderLockWhenERKNS0_9ConditionE");
  CallAcquiring(real, this, /*holding=*/false, cond);
  __tsan_acquire(this);
}
bool Mutex::LockWhenWithTimeout(const Condition& cond, Duration timeout) {
  MOCAP_REAL(MuCondTimeoutFn,
             "_ZN4absl7debian35Mutex19LockWhenWithTimeoutERKNS0_9ConditionENS0_8DurationE");
  const bool met = CallAcquiring(real, this, /*holding=*/false, cond, timeout);
  __tsan_acquire(this);
  return met;
}
bool Mutex::LockWhenWithDeadline(const Condition& cond, Time deadline) {
  MOCAP_REAL(MuCondDeadlineFn,
             "_ZN4absl7debian35Mutex20LockWhenWithDeadlineERKNS0_9ConditionENS0_4TimeE");
  const bool met = CallAcquiring(real, this, /*holding=*/false, cond, deadline);
  __tsan_acquire(this);
  return met;
}
bool Mutex::ReaderLockWhenWithTimeout(const Condition& cond, Duration timeout) {
  MOCAP_REAL(MuCondTimeoutFn,
             "_ZN4absl7debian35Mutex25ReaderLockWhenWithTimeoutERKNS0_9ConditionENS0_8DurationE");
  const bool met = CallAcquiring(real, this, /*holding=*/false, cond, timeout);
  __tsan_acquire(this);
  return met;
}
bool Mutex::ReaderLockWhenWithDeadline(const Condition& cond, Time deadline) {
  MOCAP_REAL(MuCondDeadlineFn,
             "_ZN4absl7debian35Mutex26ReaderLockWhenWithDeadlineERKNS0_9ConditionENS0_4TimeE");
  const bool met = CallAcquiring(real, this, /*holding=*/false, cond, deadline);
  __tsan_acquire(this);
  return met;
}

// CondVar::Wait* release the mutex while waiting and hold it again on return.
void CondVar::Wait(Mutex* mu) {
  MOCAP_REAL(void (*)(CondVar*, Mutex*), "_ZN4absl7debian37CondVar4WaitEPNS0_5MutexE");
  __tsan_release(mu);
  real(this, mu);
  __tsan_acquire(mu);
}
bool CondVar::WaitWithTimeout(Mutex* mu, Duration timeout) {
  MOCAP_REAL(bool (*)(CondVar*, Mutex*, Duration),
             "_ZN4absl7debian37CondVar15WaitWithTimeoutEPNS0_5MutexENS0_8DurationE");
  __tsan_release(mu);
  const bool timed_out = real(this, mu, timeout);
  __tsan_acquire(mu);
  return timed_out;
}
bool CondVar::WaitWithDeadline(Mutex* mu, Time deadline) {
  MOCAP_REAL(bool (*)(CondVar*, Mutex*, Time),
             "_ZN4absl7debian37CondVar16WaitWithDeadlineEPNS0_5MutexENS0_4TimeE");
  __tsan_release(mu);
  const bool timed_out = real(this, mu, deadline);
  __tsan_acquire(mu);
  return timed_out;
}

// Notify releases; a wait that saw the notification acquires.
void Notification::Notify() {
  MOCAP_REAL(void (*)(Notification*), "_ZN4absl7debian312Notification6NotifyEv");
  __tsan_release(this);
  real(this);
}
void Notification::WaitForNotification() const {
  MOCAP_REAL(void (*)(const Notification*),
             "_ZNK4absl7debian312Notification19WaitForNotificationEv");
  real(this);
  __tsan_acquire(const_cast<Notification*>(this));
}
bool Notification::WaitForNotificationWithTimeout(Duration timeout) const {
  MOCAP_REAL(bool (*)(const Notification*, Duration),
             "_ZNK4absl7debian312Notification30WaitForNotificationWithTimeoutENS0_8DurationE");
  const bool notified = real(this, timeout);
  if (notified) __tsan_acquire(const_cast<Notification*>(this));
  return notified;
}
bool Notification::WaitForNotificationWithDeadline(Time deadline) const {
  MOCAP_REAL(bool (*)(const Notification*, Time),
             "_ZNK4absl7debian312Notification31WaitForNotificationWithDeadlineENS0_4TimeE");
  const bool notified = real(this, deadline);
  if (notified) __tsan_acquire(const_cast<Notification*>(this));
  return notified;
}

ABSL_NAMESPACE_END
}  // namespace absl

#endif  // defined(MOCAP_TSAN_ABSL_SYNC)
