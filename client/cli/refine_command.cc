// mocap-refine refine: refines recordings in process (no server) and writes
// what a gait lab opens: positions (.csv, OpenSim .trc), joint angles (.csv,
// OpenSim .mot), an HTML report and a JSON summary of reference-free quality
// numbers (a user's file has no truth).
//
//   mocap-refine refine --input walk.tsv --method offline --output walk.trc
//       --angles_output walk.mot --report walk.html --json walk.json
//   mocap-refine refine --input captures/ --output_dir refined/ --output .trc
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <initializer_list>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_replace.h"
#include "client/cli/commands.h"
#include "client/cli/evaluation.h"
#include "client/cli/flags.h"
#include "client/cli/params.h"
#include "client/cli/recording_flags.h"
#include "client/cli/refine_quality.h"
#include "client/cli/report_html.h"
#include "core/io/csv.h"
#include "core/io/json_writer.h"
#include "core/io/mot_writer.h"
#include "core/io/recording_spec.h"
#include "core/io/text_file.h"
#include "core/io/trc_writer.h"
#include "core/pipeline/batch.h"
#include "core/pipeline/sensor_profile.h"

namespace mocap::cli {
namespace {

constexpr char kCommand[] = "refine";

// Exit codes: bad usage or bad input content (2), a file that cannot be
// written (1).
int Usage(const std::string& message) {
  std::fprintf(stderr, "mocap-refine %s: %s\n", kCommand, message.c_str());
  return 2;
}
int Usage(const absl::Status& status) { return Usage(std::string(status.message())); }
int IoFailure(const absl::Status& status) {
  std::fprintf(stderr, "mocap-refine %s: %s\n", kCommand, std::string(status.message()).c_str());
  return 1;
}

// A progress bar on stderr, drawn only when stderr is a terminal.
class Progress final {
 public:
  explicit Progress(int64_t total_frames)
      : enabled_(::isatty(2) == 1 && total_frames > 0), total_(total_frames) {}
  void Set(int64_t done, const std::string& label) {
    if (!enabled_) return;
    const auto now = std::chrono::steady_clock::now();
    if (done < total_ && now - last_ < std::chrono::milliseconds(100)) return;
    last_ = now;
    constexpr int kWidth = 30;
    const double fraction = std::min(1.0, static_cast<double>(done) / static_cast<double>(total_));
    const int filled = static_cast<int>(fraction * kWidth);
    std::fprintf(stderr, "\r[%s%s] %3.0f%% %-40.40s", std::string(filled, '#').c_str(),
                 std::string(kWidth - filled, ' ').c_str(), 100 * fraction, label.c_str());
    std::fflush(stderr);
  }
  // Erases the bar, so that a line printed next stands alone.
  void Clear() {
    if (enabled_) std::fprintf(stderr, "\r\033[K");
  }

 private:
  bool enabled_;
  int64_t total_;
  std::chrono::steady_clock::time_point last_{};
};

// Where one input's outputs go; empty: not written.
struct OutputPaths {
  std::string positions, angles, report;
};

bool HasExtension(const std::string& path, std::initializer_list<const char*> extensions) {
  for (const char* extension : extensions) {
    if (absl::EndsWithIgnoreCase(path, extension)) return true;
  }
  return false;
}

std::string Extension(const std::string& path, const std::string& fallback) {
  if (path.empty()) return fallback;
  const size_t dot = path.find_last_of('.');
  return dot == std::string::npos ? fallback : absl::AsciiStrToLower(path.substr(dot));
}

// A file-name stem for a spec: "a/02_01.amc" -> "02_01", "synthetic:60" -> "synthetic_60".
std::string StemOf(const std::string& spec) {
  std::string stem = spec;
  if (const size_t plus = absl::AsciiStrToLower(spec).find(".asf+"); plus != std::string::npos)
    stem = spec.substr(plus + 5);
  stem = io::FileStem(stem);
  return absl::StrReplaceAll(stem, {{":", "_"}, {"/", "_"}});
}

// --neutral_s: each angle's mean over the frames in the first window_s
// seconds (capture times from the first frame's; NaN values left out), NaN
// for an angle never defined there; window_s ≤ 0: over every frame.
Eigen::VectorXd NeutralAngles(const std::vector<pipeline::RefinedFrame>& frames, double window_s) {
  if (frames.empty()) return Eigen::VectorXd();
  const Eigen::Index angles = frames.front().angles_deg.size();
  Eigen::VectorXd sum = Eigen::VectorXd::Zero(angles);
  Eigen::VectorXd count = Eigen::VectorXd::Zero(angles);
  const int64_t end_us = frames.front().capture_time_us + static_cast<int64_t>(window_s * 1e6);
  for (const pipeline::RefinedFrame& frame : frames) {
    if (window_s > 0.0 && frame.capture_time_us > end_us) break;
    for (Eigen::Index a = 0; a < angles && a < frame.angles_deg.size(); ++a) {
      if (std::isfinite(frame.angles_deg[a])) {
        sum[a] += frame.angles_deg[a];
        count[a] += 1.0;
      }
    }
  }
  return (count.array() > 0.0).select(sum.array() / count.array(), std::nan("")).matrix();
}

// Every frame's angles minus the neutral ones (an angle without a neutral value is kept).
void SubtractNeutral(const Eigen::VectorXd& neutral_deg,
                     std::vector<pipeline::RefinedFrame>& frames) {
  for (pipeline::RefinedFrame& frame : frames) {
    for (Eigen::Index a = 0; a < neutral_deg.size() && a < frame.angles_deg.size(); ++a) {
      if (std::isfinite(neutral_deg[a])) frame.angles_deg[a] -= neutral_deg[a];
    }
  }
}

absl::Status WriteAngles(const std::string& path, const skeleton::Skeleton& skeleton,
                         const std::vector<pipeline::RefinedFrame>& frames) {
  std::vector<std::string> names;
  for (const skeleton::AngleDefinition& angle : skeleton.angles()) names.push_back(angle.name);
  std::vector<double> time_s;
  Eigen::MatrixXd values(static_cast<Eigen::Index>(frames.size()),
                         static_cast<Eigen::Index>(names.size()));
  for (size_t k = 0; k < frames.size(); ++k) {
    time_s.push_back(static_cast<double>(frames[k].capture_time_us) * 1e-6);
    for (size_t a = 0; a < names.size(); ++a) {
      values(static_cast<Eigen::Index>(k), static_cast<Eigen::Index>(a)) =
          static_cast<Eigen::Index>(a) < frames[k].angles_deg.size() ? frames[k].angles_deg[a]
                                                                     : std::nan("");
    }
  }
  if (HasExtension(path, {".mot"})) return io::WriteMot(path, names, time_s, values);
  return io::WriteTable(path, names, time_s, values);
}

// Metres as millimetres with two decimals; "–" for an unknown value.
std::string Millimetres(double metres) {
  return std::isfinite(metres) ? absl::StrFormat("%.2f", 1e3 * metres) : "–";
}

std::string SummaryHtml(const std::string& method, const Quality& q,
                        const skeleton::Skeleton& skeleton,
                        const std::vector<std::string>& warnings) {
  std::string html = absl::StrFormat(
      "<p>Method <b>%s</b>. The file has no truth: the numbers are reference-free (a rigid bone "
      "keeps its length, so a smaller spread is better; jitter is the RMS second difference of "
      "the positions).</p>\n<table><tr><th>frames</th><th>missing joint-frames</th>"
      "<th>jitter raw → refined (mm)</th><th>bone-length SD raw → refined (mm, mean over "
      "bones)</th><th>mean position σ (mm)</th></tr>\n<tr><td>%d</td><td>%d</td><td>%.2f → "
      "%.2f</td><td>%.2f → %.2f</td><td>%.2f</td></tr></table>\n",
      HtmlEscape(method), q.frames, q.missing_joint_frames, 1e3 * q.raw_jitter_m,
      1e3 * q.refined_jitter_m, 1e3 * MeanFinite(q.raw_bone_sd_m),
      1e3 * MeanFinite(q.refined_bone_sd_m), 1e3 * q.mean_position_sigma_m);
  html += "<table><tr><th>bone</th><th>SD raw (mm)</th><th>SD refined (mm)</th></tr>\n";
  for (int m = 0; m < skeleton.bone_count(); ++m) {
    absl::StrAppend(&html, "<tr><td class=\"name\">", HtmlEscape(skeleton.bones()[m].name),
                    "</td><td>", Millimetres(q.raw_bone_sd_m[m]), "</td><td>",
                    Millimetres(q.refined_bone_sd_m[m]), "</td></tr>\n");
  }
  html += "</table>\n";
  for (const std::string& warning : warnings)
    absl::StrAppend(&html, "<p>Warning: ", HtmlEscape(warning), "</p>\n");
  return html;
}

void QualityJson(io::JsonWriter& json, const Quality& q, const skeleton::Skeleton& skeleton) {
  json.Key("frames").Number(static_cast<double>(q.frames));
  json.Key("joints").Number(skeleton.joint_count());
  json.Key("missing_joint_frames").Number(static_cast<double>(q.missing_joint_frames));
  json.Key("jitter_m");
  json.BeginObject();
  json.Key("raw").Number(q.raw_jitter_m);
  json.Key("refined").Number(q.refined_jitter_m);
  json.EndObject();
  json.Key("bone_length_sd_m");
  json.BeginObject();
  json.Key("raw").Number(MeanFinite(q.raw_bone_sd_m));
  json.Key("refined").Number(MeanFinite(q.refined_bone_sd_m));
  json.Key("by_bone");
  json.BeginObject();
  for (int m = 0; m < skeleton.bone_count(); ++m) {
    json.Key(skeleton.bones()[m].name);
    json.BeginObject();
    json.Key("raw").Number(q.raw_bone_sd_m[m]);
    json.Key("refined").Number(q.refined_bone_sd_m[m]);
    json.EndObject();
  }
  json.EndObject();
  json.EndObject();
  json.Key("mean_position_sigma_m").Number(q.mean_position_sigma_m);
}

// The method as refine runs it: streaming options or whole-recording options.
struct MethodSetup {
  std::string name;
  bool whole_recording = false;
  pipeline::Options streaming;
  pipeline::OfflineOptions offline;
};

// The method's options for one recording: the tuned defaults, the sensor
// profile (named, or the recording's skeleton's own, as a server session
// gets it), then the --params file.
absl::StatusOr<MethodSetup> SetUpMethod(const std::string& name, int lag_ms, const Params& params,
                                        const std::string& sensor) {
  MethodSetup setup;
  setup.name = name;
  setup.whole_recording = pipeline::IsOfflineMethodName(name);
  if (setup.whole_recording) {
    if (lag_ms > 0) {
      return absl::InvalidArgumentError(
          absl::StrCat("--method ", name, " smooths the whole recording; --lag_ms does not apply"));
    }
    absl::StatusOr<pipeline::OfflineOptions> options = params.OfflineOptions(name, sensor);
    if (!options.ok()) return options.status();
    setup.offline = *std::move(options);
    return setup;
  }
  absl::StatusOr<pipeline::MethodChoice> choice = pipeline::ParseMethodName(name);
  if (!choice.ok()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "--method: unknown method '", name, "'; known: ", absl::StrJoin(EvalMethodNames(), ", ")));
  }
  if (choice->bone_lengths == pipeline::BoneLengthSource::kGiven) {
    return absl::InvalidArgumentError(
        absl::StrCat("--method ", name,
                     " needs the true bone lengths, which a recording without truth "
                     "does not have (use `mocap-refine eval` for it, or a _tkf / _raw variant)"));
  }
  if (lag_ms > 0 && !pipeline::SupportsLag(choice->method)) {
    return absl::InvalidArgumentError(
        absl::StrCat("--method ", name, " does not support --lag_ms"));
  }
  absl::StatusOr<pipeline::Options> options = params.StreamingOptions(name, sensor);
  if (!options.ok()) return options.status();
  options->lag_ms = lag_ms;
  setup.streaming = *std::move(options);
  return setup;
}

absl::StatusOr<std::vector<pipeline::RefinedFrame>> Refine(const MethodSetup& setup,
                                                           const motion::Recording& recording,
                                                           Progress& progress, int64_t done_before,
                                                           const std::string& label) {
  const double rate = recording.nominal_rate_hz > 0 ? recording.nominal_rate_hz : 30.0;
  if (setup.whole_recording) {
    pipeline::OfflineOptions options = setup.offline;
    options.streaming.nominal_rate_hz = rate;
    absl::StatusOr<std::vector<pipeline::RefinedFrame>> out =
        pipeline::RefineOffline(recording, options);
    progress.Set(done_before + recording.frame_count(), label);
    return out;
  }
  pipeline::Options options = setup.streaming;
  options.nominal_rate_hz = rate;
  absl::StatusOr<pipeline::Refiner> refiner =
      pipeline::Refiner::Create(recording.skeleton, options);
  if (!refiner.ok()) return refiner.status();
  std::vector<pipeline::RefinedFrame> out;
  out.reserve(recording.frames.size());
  for (size_t k = 0; k < recording.frames.size(); ++k) {
    if (absl::Status pushed = refiner->Push(k, recording.frames[k], out); !pushed.ok())
      return pushed;
    if (k % 512 == 0) progress.Set(done_before + static_cast<int64_t>(k), label);
  }
  refiner->Flush(out);
  progress.Set(done_before + recording.frame_count(), label);
  return out;
}

bool IsDirectory(const std::string& path) {
  struct stat info;
  return ::stat(path.c_str(), &info) == 0 && S_ISDIR(info.st_mode);
}

}  // namespace

int RunRefine(int argc, char** argv) {
  FlagSet flags(kCommand,
                "Refines recordings in process (no server) and writes positions, angles, a report\n"
                "and reference-free quality numbers.");
  flags.Add("input", "SPEC", absl::StrCat(InputHelp(), "; repeatable, or a folder"));
  flags.Add("method", "NAME",
            absl::StrCat("refinement method: ", absl::StrJoin(EvalMethodNames(), ", ")), "default");
  flags.Add("lag_ms", "N", "fixed-lag smoothing for the streaming methods that support it", "0");
  flags.Add("params", "FILE", "method parameters written by `mocap-refine tune`");
  flags.Add("sensor", "NAME",
            absl::StrCat("sensor profile the method starts from: ",
                         absl::StrJoin(pipeline::SensorProfileNames(), ", "),
                         " (default: the skeleton's own: kinect_v2 and azure_kinect theirs, "
                         "awgn for the others)"));
  AddRecordingFlags(flags);
  flags.Add("output", "FILE", "refined positions, .csv or .trc (OpenSim)");
  flags.Add("angles_output", "FILE", "refined joint angles, .csv or .mot (OpenSim)");
  flags.Add("neutral_s", "S",
            "angles relative to a neutral pose: each angle's mean over the first S seconds "
            "(the subject standing still) is subtracted from it in every output (0: none)",
            "0");
  flags.Add("neutral_input", "SPEC",
            "a static trial (the subject standing still, same skeleton as the inputs), refined "
            "with the same method: each angle's mean over it (over its first --neutral_s "
            "seconds when given) is subtracted from the inputs' angles");
  flags.Add("report", "FILE.html", "a self-contained HTML report with plots");
  flags.Add("output_dir", "DIR",
            "one set of outputs per input: DIR/STEM.refined.csv, STEM.angles.csv, "
            "STEM.report.html (--output .trc, --angles_output .mot pick those formats)");
  flags.Add("json", "FILE", "per input: frames, missing joint-frames, quality raw -> refined");
  if (absl::Status parsed = flags.Parse(argc, argv); !parsed.ok()) return Usage(parsed);
  if (flags.help_requested()) {
    std::printf("%s", flags.Usage().c_str());
    return 0;
  }

  absl::StatusOr<std::vector<std::string>> inputs = ExpandInputs(flags.All("input"));
  if (!inputs.ok()) return Usage(inputs.status());
  if (inputs->empty()) return Usage("--input is required");
  absl::StatusOr<io::LoadOptions> load = ReadRecordingFlags(flags);
  if (!load.ok()) return Usage(load.status());
  absl::StatusOr<std::optional<int64_t>> lag = flags.GetInt("lag_ms");
  if (!lag.ok()) return Usage(lag.status());
  if (lag->value_or(0) < 0 || lag->value_or(0) > pipeline::kMaxLagMs) {
    return Usage(absl::StrCat("--lag_ms must be between 0 and ", pipeline::kMaxLagMs));
  }
  Params params;
  if (std::optional<std::string> file = flags.Get("params")) {
    absl::StatusOr<Params> read = Params::ReadFile(*file);
    if (!read.ok()) return Usage(read.status());
    params = *std::move(read);
  }
  absl::StatusOr<std::optional<double>> neutral_s = flags.GetDouble("neutral_s");
  if (!neutral_s.ok()) return Usage(neutral_s.status());
  const double neutral_window_s = neutral_s->value_or(0.0);
  if (!(neutral_window_s >= 0.0) || neutral_window_s > 3600.0) {
    return Usage("--neutral_s must be between 0 and 3600 seconds");
  }
  const std::string sensor = flags.Get("sensor").value_or("");
  if (!sensor.empty()) {
    if (absl::Status known = pipeline::FindSensorProfile(sensor).status(); !known.ok()) {
      return Usage(absl::StrCat("--sensor: ", known.message()));
    }
  }
  // Checked once here (with the profile the first input will get); each
  // input's own setup follows its skeleton.
  absl::StatusOr<MethodSetup> method =
      SetUpMethod(*flags.Get("method"), static_cast<int>(lag->value_or(0)), params, sensor);
  if (!method.ok()) return Usage(method.status());

  const std::string output = flags.Get("output").value_or("");
  const std::string angles_output = flags.Get("angles_output").value_or("");
  const std::string report = flags.Get("report").value_or("");
  const std::string output_dir = flags.Get("output_dir").value_or("");
  if (!output.empty() && !HasExtension(output, {".csv", ".trc"})) {
    return Usage(absl::StrCat("--output ", output, ": expected a .csv or .trc file"));
  }
  if (!angles_output.empty() && !HasExtension(angles_output, {".csv", ".mot"})) {
    return Usage(absl::StrCat("--angles_output ", angles_output, ": expected a .csv or .mot file"));
  }
  if (!report.empty() && !HasExtension(report, {".html", ".htm"})) {
    return Usage(absl::StrCat("--report ", report, ": expected an .html file"));
  }
  // Every input's outputs.
  std::vector<OutputPaths> paths(inputs->size());
  if (!output_dir.empty()) {
    if (!IsDirectory(output_dir) && ::mkdir(output_dir.c_str(), 0777) != 0) {
      return IoFailure(absl::ErrnoToStatus(errno, absl::StrCat("--output_dir ", output_dir)));
    }
    std::map<std::string, std::string> stems;
    for (size_t i = 0; i < inputs->size(); ++i) {
      const std::string stem = StemOf((*inputs)[i]);
      if (auto [at, inserted] = stems.emplace(stem, (*inputs)[i]); !inserted) {
        return Usage(absl::StrCat("--output_dir: ", at->second, " and ", (*inputs)[i],
                                  " would both write ", stem, ".*"));
      }
      const std::string base = absl::StrCat(output_dir, "/", stem);
      paths[i] = {absl::StrCat(base, ".refined", Extension(output, ".csv")),
                  absl::StrCat(base, ".angles", Extension(angles_output, ".csv")),
                  absl::StrCat(base, ".report.html")};
    }
  } else {
    if (inputs->size() > 1 && (!output.empty() || !angles_output.empty() || !report.empty())) {
      return Usage(absl::StrCat(inputs->size(),
                                " inputs: --output, --angles_output and --report name one "
                                "file; use --output_dir for one set per input"));
    }
    paths[0] = {output, angles_output, report};
  }

  // Load everything first: bad content stops the run before anything is written.
  std::vector<motion::Recording> recordings;
  int64_t total_frames = 0;
  const bool terminal = ::isatty(2) == 1;
  for (const std::string& spec : *inputs) {
    if (terminal) std::fprintf(stderr, "\r\033[Kreading %s ...", spec.c_str());
    absl::StatusOr<motion::Recording> recording = io::LoadRecording(spec, *load);
    if (terminal) std::fprintf(stderr, "\r\033[K");
    if (!recording.ok()) return Usage(recording.status());
    if (recording->frame_count() < 2) return Usage(absl::StrCat(spec, " has fewer than 2 frames"));
    PrintWarnings(kCommand, recording->warnings);
    total_frames += recording->frame_count();
    recordings.push_back(*std::move(recording));
  }

  // --neutral_input: the static trial's neutral angles, one set for every input.
  const std::string neutral_input = flags.Get("neutral_input").value_or("");
  Eigen::VectorXd static_neutral_deg;
  std::string static_skeleton;
  if (!neutral_input.empty()) {
    absl::StatusOr<motion::Recording> trial = io::LoadRecording(neutral_input, *load);
    if (!trial.ok()) return Usage(absl::StrCat("--neutral_input: ", trial.status().message()));
    if (trial->frame_count() < 2) {
      return Usage(absl::StrCat("--neutral_input ", neutral_input, " has fewer than 2 frames"));
    }
    PrintWarnings(kCommand, trial->warnings);
    const std::string trial_sensor =
        sensor.empty() ? pipeline::DefaultSensorFor(trial->skeleton) : sensor;
    absl::StatusOr<MethodSetup> setup =
        SetUpMethod(method->name, static_cast<int>(lag->value_or(0)), params, trial_sensor);
    if (!setup.ok()) return Usage(absl::StrCat(neutral_input, ": ", setup.status().message()));
    Progress trial_progress(trial->frame_count());
    absl::StatusOr<std::vector<pipeline::RefinedFrame>> refined =
        Refine(*setup, *trial, trial_progress, 0, absl::StrCat("neutral ", neutral_input));
    trial_progress.Clear();
    if (!refined.ok()) return Usage(absl::StrCat(neutral_input, ": ", refined.status().message()));
    static_neutral_deg = NeutralAngles(*refined, neutral_window_s);
    static_skeleton = trial->skeleton.name();
    for (size_t i = 0; i < recordings.size(); ++i) {
      if (recordings[i].skeleton.name() != static_skeleton) {
        return Usage(absl::StrCat("--neutral_input ", neutral_input, " is a ", static_skeleton,
                                  " recording but ", (*inputs)[i], " is ",
                                  recordings[i].skeleton.name(),
                                  ": the static trial must have the inputs' skeleton"));
      }
    }
  }

  Progress progress(total_frames);
  io::JsonWriter json;
  json.BeginObject();
  json.Key("method").String(method->name);
  json.Key("lag_ms").Number(static_cast<double>(lag->value_or(0)));
  json.Key("params").String(flags.Get("params").value_or(""));
  json.Key("inputs");
  json.BeginArray();
  int64_t done = 0;
  for (size_t i = 0; i < recordings.size(); ++i) {
    const motion::Recording& recording = recordings[i];
    const std::string& spec = (*inputs)[i];
    const std::string label = absl::StrCat(i + 1, "/", recordings.size(), " ", spec);
    const auto start = std::chrono::steady_clock::now();
    const std::string input_sensor =
        sensor.empty() ? pipeline::DefaultSensorFor(recording.skeleton) : sensor;
    absl::StatusOr<MethodSetup> setup =
        SetUpMethod(method->name, static_cast<int>(lag->value_or(0)), params, input_sensor);
    if (!setup.ok()) return Usage(absl::StrCat(spec, ": ", setup.status().message()));
    absl::StatusOr<std::vector<pipeline::RefinedFrame>> refined =
        Refine(*setup, recording, progress, done, label);
    if (!refined.ok()) {
      progress.Clear();
      return Usage(absl::StrCat(spec, ": ", refined.status().message()));
    }
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    done += recording.frame_count();
    const Quality quality = MeasureQuality(recording, *refined);
    Eigen::VectorXd neutral_deg;
    if (static_neutral_deg.size() > 0) {
      neutral_deg = static_neutral_deg;
    } else if (neutral_window_s > 0.0) {
      neutral_deg = NeutralAngles(*refined, neutral_window_s);
    }
    SubtractNeutral(neutral_deg, *refined);

    const OutputPaths& out = paths[i];
    if (!out.positions.empty()) {
      // Frame by frame into the file: an hour of capture is never copied
      // into a second recording.
      motion::Frame frame;
      const motion::FrameSource frame_at = [&](int k) -> const motion::Frame& {
        pipeline::ToFrame((*refined)[k], frame);
        return frame;
      };
      const int frames = static_cast<int>(refined->size());
      const absl::Status written =
          HasExtension(out.positions, {".trc"})
              ? io::WriteTrc(out.positions, recording.skeleton, recording.nominal_rate_hz, frames,
                             frame_at)
              : io::WriteCsv(out.positions, recording.skeleton, frames, frame_at);
      if (!written.ok()) return IoFailure(written);
    }
    if (!out.angles.empty()) {
      if (absl::Status written = WriteAngles(out.angles, recording.skeleton, *refined);
          !written.ok()) {
        return IoFailure(written);
      }
    }
    if (!out.report.empty()) {
      ReportContent content;
      content.title = absl::StrCat("mocap-refine refine: ", StemOf(spec));
      content.spec = spec;
      content.input = &recording;
      content.methods = {{method->name, &*refined}};
      content.summary_html =
          SummaryHtml(method->name, quality, recording.skeleton, recording.warnings);
      if (absl::Status written = io::WriteTextFile(out.report, FormatHtmlReport(content));
          !written.ok()) {
        return IoFailure(written);
      }
    }
    json.BeginObject();
    json.Key("input").String(spec);
    json.Key("skeleton").String(recording.skeleton.name());
    json.Key("sensor").String(input_sensor);
    if (neutral_deg.size() > 0) {
      // The offsets subtracted (NaN: the angle was never defined in the window: kept as is).
      json.Key("neutral_deg");
      json.BeginObject();
      for (Eigen::Index a = 0; a < neutral_deg.size(); ++a) {
        json.Key(recording.skeleton.angles()[a].name).Number(neutral_deg[a]);
      }
      json.EndObject();
      if (!neutral_input.empty()) json.Key("neutral_input").String(neutral_input);
    }
    json.Key("rate_hz").Number(recording.nominal_rate_hz);
    QualityJson(json, quality, recording.skeleton);
    json.Key("seconds").Number(seconds);
    json.Key("warnings");
    json.BeginArray();
    for (const std::string& warning : recording.warnings) json.String(warning);
    json.EndArray();
    json.Key("outputs");
    json.BeginObject();
    if (!out.positions.empty()) json.Key("positions").String(out.positions);
    if (!out.angles.empty()) json.Key("angles").String(out.angles);
    if (!out.report.empty()) json.Key("report").String(out.report);
    json.EndObject();
    json.EndObject();
    {
      progress.Clear();
      std::fprintf(stderr,
                   "refine: %s: %d frames of %s, %s in %.3f s; jitter %.2f -> %.2f mm, bone SD "
                   "%.2f -> %.2f mm\n",
                   spec.c_str(), recording.frame_count(), recording.skeleton.name().c_str(),
                   method->name.c_str(), seconds, 1e3 * quality.raw_jitter_m,
                   1e3 * quality.refined_jitter_m, 1e3 * MeanFinite(quality.raw_bone_sd_m),
                   1e3 * MeanFinite(quality.refined_bone_sd_m));
    }
  }
  json.EndArray();
  json.EndObject();
  if (std::optional<std::string> path = flags.Get("json")) {
    if (absl::Status written = io::WriteTextFile(*path, json.Take() + "\n"); !written.ok())
      return IoFailure(written);
  }
  return 0;
}

}  // namespace mocap::cli
