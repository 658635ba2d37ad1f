// The CLI's shared parts (cli_support.h).
#include "client/cli_support.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <thread>

#include "absl/strings/str_format.h"
#include "absl/time/clock.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "client/client.h"
#include "client/file_io.h"
#include "client/status_line.h"
#include "google/protobuf/struct.pb.h"
#include "google/protobuf/util/json_util.h"

namespace posefair {

namespace {

// The options that take a value, and the switches (no value; "true" when given).
constexpr const char* kNamed[] = {
    "o", "format", "alpha", "beta", "position-cutoff", "orientation-cutoff", "method",
    "output-sign", "server", "report", "lag", "lag-frames", "window", "one-euro-min-cutoff",
    "one-euro-speed", "one-euro-orientation-speed", "one-euro-derivative-cutoff", "tls-ca",
    "tls-cert", "tls-key", "tls-server-name", "auth-token-file", "robust-loss", "max-gap", "plot",
    "tolerance", "max-iterations", "timeout", "times", "rate", "position-resolution",
    "orientation-resolution", "joint", "joints", "exclude-joints", "pin", "plot-joints", "jobs",
    "input-list", "share"};
constexpr const char* kSwitches[] = {"realtime", "invalid-as-missing", "automatic"};

// "-" is standard input as INPUT and standard output as -o (as with no -o).
void TakeStandardStreams(Args& a) {
  for (std::string& p : a.positional) {
    if (p == "-") p = "/dev/stdin";
  }
  if (auto o = a.named.find("o"); o != a.named.end() && o->second == "-") {
    a.named.erase(o);
    a.repeated.erase("o");
  }
}

}  // namespace

Args Parse(int argc, char** argv) {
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
    bool known = false, is_switch = false;
    for (const char* k : kNamed) known = known || name == k;
    for (const char* k : kSwitches) is_switch = is_switch || name == k;
    if (is_switch && !inline_value) {
      a.named[name] = "true";
      continue;
    }
    if (!known && !is_switch) {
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
    a.repeated[name].push_back(value);
  }
  TakeStandardStreams(a);
  return a;
}

std::optional<std::string> Get(const Args& a, const std::string& name) {
  auto it = a.named.find(name);
  if (it == a.named.end()) return std::nullopt;
  return it->second;
}

namespace {
thread_local MessageCapture* capture = nullptr;
}  // namespace

MessageCapture::MessageCapture() : outer_(capture) { capture = this; }
MessageCapture::~MessageCapture() { capture = outer_; }

namespace {
thread_local PhaseWatch* watch = nullptr;
}  // namespace

PhaseWatch::PhaseWatch() : since_(absl::ToUnixNanos(absl::Now())), outer_(watch) { watch = this; }
PhaseWatch::~PhaseWatch() { watch = outer_; }

void Phase(const char* name) {
  if (watch == nullptr) return;
  watch->since_.store(absl::ToUnixNanos(absl::Now()));
  watch->phase_.store(name);
}

void Say(const std::string& line) {
  if (capture != nullptr) {
    absl::StrAppend(&capture->text_, line, absl::EndsWith(line, "\n") ? "" : "\n");
    return;
  }
  PrintAboveStatus(absl::EndsWith(line, "\n") ? line : absl::StrCat(line, "\n"));
}

int Fail(const std::string& message, int code) {
  Say(absl::StrCat("posefair: ", message));
  return code;
}

bool OutputsSpareTheInput(const Args& a, const std::string& input) {
  for (const char* option : {"o", "report", "plot"}) {
    const std::optional<std::string> out = Get(a, option);
    std::error_code error;  // an output not there yet is not the input
    if (!out || !std::filesystem::is_regular_file(*out, error) ||
        !std::filesystem::equivalent(input, *out, error)) {
      continue;
    }
    Fail(absl::StrCat(option[1] ? "--" : "-", option, " ", *out, " is the input file",
                      input == "/dev/stdin" ? " (standard input)" : "",
                      ": writing it would lose the capture; name another output"),
         2);
    return false;
  }
  return true;
}

std::string Basename(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

// "CONVERGENCE", or the reason and its one-line message when the solve stopped otherwise.
std::string Termination(const v1::CurveDiagnostics& c) {
  const std::string name(absl::StripPrefix(v1::Termination_Name(c.termination()), "TERMINATION_"));
  if (c.termination() == v1::TERMINATION_CONVERGENCE) return name;
  return absl::StrCat(name, " (", c.termination_message(), ")");
}

// Where the curve's weight came from, in words: never "as asked" for a weight no one named.
std::string WeightSource(const v1::CurveDiagnostics& c) {
  std::string source;
  switch (c.weight_choice()) {
    case v1::WEIGHT_CHOICE_AUTOMATIC:
      source = "automatic (GCV)";
      if (c.search_bound() == v1::SEARCH_BOUND_HIGHEST_CUTOFF) {
        absl::StrAppend(&source, absl::StrFormat(" at the search's highest cutoff (%.2f Hz): the "
                                                 "data asks for no more smoothing than that",
                                                 c.search_highest_cutoff_hz()));
      } else if (c.search_bound() == v1::SEARCH_BOUND_LOWEST_CUTOFF) {
        absl::StrAppend(&source, absl::StrFormat(" at the search's lowest cutoff (%.3f Hz): the "
                                                 "data asks for more smoothing than that",
                                                 c.search_lowest_cutoff_hz()));
      }
      break;
    case v1::WEIGHT_CHOICE_DEFAULT:
      source = "default (too few instants to choose from the data)";
      break;
    default:
      source = "as asked";
  }
  if (c.weight_choice() != v1::WEIGHT_CHOICE_DEFAULT && c.default_pieces() > 0) {
    absl::StrAppend(&source, " (", c.default_pieces(),
                    " short pieces at the default cutoff)");
  }
  return source;
}

// Median steps beyond these (seconds) are no tracker's: times in another unit, most likely
// nanoseconds or microseconds since the epoch (a step of 1e6 s), which PrintSummary warns of.
constexpr double kLongestPlausibleStep = 10;
constexpr double kShortestPlausibleStep = 1e-6;

void PrintSummary(const v1::TrackDiagnostics& d) {
  constexpr double kDeg = 180.0 / 3.14159265358979323846;
  const double step = d.median_step_seconds();
  Say("%s: %d frames (%d instants%s), %d input sign flips, %.1f ms", d.name(), d.frames(),
      d.instants(), step > 0 ? absl::StrFormat(", %.4g Hz median rate", 1 / step) : "",
      d.input_sign_flips(), d.solve_seconds() * 1e3);
  if (step > kLongestPlausibleStep || (step > 0 && step < kShortestPlausibleStep)) {
    Say("  warning: the median step between frames is %.3g s: times are read as seconds (EuRoC's "
        "as nanoseconds); in another unit the cutoffs and the default mode's choice mean nothing",
        step);
  }
  if (d.pieces() > 1) {
    Say("  split at tracking losses into %d pieces; %d frames in the losses", d.pieces(),
        d.unbridged_frames());
  }
  // How the strength and the loss were chosen, and what the loss set aside.
  auto how = [](const v1::CurveDiagnostics& c, double unit, const char* unit_name) {
    std::string outliers;
    for (int i = 0; i < c.first_outliers_size(); ++i) {
      absl::StrAppend(&outliers, i ? " " : "", c.first_outliers(i));
    }
    if (c.outliers() > c.first_outliers_size()) absl::StrAppend(&outliers, " ...");
    return absl::StrCat(
        WeightSource(c),
        c.robust_loss() == v1::ROBUST_LOSS_HUBER    ? ", Huber loss"
        : c.robust_loss() == v1::ROBUST_LOSS_CAUCHY ? ", Cauchy loss"
                                                    : ", least squares",
        c.robust_loss() == v1::ROBUST_LOSS_HUBER || c.robust_loss() == v1::ROBUST_LOSS_CAUCHY
            ? absl::StrCat(" (noise ", absl::SixDigits(c.robust_scale() * unit), " ", unit_name,
                           "), ", c.outliers(), " outliers", outliers.empty() ? "" : ": frames ",
                           outliers)
            : "");
  };
  if (d.has_position()) {
    const v1::CurveDiagnostics& c = d.position();
    Say("  position:    cutoff %.2f Hz %s; correction rms %.3f mm, max %.3f mm, energy "
        "%.4g -> %.4g, %s",
        c.cutoff_hz(), how(c, 1e3, "mm"), c.rms_correction() * 1e3, c.max_correction() * 1e3,
        c.energy_before(), c.energy_after(), Termination(c));
  }
  if (d.has_orientation()) {
    const v1::CurveDiagnostics& c = d.orientation();
    Say("  orientation: cutoff %.2f Hz %s; correction rms %.3f deg, max %.3f deg, energy "
        "%.4g -> %.4g, %d iterations, converged %s, %s",
        c.cutoff_hz(), how(c, kDeg, "deg"), c.rms_correction() * kDeg, c.max_correction() * kDeg,
        c.energy_before(), c.energy_after(), c.iterations(), c.converged() ? "yes" : "NO",
        Termination(c));
  }
}

bool ReadSmoothingOptions(const Args& a, v1::SmoothingOptions& options) {
  options.set_automatic(Get(a, "automatic").has_value());
  return NumberOption(a, "alpha", [&](double v) { options.set_alpha(v); }) &&
         NumberOption(a, "beta", [&](double v) { options.set_beta(v); }) &&
         NumberOption(a, "position-cutoff", [&](double v) { options.set_position_cutoff_hz(v); }) &&
         NumberOption(a, "orientation-cutoff",
                      [&](double v) { options.set_orientation_cutoff_hz(v); }) &&
         EnumOption<v1::OutputSign>(a, "output-sign",
                                    {{"continuous", v1::OUTPUT_SIGN_CONTINUOUS},
                                     {"match-input", v1::OUTPUT_SIGN_MATCH_INPUT}},
                                    [&](v1::OutputSign o) { options.set_output_sign(o); }) &&
         EnumOption<v1::RobustLoss>(a, "robust-loss",
                                    {{"none", v1::ROBUST_LOSS_NONE},
                                     {"huber", v1::ROBUST_LOSS_HUBER},
                                     {"cauchy", v1::ROBUST_LOSS_CAUCHY}},
                                    [&](v1::RobustLoss l) { options.set_robust_loss(l); }) &&
         NumberOption(a, "max-gap", [&](double v) { options.set_max_gap_seconds(v); }) &&
         NumberOption(a, "tolerance", [&](double v) { options.set_tolerance(v); }) &&
         NumberOption(a, "max-iterations", [&](double v) {
           options.set_max_iterations(static_cast<int32_t>(std::clamp(v, 0.0, 2e9)));
         });
}

std::optional<Connection> Connect(const Args& a) {
  Connection c;
  if (const auto target = Get(a, "server")) {
    ConnectionOptions options;
    options.tls_ca = Get(a, "tls-ca").value_or("");
    options.tls_cert = Get(a, "tls-cert").value_or("");
    options.tls_key = Get(a, "tls-key").value_or("");
    options.tls_server_name = Get(a, "tls-server-name").value_or("");
    absl::StatusOr<std::shared_ptr<grpc::Channel>> channel = CreateServiceChannel(*target, options);
    if (!channel.ok()) {
      Fail(std::string(channel.status().message()));
      return std::nullopt;
    }
    c.channel = *channel;
    if (const auto file = Get(a, "auth-token-file")) {
      absl::StatusOr<std::string> token = ReadAuthToken(*file);
      if (!token.ok()) {
        Fail(absl::StrCat("--auth-token-file: ", token.status().message()));
        return std::nullopt;
      }
      c.auth_token = *token;
    }
    return c;
  }
  c.pool = std::make_unique<WorkerPool>(std::max(1u, std::thread::hardware_concurrency()));
  c.service = std::make_unique<MotionSmootherService>(*c.pool, ServiceLimits());
  c.service->set_log_calls(false);  // the command prints its own summary
  grpc::ServerBuilder builder;
  builder.RegisterService(c.service.get());
  c.server = builder.BuildAndStart();
  if (c.server == nullptr) {
    Fail("cannot start the in-process service");
    return std::nullopt;
  }
  c.channel = c.server->InProcessChannel(grpc::ChannelArguments());
  return c;
}
absl::StatusOr<std::vector<v1::TrackDiagnostics>> SmoothColumns(
    const Connection& c, const std::vector<ColumnTrack>& tracks,
    const v1::SmoothingOptions& options, absl::Duration timeout,
    std::vector<SmoothedColumns>& out) {
  out.assign(tracks.size(), SmoothedColumns());
  std::vector<v1::TrackDiagnostics> diagnostics;
  if (c.service != nullptr) {
    std::vector<MotionSmootherService::InProcessTrack> in;
    for (size_t i = 0; i < tracks.size(); ++i) {
      out[i].position.resize(tracks[i].columns.position.size());
      out[i].orientation.resize(tracks[i].columns.orientation.size());
      in.push_back({tracks[i].meta, tracks[i].columns,
                    TrackOutput{absl::MakeSpan(out[i].position), absl::MakeSpan(out[i].orientation)}});
    }
    const grpc::Status s =
        c.service->SmoothInProcess(options, in, diagnostics, absl::ToChronoTime(absl::Now() + timeout));
    if (!s.ok()) return FromGrpcStatus(s);
    return diagnostics;
  }
  std::vector<v1::Track> request;
  for (const ColumnTrack& t : tracks) {
    v1::Track& r = request.emplace_back(t.meta);
    r.mutable_time()->Add(t.columns.time.begin(), t.columns.time.end());
    r.mutable_position()->Add(t.columns.position.begin(), t.columns.position.end());
    r.mutable_orientation()->Add(t.columns.orientation.begin(), t.columns.orientation.end());
    r.mutable_weight()->Add(t.columns.weight.begin(), t.columns.weight.end());
  }
  absl::StatusOr<v1::SmoothResponse> r = Client(c.channel, c.auth_token).Smooth(request, options, timeout);
  if (!r.ok()) return r.status();
  for (int i = 0; i < r->tracks_size(); ++i) {
    out[i].position.assign(r->tracks(i).position().begin(), r->tracks(i).position().end());
    out[i].orientation.assign(r->tracks(i).orientation().begin(), r->tracks(i).orientation().end());
  }
  diagnostics.assign(r->diagnostics().begin(), r->diagnostics().end());
  return diagnostics;
}

bool ReadBatchOptions(const Args& a, v1::SmoothingOptions& options) {
  return ReadSmoothingOptions(a, options) &&
         EnumOption<v1::Method>(
             a, "method",
             {{"exact", v1::METHOD_EXACT}, {"gradient-descent", v1::METHOD_GRADIENT_DESCENT}},
             [&](v1::Method m) { options.set_method(m); }) &&
         NumberOption(a, "position-resolution",
                      [&](double v) { options.set_position_resolution(v); }) &&
         NumberOption(a, "orientation-resolution",
                      [&](double v) { options.set_orientation_resolution(v); });
}

int WriteJson(const std::string& path, const google::protobuf::Message& message) {
  std::string json;
  google::protobuf::util::JsonPrintOptions print;
  print.add_whitespace = true;
  if (!google::protobuf::util::MessageToJsonString(message, &json, print).ok()) {
    return Fail("cannot encode the report");
  }
  const absl::Status written = WriteFileAtomically(path, json);
  return written.ok() ? 0 : Fail(std::string(written.message()));
}

int WriteFailureReport(const std::string& path, const absl::Status& status) {
  google::protobuf::Struct report;
  auto& fields = *report.mutable_fields();
  fields["status"].set_string_value(absl::StatusCodeToString(status.code()));
  fields["message"].set_string_value(std::string(status.message()));
  if (status.code() == absl::StatusCode::kCancelled ||
      status.code() == absl::StatusCode::kDeadlineExceeded) {
    fields["termination"].set_string_value(v1::Termination_Name(v1::TERMINATION_CANCELLED));
  }
  return WriteJson(path, report);
}

bool ReadPins(const Args& a, std::vector<int64_t>& pins) {
  pins.clear();
  for (const std::string& list : a.repeated.count("pin") ? a.repeated.at("pin")
                                                          : std::vector<std::string>{}) {
    for (absl::string_view item : absl::StrSplit(list, ',', absl::SkipWhitespace())) {
      item = absl::StripAsciiWhitespace(item);
      const size_t dash = item.find('-', 1);
      int64_t first = 0, last = 0;
      const bool ok = dash == absl::string_view::npos
                          ? absl::SimpleAtoi(item, &first) && (last = first, true)
                          : absl::SimpleAtoi(item.substr(0, dash), &first) &&
                                absl::SimpleAtoi(item.substr(dash + 1), &last);
      if (!ok || first < 0 || last < first || last - first > (int64_t{1} << 31)) {
        Fail(absl::StrCat("--pin: '", item, "' is not a frame or a range FIRST-LAST"), 2);
        return false;
      }
      for (int64_t k = first; k <= last; ++k) pins.push_back(k);
    }
  }
  std::sort(pins.begin(), pins.end());
  pins.erase(std::unique(pins.begin(), pins.end()), pins.end());
  return true;
}

}  // namespace posefair
