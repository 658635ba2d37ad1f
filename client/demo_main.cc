// posefair_demo: smooths a TUM trajectory with the core and prints the summary; the main job
// until the service and its CLI exist.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>

#include "client/tum_format.h"
#include "core/smoother.h"

int main(int argc, char** argv) {
  const std::string input = argc > 1 ? argv[1] : "data/freiburg1_xyz-groundtruth.txt";
  const std::string output = argc > 2 ? argv[2] : "";
  absl::StatusOr<posefair::TumTrajectory> in = posefair::ReadTumFile(input);
  if (!in.ok()) {
    std::fprintf(stderr, "posefair_demo: %s\n", in.status().ToString().c_str());
    return 1;
  }
  posefair::TumTrajectory out = *in;
  const posefair::TrackView view{in->time, in->position, in->orientation, {}};
  absl::StatusOr<posefair::TrackSummary> s = posefair::SmoothTrack(
      view, posefair::SmoothingOptions(),
      posefair::TrackOutput{absl::MakeSpan(out.position), absl::MakeSpan(out.orientation)});
  if (!s.ok()) {
    std::fprintf(stderr, "posefair_demo: %s: %s\n", input.c_str(), s.status().ToString().c_str());
    return 1;
  }
  constexpr double kDeg = 180.0 / 3.14159265358979323846;
  std::printf("%s: %lld frames (%lld instants), %lld input sign flips, %.2f ms\n", input.c_str(),
              static_cast<long long>(s->frames), static_cast<long long>(s->instants),
              static_cast<long long>(s->input_sign_flips), s->solve_seconds * 1e3);
  std::printf("  position:    cutoff %.2f Hz, correction rms %.3f mm max %.3f mm, energy %.4g -> %.4g\n",
              s->position.cutoff_hz, s->position.rms_correction * 1e3,
              s->position.max_correction * 1e3, s->position.energy_before,
              s->position.energy_after);
  std::printf("  orientation: cutoff %.2f Hz, correction rms %.3f deg max %.3f deg, energy %.4g -> %.4g, "
              "%d iterations, converged %s\n",
              s->orientation.cutoff_hz, s->orientation.rms_correction * kDeg,
              s->orientation.max_correction * kDeg, s->orientation.energy_before,
              s->orientation.energy_after, s->orientation.iterations,
              s->orientation.converged ? "yes" : "no");
  if (!output.empty()) {
    std::ofstream(output) << posefair::FormatTum(out);
    std::printf("  wrote %s\n", output.c_str());
  }
  return 0;
}
