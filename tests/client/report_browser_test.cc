// The HTML reports of refine (a file without truth) and eval (with truth),
// rendered by a real browser, headless Chromium: the test appends a small
// script to a copy of each report that measures what the browser laid out
// (every plot's drawn lines and their on-screen size, the summary) and reads
// the result back from the DOM Chromium dumps. Skipped, saying so, where
// Chromium is not installed (Debian package `chromium`).
#include <sys/stat.h>

#include <cstdlib>
#include <fstream>
#include <regex>
#include <string>

#include "absl/strings/str_cat.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/command_line.h"

#ifndef MOCAP_CLI_BINARY
#error "MOCAP_CLI_BINARY must name the mocap-refine executable"
#endif

namespace mocap::cli {
namespace {

using ::mocap::testing::ReadWholeFile;
using ::mocap::testing::RunCaptured;
using ::mocap::testing::RunCli;
using ::testing::HasSubstr;

// Counts, in the laid-out page: plots, plots with no drawn line, lines whose
// on-screen box is empty, legend entries naming the truth, and whether the
// summary holds a table.
constexpr char kProbe[] = R"(<script>
window.addEventListener('load', () => {
  const plots = [...document.querySelectorAll('svg.plot')];
  let empty = 0, flat = 0, truth = 0, lines = 0;
  for (const svg of plots) {
    const paths = [...svg.querySelectorAll('path.series')];
    if (paths.length === 0) empty++;
    for (const p of paths) {
      lines++;
      const box = p.getBoundingClientRect();
      if (!(box.width > 20) || p.getTotalLength() < 20) flat++;
      if (p.dataset.label === 'truth') truth++;
    }
  }
  const summary = document.querySelector('#summary table') ? 1 : 0;
  const out = document.createElement('pre');
  out.id = 'probe';
  out.textContent = `plots=${plots.length} empty=${empty} flat=${flat} lines=${lines} ` +
                    `truth=${truth} summary=${summary}`;
  document.body.appendChild(out);
});
</script>)";

std::string Chromium() {
  for (const char* candidate : {"/usr/bin/chromium", "/usr/bin/chromium-browser"}) {
    struct stat info;
    if (::stat(candidate, &info) == 0) return candidate;
  }
  return "";
}

// The probe's line for the report at `path`, as Chromium lays it out.
std::string Probe(const std::string& chromium, const std::string& path, const std::string& dir) {
  std::string html = ReadWholeFile(path);
  const size_t end = html.rfind("</body>");
  if (end == std::string::npos) return "no </body>";
  html.insert(end, kProbe);
  const std::string probed = dir + "/probed.html";
  std::ofstream(probed) << html;
  const std::string profile = dir + "/chromium-profile";
  std::system(absl::StrCat("rm -rf ", profile).c_str());
  const std::string command =
      absl::StrCat("timeout 90 ", chromium,
                   " --headless --no-sandbox --disable-gpu --disable-quic --no-first-run "
                   "--disable-background-networking --disable-component-update --disable-sync "
                   "--virtual-time-budget=5000 --user-data-dir=",
                   profile, " --dump-dom file://", probed);
  RunCaptured(command, dir + "/dom.html");
  std::smatch match;
  const std::string dom = ReadWholeFile(dir + "/dom.html");
  const std::regex probe("<pre id=\"probe\">([^<]*)</pre>");
  if (!std::regex_search(dom, match, probe)) {
    return "no probe in the DOM; chromium said: " + ReadWholeFile(dir + "/dom.html.err");
  }
  return match[1].str();
}

int Count(const std::string& probe, const std::string& key) {
  std::smatch match;
  if (!std::regex_search(probe, match, std::regex(key + "=([0-9]+)"))) return -1;
  return std::stoi(match[1].str());
}

TEST(ReportInBrowser, RefineReportDrawsEveryPlotWithoutTruth) {
  const std::string chromium = Chromium();
  if (chromium.empty()) {
    GTEST_SKIP() << "chromium is not installed (Debian package `chromium`); this test renders "
                    "the report in it";
  }
  const std::string dir = ::testing::TempDir() + "report_refine";
  ::mkdir(dir.c_str(), 0777);
  ASSERT_EQ(RunCli(absl::StrCat("convert --input synthetic:4 --rate 30 --noise dmocap --output ",
                                dir, "/noisy.csv"),
                   dir + "/c.out"),
            0);
  ASSERT_EQ(RunCli(absl::StrCat("refine --input ", dir, "/noisy.csv --method offline --report ",
                                dir, "/report.html"),
                   dir + "/r.out"),
            0)
      << ReadWholeFile(dir + "/r.out.err");
  const std::string probe = Probe(chromium, dir + "/report.html", dir);
  // cmu21: the height of one joint, 10 angles, 8 limb bones (thighs, shanks,
  // upper arms, forearms of both sides), one method: 19 panels.
  EXPECT_EQ(Count(probe, "plots"), 19) << probe;
  EXPECT_EQ(Count(probe, "empty"), 0) << probe;
  EXPECT_EQ(Count(probe, "flat"), 0) << probe;
  EXPECT_EQ(Count(probe, "lines"), 2 * 19) << probe;  // raw and offline in each
  EXPECT_EQ(Count(probe, "truth"), 0) << probe;
  EXPECT_EQ(Count(probe, "summary"), 1) << probe;
}

TEST(ReportInBrowser, EvalReportDrawsOnePanelPerMethodWithTruth) {
  const std::string chromium = Chromium();
  if (chromium.empty()) {
    GTEST_SKIP() << "chromium is not installed (Debian package `chromium`); this test renders "
                    "the report in it";
  }
  const std::string dir = ::testing::TempDir() + "report_eval";
  ::mkdir(dir.c_str(), 0777);
  ASSERT_EQ(RunCli(absl::StrCat("eval --input synthetic:3 --rate 30 --methods raw,kf,default,"
                                "offline --report ",
                                dir, "/report.html"),
                   dir + "/e.out"),
            0)
      << ReadWholeFile(dir + "/e.out.err");
  const std::string probe = Probe(chromium, dir + "/report.html", dir);
  // 19 quantities × 3 methods (raw is the input, no panel of its own).
  EXPECT_EQ(Count(probe, "plots"), 19 * 3) << probe;
  EXPECT_EQ(Count(probe, "empty"), 0) << probe;
  EXPECT_EQ(Count(probe, "flat"), 0) << probe;
  EXPECT_EQ(Count(probe, "truth"), 19 * 3) << probe;  // one truth line per panel
  EXPECT_EQ(Count(probe, "summary"), 1) << probe;
}

}  // namespace
}  // namespace mocap::cli
