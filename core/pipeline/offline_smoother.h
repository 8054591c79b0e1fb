// OfflineSmoother: the exact RTS smoother of `offline` (batch.h) over the
// Refiner's forward pass, without keeping that pass in memory.
//
// The RTS pass (rts_smoother.h) runs backwards over x_{k|k}, P_{k|k} of every
// joint axis and frame. Kept whole, that history is 144 bytes per joint and
// frame (389 MB for an hour of a 25-joint skeleton at 30 Hz). Instead Create runs the
// forward pass once and keeps only a copy of it (a checkpoint: the filter
// bank's state, or the whole Refiner when the projection feeds back into the
// filter) at the start of every block of `block_frames` frames. Smooth then
// walks the blocks newest first: it re-runs the forward pass of one block
// from its checkpoint (the same frames through the same deterministic pass
// give the same bits), records that block's history, smooths it backwards
// from the smoothed state carried over from the block after it, and hands
// the smoothed block to the caller. Memory: one checkpoint per block plus
// one block's history, O((K/B + B)·J) instead of O(K·J); time: the forward
// pass once more per Smooth. The results are the same bits as RtsSmoothAxis
// over the whole history (tests/core/pipeline/offline_smoother_test.cc).
//
// Per frame k and joint axis, as `offline` always smoothed:
//   F_k, Q_k   the bank's transition into frame k, decayed (F' = D F,
//              Q' = D Q D, filter_bank.h) where the joint was predicted only;
//   restart    the joint was (re)initialised at k, or is not yet: no link
//              to the frame before.
//
//   absl::StatusOr<OfflineSmoother> smoother = OfflineSmoother::Create(recording, options);
//   absl::Status done = smoother->Smooth(recording, [&](const SmoothedBlock& block) {
//     for (size_t k = block.begin; k < block.end; ++k) Use(block.position_m(k, j, i));
//   });
#ifndef MOCAP_CORE_PIPELINE_OFFLINE_SMOOTHER_H_
#define MOCAP_CORE_PIPELINE_OFFLINE_SMOOTHER_H_

#include <cstddef>
#include <functional>
#include <optional>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/filters/filter_bank.h"
#include "core/motion/motion.h"
#include "core/pipeline/refiner.h"

namespace mocap::pipeline {

// The smoothed frames [begin, end) of a recording, per joint j and axis i.
struct SmoothedBlock {
  size_t begin = 0;
  size_t end = 0;
  int joint_count = 0;
  std::vector<double> positions_m;   // x_{k|N}[0], frame-major (k−begin)·3J + 3j + i
  std::vector<double> variances_m2;  // P_{k|N}(0, 0), same layout
  std::vector<char> initialized;     // (k−begin)·J + j: the filter had seen the joint
  std::vector<char> observed;        // (k−begin)·J + j: the joint was measured in frame k

  double position_m(size_t k, int j, int i) const {
    return positions_m[(k - begin) * 3 * joint_count + 3 * j + i];
  }
  double variance_m2(size_t k, int j, int i) const {
    return variances_m2[(k - begin) * 3 * joint_count + 3 * j + i];
  }
  bool is_initialized(size_t k, int j) const {
    return initialized[(k - begin) * joint_count + j] != 0;
  }
  bool is_observed(size_t k, int j) const { return observed[(k - begin) * joint_count + j] != 0; }
};

// Copyable and movable.
class OfflineSmoother final {
 public:
  // Frames per block by default: ~1 000 keeps both the checkpoints (~40 KB
  // each for 25 joints) and one block's history (~3.6 KB per frame) at a few MB
  // for an hour at 30 Hz.
  static constexpr int kDefaultBlockFrames = 1024;

  // Runs the forward pass of the Refiner made from `options` (method and lag
  // are overridden: kDefault, 0) over every frame of the recording, keeping a
  // checkpoint every block_frames (≥ 1) frames. INVALID_ARGUMENT for options
  // the Refiner refuses, block_frames < 1, or a frame the forward pass refuses
  // (naming its index).
  static absl::StatusOr<OfflineSmoother> Create(const motion::Recording& recording,
                                                const Options& options,
                                                int block_frames = kDefaultBlockFrames);

  // The smoothed recording, block by block, newest block first: visit is
  // called once per block. `recording` must be the one given to Create
  // (FAILED_PRECONDITION when its frame count differs).
  absl::Status Smooth(const motion::Recording& recording,
                      const std::function<void(const SmoothedBlock&)>& visit) const;

  // The forward pass's filter bank (its rule for missing joints).
  const filters::FilterBank& bank() const { return bank_; }
  // The options the forward pass's Refiner was created with (`default`, no
  // lag); its filter bank runs bank().options() (Refiner::filter_options).
  const Options& options() const { return options_; }

 private:
  // One point of the forward pass, copyable: the bank's state alone, or the
  // whole Refiner when its projection feeds back into the filter.
  struct Checkpoint {
    filters::BankState state;
    std::optional<Refiner> refiner;
  };

  OfflineSmoother(Options options, filters::FilterBank bank, int block_frames);
  // Frame k through the forward pass from `point` (which then holds frame k's state).
  absl::Status Push(size_t k, const motion::Frame& frame, Checkpoint& point) const;
  static const filters::BankState& StateOf(const Checkpoint& point);

  Options options_;
  filters::FilterBank bank_;
  int block_frames_ = kDefaultBlockFrames;
  size_t frame_count_ = 0;
  std::vector<Checkpoint> checkpoints_;  // before the first frame of each block
};

}  // namespace mocap::pipeline

#endif  // MOCAP_CORE_PIPELINE_OFFLINE_SMOOTHER_H_
