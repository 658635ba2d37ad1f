// Before/after plots of one smoothed track (`posefair smooth --plot FILE`), drawn by gnuplot
// from a script and data file this writes: a kept plotting tool instead of hand-drawn images.
#ifndef POSEFAIR_CLIENT_PLOT_H_
#define POSEFAIR_CLIENT_PLOT_H_

#include <string>

#include "absl/status/status.h"
#include "absl/types/span.h"

namespace posefair {

struct PlotInput {
  std::string title;
  absl::Span<const double> time;         // s, per frame
  absl::Span<const double> position_in;  // 3 per frame, or empty
  absl::Span<const double> position_out;
  absl::Span<const double> orientation_in;  // 4 per frame (w, x, y, z), or empty
  absl::Span<const double> orientation_out;
  // Frames drawn as outliers: correction beyond these (m, rad); 0 marks none.
  double position_outlier_threshold = 0;
  double orientation_outlier_threshold = 0;
  // Steps longer than this are shaded as gaps (s); 0: three times the median step.
  double gap_seconds = 0;
  // Positions in metres (axes in m, corrections in mm); false: in the file's own units
  // (skeleton files), drawn unscaled.
  bool metres = true;
};

struct PlotOptions {
  // The gnuplot to run (a name looked up on PATH, or a path).
  std::string gnuplot = "gnuplot";
};

// Draws the three position components and the four quaternion components against time, input
// as dots and output as lines (the paper's figures), and the per-frame correction in mm and
// degrees with outliers and gaps marked, into `path`: PNG or SVG by its extension.
// InvalidArgument for another extension; FailedPrecondition naming the package when gnuplot
// cannot be run; Internal with gnuplot's message when it fails.
absl::Status WritePlot(const std::string& path, const PlotInput& input,
                       const PlotOptions& options = {});

}  // namespace posefair

#endif  // POSEFAIR_CLIENT_PLOT_H_
