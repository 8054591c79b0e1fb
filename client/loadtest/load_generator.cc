#include "client/loadtest/load_generator.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <memory>
#include <thread>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "client/loadtest/event_loop.h"
#include "client/loadtest/process_sample.h"
#include "client/loadtest/replay.h"
#include "proto/wire/session_config.h"

namespace mocap::loadtest {
namespace {

Clock::duration Seconds(double s) {
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
}

}  // namespace

absl::StatusOr<LoadResult> RunLoad(Servers& servers, const client::SessionOptions& options,
                                   const motion::Recording& recording, const LoadConfig& config) {
  if (absl::Status valid = config.Validate(); !valid.ok()) return valid;
  if (recording.frame_count() < 2) {
    return absl::InvalidArgumentError(
        absl::StrCat("the recording has ", recording.frame_count(), " frames; needs at least 2"));
  }
  if (servers.size() == 0) return absl::InvalidArgumentError("no server given");
  const Replay replay(recording);
  const v1::SessionOpen open = wire::SessionOpenToProto(options.skeleton, options.refiner,
                                                        options.checkpoint_interval_frames);
  std::vector<std::unique_ptr<Station>> stations;
  for (int i = 0; i < config.sessions; ++i) {
    auto station = std::make_unique<Station>();
    station->index = i;
    station->offset = static_cast<int>(static_cast<int64_t>(i) * replay.frame_count() /
                                       std::max(1, config.sessions));
    station->jitter.seed(options.refiner.seed * 1000003u + static_cast<uint64_t>(i));
    const int64_t expected = static_cast<int64_t>(
        (config.duration_s + config.ramp_s) * std::max(1.0, recording.nominal_rate_hz) + 16);
    station->latency_ms.reserve(static_cast<size_t>(expected));
    station->processing_us.reserve(static_cast<size_t>(expected));
    stations.push_back(std::move(station));
  }
  const Clock::time_point begin = Clock::now() + std::chrono::milliseconds(100);
  const Clock::time_point end = begin + Seconds(config.ramp_s + config.duration_s);
  const Clock::time_point measured_from = begin + Seconds(config.ramp_s);
  for (auto& station : stations) {
    station->start = begin + Seconds(config.ramp_s * station->index / std::max(1, config.sessions));
  }

  // One event loop per sender thread; a station goes to the loop of its
  // connection (slot index % connections), so each TCP connection is polled
  // by one thread only.
  std::vector<std::unique_ptr<EventLoop>> loops;
  for (int t = 0; t < config.sender_threads; ++t) {
    loops.push_back(std::make_unique<EventLoop>(servers, open, replay, config, end));
  }
  for (auto& station : stations) {
    const int slot = station->index % servers.connections();
    loops[static_cast<size_t>(slot % config.sender_threads)]->Add(station.get());
  }

  std::optional<ProcessSample> before;
  std::optional<ProcessSample> client_before;
  std::optional<ProcessSample> after;
  std::optional<ProcessSample> client_after;
  // Results that had arrived when the server was sampled: their difference
  // is the frames answered in the window the server's CPU time covers.
  auto received_so_far = [&stations] {
    int64_t received = 0;
    for (const auto& station : stations) received += station->received.load();
    return received;
  };
  int64_t received_before = 0;
  int64_t received_after = 0;
  std::thread sampler([&] {
    std::this_thread::sleep_until(measured_from);
    client_before = SampleProcess(getpid());
    if (config.server_pid > 0) before = SampleProcess(config.server_pid);
    received_before = received_so_far();
    std::this_thread::sleep_until(end);
    client_after = SampleProcess(getpid());
    if (config.server_pid > 0) after = SampleProcess(config.server_pid);
    received_after = received_so_far();
  });
  std::thread progress;
  std::atomic<bool> finished{false};
  if (config.progress) {
    progress = std::thread([&] {
      Clock::time_point last = Clock::now();
      while (!finished.load()) {
        std::this_thread::sleep_for(std::chrono::milliseconds(200));
        if (Clock::now() - last < std::chrono::seconds(1)) continue;
        last = Clock::now();
        int64_t sent = 0, received = 0;
        int open_sessions = 0;
        for (auto& station : stations) {
          sent += station->sent.load(std::memory_order_relaxed);
          received += station->received.load(std::memory_order_relaxed);
          open_sessions += station->sent.load(std::memory_order_relaxed) > 0 ? 1 : 0;
        }
        std::fprintf(stderr, "\rloadtest: %d sessions sending, %lld sent, %lld received   ",
                     open_sessions, static_cast<long long>(sent), static_cast<long long>(received));
      }
    });
  }
  // The loops close their sessions once every frame is sent (the server
  // sends the remaining results first) and return when the last has ended.
  std::vector<Clock::time_point> finished_at(loops.size());
  std::vector<std::thread> threads;
  for (size_t t = 0; t < loops.size(); ++t) {
    threads.emplace_back([&, t] { finished_at[t] = loops[t]->Run(); });
  }
  for (std::thread& t : threads) t.join();
  sampler.join();
  Clock::time_point last_result = begin;
  for (const Clock::time_point at : finished_at) last_result = std::max(last_result, at);
  finished.store(true);
  if (progress.joinable()) {
    progress.join();
    std::fprintf(stderr, "\r%70s\r", "");
  }

  LoadResult result;
  result.sessions = config.sessions;
  for (auto& station : stations) {
    if (station->open) {
      ++result.admitted;
    } else {
      ++result.rejected;
    }
    ++result.status_codes[absl::StatusCodeToString(station->status.code())];
    result.sent += station->sent.load();
    result.received += station->received.load();
    result.unexpected += station->unexpected;
    result.reconnects += station->reconnects;
    result.latency_ms.insert(result.latency_ms.end(), station->latency_ms.begin(),
                             station->latency_ms.end());
    result.processing_us.insert(result.processing_us.end(), station->processing_us.begin(),
                                station->processing_us.end());
  }
  result.lost = result.sent - result.received;
  std::sort(result.latency_ms.begin(), result.latency_ms.end());
  std::sort(result.processing_us.begin(), result.processing_us.end());
  const double span_s = std::chrono::duration<double>(last_result - begin).count();
  result.throughput_fps = span_s > 0 ? static_cast<double>(result.received) / span_s : 0.0;
  result.offered_fps = result.admitted * std::max(1.0, recording.nominal_rate_hz);
  result.server_cpu_percent = CpuPercent(before, after);
  result.server_cpu_us_per_frame = CpuUsPerFrame(before, after, received_after - received_before);
  if (result.server_cpu_percent) result.server_rss_mb = after->rss_mb;
  result.client_cpu_percent = CpuPercent(client_before, client_after);
  return result;
}

absl::StatusOr<FindMaxResult> FindMax(
    Servers& servers, const client::SessionOptions& options, const motion::Recording& recording,
    const LoadConfig& config, const FindMaxOptions& find_max,
    const std::function<void(int sessions, const LoadResult& result, bool sustained)>& on_step) {
  if (!(find_max.p99_ms > 0)) return absl::InvalidArgumentError("p99_ms: must be > 0");
  if (find_max.max_sessions < 1 || find_max.max_sessions > kMaxSessions) {
    return absl::InvalidArgumentError(
        absl::StrCat("max_sessions: must be in [1, ", kMaxSessions, "]"));
  }
  if (!(find_max.settle_s >= 0 && find_max.settle_s <= kMaxDurationS)) {
    return absl::InvalidArgumentError(
        absl::StrCat("settle_s: must be in [0, ", kMaxDurationS, "] s"));
  }
  FindMaxResult out;
  int passing = 0;
  std::optional<int> failing;
  int count = std::min(config.sessions, find_max.max_sessions);
  while (true) {
    LoadConfig step = config;
    step.sessions = count;
    absl::StatusOr<LoadResult> result = RunLoad(servers, options, recording, step);
    if (!result.ok()) return result.status();
    const bool ok = Sustainable(*result, find_max.p99_ms);
    out.steps.emplace_back(count, ok);
    if (on_step) on_step(count, *result, ok);
    if (ok) {
      passing = count;
      out.best = *std::move(result);
    } else {
      failing = count;
    }
    int next;
    if (!failing) {
      if (count >= find_max.max_sessions) break;
      next = std::min(find_max.max_sessions, count * 2);
    } else {
      if (*failing - passing <= std::max(1, passing / 10)) break;
      next = (passing + *failing) / 2;
    }
    count = next;
    std::this_thread::sleep_for(std::chrono::duration<double>(find_max.settle_s));
  }
  out.max_sustainable_sessions = passing;
  return out;
}

void FindMaxJson(io::JsonWriter& json, const FindMaxOptions& find_max,
                 const FindMaxResult& result) {
  json.Key("find_max").BeginObject();
  json.Key("p99_ms").Number(find_max.p99_ms);
  json.Key("max_sustainable_sessions").Number(result.max_sustainable_sessions);
  json.Key("steps").BeginArray();
  for (const auto& [n, ok] : result.steps) {
    json.BeginObject();
    json.Key("sessions").Number(n);
    json.Key("sustained").Bool(ok);
    json.EndObject();
  }
  json.EndArray();
  json.EndObject();
}

}  // namespace mocap::loadtest
