// posefair: the command-line client. `posefair smooth` fairs a tracker file through the service
// (an in-process server by default, so one command works on a fresh machine; or --server).
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "client/client.h"
#include "client/trajectory_file.h"
#include "google/protobuf/util/json_util.h"
#include "grpcpp/grpcpp.h"
#include "grpcpp/health_check_service_interface.h"
#include "server/motion_smoother_service.h"
#include "server/worker_pool.h"

namespace posefair {
namespace {

constexpr char kUsage[] =
    "usage:\n"
    "  posefair smooth INPUT [-o OUTPUT] [--format tum|euroc|csv] [--alpha A] [--beta B]\n"
    "                  [--position-cutoff HZ] [--orientation-cutoff HZ]\n"
    "                  [--method exact|gradient-descent] [--output-sign continuous|match-input]\n"
    "                  [--server HOST:PORT] [--report FILE]\n"
    "  posefair health --server HOST:PORT\n"
    "INPUT: TUM (timestamp tx ty tz qx qy qz qw), EuRoC ground-truth CSV (ns timestamps,\n"
    "scalar first, extra columns kept) or CSV with a header naming time, x,y,z and/or\n"
    "qw,qx,qy,qz; detected when --format is not given. Without --server the service runs in\n"
    "this process. The output, in the input's format, keeps every frame, the timestamps as\n"
    "written, comments and other columns; a summary goes to stderr and --report writes the\n"
    "diagnostics as JSON.\n";

// Arguments as `--name value`, `--name=value` or `-o value`, plus positionals. Hand-written
// because Abseil flags cannot have dashes in their names, and these are the documented ones.
struct Args {
  std::vector<std::string> positional;
  std::map<std::string, std::string> named;
  std::string error;
};

Args Parse(int argc, char** argv) {
  static const char* kNamed[] = {"o",      "format", "alpha",       "beta",   "position-cutoff",
                                 "orientation-cutoff", "method", "output-sign", "server",
                                 "report"};
  Args a;
  for (int i = 2; i < argc; ++i) {
    std::string arg = argv[i];
    if (arg.size() < 2 || arg[0] != '-') {
      a.positional.push_back(arg);
      continue;
    }
    std::string name = arg.substr(arg[1] == '-' ? 2 : 1), value;
    const size_t eq = name.find('=');
    bool inline_value = eq != std::string::npos;
    if (inline_value) {
      value = name.substr(eq + 1);
      name = name.substr(0, eq);
    }
    bool known = false;
    for (const char* k : kNamed) known = known || name == k;
    if (!known) {
      a.error = absl::StrCat("unknown option ", arg);
      return a;
    }
    if (!inline_value) {
      if (i + 1 >= argc) {
        a.error = absl::StrCat("option ", arg, " needs a value");
        return a;
      }
      value = argv[++i];
    }
    a.named[name] = value;
  }
  return a;
}

std::optional<std::string> Get(const Args& a, const std::string& name) {
  auto it = a.named.find(name);
  if (it == a.named.end()) return std::nullopt;
  return it->second;
}

int Fail(const std::string& message, int code = 1) {
  std::fprintf(stderr, "posefair: %s\n", message.c_str());
  return code;
}

// Reads a number option into `set`; false (with a message) if it is not a number.
template <typename Set>
bool NumberOption(const Args& a, const std::string& name, Set set) {
  const std::optional<std::string> v = Get(a, name);
  if (!v) return true;
  double d;
  if (!absl::SimpleAtod(*v, &d)) {
    Fail(absl::StrCat("--", name, ": '", *v, "' is not a number"), 2);
    return false;
  }
  set(d);
  return true;
}

// Reads an option whose value is one of `choices` into `set`; false (with a message) otherwise.
template <typename E, typename Set>
bool EnumOption(const Args& a, const std::string& name,
                std::initializer_list<std::pair<const char*, E>> choices, Set set) {
  const std::optional<std::string> v = Get(a, name);
  if (!v) return true;
  std::string names;
  for (const auto& [text, value] : choices) {
    if (*v == text) {
      set(value);
      return true;
    }
    absl::StrAppend(&names, names.empty() ? "" : " or ", text);
  }
  Fail(absl::StrCat("--", name, " ", *v, ": use ", names), 2);
  return false;
}

std::string Basename(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

void PrintSummary(const v1::TrackDiagnostics& d) {
  constexpr double kDeg = 180.0 / 3.14159265358979323846;
  std::fprintf(stderr, "%s: %lld frames (%lld instants), %d input sign flips, %.1f ms\n",
               d.name().c_str(), static_cast<long long>(d.frames()),
               static_cast<long long>(d.instants()), d.input_sign_flips(),
               d.solve_seconds() * 1e3);
  if (d.has_position()) {
    const v1::CurveDiagnostics& c = d.position();
    std::fprintf(stderr,
                 "  position:    cutoff %.2f Hz, correction rms %.3f mm, max %.3f mm, energy "
                 "%.4g -> %.4g\n",
                 c.cutoff_hz(), c.rms_correction() * 1e3, c.max_correction() * 1e3,
                 c.energy_before(), c.energy_after());
  }
  if (d.has_orientation()) {
    const v1::CurveDiagnostics& c = d.orientation();
    std::fprintf(stderr,
                 "  orientation: cutoff %.2f Hz, correction rms %.3f deg, max %.3f deg, energy "
                 "%.4g -> %.4g, %d iterations, converged %s\n",
                 c.cutoff_hz(), c.rms_correction() * kDeg, c.max_correction() * kDeg,
                 c.energy_before(), c.energy_after(), c.iterations(),
                 c.converged() ? "yes" : "NO");
  }
}

int SmoothCommand(const Args& a) {
  if (a.positional.size() != 1) return Fail(absl::StrCat("smooth takes one INPUT\n", kUsage), 2);
  const std::string input = a.positional[0];
  std::optional<FileFormat> format;
  if (const auto f = Get(a, "format")) {
    absl::StatusOr<FileFormat> parsed = FormatFromName(*f);
    if (!parsed.ok()) return Fail(absl::StrCat("--format: ", parsed.status().message()), 2);
    format = *parsed;
  }
  v1::SmoothingOptions options;
  if (!NumberOption(a, "alpha", [&](double v) { options.set_alpha(v); }) ||
      !NumberOption(a, "beta", [&](double v) { options.set_beta(v); }) ||
      !NumberOption(a, "position-cutoff", [&](double v) { options.set_position_cutoff_hz(v); }) ||
      !NumberOption(a, "orientation-cutoff",
                    [&](double v) { options.set_orientation_cutoff_hz(v); })) {
    return 2;
  }
  if (!EnumOption<v1::Method>(a, "method",
                              {{"exact", v1::METHOD_EXACT},
                               {"gradient-descent", v1::METHOD_GRADIENT_DESCENT}},
                              [&](v1::Method m) { options.set_method(m); }) ||
      !EnumOption<v1::OutputSign>(a, "output-sign",
                                  {{"continuous", v1::OUTPUT_SIGN_CONTINUOUS},
                                   {"match-input", v1::OUTPUT_SIGN_MATCH_INPUT}},
                                  [&](v1::OutputSign o) { options.set_output_sign(o); })) {
    return 2;
  }

  absl::StatusOr<TrajectoryFile> trajectory = ReadTrajectoryFile(input, format);
  if (!trajectory.ok()) return Fail(absl::StrCat(input, ": ", trajectory.status().message()));
  if (trajectory->time.empty()) return Fail(absl::StrCat(input, ": no frames"));
  v1::Track track;
  track.set_name(Basename(input));
  track.mutable_time()->Add(trajectory->time.begin(), trajectory->time.end());
  track.mutable_position()->Add(trajectory->position.begin(), trajectory->position.end());
  track.mutable_orientation()->Add(trajectory->orientation.begin(),
                                   trajectory->orientation.end());

  // The in-process server is the same service behind the same client code as a remote one.
  std::unique_ptr<WorkerPool> pool;
  std::unique_ptr<MotionSmootherService> service;
  std::unique_ptr<grpc::Server> server;
  std::shared_ptr<grpc::Channel> channel;
  if (const auto target = Get(a, "server")) {
    channel = grpc::CreateChannel(*target, grpc::InsecureChannelCredentials());
  } else {
    pool = std::make_unique<WorkerPool>(1);
    service = std::make_unique<MotionSmootherService>(*pool, ServiceLimits());
    grpc::ServerBuilder builder;
    builder.RegisterService(service.get());
    server = builder.BuildAndStart();
    if (server == nullptr) return Fail("cannot start the in-process service");
    channel = server->InProcessChannel(grpc::ChannelArguments());
  }
  Client client(channel);
  absl::StatusOr<v1::SmoothResponse> response = client.Smooth({track}, options);
  if (!response.ok()) {
    return Fail(absl::StrCat(input, ": ", absl::StatusCodeToString(response.status().code()),
                             ": ", response.status().message()));
  }
  const v1::Track& out = response->tracks(0);
  const std::string text = FormatTrajectory(
      *trajectory, absl::MakeConstSpan(out.position().data(), out.position_size()),
      absl::MakeConstSpan(out.orientation().data(), out.orientation_size()));
  if (const auto o = Get(a, "o")) {
    std::ofstream file(*o, std::ios::binary);
    file << text;
    if (!file) return Fail(absl::StrCat("cannot write ", *o));
  } else {
    std::fwrite(text.data(), 1, text.size(), stdout);
  }
  for (const v1::TrackDiagnostics& d : response->diagnostics()) PrintSummary(d);
  if (const auto report = Get(a, "report")) {
    v1::SmoothResponse diagnostics;
    *diagnostics.mutable_diagnostics() = response->diagnostics();
    std::string json;
    google::protobuf::util::JsonPrintOptions print;
    print.add_whitespace = true;
    if (!google::protobuf::util::MessageToJsonString(diagnostics, &json, print).ok()) {
      return Fail("cannot encode the report");
    }
    std::ofstream file(*report, std::ios::binary);
    file << json;
    if (!file) return Fail(absl::StrCat("cannot write ", *report));
  }
  return 0;
}

int HealthCommand(const Args& a) {
  const auto target = Get(a, "server");
  if (!target) return Fail(absl::StrCat("health needs --server HOST:PORT\n", kUsage), 2);
  const absl::Status s = CheckHealth(
      grpc::CreateChannel(*target, grpc::InsecureChannelCredentials()), absl::Seconds(5));
  if (!s.ok()) return Fail(absl::StrCat(*target, ": ", s.message()));
  std::fprintf(stderr, "%s: SERVING\n", target->c_str());
  return 0;
}

}  // namespace
}  // namespace posefair

int main(int argc, char** argv) {
  using namespace posefair;
  if (argc < 2 || std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h") {
    std::fputs(kUsage, argc < 2 ? stderr : stdout);
    return argc < 2 ? 2 : 0;
  }
  const Args args = Parse(argc, argv);
  if (!args.error.empty()) return Fail(absl::StrCat(args.error, "\n", kUsage), 2);
  const std::string command = argv[1];
  if (command == "smooth") return SmoothCommand(args);
  if (command == "health") return HealthCommand(args);
  return Fail(absl::StrCat("unknown command ", command, "\n", kUsage), 2);
}
