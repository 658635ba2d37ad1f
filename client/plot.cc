// The gnuplot script and data for WritePlot, and running gnuplot on them.
#include "client/plot.h"

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <sstream>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_replace.h"
#include "core/numerics/quaternion.h"
#include "core/numerics/status_macros.h"

namespace posefair {
namespace {

constexpr double kDeg = 180.0 / 3.14159265358979323846;

// About two rows per pixel column of the 1400-pixel plot: more change nothing visible, and an
// SVG holds one element per drawn point (15 MB for 21k frames before this bound).
constexpr size_t kMaxDrawnRows = 3000;

bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// A gnuplot single-quoted string.
std::string Quoted(const std::string& s) {
  return "'" + absl::StrReplaceAll(s, {{"'", "''"}}) + "'";
}

// A shell single-quoted word.
std::string ShellQuoted(const std::string& s) {
  return "'" + absl::StrReplaceAll(s, {{"'", "'\\''"}}) + "'";
}

// Removes the scratch directory on every path out.
struct ScratchDir {
  std::string path;
  ~ScratchDir() {
    std::error_code ignored;
    if (!path.empty()) std::filesystem::remove_all(path, ignored);
  }
};

// The gnuplot terminal for the file's extension.
absl::StatusOr<std::string> TerminalFor(const std::string& path) {
  if (EndsWith(path, ".png"))
    return std::string("pngcairo noenhanced size 1400,1050 font 'sans,10'");
  if (EndsWith(path, ".svg"))
    return std::string("svg noenhanced size 1400,1050 dynamic font 'sans,10'");
  return absl::InvalidArgumentError(
      absl::StrCat("--plot ", path, ": the file must end in .png or .svg"));
}

// What the frames' table gives the rest of the plot.
struct FrameTable {
  std::vector<double> steps;  // time steps between frames
  std::vector<double> correction_mm, correction_deg;
  int64_t position_outliers = 0, orientation_outliers = 0;
};

// One row per frame. Columns: 1 t, 2-4 position in, 5-7 out, 8-11 quaternion in (signed like
// the output), 12-15 out, 16 correction mm, 17 correction deg, 18 position outlier,
// 19 orientation outlier.
absl::StatusOr<FrameTable> WriteFrames(const std::string& data_path, const PlotInput& in) {
  const size_t n = in.time.size();
  const bool has_position = !in.position_in.empty();
  const bool has_orientation = !in.orientation_in.empty();
  std::ofstream data(data_path);
  FrameTable table;
  table.correction_mm.resize(n);
  table.correction_deg.resize(n);
  for (size_t k = 0; k < n; ++k) {
    data << in.time[k] - in.time[0];
    double mm = 0, deg = 0;
    bool p_out = false, o_out = false;
    for (int d = 0; d < 3; ++d) data << ' ' << (has_position ? in.position_in[3 * k + d] : 0.0);
    for (int d = 0; d < 3; ++d) data << ' ' << (has_position ? in.position_out[3 * k + d] : 0.0);
    if (has_position) {
      double s = 0;
      for (int d = 0; d < 3; ++d) {
        s += std::pow(in.position_out[3 * k + d] - in.position_in[3 * k + d], 2);
      }
      const double scale = in.metres ? 1e3 : 1.0;
      mm = scale * std::sqrt(s);
      p_out = in.position_outlier_threshold > 0 && mm > scale * in.position_outlier_threshold;
    }
    Quat qi(1, 0, 0, 0), qo(1, 0, 0, 0);
    if (has_orientation) {
      qi = LoadQuat(&in.orientation_in[4 * k]).normalized();
      qo = LoadQuat(&in.orientation_out[4 * k]);
      if (qi.dot(qo) < 0) qi.coeffs() = -qi.coeffs();
      deg = kDeg * Log(qi.conjugate() * qo).norm();
      o_out = in.orientation_outlier_threshold > 0 && deg > kDeg * in.orientation_outlier_threshold;
    }
    data << ' ' << qi.w() << ' ' << qi.x() << ' ' << qi.y() << ' ' << qi.z() << ' ' << qo.w() << ' '
         << qo.x() << ' ' << qo.y() << ' ' << qo.z() << ' ' << mm << ' ' << deg << ' ' << p_out
         << ' ' << o_out << '\n';
    table.correction_mm[k] = mm;
    table.correction_deg[k] = deg;
    table.position_outliers += p_out;
    table.orientation_outliers += o_out;
    if (k > 0) table.steps.push_back(in.time[k] - in.time[k - 1]);
  }
  data.close();
  if (!data) return absl::InternalError("cannot write the plot's data");
  return table;
}

// The correction curves drawn from each stride's largest, so a spike is never thinned away.
absl::Status WritePeaks(const std::string& peaks_path, const PlotInput& in, const FrameTable& table,
                        size_t stride) {
  const size_t n = in.time.size();
  std::ofstream peaks(peaks_path);
  for (size_t begin = 0; begin < n; begin += stride) {
    const size_t end = std::min(n, begin + stride);
    auto peak = [begin, end](const std::vector<double>& v) {
      return std::max_element(v.begin() + begin, v.begin() + end) - v.begin();
    };
    const size_t mm = peak(table.correction_mm), deg = peak(table.correction_deg);
    peaks << in.time[mm] - in.time[0] << ' ' << table.correction_mm[mm] << ' '
          << in.time[deg] - in.time[0] << ' ' << table.correction_deg[deg] << '\n';
  }
  peaks.close();
  if (!peaks) return absl::InternalError("cannot write the plot's data");
  return absl::OkStatus();
}

// Gaps: steps beyond in.gap_seconds (or three times the median step), as gnuplot rectangles
// shaded in every panel; `count` receives how many.
std::string GapObjects(const PlotInput& in, const std::vector<double>& steps, int& count) {
  double gap = in.gap_seconds;
  if (gap <= 0 && !steps.empty()) {
    std::vector<double> sorted = steps;
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    gap = 3 * sorted[sorted.size() / 2];
  }
  std::ostringstream gaps;
  count = 0;
  for (size_t k = 0; k < steps.size(); ++k) {
    if (gap > 0 && steps[k] > gap) {
      gaps << "set object " << ++count << " rect from " << in.time[k] - in.time[0]
           << ", graph 0 to " << in.time[k + 1] - in.time[0]
           << ", graph 1 behind fc rgb '#e6d5f5' fs solid 0.8 noborder\n";
    }
  }
  return gaps.str();
}

// One panel: input columns from `first_in` as dots, output from `first_out` as lines.
void ComponentsPanel(std::ostringstream& gp, const std::string& data, const std::string& every,
                     const char* title, const char* ylabel,
                     std::initializer_list<const char*> names, int first_in, int first_out) {
  const char* colours[] = {"#d62728", "#2ca02c", "#1f77b4", "#9467bd"};
  gp << "set title '" << title << "'\nset ylabel '" << ylabel << "'\nplot ";
  int d = 0;
  for (const char* name : names) {
    gp << (d ? ", " : "") << data << every << " using 1:" << first_in + d << " with dots lc rgb '"
       << colours[d] << "' notitle, " << data << every << " using 1:" << first_out + d
       << " with lines lw 1.5 lc rgb '" << colours[d] << "' title '" << name << "'";
    ++d;
  }
  gp << "\n";
}

// The last panel: the correction per frame (peaks), outliers marked from every row.
void CorrectionPanel(std::ostringstream& gp, const std::string& data, const std::string& peaks,
                     const FrameTable& table, int gap_count, bool has_position,
                     bool has_orientation, const char* unit) {
  gp << "set title "
     << Quoted(absl::StrCat("correction per frame; outliers: ", table.position_outliers,
                            " position, ", table.orientation_outliers,
                            " orientation; gaps shaded: ", gap_count))
     << "\nset ylabel '" << unit << "'\nset y2label 'degrees'\nset y2tics\nset ytics nomirror\nplot ";
  std::vector<std::string> series;
  if (has_position) {
    series.push_back(
        absl::StrCat(peaks, " using 1:2 with lines lc rgb '#1f77b4' title 'position (", unit, ")'"));
    series.push_back(absl::StrCat(data,
                                  " using 1:($18 > 0 ? $16 : 1/0) with points pt 7 ps 0.8 lc rgb "
                                  "'#d62728' title 'position outlier'"));
  }
  if (has_orientation) {
    series.push_back(absl::StrCat(peaks,
                                  " using 3:4 axes x1y2 with lines lc rgb '#ff7f0e' title "
                                  "'orientation (deg)'"));
    series.push_back(absl::StrCat(data,
                                  " using 1:($19 > 0 ? $17 : 1/0) axes x1y2 with points pt 6 ps "
                                  "1.0 lc rgb '#8c564b' title 'orientation outlier'"));
  }
  for (size_t i = 0; i < series.size(); ++i) gp << (i ? ", " : "") << series[i];
  gp << "\n";
}

// Runs gnuplot on the script; its exit and its log decide the status.
absl::Status RunGnuplot(const PlotOptions& options, const std::string& script_path,
                        const std::string& log_path, const std::string& path) {
  const std::string command =
      absl::StrCat(ShellQuoted(options.gnuplot), " ", ShellQuoted(script_path), " > ",
                   ShellQuoted(log_path), " 2>&1");
  const int status = std::system(command.c_str());
  const int exit_code = status == -1 ? -1 : WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  if (exit_code == 127 || exit_code == 126) {
    return absl::FailedPreconditionError(
        absl::StrCat("--plot needs gnuplot, which could not be run (", options.gnuplot,
                     "); install it: apt-get install gnuplot-nox (Debian/Ubuntu)"));
  }
  if (exit_code != 0) {
    std::ifstream log(log_path);
    std::stringstream message;
    message << log.rdbuf();
    return absl::InternalError(
        absl::StrCat("gnuplot failed (exit ", exit_code, "): ", message.str()));
  }
  std::error_code ec;
  if (std::filesystem::file_size(path, ec) == 0 || ec) {
    return absl::InternalError(absl::StrCat("gnuplot wrote no image to ", path));
  }
  return absl::OkStatus();
}

}  // namespace

absl::Status WritePlot(const std::string& path, const PlotInput& in, const PlotOptions& options) {
  ASSIGN_OR_RETURN(const std::string terminal, TerminalFor(path));
  const size_t n = in.time.size();
  if (n == 0) return absl::InvalidArgumentError("nothing to plot: no frames");
  const bool has_position = !in.position_in.empty();
  const bool has_orientation = !in.orientation_in.empty();
  char dir_template[] = "/tmp/posefair-plot-XXXXXX";
  if (mkdtemp(dir_template) == nullptr) {
    return absl::InternalError("cannot create a scratch directory");
  }
  const ScratchDir scratch{dir_template};
  const std::string data_path = scratch.path + "/frames.dat";
  const std::string peaks_path = scratch.path + "/peaks.dat";
  const std::string script_path = scratch.path + "/plot.gp";
  ASSIGN_OR_RETURN(const FrameTable table, WriteFrames(data_path, in));
  // Curves are drawn from every stride-th row (kMaxDrawnRows at most); outlier marks use every
  // row.
  const size_t stride = (n + kMaxDrawnRows - 1) / kMaxDrawnRows;
  RETURN_IF_ERROR(WritePeaks(peaks_path, in, table, stride));
  int gap_count = 0;
  const std::string gaps = GapObjects(in, table.steps, gap_count);

  const std::string data = Quoted(data_path),
                    every = stride > 1 ? absl::StrCat(" every ", stride) : "";
  const int panels = (has_position ? 1 : 0) + (has_orientation ? 1 : 0) + 1;
  std::ostringstream gp;
  gp << "set terminal " << terminal << "\n"
     << "set output " << Quoted(path) << "\n"
     << "set datafile separator whitespace\n"
     << "set multiplot layout " << panels << ",1 title "
     << Quoted(absl::StrCat(in.title, ": input (dots) and posefair's output (lines)")) << "\n"
     << "set grid\nset key outside right top\nset xlabel 'time (s)'\n"
     << "set xrange [0:" << std::max(in.time[n - 1] - in.time[0], 1e-9) << "]\n"
     << gaps;
  if (has_position) {
    ComponentsPanel(gp, data, every, "position", in.metres ? "m" : "file units", {"x", "y", "z"}, 2,
                    5);
  }
  if (has_orientation) {
    ComponentsPanel(gp, data, every, "orientation (unit quaternion)", "", {"w", "x", "y", "z"}, 8,
                    12);
  }
  CorrectionPanel(gp, data, Quoted(peaks_path), table, gap_count, has_position, has_orientation,
                  in.metres ? "mm" : "file units");
  gp << "unset multiplot\n";
  {
    std::ofstream script(script_path);
    script << gp.str();
    if (!script) return absl::InternalError("cannot write the plot's script");
  }
  return RunGnuplot(options, script_path, scratch.path + "/gnuplot.log", path);
}

}  // namespace posefair
