#include "server/session_memory_budget.h"

#include <utility>
#include <vector>

#include "gtest/gtest.h"

namespace mocap::server {
namespace {

// The header's formula, by hand: 3 · 532 040 (cmu21 `default`, 5 s lag at
// 30 Hz: Session.EveryCheckpointFitsTheWorstCaseBound) + 256 KiB + 1 MiB
// + 2 · 64 KiB + 64 KiB.
TEST(SessionMemoryBudget, TheChargeIsThreeCheckpointsAndTheBuffers) {
  EXPECT_EQ(SessionCharge(532'040, 256 << 10, 1 << 20, 64 << 10),
            3 * 532'040 + 262'144 + 1'048'576 + 131'072 + 65'536);
}

TEST(SessionMemoryBudget, RefusesBeyondTheBudgetNamingItAndGivesBytesBack) {
  std::vector<int64_t> seen;
  SessionMemoryBudget budget(1000, [&seen](int64_t reserved) { seen.push_back(reserved); });
  absl::StatusOr<SessionMemoryBudget::Reservation> a = budget.Reserve(600);
  ASSERT_TRUE(a.ok());
  EXPECT_EQ(a->bytes(), 600);
  absl::StatusOr<SessionMemoryBudget::Reservation> b = budget.Reserve(401);
  ASSERT_FALSE(b.ok());
  EXPECT_EQ(b.status().code(), absl::StatusCode::kResourceExhausted);
  EXPECT_NE(b.status().message().find("--session_memory_budget_bytes"), absl::string_view::npos);
  EXPECT_NE(b.status().message().find("401"), absl::string_view::npos);
  EXPECT_NE(b.status().message().find("600 of its 1000"), absl::string_view::npos);
  absl::StatusOr<SessionMemoryBudget::Reservation> c = budget.Reserve(400);  // exactly full
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(budget.reserved_bytes(), 1000);
  {
    SessionMemoryBudget::Reservation moved = *std::move(a);  // the bytes move with it
    EXPECT_EQ(budget.reserved_bytes(), 1000);
  }
  EXPECT_EQ(budget.reserved_bytes(), 400);
  *c = SessionMemoryBudget::Reservation();  // assigning an empty one releases
  EXPECT_EQ(budget.reserved_bytes(), 0);
  EXPECT_EQ(seen, (std::vector<int64_t>{600, 1000, 400, 0}));
  EXPECT_FALSE(budget.Reserve(-1).ok());
}

}  // namespace
}  // namespace mocap::server
