// The self-contained HTML page of `mocap-refine eval --report`: the tables and
// inline SVG plots (a joint's trajectory raw/refined/truth, each angle over
// time, bone lengths over time) of the first evaluated recording.
#ifndef MOCAP_CLIENT_CLI_REPORT_HTML_H_
#define MOCAP_CLIENT_CLI_REPORT_HTML_H_

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "client/cli/evaluation.h"
#include "core/pipeline/refiner.h"

namespace mocap::cli {

// One polyline of a plot.
struct Series {
  std::string label;
  std::vector<double> x;
  std::vector<double> y;  // NaN breaks the line
};

// An SVG line chart of the series, axes labelled, a legend.
std::string SvgLinePlot(const std::string& title, const std::string& x_label,
                        const std::string& y_label, const std::vector<Series>& series);

// frames[i] are the refined frames of results[i] on the first case.
absl::Status WriteHtmlReport(const std::string& path, const EvalCase& first_case,
                             const std::vector<MethodResult>& results,
                             const std::vector<std::vector<pipeline::RefinedFrame>>& frames);

}  // namespace mocap::cli

#endif  // MOCAP_CLIENT_CLI_REPORT_HTML_H_
