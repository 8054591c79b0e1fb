// mocap-refine tune: searches each method's parameters on the clips named and
// writes them as a file that `eval --params FILE` reads. Report on other clips.
//
//   mocap-refine tune --input A.asf+B.amc --rate 30 --noise awgn --methods kf,one_euro
//       --output params.txt
//
// The search is a coordinate descent on a log scale: for each parameter in
// turn it tries the value times and divided by a step, keeps what lowers the
// pooled per-coordinate RMSE, and halves the step (in log terms) when no
// parameter improves. It is deterministic (the noise is seeded) and bounded by
// --rounds.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "client/cli/commands.h"
#include "client/cli/evaluation.h"
#include "client/cli/flags.h"
#include "client/cli/params.h"
#include "core/pipeline/batch.h"

namespace mocap::cli {
namespace {

// The parameters searched per method, with a starting value for methods whose
// default does not read them.
std::vector<std::string> SearchedKeys(const std::string& method) {
  if (method == "one_euro") return {"min_cutoff_hz", "beta"};
  if (method == "butterworth") return {"cutoff_hz"};
  if (method == "raw") return {};
  if (method == "kf" || method == "rts" || method == "kf+projection") return {"process_noise"};
  return {"process_noise", "band_margin_sigmas"};
}

// Current value of a key in the method's default options.
double CurrentValue(const std::string& method, const std::string& key, const Params& params) {
  const std::map<std::string, double> set = params.Of(method);
  if (auto found = set.find(key); found != set.end()) return found->second;
  pipeline::Options options;
  filters::ButterworthFilter::Options butterworth;
  if (pipeline::IsOfflineMethodName(method)) {
    pipeline::OfflineOptions offline = *params.OfflineOptions(method);
    options = offline.streaming;
    butterworth = offline.butterworth;
  } else {
    options = *params.StreamingOptions(method);
  }
  absl::StatusOr<double> value = ParamValue(key, options, butterworth);
  if (!value.ok()) return 1.0;
  // The search multiplies: One Euro's β starts from 0.1 where it is 0.
  if (key == "beta" && !(*value > 0)) return 0.1;
  return *value;
}

int Fail(const absl::Status& status) { return ReportFailure("tune", status); }

}  // namespace

int RunTune(int argc, char** argv) {
  FlagSet flags("tune", "Searches method parameters on the clips named; writes a --params file.");
  flags.Add("input", "SPEC", "recording spec to tune on (repeatable)");
  AddNoiseFlags(flags, "awgn", "noise seed (case i uses N + i)");
  AddTruthFlags(flags);
  flags.Add("objective", "NAME",
            "what the search minimises: joint_rmse (per-coordinate RMSE against the truth) or, "
            "with --truth, angle_debiased (flexion-angle RMSE with each angle's offset removed, "
            "plus the debiased joint RMSE in cm)",
            "joint_rmse");
  flags.Add("methods", "LIST", "comma-separated methods to tune",
            "kf,tkf,one_euro,rts,butterworth,default,offline");
  flags.Add("lag_ms", "N", "fixed lag for the methods that support it", "0");
  flags.Add("rounds", "N", "step refinements of the search", "4");
  flags.Add("params", "FILE", "start from these parameters");
  flags.Add("output", "FILE", "where to write the parameters");
  if (absl::Status parsed = flags.Parse(argc, argv); !parsed.ok()) return Fail(parsed);
  if (flags.help_requested()) {
    std::printf("%s", flags.Usage().c_str());
    return 0;
  }
  if (!flags.Has("output")) return Fail(absl::InvalidArgumentError("--output is required"));
  EvalSetup setup;
  setup.inputs = flags.All("input");
  if (absl::Status read = ReadNoiseFlags(flags, setup); !read.ok()) return Fail(read);
  if (absl::Status read = ReadTruthFlags(flags, setup); !read.ok()) return Fail(read);
  const std::string objective = flags.Get("objective").value_or("joint_rmse");
  if (objective != "joint_rmse" && objective != "angle_debiased") {
    return Fail(absl::InvalidArgumentError(
        absl::StrCat("--objective must be joint_rmse or angle_debiased, got '", objective, "'")));
  }
  if (objective == "angle_debiased" && setup.truths.empty()) {
    return Fail(absl::InvalidArgumentError("--objective angle_debiased needs --truth"));
  }
  absl::StatusOr<std::optional<int64_t>> lag = flags.GetInt("lag_ms");
  absl::StatusOr<std::optional<int64_t>> rounds = flags.GetInt("rounds");
  for (const absl::Status& s : {lag.status(), rounds.status()}) {
    if (!s.ok()) return Fail(s);
  }
  Params params;
  if (std::optional<std::string> file = flags.Get("params")) {
    absl::StatusOr<Params> read = Params::ReadFile(*file);
    if (!read.ok()) return Fail(read.status());
    params = *std::move(read);
  }
  absl::StatusOr<std::vector<EvalCase>> cases = PrepareCases(setup);
  if (!cases.ok()) return Fail(cases.status());

  const std::vector<std::string> methods =
      absl::StrSplit(*flags.Get("methods"), ',', absl::SkipEmpty());
  for (const std::string& method : methods) {
    const bool lagged = lag->value_or(0) > 0 && pipeline::ParseMethodName(method).ok() &&
                        pipeline::SupportsLag(pipeline::ParseMethodName(method)->method);
    const int lag_ms = lagged ? static_cast<int>(lag->value_or(0)) : 0;
    const auto score = [&](const Params& candidate) {
      absl::StatusOr<MethodResult> result = EvaluateMethod(*cases, method, candidate, lag_ms);
      if (!result.ok()) return std::numeric_limits<double>::infinity();
      // Both objectives in metres-like units: 1° of angle weighs as 1 cm.
      const double value =
          objective == "angle_debiased"
              ? 0.01 * result->flexion_mean_rmse_debiased_deg + result->joint_rmse_debiased_m
              : result->joint_rmse_m;
      return std::isfinite(value) ? value : std::numeric_limits<double>::infinity();
    };
    double best = score(params);
    std::fprintf(stderr, "tune: %s starts at %.3f cm\n", method.c_str(), 100 * best);
    double step = 2.0;  // multiplicative
    for (int round = 0; round < rounds->value_or(4); ++round) {
      bool improved = true;
      for (int pass = 0; improved && pass < 8; ++pass) {
        improved = false;
        for (const std::string& key : SearchedKeys(method)) {
          const double current = CurrentValue(method, key, params);
          for (const double candidate_value : {current * step, current / step}) {
            Params candidate = params;
            candidate.Set(method, key, candidate_value);
            const double value = score(candidate);
            if (value < best - 1e-7) {
              best = value;
              params = candidate;
              improved = true;
              std::fprintf(stderr, "tune: %s %s = %.4g -> %.3f cm\n", method.c_str(), key.c_str(),
                           candidate_value, 100 * best);
              break;
            }
          }
        }
      }
      step = std::sqrt(step);
    }
    std::printf("%s: %.3f cm\n", method.c_str(), 100 * best);
  }
  std::ofstream(*flags.Get("output"))
      << "# mocap-refine tune on " << setup.inputs.size() << " clip(s), noise "
      << noise::NoiseModelName(setup.noise.model) << ", rate " << setup.rate_hz << " Hz\n"
      << params.Format();
  std::printf("parameters: %s\n", flags.Get("output")->c_str());
  return 0;
}

}  // namespace mocap::cli
