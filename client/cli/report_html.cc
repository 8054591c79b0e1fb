#include "client/cli/report_html.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/angles/joint_angles.h"

namespace mocap::cli {
namespace {

constexpr const char* kColours[] = {"#222222", "#d62728", "#1f77b4", "#2ca02c", "#ff7f0e",
                                    "#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22"};

std::string Escape(const std::string& text) {
  std::string out;
  for (const char c : text) {
    if (c == '<')
      out += "&lt;";
    else if (c == '>')
      out += "&gt;";
    else if (c == '&')
      out += "&amp;";
    else
      out += c;
  }
  return out;
}

std::vector<double> Times(const motion::Recording& recording) {
  std::vector<double> t;
  for (const motion::Frame& frame : recording.frames) {
    t.push_back((frame.capture_time_us - recording.frames.front().capture_time_us) * 1e-6);
  }
  return t;
}

// The joint that moves most in the truth (largest vertical range): the most
// telling trajectory to plot.
int MostMovingJoint(const motion::Recording& truth) {
  int best = 0;
  double best_range = -1;
  for (int j = 0; j < truth.skeleton.joint_count(); ++j) {
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (const motion::Frame& f : truth.frames) {
      lo = std::min(lo, f.positions_m(1, j));
      hi = std::max(hi, f.positions_m(1, j));
    }
    if (hi - lo > best_range) {
      best_range = hi - lo;
      best = j;
    }
  }
  return best;
}

}  // namespace

std::string SvgLinePlot(const std::string& title, const std::string& x_label,
                        const std::string& y_label, const std::vector<Series>& series) {
  constexpr double kWidth = 760, kHeight = 300, kLeft = 60, kRight = 150, kTop = 30, kBottom = 40;
  double x_lo = std::numeric_limits<double>::infinity(), x_hi = -x_lo, y_lo = x_lo, y_hi = -x_lo;
  for (const Series& s : series) {
    for (size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      x_lo = std::min(x_lo, s.x[i]);
      x_hi = std::max(x_hi, s.x[i]);
      y_lo = std::min(y_lo, s.y[i]);
      y_hi = std::max(y_hi, s.y[i]);
    }
  }
  if (!(x_hi > x_lo)) x_hi = x_lo + 1;
  if (!(y_hi > y_lo)) y_hi = y_lo + 1;
  const double pad = 0.05 * (y_hi - y_lo);
  y_lo -= pad;
  y_hi += pad;
  const auto px = [&](double x) {
    return kLeft + (x - x_lo) / (x_hi - x_lo) * (kWidth - kLeft - kRight);
  };
  const auto py = [&](double y) {
    return kHeight - kBottom - (y - y_lo) / (y_hi - y_lo) * (kHeight - kTop - kBottom);
  };
  std::string svg = absl::StrFormat(
      "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"%.0f\" height=\"%.0f\" "
      "font-family=\"sans-serif\" font-size=\"11\">\n<text x=\"%.0f\" y=\"18\" "
      "font-size=\"13\">%s</text>\n",
      kWidth, kHeight, kLeft, Escape(title));
  absl::StrAppendFormat(&svg,
                        "<rect x=\"%.0f\" y=\"%.0f\" width=\"%.0f\" height=\"%.0f\" fill=\"none\" "
                        "stroke=\"#999\"/>\n",
                        kLeft, kTop, kWidth - kLeft - kRight, kHeight - kTop - kBottom);
  for (int tick = 0; tick <= 4; ++tick) {
    const double x = x_lo + tick * (x_hi - x_lo) / 4, y = y_lo + tick * (y_hi - y_lo) / 4;
    absl::StrAppendFormat(&svg, "<text x=\"%.1f\" y=\"%.1f\" text-anchor=\"middle\">%.3g</text>\n",
                          px(x), kHeight - kBottom + 14, x);
    absl::StrAppendFormat(&svg, "<text x=\"%.1f\" y=\"%.1f\" text-anchor=\"end\">%.3g</text>\n",
                          kLeft - 4, py(y) + 4, y);
  }
  absl::StrAppendFormat(&svg, "<text x=\"%.1f\" y=\"%.1f\" text-anchor=\"middle\">%s</text>\n",
                        (kLeft + kWidth - kRight) / 2, kHeight - 6, Escape(x_label));
  absl::StrAppendFormat(&svg,
                        "<text x=\"12\" y=\"%.1f\" transform=\"rotate(-90 12 %.1f)\" "
                        "text-anchor=\"middle\">%s</text>\n",
                        (kTop + kHeight - kBottom) / 2, (kTop + kHeight - kBottom) / 2,
                        Escape(y_label));
  for (size_t s = 0; s < series.size(); ++s) {
    const char* colour = kColours[s % (sizeof(kColours) / sizeof(kColours[0]))];
    std::string path;
    bool pen_down = false;
    for (size_t i = 0; i < series[s].x.size(); ++i) {
      if (!std::isfinite(series[s].x[i]) || !std::isfinite(series[s].y[i])) {
        pen_down = false;
        continue;
      }
      absl::StrAppendFormat(&path, "%s%.1f %.1f ", pen_down ? "L" : "M", px(series[s].x[i]),
                            py(series[s].y[i]));
      pen_down = true;
    }
    absl::StrAppendFormat(
        &svg, "<path d=\"%s\" fill=\"none\" stroke=\"%s\" stroke-width=\"1.2\"/>\n", path, colour);
    absl::StrAppendFormat(
        &svg,
        "<line x1=\"%.0f\" x2=\"%.0f\" y1=\"%.0f\" y2=\"%.0f\" stroke=\"%s\" stroke-width=\"2\"/>",
        kWidth - kRight + 10, kWidth - kRight + 28, kTop + 8 + 14.0 * s, kTop + 8 + 14.0 * s,
        colour);
    absl::StrAppendFormat(&svg, "<text x=\"%.0f\" y=\"%.0f\">%s</text>\n", kWidth - kRight + 32,
                          kTop + 12 + 14.0 * s, Escape(series[s].label));
  }
  return svg + "</svg>\n";
}

absl::Status WriteHtmlReport(const std::string& path, const EvalCase& first_case,
                             const std::vector<MethodResult>& results,
                             const std::vector<std::vector<pipeline::RefinedFrame>>& frames) {
  const motion::Recording& truth = first_case.clean;
  const std::vector<double> t = Times(truth);
  std::string html =
      "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>mocap-refine "
      "evaluation</title>\n"
      "<style>body{font-family:sans-serif;margin:2em}table{border-collapse:collapse}"
      "td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}th{background:#eee}</style>"
      "</head><body>\n<h1>mocap-refine evaluation</h1>\n";
  absl::StrAppend(&html, "<p>Plots: ", Escape(first_case.spec), ", ", truth.frame_count(),
                  " frames.</p>\n");
  absl::StrAppend(
      &html,
      "<h2>Bone lengths and joint positions (cm)</h2>\n<table><tr><th>method</th><th>bone RMSE</th>"
      "<th>joint RMSE</th><th>Δ% vs raw</th><th>MPJPE</th><th>bone SD</th><th>angle RMSE (°)</th>"
      "<th>µs/frame</th></tr>\n");
  for (const MethodResult& r : results) {
    absl::StrAppendFormat(
        &html,
        "<tr><td style=\"text-align:left\">%s%s</td><td>%.2f</td><td>%.2f</td><td>%.1f</td>"
        "<td>%.2f</td><td>%.2f</td><td>%.2f</td><td>%.1f</td></tr>\n",
        Escape(r.method), r.lag_ms > 0 ? absl::StrCat(" (lag ", r.lag_ms, " ms)") : "",
        100 * r.bone_rmse_m, 100 * r.joint_rmse_m,
        100 * (r.raw_joint_rmse_m - r.joint_rmse_m) / r.raw_joint_rmse_m, 100 * r.mpjpe_m,
        100 * r.bone_sd_m, r.angle_mean_rmse_deg, r.us_per_frame);
  }
  html += "</table>\n";
  if (!results.empty() && !results.front().angle_names.empty()) {
    html += "<h2>Joint-angle RMSE (°)</h2>\n<table><tr><th>angle</th>";
    for (const MethodResult& r : results) absl::StrAppend(&html, "<th>", Escape(r.method), "</th>");
    html += "</tr>\n";
    for (size_t a = 0; a < results.front().angle_names.size(); ++a) {
      absl::StrAppend(&html, "<tr><td style=\"text-align:left\">", results.front().angle_names[a],
                      "</td>");
      for (const MethodResult& r : results)
        absl::StrAppendFormat(&html, "<td>%.2f</td>", r.angle_rmse_deg[a]);
      html += "</tr>\n";
    }
    html += "</table>\n";
  }

  // A joint's vertical trajectory: raw input, truth, each method.
  const int joint = MostMovingJoint(truth);
  std::vector<Series> trajectory;
  Series raw{"raw input", t, {}}, clean{"truth", t, {}};
  for (int k = 0; k < truth.frame_count(); ++k) {
    raw.y.push_back(first_case.noisy.frames[k].positions_m(1, joint));
    clean.y.push_back(truth.frames[k].positions_m(1, joint));
  }
  trajectory.push_back(raw);
  trajectory.push_back(clean);
  for (size_t m = 0; m < results.size(); ++m) {
    Series s{results[m].method, t, {}};
    for (const pipeline::RefinedFrame& f : frames[m]) s.y.push_back(f.positions_m(1, joint));
    trajectory.push_back(std::move(s));
  }
  absl::StrAppend(&html, "<h2>Trajectory</h2>\n",
                  SvgLinePlot(absl::StrCat(truth.skeleton.joint_names()[joint], " height"),
                              "time (s)", "y (m)", trajectory));

  // Every angle over time.
  absl::StatusOr<angles::JointAngles> joint_angles =
      angles::JointAngles::Create(truth.skeleton, {});
  if (joint_angles.ok()) {
    html += "<h2>Joint angles</h2>\n";
    for (int a = 0; a < joint_angles->angle_count(); ++a) {
      std::vector<Series> plot;
      Series truth_angle{"truth", t, {}};
      for (int k = 0; k < truth.frame_count(); ++k)
        truth_angle.y.push_back(first_case.true_angles_deg(k, a));
      plot.push_back(truth_angle);
      for (size_t m = 0; m < results.size(); ++m) {
        Series s{results[m].method, t, {}};
        for (const pipeline::RefinedFrame& f : frames[m]) s.y.push_back(f.angles_deg[a]);
        plot.push_back(std::move(s));
      }
      absl::StrAppend(
          &html, SvgLinePlot(joint_angles->definitions()[a].name, "time (s)", "degrees", plot));
    }
  }

  // Bone lengths over time: the first bone of the skeleton and its truth.
  html += "<h2>Bone lengths</h2>\n";
  for (int m = 0; m < std::min(3, truth.skeleton.bone_count()); ++m) {
    std::vector<Series> plot;
    plot.push_back(
        Series{"truth", t, std::vector<double>(t.size(), first_case.true_bone_lengths_m[m])});
    for (size_t r = 0; r < results.size(); ++r) {
      Series s{results[r].method, t, {}};
      for (const pipeline::RefinedFrame& f : frames[r]) s.y.push_back(f.bone_lengths_m[m]);
      plot.push_back(std::move(s));
    }
    absl::StrAppend(&html,
                    SvgLinePlot(truth.skeleton.bones()[m].name, "time (s)", "length (m)", plot));
  }
  html += "</body></html>\n";
  std::ofstream file(path);
  if (!file) return absl::InternalError(absl::StrCat("cannot write ", path));
  file << html;
  return file ? absl::OkStatus() : absl::InternalError(absl::StrCat("cannot write ", path));
}

}  // namespace mocap::cli
