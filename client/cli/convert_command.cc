// mocap-refine convert: a recording spec to CSV or OpenSim TRC, optionally
// decimated and corrupted by a noise model (the clean version can be written
// beside it as the truth).
//
//   mocap-refine convert --input synthetic:20 --rate 30 --noise dmocap --seed 7
//       --output raw.csv --truth_output clean.csv
#include <cmath>
#include <cstdio>
#include <string>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "client/cli/commands.h"
#include "client/cli/evaluation.h"
#include "client/cli/flags.h"
#include "core/io/csv.h"
#include "core/io/trc_writer.h"

namespace mocap::cli {
namespace {

absl::Status Write(const std::string& path, const motion::Recording& recording) {
  if (absl::EndsWithIgnoreCase(path, ".trc")) return io::WriteTrc(path, recording);
  if (absl::EndsWithIgnoreCase(path, ".csv")) return io::WriteCsv(path, recording);
  return absl::InvalidArgumentError(
      absl::StrCat("output ", path, ": expected a .csv or .trc file"));
}

int Fail(const absl::Status& status) { return ReportFailure("convert", status); }

}  // namespace

int RunConvert(int argc, char** argv) {
  FlagSet flags("convert",
                "Loads a recording, optionally decimates it and adds noise, and writes it.");
  flags.Add("input", "SPEC",
            "recording spec: FILE.bvh, FILE.csv, FILE.tsv, A.asf+M.amc, synthetic[:S]");
  AddNoiseFlags(flags, "none", "noise seed");
  flags.Add("output", "FILE", "the (noisy) recording, .csv or .trc");
  flags.Add("truth_output", "FILE", "the clean recording, .csv or .trc");
  if (absl::Status parsed = flags.Parse(argc, argv); !parsed.ok()) return Fail(parsed);
  if (flags.help_requested()) {
    std::printf("%s", flags.Usage().c_str());
    return 0;
  }
  if (!flags.Has("input") || !flags.Has("output")) {
    return Fail(absl::InvalidArgumentError("--input and --output are required"));
  }
  EvalSetup setup;
  setup.inputs = {*flags.Get("input")};
  if (absl::Status read = ReadNoiseFlags(flags, setup); !read.ok()) return Fail(read);

  absl::StatusOr<std::vector<EvalCase>> cases = PrepareCases(setup);
  if (!cases.ok()) return Fail(cases.status());
  const EvalCase& c = cases->front();
  if (absl::Status written = Write(*flags.Get("output"), c.noisy); !written.ok())
    return Fail(written);
  std::printf("convert: %s -> %s: %d frames of %s (%d joints) at %.4g Hz, noise %s\n",
              c.spec.c_str(), flags.Get("output")->c_str(), c.noisy.frame_count(),
              c.noisy.skeleton.name().c_str(), c.noisy.skeleton.joint_count(),
              c.noisy.nominal_rate_hz, noise::NoiseModelName(setup.noise.model).c_str());
  if (std::optional<std::string> truth = flags.Get("truth_output")) {
    if (absl::Status written = Write(*truth, c.clean); !written.ok()) return Fail(written);
    std::printf("convert: clean truth -> %s\n", truth->c_str());
  }
  return 0;
}

}  // namespace mocap::cli
