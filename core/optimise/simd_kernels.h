// The two innermost loops of DifferentialEvolution on a bone objective, each
// in a portable version and an AVX-512 version picked at run time (the CPU is
// asked once; the library is built for plain x86-64, so a binary runs on any
// machine and is faster where AVX-512 is present):
//
//   MutateBlock    one block of ≤ 64 trial components: the mutant
//                  v = x_r1 + F·(x_r2 − x_r3) (eq. 22), the binomial crossover
//                  by a bit mask, and which mutant components left the box.
//   BoneDeviation  S(X) = Σ_m |‖x_a − x_b‖ − L̄_m| (eq. 23) over the terms.
//
// Both versions give the same bits for the same input: the same IEEE
// operations in the same order (a multiply and an add, never a fused
// multiply-add; correctly rounded square roots), and S summed the same way,
// term m into partial sum m mod 8, the eight partial sums then added as
// ((s0 + s1) + (s2 + s3)) + ((s4 + s5) + (s6 + s7)). A seed therefore gives the
// same DE run on every machine (simd_kernels_test checks the two against
// each other). Plain pointers only: nothing of Eigen crosses into code built
// for another instruction set.
//
// Internal to core/optimise; the tests call each version directly.
#ifndef MOCAP_CORE_OPTIMISE_SIMD_KERNELS_H_
#define MOCAP_CORE_OPTIMISE_SIMD_KERNELS_H_

#include <cstdint>

namespace mocap::optimise::internal {

// What MutateBlock does with a mutant component outside the box.
enum class RepairRule {
  kReport,    // nothing: the caller repairs the components of the result
  kRedraw,    // lower + U·2⁻³²·(upper − lower), U the next of `redraws` (a finite box)
  kMidpoint,  // (violated bound + parent)/2, clamped to the box
};

// One block of a trial: `width` (1..64) components from offset 0 of each
// pointer. u_k = v_k where bit k of `take` is set, p_k (the parent) elsewhere.
// With a box (lower and upper non-null) the result is the set of bits k of
// `take` whose v_k is outside [lower_k, upper_k] or NaN; `rule` says whether
// those are repaired here. kRedraw takes one value of `redraws` per such
// component, in increasing k (the caller advances its stream by the result's
// popcount; `redraws` holds at least `width` + 8 values: the vector version
// reads whole groups of 8 past the last one it uses). Without a box the
// result is 0.
struct MutateBlockArgs {
  const double* x1;  // x_r1
  const double* x2;  // x_r2
  const double* x3;  // x_r3
  const double* parent;
  const double* lower;  // null: no box
  const double* upper;
  double scale_factor;  // F
  uint64_t take;        // bit k: component k from the mutant
  int width;
  RepairRule rule;
  const uint32_t* redraws;  // kRedraw only
  double* trial;            // u, written in full
};
// kMidpoint on one component: (the bound v violated + parent)/2, clamped to
// [lower, upper] (a parent carried in from outside the box, e.g. a new
// frame's box, could leave it outside). NaN counts as above the box.
double MidpointRepair(double lower, double upper, double v, double parent);

using MutateBlockFunction = uint64_t (*)(const MutateBlockArgs& args);
uint64_t MutateBlockPortable(const MutateBlockArgs& args);
uint64_t MutateBlockAvx512(const MutateBlockArgs& args);  // only where HasAvx512()

// S over `count` terms: term m joins the coordinates at parent_offset[m] and
// child_offset[m] (3a and 3b) of x, reference_m[m] = L̄_m. The three arrays
// are padded with zeros to a multiple of 8 entries (the AVX2 version reads
// whole groups of 8; a zero term adds exactly 0).
struct BoneTerms {
  const int32_t* parent_offset;
  const int32_t* child_offset;
  const double* reference_m;
  int count;
};
using BoneDeviationFunction = double (*)(const double* x, const BoneTerms& terms);
double BoneDeviationPortable(const double* x, const BoneTerms& terms);
double BoneDeviationAvx2(const double* x, const BoneTerms& terms);  // only where HasAvx2()

// S of `count` candidates, candidate c at first + c·stride (dimension
// doubles each), into values[c]: the same bits as BoneDeviationPortable on
// each. The AVX-512 version takes 8 candidates at a time, transposed so that
// each lane is one candidate (a joint coordinate of 8 candidates is one
// load; no horizontal adds, no call per candidate), for dimension ≤
// kMaxBatchDimension; the rest go one at a time.
inline constexpr int kMaxBatchDimension = 3 * 64;
struct CandidateBatch {
  const double* first;
  int stride;
  int count;
  int dimension;
};
using BoneDeviationBatchFunction = void (*)(const CandidateBatch& batch, const BoneTerms& terms,
                                            double* values);
void BoneDeviationBatchPortable(const CandidateBatch& batch, const BoneTerms& terms,
                                double* values);
void BoneDeviationBatchAvx512(const CandidateBatch& batch, const BoneTerms& terms,
                              double* values);  // only where HasAvx512()

// True when this CPU and its OS run AVX-512F (AVX2) code.
bool HasAvx512();
bool HasAvx2();

// The fastest version this machine runs (chosen on the first call).
MutateBlockFunction BestMutateBlock();
BoneDeviationFunction BestBoneDeviation();
BoneDeviationBatchFunction BestBoneDeviationBatch();

}  // namespace mocap::optimise::internal

#endif  // MOCAP_CORE_OPTIMISE_SIMD_KERNELS_H_
