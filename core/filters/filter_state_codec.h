// Encode / Decode of the filters' states: the bytes a session checkpoint
// (core/pipeline/refiner_checkpoint.cc) holds for the filter bank, the
// fixed-lag window and the One Euro filters, in the byte codec of
// core/base/byte_codec.h.
//
// Decode reads into a state that already has the shape its filter's
// InitialState() makes (for the same joint count and options) and accepts
// only what such a state can hold: every array's count must equal that
// shape's, every bool byte be 0 or 1, and every index-like integer lie in
// range (ring slots and fill counts within the window, frame counts ≥ 0, the
// lag window's count within its frames and its newest slot set exactly when
// it holds a frame). On anything else the reader fails (ByteReader::ok() is
// false) and the state is partly overwritten: decode into a copy. Whether the
// numbers are finite is the caller's rule (the Refiner's restore checks it).
//
//   base::ByteWriter out;  Encode(bank_state, out);
//   BankState back = bank.InitialState();
//   base::ByteReader in(out.bytes());
//   Decode(in, back);  // in.ok() && in.empty(): back == bank_state
#ifndef MOCAP_CORE_FILTERS_FILTER_STATE_CODEC_H_
#define MOCAP_CORE_FILTERS_FILTER_STATE_CODEC_H_

#include "core/base/byte_codec.h"
#include "core/filters/filter_bank.h"
#include "core/filters/fixed_lag_smoother.h"
#include "core/filters/one_euro_filter.h"

namespace mocap::filters {

// u32 J, per joint (initialized, restarted, 3 axes of x and row-major P,
// band_lower_m, band_upper_m, velocity window count and next slot,
// consecutive coasting frames, the four counters), u32 J·N velocities, then
// has_previous_frame, previous_capture_time_us, frame_count, last_dt_s,
// last_transition, last_process_noise.
void Encode(const BankState& state, base::ByteWriter& out);
bool Decode(base::ByteReader& in, BankState& state);

// filtered, transitions, process_noises, initialized, restarted,
// capture_time_us (each u32 count and elements), count, newest,
// frames_pushed, has_output, output_frame_index, output_capture_time_us,
// output, output_initialized.
void Encode(const FixedLagState& state, base::ByteWriter& out);
bool Decode(base::ByteReader& in, FixedLagState& state);

// initialized, value, derivative, time_us.
void Encode(const OneEuroFilter::State& state, base::ByteWriter& out);
bool Decode(base::ByteReader& in, OneEuroFilter::State& state);

// One joint's learned measurement noise (noise_estimator.h): variance_m2,
// recent_m, recent_dt_s, recent_count (0–3), samples (≥ 0).
void Encode(const NoiseEstimate& estimate, base::ByteWriter& out);
bool Decode(base::ByteReader& in, NoiseEstimate& estimate);

}  // namespace mocap::filters

#endif  // MOCAP_CORE_FILTERS_FILTER_STATE_CODEC_H_
