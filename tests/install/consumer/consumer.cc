// Smooths a noisy circle with the installed core and checks the result came closer to it; also
// builds a client (no server needed) to show posefair::client links.
#include <cmath>
#include <cstdio>
#include <vector>

#include "client/client.h"
#include "core/batch/smoother.h"
#include "grpcpp/create_channel.h"

int main() {
  const int n = 500;
  std::vector<double> time(n), position(3 * n), clean(3 * n);
  for (int i = 0; i < n; ++i) {
    time[i] = 0.01 * i;
    clean[3 * i] = std::cos(time[i]);
    clean[3 * i + 1] = std::sin(time[i]);
    clean[3 * i + 2] = 0;
    for (int d = 0; d < 3; ++d) position[3 * i + d] = clean[3 * i + d] + 0.002 * std::sin(97.0 * i + d);
  }
  std::vector<double> out(3 * n);
  posefair::SmoothingOptions options;
  options.position_cutoff_hz = 2;
  const absl::StatusOr<posefair::TrackSummary> summary = posefair::SmoothTrack(
      posefair::TrackView{time, position, {}, {}, {}}, options,
      posefair::TrackOutput{absl::MakeSpan(out), {}});
  if (!summary.ok()) {
    std::fprintf(stderr, "SmoothTrack: %s\n", summary.status().ToString().c_str());
    return 1;
  }
  double before = 0, after = 0;
  for (int k = 0; k < 3 * n; ++k) {
    before += (position[k] - clean[k]) * (position[k] - clean[k]);
    after += (out[k] - clean[k]) * (out[k] - clean[k]);
  }
  posefair::Client client(grpc::CreateChannel("127.0.0.1:1", grpc::InsecureChannelCredentials()));
  std::printf("termination %s, squared error %.3g -> %.3g\n",
              posefair::TerminationTypeName(summary->position.termination), before, after);
  return summary->position.converged && after < 0.5 * before ? 0 : 1;
}
