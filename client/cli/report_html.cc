#include "client/cli/report_html.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/angles/joint_angles.h"
#include "core/io/text_file.h"

namespace mocap::cli {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Distinct hues for the methods (none grey or black: raw is grey, truth black).
constexpr const char* kMethodColours[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd",
                                          "#8c564b", "#e377c2", "#17becf", "#bcbd22", "#3969ac",
                                          "#11a579", "#e73f74", "#7f3c8d", "#f2b701"};
constexpr char kRawColour[] = "#9a9a9a";
constexpr char kTruthColour[] = "#000000";
// A panel draws at most this many points per line (longer series are thinned).
constexpr size_t kMaxPoints = 800;

std::vector<double> Times(const motion::Recording& recording) {
  std::vector<double> t;
  t.reserve(recording.frames.size());
  for (const motion::Frame& frame : recording.frames) {
    t.push_back(
        static_cast<double>(frame.capture_time_us - recording.frames.front().capture_time_us) *
        1e-6);
  }
  return t;
}

bool Present(const motion::Frame& frame, int joint) {
  return (frame.confidence.size() == 0 || frame.confidence[joint] > 0) &&
         frame.positions_m.col(joint).allFinite();
}

// The joint with the largest vertical range: the most telling trajectory.
int MostMovingJoint(const motion::Recording& recording) {
  int best = 0;
  double best_range = -1;
  for (int j = 0; j < recording.skeleton.joint_count(); ++j) {
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (const motion::Frame& f : recording.frames) {
      if (!Present(f, j)) continue;
      lo = std::min(lo, f.positions_m(1, j));
      hi = std::max(hi, f.positions_m(1, j));
    }
    if (hi > lo && hi - lo > best_range) {
      best_range = hi - lo;
      best = j;
    }
  }
  return best;
}

int FindBone(const skeleton::Skeleton& skeleton, int a, int b) {
  for (int m = 0; m < skeleton.bone_count(); ++m) {
    const skeleton::Bone& bone = skeleton.bones()[m];
    if ((bone.parent == a && bone.child == b) || (bone.parent == b && bone.child == a)) return m;
  }
  return -1;
}

// The limb bones of both sides the knee and elbow angles read (thigh, shank,
// upper arm, forearm; left then right), or the first bones when there are none.
std::vector<int> LimbBones(const skeleton::Skeleton& skeleton) {
  std::vector<int> bones;
  for (skeleton::AngleKind kind :
       {skeleton::AngleKind::kKneeFlexion, skeleton::AngleKind::kElbowFlexion}) {
    for (skeleton::Side side : {skeleton::Side::kLeft, skeleton::Side::kRight}) {
      for (const skeleton::AngleDefinition& angle : skeleton.angles()) {
        if (angle.kind != kind || angle.side != side) continue;
        for (int m : {FindBone(skeleton, angle.proximal, angle.middle),
                      FindBone(skeleton, angle.middle, angle.distal)}) {
          if (m >= 0 && std::find(bones.begin(), bones.end(), m) == bones.end()) bones.push_back(m);
        }
      }
    }
  }
  for (int m = 0; bones.empty() && m < std::min(4, skeleton.bone_count()); ++m) bones.push_back(m);
  return bones;
}

Series Thinned(Series s) {
  if (s.x.size() <= kMaxPoints) return s;
  const size_t stride = (s.x.size() + kMaxPoints - 1) / kMaxPoints;
  Series out = s;
  out.x.clear();
  out.y.clear();
  for (size_t i = 0; i < s.x.size(); i += stride) {
    // A gap anywhere in the stride stays a gap.
    bool gap = false;
    for (size_t k = i; k < std::min(i + stride, s.x.size()); ++k)
      gap = gap || !std::isfinite(s.y[k]);
    out.x.push_back(s.x[i]);
    out.y.push_back(gap ? kNaN : s.y[i]);
  }
  return out;
}

// What one row of panels plots: a value per frame of the input, the truth
// and a method's refined frames.
struct Quantity {
  std::string title;
  std::string y_label;
  std::vector<double> input;
  std::vector<double> truth;  // empty: none
  // The value of a refined frame.
  double (*of_refined)(const pipeline::RefinedFrame&, int index) = nullptr;
  int index = 0;
};

double RefinedHeight(const pipeline::RefinedFrame& f, int joint) {
  return joint < f.positions_m.cols() ? f.positions_m(1, joint) : kNaN;
}
double RefinedAngle(const pipeline::RefinedFrame& f, int angle) {
  return angle < f.angles_deg.size() ? f.angles_deg[angle] : kNaN;
}
double RefinedBone(const pipeline::RefinedFrame& f, int bone) {
  return bone < f.bone_lengths_m.size() ? f.bone_lengths_m[bone] : kNaN;
}

}  // namespace

std::string HtmlEscape(const std::string& text) {
  std::string out;
  for (const char c : text) {
    if (c == '<') {
      out += "&lt;";
    } else if (c == '>') {
      out += "&gt;";
    } else if (c == '&') {
      out += "&amp;";
    } else if (c == '"') {
      out += "&quot;";
    } else {
      out += c;
    }
  }
  return out;
}

std::vector<double> NiceTicks(double lo, double hi, int target_count) {
  if (!std::isfinite(lo) || !std::isfinite(hi)) return {0.0, 1.0};
  if (hi < lo) std::swap(lo, hi);
  if (hi - lo < 1e-9 * std::max(1.0, std::abs(hi))) {
    // A flat line: a range of 10 % of the value (or 1) around it.
    const double half = 0.05 * (std::abs(lo) > 0 ? std::abs(lo) : 10.0);
    lo -= half;
    hi += half;
  }
  const double raw = (hi - lo) / std::max(1, target_count);
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
  const double residual = raw / magnitude;
  const double step = (residual < 1.5   ? 1.0
                       : residual < 3.0 ? 2.0
                       : residual < 7.0 ? 5.0
                                        : 10.0) *
                      magnitude;
  const double first = std::floor(lo / step + 1e-9);
  const double last = std::ceil(hi / step - 1e-9);
  std::vector<double> ticks;
  for (double k = first; k <= last + 0.5; k += 1.0) ticks.push_back(k * step);
  if (ticks.size() < 2) ticks.push_back(ticks.back() + step);
  return ticks;
}

std::string FormatTick(double value, double step) {
  const int decimals =
      step > 0 ? std::max(0, static_cast<int>(-std::floor(std::log10(step) + 1e-9))) : 0;
  if (std::abs(value) < step * 1e-6) value = 0.0;
  return absl::StrFormat("%.*f", decimals, value);
}

std::string SvgLinePlot(const std::string& title, const std::string& x_label,
                        const std::string& y_label, const std::vector<Series>& series) {
  constexpr double kWidth = 460, kHeight = 230, kLeft = 58, kRight = 12, kTop = 40, kBottom = 36;
  double x_lo = std::numeric_limits<double>::infinity(), x_hi = -x_lo, y_lo = x_lo, y_hi = -x_lo;
  for (const Series& s : series) {
    for (size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      x_lo = std::min(x_lo, s.x[i]);
      x_hi = std::max(x_hi, s.x[i]);
      y_lo = std::min(y_lo, s.y[i]);
      y_hi = std::max(y_hi, s.y[i]);
    }
  }
  if (!std::isfinite(x_lo)) x_lo = 0, x_hi = 1, y_lo = 0, y_hi = 1;
  const std::vector<double> x_ticks = NiceTicks(x_lo, x_hi, 5);
  const std::vector<double> y_ticks = NiceTicks(y_lo, y_hi, 4);
  const double x_step = x_ticks[1] - x_ticks[0], y_step = y_ticks[1] - y_ticks[0];
  // The x axis spans the data (time starts at 0); the y axis its ticks.
  const double x0 = x_lo, x1 = x_hi > x_lo ? x_hi : x_lo + x_step;
  const double y0 = y_ticks.front(), y1 = y_ticks.back();
  const double plot_w = kWidth - kLeft - kRight, plot_h = kHeight - kTop - kBottom;
  const auto px = [&](double x) { return kLeft + (x - x0) / (x1 - x0) * plot_w; };
  const auto py = [&](double y) { return kTop + plot_h - (y - y0) / (y1 - y0) * plot_h; };

  std::string svg = absl::StrFormat(
      "<svg class=\"plot\" xmlns=\"http://www.w3.org/2000/svg\" width=\"%.0f\" height=\"%.0f\" "
      "viewBox=\"0 0 %.0f %.0f\" font-family=\"sans-serif\" font-size=\"11\">\n"
      "<text x=\"%.0f\" y=\"15\" font-size=\"13\" font-weight=\"bold\">%s</text>\n",
      kWidth, kHeight, kWidth, kHeight, kLeft, HtmlEscape(title));
  // Legend: one swatch and label per series, left to right under the title.
  double legend_x = kLeft;
  for (const Series& s : series) {
    absl::StrAppendFormat(&svg,
                          "<line x1=\"%.0f\" x2=\"%.0f\" y1=\"28\" y2=\"28\" stroke=\"%s\" "
                          "stroke-width=\"2.5\"%s/><text x=\"%.0f\" y=\"32\">%s</text>\n",
                          legend_x, legend_x + 16, s.colour,
                          s.dashed ? " stroke-dasharray=\"4 3\"" : "", legend_x + 20,
                          HtmlEscape(s.label));
    legend_x += 28 + 6.5 * static_cast<double>(s.label.size());
  }
  absl::StrAppendFormat(&svg,
                        "<rect x=\"%.0f\" y=\"%.0f\" width=\"%.0f\" height=\"%.0f\" fill=\"none\" "
                        "stroke=\"#888\"/>\n",
                        kLeft, kTop, plot_w, plot_h);
  for (double x : x_ticks) {
    if (x < x0 - 1e-9 * x_step || x > x1 + 1e-9 * x_step) continue;
    absl::StrAppendFormat(&svg,
                          "<line x1=\"%.1f\" x2=\"%.1f\" y1=\"%.0f\" y2=\"%.0f\" stroke=\"#eee\"/>"
                          "<text x=\"%.1f\" y=\"%.0f\" text-anchor=\"middle\">%s</text>\n",
                          px(x), px(x), kTop, kTop + plot_h, px(x), kTop + plot_h + 13,
                          FormatTick(x, x_step));
  }
  for (double y : y_ticks) {
    absl::StrAppendFormat(&svg,
                          "<line x1=\"%.0f\" x2=\"%.0f\" y1=\"%.1f\" y2=\"%.1f\" stroke=\"#eee\"/>"
                          "<text x=\"%.0f\" y=\"%.1f\" text-anchor=\"end\">%s</text>\n",
                          kLeft, kLeft + plot_w, py(y), py(y), kLeft - 4, py(y) + 4,
                          FormatTick(y, y_step));
  }
  absl::StrAppendFormat(&svg, "<text x=\"%.1f\" y=\"%.0f\" text-anchor=\"middle\">%s</text>\n",
                        kLeft + plot_w / 2, kHeight - 6, HtmlEscape(x_label));
  absl::StrAppendFormat(&svg,
                        "<text x=\"12\" y=\"%.1f\" transform=\"rotate(-90 12 %.1f)\" "
                        "text-anchor=\"middle\">%s</text>\n",
                        kTop + plot_h / 2, kTop + plot_h / 2, HtmlEscape(y_label));
  for (const Series& raw_series : series) {
    const Series s = Thinned(raw_series);
    std::string path;
    bool pen_down = false;
    for (size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) {
        pen_down = false;
        continue;
      }
      absl::StrAppendFormat(&path, "%s%.1f %.1f ", pen_down ? "L" : "M", px(s.x[i]), py(s.y[i]));
      pen_down = true;
    }
    if (path.empty()) continue;
    absl::StrAppendFormat(&svg,
                          "<path class=\"series\" data-label=\"%s\" d=\"%s\" fill=\"none\" "
                          "stroke=\"%s\" stroke-width=\"%.1f\" stroke-opacity=\"0.85\"%s/>\n",
                          HtmlEscape(s.label), path, s.colour, s.width,
                          s.dashed ? " stroke-dasharray=\"5 3\"" : "");
  }
  return svg + "</svg>\n";
}

std::string FormatHtmlReport(const ReportContent& content) {
  const motion::Recording& input = *content.input;
  const motion::Recording* truth = content.truth;
  const std::vector<double> t = Times(input);
  const int K = input.frame_count();
  std::string html = absl::StrCat(
      "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>", HtmlEscape(content.title),
      "</title>\n<style>body{font-family:sans-serif;margin:1.5em;color:#222}"
      "table{border-collapse:collapse;margin-bottom:1em}"
      "td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}th{background:#eee}"
      "td.name{text-align:left}.row{display:flex;flex-wrap:wrap;gap:8px}"
      ".panel{border:1px solid #ddd;padding:2px}h3{margin:1em 0 .3em 0}</style>"
      "</head><body>\n<h1>",
      HtmlEscape(content.title), "</h1>\n");
  absl::StrAppend(&html, "<div id=\"summary\">\n", content.summary_html, "</div>\n");

  // The methods that get panels: everything but "raw" (the input itself).
  std::vector<std::pair<const ReportMethod*, std::string>> shown;
  for (size_t m = 0; m < content.methods.size(); ++m) {
    const ReportMethod& method = content.methods[m];
    if (method.name == "raw" || method.frames == nullptr ||
        static_cast<int>(method.frames->size()) != K) {
      continue;
    }
    shown.push_back({&method, kMethodColours[m % (sizeof(kMethodColours) / sizeof(char*))]});
  }
  absl::StrAppend(&html, "<p>Plots: ", HtmlEscape(content.spec), ", ", K, " frames, ",
                  HtmlEscape(input.skeleton.name()),
                  ". Each panel shows one method (colour) "
                  "against the raw input (grey)",
                  truth != nullptr ? " and the truth (black, dashed)"
                                   : "; the file has no truth, so none is drawn",
                  ".</p>\n");

  std::vector<Quantity> quantities;
  const motion::Recording& moving_source = truth != nullptr ? *truth : input;
  const int joint = MostMovingJoint(moving_source);
  {
    Quantity q;
    q.title = absl::StrCat(input.skeleton.joint_names()[joint], " height");
    q.y_label = "y (m)";
    q.of_refined = RefinedHeight;
    q.index = joint;
    for (const motion::Frame& f : input.frames)
      q.input.push_back(Present(f, joint) ? f.positions_m(1, joint) : kNaN);
    if (truth != nullptr) {
      for (const motion::Frame& f : truth->frames) q.truth.push_back(f.positions_m(1, joint));
    }
    quantities.push_back(std::move(q));
  }
  absl::StatusOr<angles::JointAngles> joint_angles =
      angles::JointAngles::Create(input.skeleton, {});
  if (joint_angles.ok()) {
    Eigen::VectorXd row(joint_angles->angle_count());
    std::vector<Quantity> angle_rows(joint_angles->angle_count());
    for (int a = 0; a < joint_angles->angle_count(); ++a) {
      angle_rows[a].title = joint_angles->definitions()[a].name;
      angle_rows[a].y_label = "degrees";
      angle_rows[a].of_refined = RefinedAngle;
      angle_rows[a].index = a;
    }
    for (const motion::Frame& f : input.frames) {
      joint_angles->Compute(f.positions_m, row);
      for (int a = 0; a < row.size(); ++a) angle_rows[a].input.push_back(row[a]);
    }
    if (truth != nullptr) {
      for (const motion::Frame& f : truth->frames) {
        joint_angles->Compute(f.positions_m, row);
        for (int a = 0; a < row.size(); ++a) angle_rows[a].truth.push_back(row[a]);
      }
    }
    for (Quantity& q : angle_rows) quantities.push_back(std::move(q));
  }
  for (int m : LimbBones(input.skeleton)) {
    const skeleton::Bone& bone = input.skeleton.bones()[m];
    Quantity q;
    q.title = absl::StrCat(bone.name, " length");
    q.y_label = "length (m)";
    q.of_refined = RefinedBone;
    q.index = m;
    for (const motion::Frame& f : input.frames) {
      q.input.push_back(
          Present(f, bone.parent) && Present(f, bone.child)
              ? (f.positions_m.col(bone.child) - f.positions_m.col(bone.parent)).norm()
              : kNaN);
    }
    if (truth != nullptr && truth->frame_count() > 0) {
      const Eigen::VectorXd lengths =
          motion::BoneLengths(truth->skeleton, truth->frames.front().positions_m);
      q.truth.assign(static_cast<size_t>(K), lengths[m]);
    }
    quantities.push_back(std::move(q));
  }

  if (shown.empty()) {
    html += "<p>No refined method to plot.</p>\n";
  }
  for (const Quantity& q : quantities) {
    if (shown.empty()) break;
    absl::StrAppend(&html, "<h3>", HtmlEscape(q.title), "</h3>\n<div class=\"row\">\n");
    for (const auto& [method, colour] : shown) {
      std::vector<Series> plot;
      plot.push_back(Series{"raw", t, q.input, kRawColour, false, 1.0});
      if (!q.truth.empty()) plot.push_back(Series{"truth", t, q.truth, kTruthColour, true, 1.2});
      Series refined{method->name, t, {}, colour, false, 1.6};
      for (const pipeline::RefinedFrame& f : *method->frames)
        refined.y.push_back(q.of_refined(f, q.index));
      plot.push_back(std::move(refined));
      absl::StrAppend(
          &html, "<div class=\"panel\">",
          SvgLinePlot(absl::StrCat(q.title, ": ", method->name), "time (s)", q.y_label, plot),
          "</div>\n");
    }
    html += "</div>\n";
  }
  html += "</body></html>\n";
  return html;
}

absl::Status WriteHtmlReport(const std::string& path, const EvalCase& first_case,
                             const std::vector<MethodResult>& results,
                             const std::vector<std::vector<pipeline::RefinedFrame>>& frames) {
  std::string summary = absl::StrCat(
      "<p>The clean recording is the truth; a noise model made the input the methods refined. "
      "Numbers pool every evaluated recording.</p>\n",
      "<h2>Bone lengths and joint positions (cm)</h2>\n<table><tr><th>method</th><th>bone "
      "RMSE</th><th>joint RMSE</th><th>Δ% vs raw</th><th>MPJPE</th><th>bone SD</th><th>angle "
      "RMSE (°)</th><th>µs/frame</th></tr>\n");
  for (const MethodResult& r : results) {
    absl::StrAppendFormat(
        &summary,
        "<tr><td class=\"name\">%s%s</td><td>%.2f</td><td>%.2f</td><td>%.1f</td>"
        "<td>%.2f</td><td>%.2f</td><td>%.2f</td><td>%.1f</td></tr>\n",
        HtmlEscape(r.method), r.lag_ms > 0 ? absl::StrCat(" (lag ", r.lag_ms, " ms)") : "",
        100 * r.bone_rmse_m, 100 * r.joint_rmse_m,
        100 * (r.raw_joint_rmse_m - r.joint_rmse_m) / r.raw_joint_rmse_m, 100 * r.mpjpe_m,
        100 * r.bone_sd_m, r.angle_mean_rmse_deg, r.us_per_frame);
  }
  summary += "</table>\n";
  if (!results.empty() && !results.front().angle_names.empty()) {
    summary += "<h2>Joint-angle RMSE (°)</h2>\n<table><tr><th>angle</th>";
    for (const MethodResult& r : results)
      absl::StrAppend(&summary, "<th>", HtmlEscape(r.method), "</th>");
    summary += "</tr>\n";
    for (size_t a = 0; a < results.front().angle_names.size(); ++a) {
      absl::StrAppend(&summary, "<tr><td class=\"name\">",
                      HtmlEscape(results.front().angle_names[a]), "</td>");
      for (const MethodResult& r : results)
        absl::StrAppendFormat(&summary, "<td>%.2f</td>", r.angle_rmse_deg[a]);
      summary += "</tr>\n";
    }
    summary += "</table>\n";
  }
  ReportContent content;
  content.title = "mocap-refine evaluation";
  content.spec = first_case.spec;
  content.input = &first_case.noisy;
  content.truth = &first_case.clean;
  content.summary_html = std::move(summary);
  for (size_t m = 0; m < results.size() && m < frames.size(); ++m)
    content.methods.push_back({results[m].method, &frames[m]});
  return io::WriteTextFile(path, FormatHtmlReport(content));
}

}  // namespace mocap::cli
