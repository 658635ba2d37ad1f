// Seed corpora for the fuzzers from real tracker files: each file's first lines as a
// trajectory seed, and its first frames as a SmoothRequest and as a StreamRequest.
// Usage: make_seeds OUT_DIR FILE...
#include <fstream>
#include <sstream>
#include <string>

#include "client/trajectory_file.h"
#include "posefair/v1/posefair.pb.h"

int main(int argc, char** argv) {
  if (argc < 3) return 2;
  const std::string out = argv[1];
  for (int i = 2; i < argc; ++i) {
    std::ifstream in(argv[i], std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    const std::string text = ss.str().substr(0, 4096);
    std::ofstream(out + "/trajectory/seed" + std::to_string(i), std::ios::binary) << text;
    absl::StatusOr<posefair::TrajectoryFile> file = posefair::ParseTrajectory(ss.str());
    if (!file.ok()) continue;
    posefair::v1::Track track;
    track.set_name("seed");
    const size_t n = std::min<size_t>(file->time.size(), 300);
    track.mutable_time()->Add(file->time.begin(), file->time.begin() + n);
    if (!file->position.empty()) {
      track.mutable_position()->Add(file->position.begin(), file->position.begin() + 3 * n);
    }
    if (!file->orientation.empty()) {
      track.mutable_orientation()->Add(file->orientation.begin(), file->orientation.begin() + 4 * n);
    }
    posefair::v1::SmoothRequest request;
    *request.add_tracks() = track;
    request.mutable_options()->set_position_cutoff_hz(5);
    std::ofstream(out + "/request/seed" + std::to_string(i), std::ios::binary)
        << request.SerializeAsString();
    posefair::v1::StreamRequest stream;
    stream.mutable_config()->set_lag_seconds(0.05);
    *stream.add_frames() = track;
    std::ofstream(out + "/stream/seed" + std::to_string(i), std::ios::binary)
        << stream.SerializeAsString();
    // Automatic strength with a short lag: the weight choice and the window's free past.
    stream.mutable_config()->set_lag_seconds(0.01);
    stream.mutable_config()->mutable_options()->set_automatic(true);
    std::ofstream(out + "/stream/auto" + std::to_string(i), std::ios::binary)
        << stream.SerializeAsString();
  }
  return 0;
}
