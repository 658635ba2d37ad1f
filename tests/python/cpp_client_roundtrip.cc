// The C++ client (client/client.h) on a request file: the reference the Python package is
// tested and benchmarked against. Reads a serialized SmoothRequest, smooths it `--repeat` times
// with posefair::Client, writes the last SmoothResponse, and prints one JSON line with the
// median and fastest seconds per call (from request in memory to response in memory).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "absl/flags/flag.h"
#include "absl/flags/parse.h"
#include "client/client.h"
#include "posefair/v1/posefair.pb.h"

ABSL_FLAG(std::string, target, "", "The server, host:port");
ABSL_FLAG(std::string, request, "", "A serialized posefair.v1.SmoothRequest");
ABSL_FLAG(std::string, response, "", "Where to write the serialized SmoothResponse");
ABSL_FLAG(int, repeat, 1, "Calls to time");
ABSL_FLAG(std::string, token, "", "Bearer token");

int main(int argc, char** argv) {
  absl::ParseCommandLine(argc, argv);
  posefair::v1::SmoothRequest request;
  std::ifstream in(absl::GetFlag(FLAGS_request), std::ios::binary);
  if (!request.ParseFromIstream(&in)) {
    std::fprintf(stderr, "cannot read a SmoothRequest from %s\n",
                 absl::GetFlag(FLAGS_request).c_str());
    return 2;
  }
  const std::vector<posefair::v1::Track> tracks(request.tracks().begin(), request.tracks().end());
  posefair::Client client(posefair::CreateServiceChannel(absl::GetFlag(FLAGS_target)),
                          absl::GetFlag(FLAGS_token));
  std::vector<double> seconds;
  absl::StatusOr<posefair::v1::SmoothResponse> response;
  for (int k = 0; k < std::max(1, absl::GetFlag(FLAGS_repeat)); ++k) {
    const auto start = std::chrono::steady_clock::now();
    response = client.Smooth(tracks, request.options());
    seconds.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    if (!response.ok()) {
      std::fprintf(stderr, "%s\n", response.status().ToString().c_str());
      return 1;
    }
  }
  std::ofstream out(absl::GetFlag(FLAGS_response), std::ios::binary);
  if (!response->SerializeToOstream(&out)) return 2;
  std::sort(seconds.begin(), seconds.end());
  std::printf("{\"median_seconds\": %.9g, \"fastest_seconds\": %.9g}\n",
              seconds[seconds.size() / 2], seconds.front());
  return 0;
}
