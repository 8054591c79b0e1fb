#include "core/optimise/aligned_columns.h"

#include <cstdint>
#include <utility>

#include "gtest/gtest.h"

namespace mocap::optimise {
namespace {

bool OnCacheLine(const double* p) { return reinterpret_cast<std::uintptr_t>(p) % 64 == 0; }

TEST(AlignedColumns, EveryColumnStartsOnACacheLineAndThePaddingIsZero) {
  for (const int rows : {1, 7, 8, 9, 63, 64, 65}) {
    AlignedColumns m(rows, 5);
    EXPECT_EQ(m.rows(), rows);
    EXPECT_EQ(m.cols(), 5);
    EXPECT_EQ(m.stride() % 8, 0);
    EXPECT_GE(m.stride(), rows);
    EXPECT_LT(m.stride(), rows + 8);
    m.matrix().setConstant(2.0);  // the view covers the rows, not the padding
    for (int c = 0; c < 5; ++c) {
      EXPECT_TRUE(OnCacheLine(m.column(c))) << rows << " rows, column " << c;
      EXPECT_EQ(m.matrix().col(c).data(), m.column(c));
      for (int r = 0; r < m.stride(); ++r) EXPECT_EQ(m.column(c)[r], r < rows ? 2.0 : 0.0);
    }
  }
}

TEST(AlignedColumns, CopiesAreDeepAndMovesTakeTheBuffer) {
  AlignedColumns a(63, 3);
  a.matrix()(62, 2) = 5.0;
  AlignedColumns b(a);
  b.matrix()(62, 2) = 6.0;
  EXPECT_EQ(a.matrix()(62, 2), 5.0);
  EXPECT_NE(b.column(0), a.column(0));
  EXPECT_TRUE(OnCacheLine(b.column(1)));

  AlignedColumns c(1, 1);
  c = a;
  EXPECT_EQ(c.rows(), 63);
  EXPECT_EQ(c.matrix()(62, 2), 5.0);

  const double* buffer = c.column(0);
  AlignedColumns d(std::move(c));
  EXPECT_EQ(d.column(0), buffer);
  EXPECT_EQ(d.matrix()(62, 2), 5.0);
}

}  // namespace
}  // namespace mocap::optimise
