// The per-frame DE problem of scripts/de_peer_benchmark and our time on it.
//
//   mocap_de_peer --population 945 --generations 100 --frames 3 [--repeats 1]
//
// prints one JSON object: the cmu21 bones (parent, child joint indices), the
// true bone lengths L̄ (reference_m), for each of the first `frames` noisy
// frames of the seeded walk (AWGN σ = 7 cm) its 63 coordinates (the box is
// ±box_m around them), and our DE's seconds per frame and best S on it. The
// objective is the paper's S(X) = Σ_m |‖x_a − x_b‖ − L̄_m| (eq. 23), DE/rand/1/bin
// with deferred generations, F = 0.5, CR = 0.9, out-of-box trial components
// redrawn uniformly inside the box, a uniform initial population in the box,
// exactly `generations` generations (no stall test): NP·(G + 1) evaluations,
// the budget the script gives scipy. With --repeats R each frame is solved R
// times from the same seed (the same work each time) and every solve's wall
// and CPU seconds are listed, so the script can take a median that a moment
// of load on a shared machine does not move.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <random>
#include <string>

#include "bench/bench_data.h"
#include "core/optimise/bone_objective.h"
#include "core/optimise/differential_evolution.h"

namespace mocap::bench {
namespace {

int Run(int argc, char** argv) {
  int population = 945;
  int generations = 100;
  int frames = 3;
  double box_m = 0.05;
  int repeats = 1;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    if (flag == "--population")
      population = std::atoi(argv[i + 1]);
    else if (flag == "--generations")
      generations = std::atoi(argv[i + 1]);
    else if (flag == "--frames")
      frames = std::atoi(argv[i + 1]);
    else if (flag == "--repeats")
      repeats = std::atoi(argv[i + 1]);
    else if (flag == "--box_m")
      box_m = std::atof(argv[i + 1]);
    else {
      std::fprintf(stderr, "mocap_de_peer: unknown flag %s\n", flag.c_str());
      return 2;
    }
  }
  if (population < 4 || generations < 0 || frames < 1 || frames > 100 || !(box_m > 0) ||
      repeats < 1 || repeats > 100) {
    std::fprintf(stderr,
                 "mocap_de_peer: need population >= 4, generations >= 0, frames in "
                 "[1, 100], box_m > 0, repeats in [1, 100]\n");
    return 2;
  }
  const motion::Recording noisy = NoisyWalk("cmu21", 30.0, 10.0);
  const Eigen::VectorXd reference = WalkBoneLengths("cmu21", 30.0, 10.0);
  absl::StatusOr<optimise::BoneObjective> objective =
      optimise::BoneObjective::Create(noisy.skeleton, {});
  if (!objective.ok() || !objective->SetReferenceLengths(reference).ok()) return 1;
  optimise::DifferentialEvolution::Options options;
  options.population_size = population;
  options.max_generations = generations;
  options.stall_generations = 0;
  options.scale_factor = 0.5;
  options.crossover_rate = 0.9;
  options.bounds_handling = optimise::BoundsHandling::kRedrawUniform;
  absl::StatusOr<optimise::DifferentialEvolution> de =
      optimise::DifferentialEvolution::Create(objective->dimension(), options);
  if (!de.ok()) {
    std::fprintf(stderr, "mocap_de_peer: %s\n", de.status().ToString().c_str());
    return 2;
  }
  std::string frames_json;
  std::string solve_seconds_json;
  std::string solve_cpu_seconds_json;
  std::string best_json;
  double seconds = 0.0;
  double cpu_seconds = 0.0;  // process CPU time: less sensitive than wall time to a loaded machine
  int evaluations = 0;
  for (int k = 0; k < frames; ++k) {
    const Eigen::Map<const Eigen::VectorXd> center(noisy.frames[k].positions_m.data(),
                                                   objective->dimension());
    const Eigen::VectorXd lower = center.array() - box_m;
    const Eigen::VectorXd upper = center.array() + box_m;
    if (!de->SetBounds(lower, upper).ok()) return 1;
    double best_objective = 0.0;
    for (int r = 0; r < repeats; ++r) {
      std::mt19937_64 rng(k + 1);  // the same solve on every repeat
      const auto start = std::chrono::steady_clock::now();
      const std::clock_t cpu_start = std::clock();
      de->InitialiseUniform(lower, upper, rng);
      const optimise::DifferentialEvolution::Summary& summary = de->RunBatch(
          [&](const Eigen::Ref<const Eigen::MatrixXd>& candidates,
              Eigen::Ref<Eigen::VectorXd> values) { objective->Evaluate(candidates, values); },
          rng);
      const double solve_seconds =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      const double solve_cpu_seconds =
          static_cast<double>(std::clock() - cpu_start) / CLOCKS_PER_SEC;
      seconds += solve_seconds;
      cpu_seconds += solve_cpu_seconds;
      evaluations = summary.evaluations;
      best_objective = summary.best_objective;
      char number[64];
      const bool first = k == 0 && r == 0;
      std::snprintf(number, sizeof(number), "%s%.9g", first ? "" : ", ", solve_seconds);
      solve_seconds_json += number;
      std::snprintf(number, sizeof(number), "%s%.9g", first ? "" : ", ", solve_cpu_seconds);
      solve_cpu_seconds_json += number;
    }
    frames_json += k == 0 ? "[" : ", [";
    for (int d = 0; d < objective->dimension(); ++d) {
      char number[32];
      std::snprintf(number, sizeof(number), "%s%.17g", d == 0 ? "" : ", ", center[d]);
      frames_json += number;
    }
    frames_json += "]";
    char best[48];
    std::snprintf(best, sizeof(best), "%s%.9g", k == 0 ? "" : ", ", best_objective);
    best_json += best;
  }
  std::string bones_json;
  for (size_t m = 0; m < noisy.skeleton.bones().size(); ++m) {
    char bone[64];
    std::snprintf(bone, sizeof(bone), "%s[%d, %d]", m == 0 ? "" : ", ",
                  noisy.skeleton.bones()[m].parent, noisy.skeleton.bones()[m].child);
    bones_json += bone;
  }
  std::string reference_json;
  for (Eigen::Index m = 0; m < reference.size(); ++m) {
    char length[32];
    std::snprintf(length, sizeof(length), "%s%.17g", m == 0 ? "" : ", ", reference[m]);
    reference_json += length;
  }
  std::printf(
      "{\"skeleton\": \"cmu21\", \"dimension\": %d, \"population\": %d, \"generations\": %d, "
      "\"box_m\": %.17g, \"bones\": [%s], \"reference_m\": [%s], \"frames\": [%s], "
      "\"ours\": {\"seconds_per_frame\": %.9g, \"cpu_seconds_per_frame\": %.9g, "
      "\"evaluations_per_frame\": %d, \"solve_seconds\": [%s], \"solve_cpu_seconds\": [%s], "
      "\"best_objective_m\": [%s]}}\n",
      objective->dimension(), population, generations, box_m, bones_json.c_str(),
      reference_json.c_str(), frames_json.c_str(), seconds / (frames * repeats),
      cpu_seconds / (frames * repeats), evaluations, solve_seconds_json.c_str(),
      solve_cpu_seconds_json.c_str(), best_json.c_str());
  return 0;
}

}  // namespace
}  // namespace mocap::bench

int main(int argc, char** argv) { return mocap::bench::Run(argc, argv); }
