#include "core/optimise/simd_kernels.h"

#include <cmath>
#include <cstddef>
#include <cstdint>

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define MOCAP_OPTIMISE_AVX512 1
#include <immintrin.h>
#endif

namespace mocap::optimise::internal {
namespace {

constexpr double kTwoToMinus32 = 1.0 / 4294967296.0;

uint64_t LowBits(int width) { return width == 64 ? ~uint64_t{0} : (uint64_t{1} << width) - 1; }

// The final sum of the eight partial sums, in the order both versions use.
double AddPartialSums(const double* s) {
  return ((s[0] + s[1]) + (s[2] + s[3])) + ((s[4] + s[5]) + (s[6] + s[7]));
}

// The repairs of args.rule on the components of `outside`, in increasing k.
// The portable MutateBlock ends here (a handful per trial).
void RepairOutside(const MutateBlockArgs& args, uint64_t outside) {
  if (args.rule == RepairRule::kReport) return;
  double* u = args.trial;
  int next = 0;  // the next value of args.redraws
  for (uint64_t left = outside; left != 0; left &= left - 1) {
    const int m = __builtin_ctzll(left);
    const double lower = args.lower[m];
    const double upper = args.upper[m];
    if (args.rule == RepairRule::kRedraw) {
      u[m] = lower + (static_cast<double>(args.redraws[next++]) * kTwoToMinus32) * (upper - lower);
    } else {
      u[m] = MidpointRepair(lower, upper, u[m], args.parent[m]);
    }
  }
}

}  // namespace

double MidpointRepair(double lower, double upper, double v, double parent) {
  const double bound = v < lower ? lower : upper;  // NaN: upper
  const double midpoint = 0.5 * (bound + parent);
  return midpoint < lower ? lower : (midpoint > upper ? upper : midpoint);
}

uint64_t MutateBlockPortable(const MutateBlockArgs& args) {
  const double* a = args.x1;
  const double* b = args.x2;
  const double* c = args.x3;
  const double* p = args.parent;
  const double f = args.scale_factor;
  const bool bounded = args.lower != nullptr;
  double* u = args.trial;
  // Branch-free per component: the mutant everywhere and the in-box test as a
  // bit mask, then the parent's components where the crossover keeps them
  // (about (1 − CR)·width). A branch per component on a random outcome would
  // mispredict at every tenth one.
  uint64_t inside = 0;  // bit k: v_k is in the box
  for (int k = 0; k < args.width; ++k) {
    const double v = a[k] + f * (b[k] - c[k]);  // (22)
    u[k] = v;
    if (bounded) {
      // NaN fails both comparisons: repaired like an out-of-box component.
      inside |= static_cast<uint64_t>((v >= args.lower[k]) & (v <= args.upper[k])) << k;
    }
  }
  const uint64_t all = LowBits(args.width);
  for (uint64_t kept = ~args.take & all; kept != 0; kept &= kept - 1) {
    const int m = __builtin_ctzll(kept);
    u[m] = p[m];
  }
  if (!bounded) return 0;
  const uint64_t outside = ~inside & args.take & all;
  RepairOutside(args, outside);
  return outside;
}

double BoneDeviationPortable(const double* x, const BoneTerms& terms) {
  double partial[8] = {};
  // Whole groups of 8 over the zero padding, so the inner loop unrolls and
  // the partial sums stay in registers.
  for (int m = 0; m < terms.count; m += 8) {
    for (int lane = 0; lane < 8; ++lane) {
      const int a = terms.parent_offset[m + lane];
      const int b = terms.child_offset[m + lane];
      const double dx = x[a] - x[b];
      const double dy = x[a + 1] - x[b + 1];
      const double dz = x[a + 2] - x[b + 2];
      const double length = std::sqrt(dx * dx + dy * dy + dz * dz);     // (19)
      partial[lane] += std::abs(length - terms.reference_m[m + lane]);  // (23)
    }
  }
  return AddPartialSums(partial);
}

void BoneDeviationBatchPortable(const CandidateBatch& batch, const BoneTerms& terms,
                                double* values) {
  const BoneDeviationFunction single = BestBoneDeviation();
  for (int c = 0; c < batch.count; ++c) {
    values[c] = single(batch.first + static_cast<ptrdiff_t>(c) * batch.stride, terms);
  }
}

#if defined(MOCAP_OPTIMISE_AVX512)

// rows[l] = components r..r+7 of candidate l in; out: rows[k] = component
// r + k of candidates 0..7 (an 8×8 transpose: pairs, then 128-bit lanes).
__attribute__((target("avx512f"), always_inline)) inline void Transpose8x8(__m512d* rows) {
  __m512d t[8];
#pragma GCC unroll 4
  for (int p = 0; p < 4; ++p) {
    t[2 * p] = _mm512_maskz_unpacklo_pd(0xFF, rows[2 * p], rows[2 * p + 1]);  // components 0 2 4 6
    t[2 * p + 1] =
        _mm512_maskz_unpackhi_pd(0xFF, rows[2 * p], rows[2 * p + 1]);  // components 1 3 5 7
  }
  __m512d u[8];
#pragma GCC unroll 2
  for (int h = 0; h < 2; ++h) {  // candidates 0-3, 4-7
    const __m512d* q = t + 4 * h;
    u[4 * h + 0] = _mm512_maskz_shuffle_f64x2(0xFF, q[0], q[2], 0x88);  // components 0, 4
    u[4 * h + 1] = _mm512_maskz_shuffle_f64x2(0xFF, q[1], q[3], 0x88);  // 1, 5
    u[4 * h + 2] = _mm512_maskz_shuffle_f64x2(0xFF, q[0], q[2], 0xdd);  // 2, 6
    u[4 * h + 3] = _mm512_maskz_shuffle_f64x2(0xFF, q[1], q[3], 0xdd);  // 3, 7
  }
#pragma GCC unroll 4
  for (int k = 0; k < 4; ++k) {
    rows[k] = _mm512_maskz_shuffle_f64x2(0xFF, u[k], u[4 + k], 0x88);
    rows[k + 4] = _mm512_maskz_shuffle_f64x2(0xFF, u[k], u[4 + k], 0xdd);
  }
}

__attribute__((target("avx512f"))) void BoneDeviationBatchAvx512(const CandidateBatch& batch,
                                                                 const BoneTerms& terms,
                                                                 double* values) {
  const int d = batch.dimension;
  int c = 0;
  if (d <= kMaxBatchDimension) {
    // Component j of the group's 8 candidates at column[8j .. 8j + 7].
    alignas(64) double column[(kMaxBatchDimension + 8) * 8];
    for (; c + 8 <= batch.count; c += 8) {
      const double* first = batch.first + static_cast<ptrdiff_t>(c) * batch.stride;
      for (int r = 0; r < d; r += 8) {
        const int n = d - r < 8 ? d - r : 8;
        const auto lanes = static_cast<__mmask8>((1u << n) - 1);
        __m512d rows[8];
#pragma GCC unroll 8
        for (int l = 0; l < 8; ++l) {
          rows[l] =
              _mm512_maskz_loadu_pd(lanes, first + static_cast<ptrdiff_t>(l) * batch.stride + r);
        }
        Transpose8x8(rows);
        // Rows past the candidate's end are zeros; storing them is harmless
        // (column has room for whole groups of 8).
#pragma GCC unroll 8
        for (int k = 0; k < 8; ++k) _mm512_store_pd(column + 8 * (r + k), rows[k]);
      }
      // Term m into partial sum m mod 8, as the one-candidate versions.
      __m512d partial[8];
#pragma GCC unroll 8
      for (__m512d& sum : partial) sum = _mm512_setzero_pd();
      for (int m = 0; m < terms.count; m += 8) {
#pragma GCC unroll 8
        for (int lane = 0; lane < 8; ++lane) {
          const double* a = column + 8 * terms.parent_offset[m + lane];
          const double* b = column + 8 * terms.child_offset[m + lane];
          const __m512d dx = _mm512_sub_pd(_mm512_load_pd(a), _mm512_load_pd(b));
          const __m512d dy = _mm512_sub_pd(_mm512_load_pd(a + 8), _mm512_load_pd(b + 8));
          const __m512d dz = _mm512_sub_pd(_mm512_load_pd(a + 16), _mm512_load_pd(b + 16));
          const __m512d squared = _mm512_add_pd(
              _mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy)), _mm512_mul_pd(dz, dz));
          const __m512d deviation = _mm512_sub_pd(_mm512_maskz_sqrt_pd(0xFF, squared),  // (19)
                                                  _mm512_set1_pd(terms.reference_m[m + lane]));
          partial[lane] = _mm512_add_pd(partial[lane], _mm512_abs_pd(deviation));  // (23)
        }
      }
      const __m512d sum = _mm512_add_pd(_mm512_add_pd(_mm512_add_pd(partial[0], partial[1]),
                                                      _mm512_add_pd(partial[2], partial[3])),
                                        _mm512_add_pd(_mm512_add_pd(partial[4], partial[5]),
                                                      _mm512_add_pd(partial[6], partial[7])));
      _mm512_storeu_pd(values + c, sum);
    }
  }
  const BoneDeviationFunction single = BestBoneDeviation();
  for (; c < batch.count; ++c) {
    values[c] = single(batch.first + static_cast<ptrdiff_t>(c) * batch.stride, terms);
  }
}

// kSpread[o][l] = popcount(o & (2^l − 1)): which of the next draws lane l
// of a group with outside lanes o takes (its rank among them).
struct SpreadTable {
  uint8_t rank[256][8];
  constexpr SpreadTable() : rank{} {
    for (int o = 0; o < 256; ++o) {
      int count = 0;
      for (int l = 0; l < 8; ++l) {
        rank[o][l] = static_cast<uint8_t>(count);
        count += (o >> l) & 1;
      }
    }
  }
};
constexpr SpreadTable kSpread;

// One group of 8 trial components from k on (only `lanes` of them when not
// kFull): the mutant, the crossover blend, the in-box test (ordered, quiet
// comparisons: NaN is never inside), the repair of kRule without a branch on
// the (random) outside lanes, and the store. Returns the outside lanes.
template <bool kFull, bool kBounded, RepairRule kRule>
__attribute__((target("avx512f,popcnt"), always_inline)) inline __mmask8 TrialGroupAvx512(
    const double* x1, const double* x2, const double* x3, const double* parent, const double* lower,
    const double* upper, uint64_t take_all, double* trial, int k, __mmask8 lanes, __m512d scale,
    const uint32_t*& redraws) {
  const auto load = [&](const double* p) __attribute__((target("avx512f"), always_inline)) {
    return kFull ? _mm512_loadu_pd(p + k) : _mm512_maskz_loadu_pd(lanes, p + k);
  };
  // Masked forms with every lane on where GCC 12 would flag the "undefined"
  // source register of the unmasked intrinsic as uninitialised.
  constexpr __mmask8 kAll = 0xFF;
  const __m512d v =
      _mm512_add_pd(load(x1), _mm512_mul_pd(scale, _mm512_sub_pd(load(x2), load(x3))));
  const auto take = static_cast<__mmask8>(take_all >> k);
  const __m512d p = load(parent);
  __m512d u = _mm512_mask_blend_pd(take, p, v);
  __mmask8 outside = 0;
  if (kBounded) {
    const __m512d low = load(lower);
    const __m512d high = load(upper);
    const __mmask8 inside = _mm512_mask_cmp_pd_mask(lanes, v, low, _CMP_GE_OQ) &
                            _mm512_mask_cmp_pd_mask(lanes, v, high, _CMP_LE_OQ);
    outside = static_cast<__mmask8>(~inside & take & lanes);
    if (kRule == RepairRule::kRedraw) {
      // The next popcount(outside) draws, lane l of them taking draw number
      // rank(l) by a permutation (the draws past them land on inside lanes
      // and are blended away).
      const __m256i ranks = _mm256_cvtepu8_epi32(
          _mm_loadl_epi64(reinterpret_cast<const __m128i*>(kSpread.rank[outside])));
      const __m256i draws = _mm256_permutevar8x32_epi32(
          _mm256_loadu_si256(reinterpret_cast<const __m256i*>(redraws)), ranks);
      redraws += _mm_popcnt_u32(outside);
      const __m512d redrawn =
          _mm512_add_pd(low, _mm512_mul_pd(_mm512_mul_pd(_mm512_maskz_cvtepu32_pd(kAll, draws),
                                                         _mm512_set1_pd(kTwoToMinus32)),
                                           _mm512_sub_pd(high, low)));
      u = _mm512_mask_blend_pd(outside, u, redrawn);
    } else if (kRule == RepairRule::kMidpoint) {
      const __m512d bound = _mm512_mask_blend_pd(_mm512_cmp_pd_mask(v, low, _CMP_LT_OQ), high, low);
      const __m512d midpoint = _mm512_mul_pd(_mm512_set1_pd(0.5), _mm512_add_pd(bound, p));
      const __mmask8 below = _mm512_cmp_pd_mask(midpoint, low, _CMP_LT_OQ);
      const __mmask8 above = _mm512_cmp_pd_mask(midpoint, high, _CMP_GT_OQ);
      __m512d repaired =
          _mm512_mask_blend_pd(static_cast<__mmask8>(above & ~below), midpoint, high);
      repaired = _mm512_mask_blend_pd(below, repaired, low);
      u = _mm512_mask_blend_pd(outside, u, repaired);
    }
  }
  if (kFull) {
    _mm512_storeu_pd(trial + k, u);
  } else {
    _mm512_mask_storeu_pd(trial + k, lanes, u);
  }
  return outside;
}

// MutateBlockAvx512 for one rule: eight components at a time; masked loads
// and stores (slower) only for the last, partial group, and they never touch
// the lanes past the block.
template <bool kBounded, RepairRule kRule>
__attribute__((target("avx512f,popcnt"))) uint64_t MutateBlockAvx512For(
    const MutateBlockArgs& args) {
  // Every field read once into a scalar local: the stores to the trial could
  // alias args. (Not a copy of the struct: GCC copies that with 64-byte
  // aligned vector stores into the realigned frame, which ASan's fake stack
  // for use-after-return detection does not align, and the copy faults.)
  const double* const x1 = args.x1;
  const double* const x2 = args.x2;
  const double* const x3 = args.x3;
  const double* const parent = args.parent;
  const double* const lower = args.lower;
  const double* const upper = args.upper;
  const uint64_t take = args.take;
  const int width = args.width;
  double* const trial = args.trial;
  const __m512d scale = _mm512_set1_pd(args.scale_factor);
  const uint32_t* redraws = args.redraws;
  uint64_t outside = 0;
  const int whole = width & ~7;
  for (int k = 0; k < whole; k += 8) {
    outside |= static_cast<uint64_t>(TrialGroupAvx512<true, kBounded, kRule>(
                   x1, x2, x3, parent, lower, upper, take, trial, k, 0xFF, scale, redraws))
               << k;
  }
  if (whole < width) {
    const auto lanes = static_cast<__mmask8>((1u << (width - whole)) - 1);
    outside |= static_cast<uint64_t>(TrialGroupAvx512<false, kBounded, kRule>(
                   x1, x2, x3, parent, lower, upper, take, trial, whole, lanes, scale, redraws))
               << whole;
  }
  return outside;
}

uint64_t MutateBlockAvx512(const MutateBlockArgs& args) {
  if (args.lower == nullptr) return MutateBlockAvx512For<false, RepairRule::kReport>(args);
  switch (args.rule) {
    case RepairRule::kRedraw:
      return MutateBlockAvx512For<true, RepairRule::kRedraw>(args);
    case RepairRule::kMidpoint:
      return MutateBlockAvx512For<true, RepairRule::kMidpoint>(args);
    case RepairRule::kReport:
      break;
  }
  return MutateBlockAvx512For<true, RepairRule::kReport>(args);
}

// Four terms' squared lengths in term order, each exactly (dx² + dy²) + dz²:
// a term's (dx, dy, dz, 0) from two three-lane loads (the fourth lane is never
// read, so the last joint's coordinates may end the array), squared, then
// horizontal adds (dz² + 0 is exact) and a lane shuffle.
__attribute__((target("avx2"))) inline __m256d SquaredLengths4(const double* x, const int32_t* a,
                                                               const int32_t* b) {
  const __m256i xyz = _mm256_set_epi64x(0, -1, -1, -1);
  __m256d d[4];
  for (int t = 0; t < 4; ++t) {
    const __m256d difference =
        _mm256_sub_pd(_mm256_maskload_pd(x + a[t], xyz), _mm256_maskload_pd(x + b[t], xyz));
    d[t] = _mm256_mul_pd(difference, difference);
  }
  const __m256d h01 = _mm256_hadd_pd(d[0], d[1]);  // dx0²+dy0², dx1²+dy1², dz0², dz1²
  const __m256d h23 = _mm256_hadd_pd(d[2], d[3]);
  return _mm256_add_pd(_mm256_permute2f128_pd(h01, h23, 0x20),   // the four dx² + dy²
                       _mm256_permute2f128_pd(h01, h23, 0x31));  // the four dz²
}

__attribute__((target("avx2"))) double BoneDeviationAvx2(const double* x, const BoneTerms& terms) {
  const __m256d magnitude = _mm256_castsi256_pd(_mm256_set1_epi64x(0x7fffffffffffffff));
  __m256d low = _mm256_setzero_pd();  // partial sums 0..3
  __m256d high = low;                 // partial sums 4..7
  for (int m = 0; m < terms.count; m += 8) {
    // Eight terms at a time; the padding past count is zero terms.
    const int32_t* a = terms.parent_offset + m;
    const int32_t* b = terms.child_offset + m;
    const double* reference = terms.reference_m + m;
    const __m256d first = _mm256_sub_pd(_mm256_sqrt_pd(SquaredLengths4(x, a, b)),  // (19)
                                        _mm256_loadu_pd(reference));
    const __m256d second = _mm256_sub_pd(_mm256_sqrt_pd(SquaredLengths4(x, a + 4, b + 4)),
                                         _mm256_loadu_pd(reference + 4));
    low = _mm256_add_pd(low, _mm256_and_pd(first, magnitude));  // (23) |L_m − L̄_m|
    high = _mm256_add_pd(high, _mm256_and_pd(second, magnitude));
  }
  double sums[8];
  _mm256_storeu_pd(sums, low);
  _mm256_storeu_pd(sums + 4, high);
  return AddPartialSums(sums);
}

bool HasAvx2() { return __builtin_cpu_supports("avx2"); }

bool HasAvx512() { return __builtin_cpu_supports("avx512f"); }

#else

uint64_t MutateBlockAvx512(const MutateBlockArgs& args) { return MutateBlockPortable(args); }
double BoneDeviationAvx2(const double* x, const BoneTerms& terms) {
  return BoneDeviationPortable(x, terms);
}
void BoneDeviationBatchAvx512(const CandidateBatch& batch, const BoneTerms& terms, double* values) {
  BoneDeviationBatchPortable(batch, terms, values);
}
bool HasAvx512() { return false; }
bool HasAvx2() { return false; }

#endif

MutateBlockFunction BestMutateBlock() {
  static const MutateBlockFunction best = HasAvx512() ? MutateBlockAvx512 : MutateBlockPortable;
  return best;
}

BoneDeviationBatchFunction BestBoneDeviationBatch() {
  static const BoneDeviationBatchFunction best =
      HasAvx512() ? BoneDeviationBatchAvx512 : BoneDeviationBatchPortable;
  return best;
}

BoneDeviationFunction BestBoneDeviation() {
  static const BoneDeviationFunction best = HasAvx2() ? BoneDeviationAvx2 : BoneDeviationPortable;
  return best;
}

}  // namespace mocap::optimise::internal
