// The self-contained HTML report of `mocap-refine eval --report` and
// `mocap-refine refine --report`: a summary of the numbers at the top, then
// small inline SVG plots, one panel per method against the raw input (and
// the truth where there is one): the most moving joint's height, each joint
// angle over time, and the lengths of both sides' limb bones over time. No
// script, no network: one file that opens anywhere.
//
//   ReportContent content;
//   content.title = "mocap-refine refine";
//   content.input = &recording;             // what the methods saw
//   content.methods = {{"default", &refined}};
//   std::string html = FormatHtmlReport(content);  // content.truth == nullptr: no "truth" line
#ifndef MOCAP_CLIENT_CLI_REPORT_HTML_H_
#define MOCAP_CLIENT_CLI_REPORT_HTML_H_

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "client/cli/evaluation.h"
#include "core/motion/motion.h"
#include "core/pipeline/refiner.h"

namespace mocap::cli {

// One polyline of a plot.
struct Series {
  std::string label;
  std::vector<double> x;
  std::vector<double> y;  // NaN breaks the line
  std::string colour = "#1f77b4";
  bool dashed = false;
  double width = 1.5;
};

// Ticks at multiples of one "nice" step (1, 2 or 5 × 10ⁿ) covering [lo, hi]
// with about target_count intervals; the first tick ≤ lo, the last ≥ hi.
// lo == hi gets a unit-sized range around it.
std::vector<double> NiceTicks(double lo, double hi, int target_count);
// A tick's label with as many decimals as the step needs ("0.05", "10", never "-0").
std::string FormatTick(double value, double step);

// An SVG line chart: title, legend, both axes with nice ticks and grid lines.
std::string SvgLinePlot(const std::string& title, const std::string& x_label,
                        const std::string& y_label, const std::vector<Series>& series);

struct ReportMethod {
  std::string name;
  const std::vector<pipeline::RefinedFrame>* frames = nullptr;  // one per input frame
};

struct ReportContent {
  std::string title;                         // the page heading
  std::string spec;                          // which recording the plots show
  const motion::Recording* input = nullptr;  // what the methods refined
  const motion::Recording* truth = nullptr;  // nullptr: the file has no truth
  std::vector<ReportMethod> methods;         // "raw" gets no panel (it is the input)
  std::string summary_html;                  // tables for the top, already escaped
};

// The page; every method's frames must match the input's frame count.
std::string FormatHtmlReport(const ReportContent& content);

// HTML-escapes text (< > & ").
std::string HtmlEscape(const std::string& text);

// eval's report: the tables of results, then FormatHtmlReport of the first
// case with its truth. frames[i] are the refined frames of results[i] on it.
absl::Status WriteHtmlReport(const std::string& path, const EvalCase& first_case,
                             const std::vector<MethodResult>& results,
                             const std::vector<std::vector<pipeline::RefinedFrame>>& frames);

}  // namespace mocap::cli

#endif  // MOCAP_CLIENT_CLI_REPORT_HTML_H_
