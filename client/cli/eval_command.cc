// mocap-refine eval: the paper's evaluation, offline and in-process.
//
//   mocap-refine eval --input 02.asf+02_01_walk.amc --rate 30 --noise awgn --sigma 0.07
//       --methods raw,kf,tkf,tkf_g-de_tkf,default --json results.json --report report.html
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "client/cli/commands.h"
#include "client/cli/evaluation.h"
#include "client/cli/flags.h"
#include "client/cli/params.h"
#include "client/cli/report_html.h"
#include "core/io/json_writer.h"

namespace mocap::cli {
namespace {

constexpr char kDefaultMethods[] =
    "raw,kf,ekf,ukf,tkf,tkf+de_raw,tkf+de_tkf,tkf+de_ref,tkf_u-de_tkf,tkf_u-de_ref,tkf_g-de_tkf,"
    "tkf_g-de_ref,default,offline";

std::string Percent(double value, double raw) {
  if (!std::isfinite(value) || !std::isfinite(raw) || raw <= 0) return "-";
  return absl::StrFormat("%.1f%%", 100.0 * (raw - value) / raw);
}

void PrintTable1(const std::vector<MethodResult>& results) {
  std::printf("\nTable 1 layout: bone lengths and joint positions (per-coordinate RMSE, cm)\n");
  std::printf("%-18s %7s %8s   %7s %8s   %8s %8s %10s\n", "method", "bone", "Δ%", "joint", "Δ%",
              "MPJPE", "bone SD", "µs/frame");
  for (const MethodResult& r : results) {
    const std::string name =
        r.lag_ms > 0 ? absl::StrCat(r.method, " (lag ", r.lag_ms, " ms)") : r.method;
    std::printf("%-18s %7.2f %8s   %7.2f %8s   %8.2f %8.2f %10.1f\n", name.c_str(),
                100 * r.bone_rmse_m, Percent(r.bone_rmse_m, r.raw_bone_rmse_m).c_str(),
                100 * r.joint_rmse_m, Percent(r.joint_rmse_m, r.raw_joint_rmse_m).c_str(),
                100 * r.mpjpe_m, 100 * r.bone_sd_m, r.us_per_frame);
  }
}

void PrintTable3(const std::vector<MethodResult>& results) {
  if (results.empty() || results.front().angle_names.empty()) return;
  std::printf("\nTable 3 layout: joint-angle RMSE (degrees)\n%-22s", "angle");
  for (const MethodResult& r : results) std::printf(" %12.12s", r.method.c_str());
  std::printf("\n");
  const size_t shown = std::min<size_t>(6, results.front().angle_names.size());
  for (size_t a = 0; a < results.front().angle_names.size(); ++a) {
    std::printf("%-22s", results.front().angle_names[a].c_str());
    for (const MethodResult& r : results) std::printf(" %12.2f", r.angle_rmse_deg[a]);
    std::printf("\n");
  }
  std::printf("%-22s", absl::StrCat("mean of first ", shown).c_str());
  for (const MethodResult& r : results) std::printf(" %12.2f", r.angle_mean_rmse_deg);
  std::printf("\n");
}

// Against a reference by another system: the numbers with each joint's and
// angle's constant offset removed, and the reference-free bone lengths.
void PrintPairedTable(const std::vector<MethodResult>& results) {
  std::printf(
      "\nAgainst the reference (flexion = hip, knee, elbow flexion of both sides; "
      "debiased = each joint's and angle's constant offset removed)\n");
  std::printf("%-22s %9s %9s %8s   %9s %9s   %8s %8s %9s\n", "method", "flex °", "debiased", "Δ%",
              "joint cm", "debiased", "bone SD", "Δ%", "median Δ%");
  for (const MethodResult& r : results) {
    const std::string name =
        r.lag_ms > 0 ? absl::StrCat(r.method, " (lag ", r.lag_ms, " ms)") : r.method;
    std::printf(
        "%-22s %9.2f %9.2f %8s   %9.2f %9.2f   %8.2f %8s %9.1f\n", name.c_str(),
        r.flexion_mean_rmse_deg, r.flexion_mean_rmse_debiased_deg,
        Percent(r.flexion_mean_rmse_debiased_deg, r.raw_flexion_mean_rmse_debiased_deg).c_str(),
        100 * r.joint_rmse_m, 100 * r.joint_rmse_debiased_m, 100 * r.bone_sd_m,
        Percent(r.bone_sd_m, r.raw_bone_sd_m).c_str(), r.bone_median_change_max_percent);
  }
}

std::string ResultsJson(const FlagSet& flags, const EvalSetup& setup,
                        const std::vector<EvalCase>& cases,
                        const std::vector<MethodResult>& results) {
  io::JsonWriter json;
  json.BeginObject();
  json.Key("options");
  json.BeginObject();
  json.Key("inputs");
  json.BeginArray();
  for (const std::string& input : setup.inputs) json.String(input);
  json.EndArray();
  json.Key("rate_hz").Number(setup.rate_hz);
  json.Key("noise").String(noise::NoiseModelName(setup.noise.model));
  json.Key("sigma_m").Number(setup.noise.awgn.sigma_m);
  json.Key("seed").Number(static_cast<double>(setup.seed));
  json.Key("lag_ms").Number(static_cast<double>(results.empty() ? 0 : results.front().lag_ms));
  json.Key("params").String(flags.Get("params").value_or(""));
  json.Key("truths");
  json.BeginArray();
  for (const std::string& truth : setup.truths) json.String(truth);
  json.EndArray();
  json.Key("align_time").String(metrics::TimeAlignmentName(setup.alignment.time));
  json.Key("align_space").String(setup.alignment.rigid ? "rigid" : "none");
  json.EndObject();
  if (!setup.truths.empty()) {
    // One entry per input/truth pair: how it was aligned.
    json.Key("alignment");
    json.BeginArray();
    for (const EvalCase& c : cases) {
      json.BeginObject();
      json.Key("input").String(c.spec);
      json.Key("truth").String(c.truth_spec);
      json.Key("rate_hz").Number(c.alignment.rate_hz);
      json.Key("lag_s").Number(c.alignment.lag_s);
      json.Key("residual_cm").Number(100 * c.alignment.residual_m);
      json.Key("mean_distance_cm").Number(100 * c.alignment.mean_distance_m);
      json.Key("overlap_frames").Number(c.alignment.overlap_frames);
      json.Key("frames").Number(c.noisy.frame_count());
      json.Key("joints_in_common").Number(static_cast<double>(c.alignment.joints.size()));
      json.EndObject();
    }
    json.EndArray();
  }
  json.Key("results");
  json.BeginArray();
  for (const MethodResult& r : results) {
    json.BeginObject();
    json.Key("method").String(r.method);
    json.Key("lag_ms").Number(r.lag_ms);
    json.Key("frames").Number(static_cast<double>(r.frames));
    json.Key("joint_rmse_cm").Number(100 * r.joint_rmse_m);
    json.Key("joint_rmse_reduction_percent")
        .Number(100 * (r.raw_joint_rmse_m - r.joint_rmse_m) / r.raw_joint_rmse_m);
    json.Key("mpjpe_cm").Number(100 * r.mpjpe_m);
    json.Key("bone_rmse_cm").Number(100 * r.bone_rmse_m);
    json.Key("bone_sd_cm").Number(100 * r.bone_sd_m);
    json.Key("angle_rmse_deg").Number(r.angle_mean_rmse_deg);
    json.Key("angle_rmse_by_angle_deg");
    json.BeginObject();
    for (size_t a = 0; a < r.angle_names.size(); ++a)
      json.Key(r.angle_names[a]).Number(r.angle_rmse_deg[a]);
    json.EndObject();
    json.Key("joint_rmse_debiased_cm").Number(100 * r.joint_rmse_debiased_m);
    json.Key("raw_joint_rmse_debiased_cm").Number(100 * r.raw_joint_rmse_debiased_m);
    json.Key("angle_rmse_debiased_deg").Number(r.angle_mean_rmse_debiased_deg);
    json.Key("angle_rmse_debiased_by_angle_deg");
    json.BeginObject();
    for (size_t a = 0; a < r.angle_names.size(); ++a)
      json.Key(r.angle_names[a]).Number(r.angle_rmse_debiased_deg[a]);
    json.EndObject();
    json.Key("flexion_angle_rmse_deg").Number(r.flexion_mean_rmse_deg);
    json.Key("flexion_angle_rmse_debiased_deg").Number(r.flexion_mean_rmse_debiased_deg);
    json.Key("raw_flexion_angle_rmse_deg").Number(r.raw_flexion_mean_rmse_deg);
    json.Key("raw_flexion_angle_rmse_debiased_deg").Number(r.raw_flexion_mean_rmse_debiased_deg);
    json.Key("raw_bone_sd_cm").Number(100 * r.raw_bone_sd_m);
    json.Key("bone_median_change_max_percent").Number(r.bone_median_change_max_percent);
    json.Key("bone_median_change_percent");
    json.BeginObject();
    for (size_t m = 0; m < r.bone_names.size(); ++m)
      json.Key(r.bone_names[m]).Number(r.bone_median_change_percent[m]);
    json.EndObject();
    json.Key("us_per_frame").Number(r.us_per_frame);
    json.EndObject();
  }
  json.EndArray();
  json.EndObject();
  return json.Take();
}

int Fail(const absl::Status& status) { return ReportFailure("eval", status); }

}  // namespace

int RunEval(int argc, char** argv) {
  FlagSet flags("eval",
                "Evaluates refinement methods offline: clean input = truth, a noise model makes\n"
                "the input, each method refines it, and the paper's tables compare.");
  flags.Add(
      "input", "SPEC",
      "recording spec (repeatable): FILE.bvh, FILE.csv, FILE.tsv, A.asf+M.amc, synthetic[:S]");
  AddNoiseFlags(flags, "awgn", "noise seed (case i uses N + i)");
  AddTruthFlags(flags);
  flags.Add("methods", "LIST", "comma-separated method names", kDefaultMethods);
  flags.Add("lag_ms", "N", "fixed-lag smoothing for the methods that support it", "0");
  flags.Add("params", "FILE", "method parameters written by `mocap-refine tune`");
  flags.Add("json", "FILE", "write the results as JSON");
  flags.Add("report", "FILE.html", "write a self-contained HTML report with plots");
  if (absl::Status parsed = flags.Parse(argc, argv); !parsed.ok()) return Fail(parsed);
  if (flags.help_requested()) {
    std::printf("%s", flags.Usage().c_str());
    return 0;
  }

  EvalSetup setup;
  setup.inputs = flags.All("input");
  if (setup.inputs.empty()) return Fail(absl::InvalidArgumentError("--input is required"));
  if (absl::Status read = ReadNoiseFlags(flags, setup); !read.ok()) return Fail(read);
  if (absl::Status read = ReadTruthFlags(flags, setup); !read.ok()) return Fail(read);
  absl::StatusOr<std::optional<int64_t>> lag = flags.GetInt("lag_ms");
  if (!lag.ok()) return Fail(lag.status());
  const int lag_ms = static_cast<int>(lag->value_or(0));

  Params params;
  if (std::optional<std::string> file = flags.Get("params")) {
    absl::StatusOr<Params> read = Params::ReadFile(*file);
    if (!read.ok()) return Fail(read.status());
    params = *std::move(read);
  }
  const std::vector<std::string> methods =
      absl::StrSplit(*flags.Get("methods"), ',', absl::SkipEmpty());

  absl::StatusOr<std::vector<EvalCase>> cases = PrepareCases(setup);
  if (!cases.ok()) return Fail(cases.status());
  int64_t frames = 0;
  for (const EvalCase& c : *cases) frames += c.clean.frame_count();
  if (setup.truths.empty()) {
    std::fprintf(stderr, "eval: %zu recording(s), %lld frames, noise %s\n", cases->size(),
                 static_cast<long long>(frames), noise::NoiseModelName(setup.noise.model).c_str());
  } else {
    std::fprintf(stderr, "eval: %zu recording(s) paired with a reference, %lld frames\n",
                 cases->size(), static_cast<long long>(frames));
    for (const EvalCase& c : *cases) {
      std::fprintf(stderr,
                   "eval:   %s: rate %.2f Hz, lag %+.3f s, %d of %d frames overlap, "
                   "%.1f cm mean distance\n",
                   c.spec.c_str(), c.alignment.rate_hz, c.alignment.lag_s,
                   c.alignment.overlap_frames, c.noisy.frame_count(),
                   100 * c.alignment.mean_distance_m);
    }
  }

  std::vector<MethodResult> results;
  std::vector<std::vector<pipeline::RefinedFrame>> plotted;
  for (const std::string& method : methods) {
    std::fprintf(stderr, "eval: %s ...\n", method.c_str());
    const bool lagged = lag_ms > 0 && !pipeline::IsOfflineMethodName(method) &&
                        pipeline::ParseMethodName(method).ok() &&
                        pipeline::SupportsLag(pipeline::ParseMethodName(method)->method);
    std::vector<pipeline::RefinedFrame> first;
    absl::StatusOr<MethodResult> result =
        EvaluateMethod(*cases, method, params, lagged ? lag_ms : 0, &first);
    if (!result.ok()) return Fail(result.status());
    results.push_back(*std::move(result));
    plotted.push_back(std::move(first));
  }

  PrintTable1(results);
  PrintTable3(results);
  if (!setup.truths.empty()) PrintPairedTable(results);
  if (std::optional<std::string> path = flags.Get("json")) {
    std::ofstream(*path) << ResultsJson(flags, setup, *cases, results) << "\n";
    std::printf("\nJSON: %s\n", path->c_str());
  }
  if (std::optional<std::string> path = flags.Get("report")) {
    if (absl::Status written = WriteHtmlReport(*path, cases->front(), results, plotted);
        !written.ok()) {
      return Fail(written);
    }
    std::printf("report: %s\n", path->c_str());
  }
  return 0;
}

}  // namespace mocap::cli
