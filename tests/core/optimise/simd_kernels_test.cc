#include "core/optimise/simd_kernels.h"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "gtest/gtest.h"

namespace mocap::optimise::internal {
namespace {

// The bits of a double, so NaN and −0 compare exactly.
uint64_t Bits(double value) {
  uint64_t bits;
  std::memcpy(&bits, &value, sizeof(bits));
  return bits;
}

// Random blocks as DE builds them: columns in a ±1 box around 0 (about a
// third of the mutants leave it), some NaN, widths 1..64, every repair rule.
struct Block {
  std::vector<double> x1, x2, x3, parent, lower, upper;
  std::vector<uint32_t> redraws;
  uint64_t take = 0;
  int width = 0;
};

Block RandomBlock(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  Block block;
  block.width = static_cast<int>(rng() % 64) + 1;
  for (std::vector<double>* column :
       {&block.x1, &block.x2, &block.x3, &block.parent, &block.lower, &block.upper}) {
    column->resize(block.width);
  }
  for (int k = 0; k < block.width; ++k) {
    block.x1[k] = unit(rng);
    block.x2[k] = rng() % 50 == 0 ? std::numeric_limits<double>::quiet_NaN() : unit(rng);
    block.x3[k] = unit(rng);
    block.parent[k] = unit(rng);
    block.lower[k] = -1.0 + 0.2 * unit(rng);
    block.upper[k] = 1.0 + 0.2 * unit(rng);
  }
  block.take = rng();
  block.redraws.resize(64 + 8);
  for (uint32_t& draw : block.redraws) draw = static_cast<uint32_t>(rng());
  return block;
}

TEST(SimdKernels, MutateBlockVersionsGiveTheSameBits) {
  if (!HasAvx512()) GTEST_SKIP() << "this CPU has no AVX-512F: only the portable version runs here";
  std::mt19937_64 rng(11);
  int repaired = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    const Block block = RandomBlock(rng);
    for (const RepairRule rule :
         {RepairRule::kReport, RepairRule::kRedraw, RepairRule::kMidpoint}) {
      for (const bool bounded : {true, false}) {
        std::vector<double> portable(block.width, -7.0), vector(block.width, -9.0);
        MutateBlockArgs args{block.x1.data(),
                             block.x2.data(),
                             block.x3.data(),
                             block.parent.data(),
                             bounded ? block.lower.data() : nullptr,
                             bounded ? block.upper.data() : nullptr,
                             0.5,
                             block.take,
                             block.width,
                             rule,
                             block.redraws.data(),
                             portable.data()};
        const uint64_t portable_outside = MutateBlockPortable(args);
        args.trial = vector.data();
        const uint64_t vector_outside = MutateBlockAvx512(args);
        ASSERT_EQ(portable_outside, vector_outside) << "trial " << trial;
        for (int k = 0; k < block.width; ++k) {
          ASSERT_EQ(Bits(portable[k]), Bits(vector[k]))
              << "trial " << trial << ", component " << k << ": " << portable[k] << " vs "
              << vector[k];
        }
        repaired += __builtin_popcountll(portable_outside);
      }
    }
  }
  EXPECT_GT(repaired, 10000);  // the repairs were exercised, not only the blend
}

TEST(SimdKernels, PortableMutateBlockRepairsByTheRules) {
  // One component per rule, by hand: x1 = 0.9, x2 − x3 = 0.6, F = 0.5 gives
  // v = 1.2 above the box [−1, 1]; the parent is 0.4.
  const double x1 = 0.9, x2 = 0.8, x3 = 0.2, parent = 0.4, lower = -1.0, upper = 1.0;
  const uint32_t draw = 1u << 31;  // U·2⁻³² = 0.5
  double trial = 0.0;
  MutateBlockArgs args{&x1,    &x2,   &x3,        &parent,     &lower,
                       &upper, 0.5,   /*take=*/1, /*width=*/1, RepairRule::kReport,
                       &draw,  &trial};
  EXPECT_EQ(MutateBlockPortable(args), 1u);
  EXPECT_DOUBLE_EQ(trial, 1.2);  // reported, left for the caller
  args.rule = RepairRule::kRedraw;
  MutateBlockPortable(args);
  EXPECT_DOUBLE_EQ(trial, 0.0);  // −1 + 0.5·2
  args.rule = RepairRule::kMidpoint;
  MutateBlockPortable(args);
  EXPECT_DOUBLE_EQ(trial, 0.7);  // (1 + 0.4)/2
  args.take = 0;                 // the parent's component: nothing to repair
  EXPECT_EQ(MutateBlockPortable(args), 0u);
  EXPECT_DOUBLE_EQ(trial, 0.4);
}

// A random tree-like skeleton of `joints` joints and its terms, padded to 8.
struct Terms {
  std::vector<int32_t> parent, child;
  std::vector<double> reference;
  int count = 0;
  BoneTerms View() const { return {parent.data(), child.data(), reference.data(), count}; }
};

Terms RandomTerms(int joints, std::mt19937_64& rng) {
  Terms terms;
  terms.count = joints - 1;
  const size_t padded = (terms.count + 7) / 8 * 8;
  terms.parent.assign(padded, 0);
  terms.child.assign(padded, 0);
  terms.reference.assign(padded, 0.0);
  std::uniform_real_distribution<double> length(0.05, 0.5);
  for (int m = 0; m < terms.count; ++m) {
    terms.parent[m] = 3 * static_cast<int32_t>(rng() % (m + 1));
    terms.child[m] = 3 * (m + 1);
    terms.reference[m] = length(rng);
  }
  return terms;
}

TEST(SimdKernels, BoneDeviationVersionsGiveTheSameBits) {
  if (!HasAvx2()) GTEST_SKIP() << "this CPU has no AVX2: only the portable version runs here";
  std::mt19937_64 rng(12);
  std::uniform_real_distribution<double> position(-1.0, 1.0);
  for (int trial = 0; trial < 2000; ++trial) {
    const int joints = static_cast<int>(rng() % 40) + 2;
    const Terms terms = RandomTerms(joints, rng);
    std::vector<double> x(3 * joints);  // exactly 3J: the last joint ends the array
    for (double& coordinate : x) coordinate = position(rng);
    const double portable = BoneDeviationPortable(x.data(), terms.View());
    const double vector = BoneDeviationAvx2(x.data(), terms.View());
    ASSERT_EQ(Bits(portable), Bits(vector))
        << "trial " << trial << ": " << portable << " vs " << vector;
  }
}

TEST(SimdKernels, BatchBoneDeviationGivesTheOneCandidateBits) {
  // Batches of 1..40 candidates (whole groups of 8 and a rest), a stride
  // longer than the dimension, skeletons up to 64 joints (the vector
  // version's limit) and one past it (the one-candidate fallback).
  std::mt19937_64 rng(13);
  std::uniform_real_distribution<double> position(-1.0, 1.0);
  for (int trial = 0; trial < 300; ++trial) {
    const int joints = trial == 0 ? 65 : static_cast<int>(rng() % 63) + 2;
    const Terms terms = RandomTerms(joints, rng);
    const int dimension = 3 * joints;
    const int stride = dimension + static_cast<int>(rng() % 3);
    const int count = static_cast<int>(rng() % 40) + 1;
    std::vector<double> candidates(static_cast<size_t>(stride) * count);
    for (double& coordinate : candidates) coordinate = position(rng);
    const CandidateBatch batch{candidates.data(), stride, count, dimension};
    std::vector<double> portable(count, -1.0), best(count, -2.0);
    BoneDeviationBatchPortable(batch, terms.View(), portable.data());
    BestBoneDeviationBatch()(batch, terms.View(), best.data());
    for (int c = 0; c < count; ++c) {
      const double single = BoneDeviationPortable(candidates.data() + c * stride, terms.View());
      ASSERT_EQ(Bits(portable[c]), Bits(single)) << "trial " << trial << ", candidate " << c;
      ASSERT_EQ(Bits(best[c]), Bits(single)) << "trial " << trial << ", candidate " << c;
    }
  }
}

TEST(SimdKernels, PortableBoneDeviationIsTheSumOfLengthErrors) {
  // Two bones from joint 0 at the origin: to (3, 4, 0), length 5, and to
  // (0, 0, 2), length 2; references 4 and 3 give |5 − 4| + |2 − 3| = 2.
  const std::vector<double> x = {0, 0, 0, 3, 4, 0, 0, 0, 2};
  const std::vector<int32_t> parent = {0, 0, 0, 0, 0, 0, 0, 0};
  const std::vector<int32_t> child = {3, 6, 0, 0, 0, 0, 0, 0};
  const std::vector<double> reference = {4, 3, 0, 0, 0, 0, 0, 0};
  EXPECT_DOUBLE_EQ(
      BoneDeviationPortable(x.data(), {parent.data(), child.data(), reference.data(), 2}), 2.0);
  EXPECT_DOUBLE_EQ(
      BestBoneDeviation()(x.data(), {parent.data(), child.data(), reference.data(), 2}), 2.0);
}

}  // namespace
}  // namespace mocap::optimise::internal
