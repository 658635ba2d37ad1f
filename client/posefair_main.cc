// posefair: the command-line client. `posefair smooth` fairs a tracker file through the service
// (an in-process server by default, so one command works on a fresh machine; or --server);
// `posefair stream` replays one through live smoothing.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <deque>
#include <functional>
#include <mutex>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/strip.h"
#include "absl/time/clock.h"
#include "absl/types/span.h"
#include "client/cli_support.h"
#include "client/batch_command.h"
#include "client/client.h"
#include "client/file_io.h"
#include "client/live_stream.h"
#include "client/live_trajectory_input.h"
#include "client/huge_page_heap.h"
#include "client/plot.h"
#include "client/skeleton_command.h"
#include "client/status_line.h"
#include "server/heap_retention.h"
#include "client/trajectory_file.h"
#include "core/batch/smoother.h"
#include "core/batch/summary.h"
#include "grpcpp/grpcpp.h"

namespace posefair {
namespace {

constexpr char kUsage[] =
    "usage:\n"
    "  posefair smooth INPUT [-o OUTPUT] [--format tum|euroc|csv|kitti|bvh|gltf] [--times FILE]\n"
    "  posefair smooth INPUT... | FOLDER | --input-list FILE -o OUTPUT_FOLDER [--jobs N]\n"
    "                  [--share K/N] [--report FOLDER] [options]\n"
    "                  [--rate HZ] [--alpha A] [--beta B]\n"
    "                  [--position-cutoff HZ] [--orientation-cutoff HZ] [--automatic]\n"
    "                  [--robust-loss none|huber|cauchy] [--max-gap S]\n"
    "                  [--position-resolution M] [--orientation-resolution RAD]\n"
    "                  [--method exact|gradient-descent] [--output-sign continuous|match-input]\n"
    "                  [--tolerance T] [--max-iterations N] [--timeout S]\n"
    "                  [--server HOST:PORT] [--report FILE] [--plot FILE.png|FILE.svg]\n"
    "                  [--pin FRAMES e.g. 0,120-130] [--invalid-as-missing]\n"
    "                  skeletons (.bvh .gltf .glb): [--joint 'GLOB:position-cutoff=HZ,...']...\n"
    "                  [--joints GLOB,...] [--exclude-joints GLOB,...] [--plot-joints NAME,...]\n"
    "  posefair stream INPUT [-o OUTPUT] [--format tum|euroc|csv|kitti] [--times FILE]\n"
    "                  [--rate HZ] [--server HOST:PORT]\n"
    "                  [--realtime] [--method fixed-lag|one-euro] [--lag S] [--lag-frames N]\n"
    "                  [--window S] [--alpha A] [--beta B] [--position-cutoff HZ]\n"
    "                  [--orientation-cutoff HZ] [--automatic]\n"
    "                  [--robust-loss none|huber|cauchy] [--max-gap S]\n"
    "                  [--tolerance T] [--max-iterations N]\n"
    "                  [--output-sign continuous|match-input] [--one-euro-min-cutoff HZ]\n"
    "                  [--one-euro-speed K] [--one-euro-orientation-speed K]\n"
    "                  [--one-euro-derivative-cutoff HZ] [--invalid-as-missing]\n"
    "  posefair health --server HOST:PORT\n"
    "with --server, also: [--tls-ca PEM [--tls-cert PEM --tls-key PEM] [--tls-server-name NAME]]\n"
    "                     [--auth-token-file FILE]\n"
    "INPUT: TUM (timestamp tx ty tz qx qy qz qw), EuRoC ground-truth CSV (ns timestamps,\n"
    "scalar first, extra columns kept), CSV with a header naming time, x,y,z and/or\n"
    "qw,qx,qy,qz (and weight or confidence per frame), KITTI poses (a row-major 3x4 [R|t]\n"
    "per line; times from --times FILE, one per line, or --rate HZ), or a skeleton: BVH,\n"
    "glTF or GLB (every animated joint one track, written back in kind; see docs/cli.md);\n"
    "detected when --format is not given. Several inputs or a folder (its files, not\n"
    "hidden ones) are smoothed --jobs at a time (default: one per core) into OUTPUT_FOLDER\n"
    "under the same names, with progress on stderr and a table at the end; exit 1 if any\n"
    "failed. --input-list reads input paths, one per line; --share K/N takes every N-th\n"
    "input from the K-th (a Kubernetes Indexed Job's index K of N). The robust loss's\n"
    "noise floor is the finest step the file's digits resolve unless the resolution options\n"
    "say otherwise (0: none). Without --server the service runs in\n"
    "this process; HOST:PORT may be any gRPC target (dns:///name:port, ipv4:a:p,b:p), whose\n"
    "addresses share the calls (round robin). The output, in the input's format, keeps every\n"
    "frame, the timestamps as written, comments and other columns; a summary goes to stderr\n"
    "and --report writes the diagnostics as JSON. `stream` replays INPUT frame by frame\n"
    "through SmoothStream (at its own timestamps with --realtime) and writes what comes back\n"
    "the same way; when the server goes away (draining, lost) it reconnects and sends on\n"
    "from the first frame that did not come back (a new window starts there). An INPUT\n"
    "written as it is read (a pipe, `-`, a FIFO) streams live: each line goes out once it\n"
    "is whole and each frame is written as soon as it is back.\n"
    "Without --alpha/--beta/cutoffs `smooth` chooses the strength from the data (GCV), uses a\n"
    "Huber loss against glitches and splits the track at losses over 1 s or 10 of its median\n"
    "steps, whichever is longer; naming a weight or\n"
    "cutoff gives the paper's least squares (add --robust-loss to have both). --plot draws\n"
    "input and output with gnuplot (apt-get install gnuplot-nox). `stream` gives the exact\n"
    "fixed-lag estimate; without a weight or cutoff it chooses the strength for its lag from\n"
    "the last seconds (6 Hz until the first choice, after 2 s) and gates glitches (Huber).\n";

// The input file, with --format honoured; exit code in `code` on failure.
// --format into `format` (unset: detected); false (message printed) on a bad name.
bool ReadFormatOption(const Args& a, std::optional<FileFormat>& format) {
  if (const auto f = Get(a, "format")) {
    absl::StatusOr<FileFormat> parsed = FormatFromName(*f);
    if (!parsed.ok()) return Fail(absl::StrCat("--format: ", parsed.status().message()), 2), false;
    format = *parsed;
  }
  return true;
}

std::optional<TrajectoryFile> LoadInput(const Args& a, const std::string& input, int& code,
                                        bool streaming) {
  std::optional<FileFormat> format;
  if (!ReadFormatOption(a, format)) {
    code = 2;
    return std::nullopt;
  }
  FrameTimes times;
  if (const auto path = Get(a, "times")) {
    absl::StatusOr<std::vector<double>> read = ReadTimesFile(*path);
    if (!read.ok()) {
      code = Fail(absl::StrCat("--times: ", read.status().message()));
      return std::nullopt;
    }
    times.seconds = *std::move(read);
  }
  if (!NumberOption(a, "rate", [&](double v) { times.rate_hz = v; })) {
    code = 2;
    return std::nullopt;
  }
  if (Get(a, "rate") && !(times.rate_hz > 0 && std::isfinite(times.rate_hz))) {
    code = Fail("--rate: must be a finite rate > 0 in Hz", 2);
    return std::nullopt;
  }
  absl::StatusOr<TrajectoryFile> trajectory = ReadTrajectoryFile(input, format, times);
  if (!trajectory.ok()) {
    code = Fail(absl::StrCat(input, ": ", trajectory.status().message()));
    return std::nullopt;
  }
  if (trajectory->time.empty()) {
    code = Fail(absl::StrCat(input, ": no frames"));
    return std::nullopt;
  }
  // Invalid frames: with --invalid-as-missing, `smooth` makes the frames the service would
  // refuse missing here and `stream` sends them for the server to judge
  // (StreamConfig.invalid_frames_as_missing); without it, values that are not finite are an
  // error naming the line here, and other refused poses after the service's refusal
  // (NameInvalidFrame).
  const bool as_missing = Get(a, "invalid-as-missing").has_value();
  if (!(streaming && as_missing)) {
    const PoseRule rule = as_missing ? PoseRule(ValidateFramePose) : nullptr;
    const absl::StatusOr<int64_t> missing = TakeInvalidFrames(*trajectory, as_missing, rule);
    if (!missing.ok()) {
      code = Fail(absl::StrCat(input, ": ", missing.status().message()));
      return std::nullopt;
    }
    if (*missing > 0) {
      Say("%s: %d invalid frames (a value not finite, a quaternion not of unit norm) taken as "
          "missing", input, *missing);
    }
  }
  return *std::move(trajectory);
}


// When the service refused the track for a frame's pose, its status code and that frame's line
// and what is wrong with it ("INVALID_ARGUMENT: line 11: frame 9, ..."); else "".
std::string NameInvalidFrame(TrajectoryFile& f, const absl::Status& refused) {
  if (refused.code() != absl::StatusCode::kInvalidArgument) return "";
  const absl::StatusOr<int64_t> s = TakeInvalidFrames(f, false, ValidateFramePose);
  return s.ok() ? ""
                : absl::StrCat(absl::StatusCodeToString(refused.code()), ": ",
                               s.status().message());
}

// Writes the file with the smoothed columns to -o (or stdout); exit code. The file appears
// whole or not at all: it is written beside its name and renamed over it.
int WriteOutput(const Args& a, const TrajectoryFile& trajectory, absl::Span<const double> position,
                absl::Span<const double> orientation) {
  const std::optional<std::string> o = Get(a, "o");
  if (!o) {
    (void)WriteTrajectory(trajectory, position, orientation, [](absl::string_view block) {
      std::fwrite(block.data(), 1, block.size(), stdout);
      return absl::OkStatus();
    });
    return 0;
  }
  absl::StatusOr<AtomicFileWriter> file = AtomicFileWriter::Open(*o);
  absl::Status s = file.status();
  if (s.ok()) {
    s = WriteTrajectory(trajectory, position, orientation,
                        [&](absl::string_view block) { return file->Append(block); });
  }
  if (s.ok()) s = file->Commit();
  return s.ok() ? 0 : Fail(std::string(s.message()));
}

// The file's own resolution as the robust loss's floor, unless the options name one.
void TakeResolution(const TrajectoryFile& trajectory, v1::SmoothingOptions& options) {
  if (!options.has_position_resolution() && trajectory.position_resolution > 0) {
    options.set_position_resolution(trajectory.position_resolution);
  }
  if (!options.has_orientation_resolution() && trajectory.orientation_resolution > 0) {
    options.set_orientation_resolution(trajectory.orientation_resolution);
  }
}

// --plot: input against output, outliers marked by the threshold the solve used.
int PlotResult(const std::string& plot, const std::string& input, const TrajectoryFile& trajectory,
               const v1::SmoothingOptions& options, const SmoothedColumns& out,
               const v1::TrackDiagnostics& d) {
  PlotInput p;
  p.title = Basename(input);
  p.time = trajectory.time;
  p.position_in = trajectory.position;
  p.position_out = out.position;
  p.orientation_in = trajectory.orientation;
  p.orientation_out = out.orientation;
  p.position_outlier_threshold = d.position().outlier_threshold();
  p.orientation_outlier_threshold = d.orientation().outlier_threshold();
  p.gap_seconds = options.has_max_gap_seconds() ? options.max_gap_seconds() : 0;
  if (absl::Status s = WritePlot(plot, p); !s.ok()) return Fail(std::string(s.message()));
  Say("plot written to %s", plot);
  return 0;
}

// What `smooth` reads before any file: the options and the call's timeout; false (message
// printed) on a bad value.
bool ReadSmoothCommand(const Args& a, v1::SmoothingOptions& options, absl::Duration& timeout) {
  double timeout_seconds = 600;
  if (!ReadBatchOptions(a, options) ||
      !NumberOption(a, "timeout", [&](double v) { timeout_seconds = v; })) {
    return false;
  }
  if (!(timeout_seconds > 0)) return Fail("--timeout: must be > 0 seconds", 2), false;
  const std::optional<std::string> plot = Get(a, "plot");
  if (plot && !absl::EndsWith(*plot, ".png") && !absl::EndsWith(*plot, ".svg")) {
    return Fail(absl::StrCat("--plot ", *plot, ": the file must end in .png or .svg"), 2), false;
  }
  timeout = absl::Seconds(std::min(timeout_seconds, 1e9));
  return true;
}

// One file, as `posefair smooth INPUT` smooths it: read, smooth through `connection`, write -o
// (or stdout), the summary, --plot, --report; `frames` set once read. Exit code.
int SmoothFile(const Args& a, const std::string& input, const Connection& connection,
               const v1::SmoothingOptions& common, absl::Duration timeout, int64_t* frames) {
  if (!OutputsSpareTheInput(a, input)) return 2;
  if (const std::optional<SkeletonFormat> skeleton = SkeletonFormatOf(input, Get(a, "format"))) {
    return SmoothSkeleton(a, input, *skeleton, connection, common, timeout, frames);
  }
  const std::optional<std::string> report = Get(a, "report");
  std::vector<int64_t> pins;
  if (!ReadPins(a, pins)) return 2;
  int code = 0;
  Phase("reading");
  std::optional<TrajectoryFile> trajectory = LoadInput(a, input, code, false);
  if (!trajectory) return code;
  *frames = static_cast<int64_t>(trajectory->time.size());
  v1::SmoothingOptions options = common;
  TakeResolution(*trajectory, options);

  std::vector<ColumnTrack> tracks(1);
  tracks[0].meta.set_name(Basename(input));
  tracks[0].meta.mutable_pinned_frames()->Add(pins.begin(), pins.end());
  tracks[0].columns = TrackView{trajectory->time, trajectory->position, trajectory->orientation,
                                trajectory->weight, {}};
  Phase("solving");
  std::vector<SmoothedColumns> out;
  const absl::StatusOr<std::vector<v1::TrackDiagnostics>> diagnostics =
      SmoothColumns(connection, tracks, options, timeout, out);
  if (!diagnostics.ok()) {
    if (report) WriteFailureReport(*report, diagnostics.status());
    const std::string line = NameInvalidFrame(*trajectory, diagnostics.status());
    if (!line.empty()) return Fail(absl::StrCat(input, ": ", line));
    return Fail(absl::StrCat(input, ": ", absl::StatusCodeToString(diagnostics.status().code()),
                             ": ", diagnostics.status().message()));
  }
  Phase("writing");
  if (int c = WriteOutput(a, *trajectory, out[0].position, out[0].orientation); c != 0) return c;
  for (const v1::TrackDiagnostics& d : *diagnostics) PrintSummary(d);
  if (const std::optional<std::string> plot = Get(a, "plot")) {
    if (int c = PlotResult(*plot, input, *trajectory, options, out[0], (*diagnostics)[0]); c != 0) {
      return c;
    }
  }
  if (!report) return 0;
  v1::SmoothResponse r;
  r.mutable_diagnostics()->Add(diagnostics->begin(), diagnostics->end());
  return WriteJson(*report, r);
}

// Options for one kind of input. A one-input `smooth` of the other kind refuses them (they
// would be ignored); several inputs may mix kinds, each file taking those that fit it.
constexpr const char* kSkeletonOnly[] = {"joint", "joints", "exclude-joints", "plot-joints"};
constexpr const char* kTrajectoryOnly[] = {"times", "rate", "invalid-as-missing"};

// The first option of `a` for the other kind of input than `input`'s, with why; "" if none.
std::string OptionOfTheOtherKind(const Args& a, const std::string& input) {
  const bool skeleton = SkeletonFormatOf(input, Get(a, "format")).has_value();
  const absl::Span<const char* const> others =
      skeleton ? absl::MakeConstSpan(kTrajectoryOnly) : absl::MakeConstSpan(kSkeletonOnly);
  for (const std::string name : others) {
    if (a.named.count(name) == 0) continue;  // Parse keeps every option there
    if (!skeleton) return absl::StrCat("--", name, " is for skeletons; ", input,
                                       " is a trajectory file");
    return name == "invalid-as-missing"
               ? absl::StrCat("--", name, " is for trajectory files; ", input,
                              " is a skeleton, whose values must all be numbers")
               : absl::StrCat("--", name, " is for KITTI poses; ", input,
                              " is a skeleton, with its own frame times");
  }
  return "";
}

int SmoothCommand(const Args& a) {
  if (a.positional.empty() && !Get(a, "input-list")) {
    return Fail(absl::StrCat("smooth takes an INPUT\n", kUsage), 2);
  }
  v1::SmoothingOptions options;
  absl::Duration timeout;
  if (!ReadSmoothCommand(a, options, timeout)) return 2;
  std::optional<Connection> connection = Connect(a);
  if (!connection) return 1;
  if (IsBatch(a)) {
    return SmoothFiles(a, [&](const Args& file_args, const std::string& input, int64_t* frames) {
      return SmoothFile(file_args, input, *connection, options, timeout, frames);
    });
  }
  const std::string input = a.positional[0];
  if (const std::string other = OptionOfTheOtherKind(a, input); !other.empty()) {
    return Fail(other, 2);
  }
  int64_t frames = 0;
  if (!StderrIsTerminal()) return SmoothFile(a, input, *connection, options, timeout, &frames);
  // On a terminal a long file shows its phase as it goes, and what it says comes after.
  PhaseWatch watch;
  MessageCapture said;
  int code;
  {
    StatusLine status([&] {
      return absl::StrFormat("posefair: %s: %s (%.1f s)", Basename(input), watch.phase(),
                             absl::ToDoubleSeconds(watch.elapsed()));
    });
    code = SmoothFile(a, input, *connection, options, timeout, &frames);
  }
  PrintAboveStatus(said.text());
  return code;
}

// The options of `stream`; false (message printed) on a bad value.
bool ReadStreamConfig(const Args& a, v1::StreamConfig& config) {
  config.set_invalid_frames_as_missing(Get(a, "invalid-as-missing").has_value());
  return ReadSmoothingOptions(a, *config.mutable_options()) &&
         EnumOption<v1::StreamMethod>(
             a, "method",
             {{"fixed-lag", v1::STREAM_METHOD_FIXED_LAG}, {"one-euro", v1::STREAM_METHOD_ONE_EURO}},
             [&](v1::StreamMethod m) { config.set_method(m); }) &&
         NumberOption(a, "lag", [&](double v) { config.set_lag_seconds(v); }) &&
         NumberOption(a, "lag-frames",
                      [&](double v) { config.set_lag_frames(static_cast<int>(v)); }) &&
         NumberOption(a, "window", [&](double v) { config.set_window_seconds(v); }) &&
         NumberOption(a, "one-euro-min-cutoff",
                      [&](double v) { config.set_one_euro_min_cutoff_hz(v); }) &&
         NumberOption(a, "one-euro-speed",
                      [&](double v) { config.set_one_euro_speed_coefficient(v); }) &&
         NumberOption(a, "one-euro-orientation-speed",
                      [&](double v) { config.set_one_euro_orientation_speed_coefficient(v); }) &&
         NumberOption(a, "one-euro-derivative-cutoff",
                      [&](double v) { config.set_one_euro_derivative_cutoff_hz(v); });
}

// Frame k of the file as a one-frame request of track `name`.
v1::StreamRequest FrameRequest(const std::string& name, const TrajectoryFile& f, size_t k) {
  v1::StreamRequest request;
  v1::Track* t = request.add_frames();
  t->set_name(name);
  t->add_time(f.time[k]);
  if (!f.position.empty()) t->mutable_position()->Add(&f.position[3 * k], &f.position[3 * k + 3]);
  if (!f.orientation.empty()) {
    t->mutable_orientation()->Add(&f.orientation[4 * k], &f.orientation[4 * k + 4]);
  }
  if (!f.weight.empty()) t->add_weight(f.weight[k]);
  return request;
}

// What a replay's stats say over all its streams. A reconnect starts a new stream, whose counts
// and frame indices start again from its first frame, the first not back: the frames from there
// are judged again, so the old stream's rejections of them are taken back (exactly while all of
// them were listed).
struct StreamTally {
  v1::TrackStreamStats last;      // the newest stream's
  int64_t invalid_before = 0;     // in the streams before it
  int64_t rejected_before = 0;
  int64_t losses_before = 0;  // a loss ends at a frame its stream took: never seen twice
  size_t stream_start = 0;        // file frame of the newest stream's frame 0
  std::vector<int64_t> first_rejected;  // file frames, the first kMaxListedOutliers

  void Take(const v1::TrackStreamStats& s) {
    last = s;
    for (int64_t k : s.rejected_frame_indices()) {
      if (first_rejected.size() >= static_cast<size_t>(kMaxListedOutliers)) break;
      first_rejected.push_back(static_cast<int64_t>(stream_start) + k);
    }
  }
  void Reopened(size_t frames_back) {
    const int64_t from = static_cast<int64_t>(frames_back);
    const auto again = std::remove_if(first_rejected.begin(), first_rejected.end(),
                                      [from](int64_t k) { return k >= from; });
    invalid_before += last.invalid_frames();
    losses_before += last.tracking_losses();
    rejected_before += last.rejected_frames() - (first_rejected.end() - again);
    first_rejected.erase(again, first_rejected.end());
    last.Clear();
    stream_start = frames_back;
  }
};

void PrintStreamSummary(const std::string& name, size_t n, const v1::StreamConfig& config,
                        const StreamTally& tally) {
  const bool one_euro = config.method() == v1::STREAM_METHOD_ONE_EURO;
  const v1::TrackStreamStats& stats = tally.last;
  std::fprintf(stderr,
               "%s: %zu frames streamed (%s), %lld invalid taken as missing, solve %.1f us per "
               "frame",
               name.c_str(), n, one_euro ? "one-euro" : "fixed-lag",
               static_cast<long long>(tally.invalid_before + stats.invalid_frames()),
               stats.solve_seconds_per_frame() * 1e6);
  if (!one_euro) {
    std::fprintf(stderr, " (%.1f iterations), alpha %.3g beta %.3g", stats.iterations_per_solve(),
                 stats.alpha(), stats.beta());
    const int64_t losses = tally.losses_before + stats.tracking_losses();
    if (losses > 0) {
      std::fprintf(stderr, ", split at %lld tracking loss%s", static_cast<long long>(losses),
                   losses == 1 ? "" : "es");
    }
    const int64_t rejected = tally.rejected_before + stats.rejected_frames();
    std::fprintf(stderr, ", %lld rejected as glitches", static_cast<long long>(rejected));
    std::string frames;
    for (int64_t k : tally.first_rejected) absl::StrAppend(&frames, frames.empty() ? "" : " ", k);
    if (rejected > static_cast<int64_t>(tally.first_rejected.size())) {
      absl::StrAppend(&frames, " ...");
    }
    if (!tally.first_rejected.empty()) std::fprintf(stderr, ": frames %s", frames.c_str());
  }
  std::fprintf(stderr, "\n");
}

// --realtime: frame k leaves as long after the first one's sending as its time is after the
// first frame's.
std::function<void(size_t)> PaceByFileTime(std::function<double(size_t)> time_of) {
  struct First {
    std::chrono::steady_clock::time_point sent;
    double time = 0;
  };
  return [time_of = std::move(time_of), first = std::optional<First>()](size_t k) mutable {
    if (!first) first = First{std::chrono::steady_clock::now(), time_of(k)};
    std::this_thread::sleep_until(
        first->sent + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                          std::chrono::duration<double>(time_of(k) - first->time)));
  };
}

std::function<void(const absl::Status&, size_t)> ReconnectNotice(const std::string& name,
                                                                 StreamTally& tally) {
  return [&name, &tally](const absl::Status& status, size_t back) {
    tally.Reopened(back);
    std::fprintf(stderr, "%s: %s after %zu frames back (%s); reconnecting\n", name.c_str(),
                 absl::StatusCodeToString(status.code()).c_str(), back,
                 std::string(status.message()).c_str());
  };
}

// True for an input that is written while it is read (a pipe, a FIFO, a terminal): `stream`
// then sends each line once it is whole and writes each frame as it comes back.
bool IsLiveInput(const std::string& input) {
  struct stat info {};
  return stat(input.c_str(), &info) == 0 && !S_ISREG(info.st_mode);
}

// A data line read but not yet back, and the other lines read before it.
struct LiveFrame {
  std::string text_before;
  LiveTrajectoryInput::Line line;
};

// The frames of a live input in order, from the first not yet written: filled by the reader
// (the sending thread), emptied from the front as responses come (gRPC's thread).
class LiveFrames {
 public:
  // Frame k (first() <= k < end()).
  double Time(size_t k) {
    std::lock_guard<std::mutex> lock(mu_);
    return frames_[k - first_].line.frame->time[1];
  }
  void Add(LiveFrame f) {
    std::lock_guard<std::mutex> lock(mu_);
    frames_.push_back(std::move(f));
  }
  size_t end() {
    std::lock_guard<std::mutex> lock(mu_);
    return first_ + frames_.size();
  }
  // Frames [first(), first() + count) out of the queue.
  std::vector<LiveFrame> TakeFront(size_t count) {
    std::lock_guard<std::mutex> lock(mu_);
    count = std::min(count, frames_.size());
    std::vector<LiveFrame> out(std::make_move_iterator(frames_.begin()),
                               std::make_move_iterator(frames_.begin() + count));
    frames_.erase(frames_.begin(), frames_.begin() + count);
    first_ += count;
    return out;
  }
  // The request of frame k, or nullopt if it is no longer (or not yet) held.
  std::optional<v1::StreamRequest> Request(const std::string& name, size_t k) {
    std::lock_guard<std::mutex> lock(mu_);
    if (k < first_ || k >= first_ + frames_.size()) return std::nullopt;
    return FrameRequest(name, *frames_[k - first_].line.frame, 1);
  }

 private:
  std::mutex mu_;
  std::deque<LiveFrame> frames_;
  size_t first_ = 0;
};

// How a stream ended, as the command's exit: 0 when every frame came back with its own time;
// else the failure said. `named`: the refused frame's line, when the input could name it.
int StreamEnd(const std::string& input, const absl::Status& status, const std::string& named,
              size_t received, size_t n, bool times_match) {
  if (!status.ok()) {
    if (!named.empty()) return Fail(absl::StrCat(input, ": ", named));
    return Fail(
        absl::StrCat(input, ": ", absl::StatusCodeToString(status.code()), ": ", status.message()));
  }
  if (received != n || !times_match) {
    return Fail(absl::StrCat(input, ": the service sent back ", received, " of ", n, " frames",
                             times_match ? "" : " with other timestamps"));
  }
  return 0;
}

// Where a live input's output goes: -o's partial file, renamed by Close, or standard output,
// flushed at every Write. The first error is kept and later writes are skipped.
class LiveOutput {
 public:
  // False (message printed) when -o cannot be opened.
  bool Open(const Args& a) {
    const std::optional<std::string> o = Get(a, "o");
    if (!o) return true;
    absl::StatusOr<AtomicFileWriter> opened = AtomicFileWriter::Open(*o);
    if (!opened.ok()) return Fail(std::string(opened.status().message())), false;
    file_.emplace(*std::move(opened));
    return true;
  }
  void Write(absl::string_view text) {
    if (!error_.ok()) return;
    if (file_) {
      error_ = file_->Append(text);
    } else if (std::fwrite(text.data(), 1, text.size(), stdout) != text.size() ||
               std::fflush(stdout) != 0) {
      error_ = absl::UnavailableError("cannot write the standard output");
    }
  }
  absl::Status Close() {
    if (file_ && error_.ok()) error_ = file_->Commit();
    return error_;
  }

 private:
  std::optional<AtomicFileWriter> file_;
  absl::Status error_;
};

// The reading side of a live input: frame k's request, reading lines until its data line (the
// others kept to be written before it); nullopt at the end of the input or at an error (kept).
struct LiveSource {
  LiveSource(LiveTrajectoryInput in, std::string track) : input(std::move(in)), name(track) {}

  LiveTrajectoryInput input;
  std::string name;
  LiveFrames frames;
  std::string text_before;  // lines read since the last frame
  absl::Status error;

  std::optional<v1::StreamRequest> Frame(size_t k) {
    if (k < frames.end()) return frames.Request(name, k);
    while (error.ok()) {
      absl::StatusOr<std::optional<LiveTrajectoryInput::Line>> line = input.Next();
      if (!line.ok()) error = line.status();
      if (!line.ok() || !*line) break;
      if (!(*line)->frame) {
        text_before += (*line)->text;
        continue;
      }
      frames.Add(LiveFrame{std::exchange(text_before, ""), **std::move(line)});
      return frames.Request(name, k);
    }
    return std::nullopt;
  }
};

// The text of the frames a response brings back, with the lines before each; false when a
// frame came back with another time.
bool TextOfResponse(const v1::StreamResponse& r, LiveFrames& frames, std::string& out) {
  bool times_match = true;
  for (const v1::Track& t : r.frames()) {
    std::vector<LiveFrame> back = frames.TakeFront(t.time_size());
    for (size_t i = 0; i < back.size(); ++i) {
      times_match = times_match && t.time(i) == back[i].line.frame->time[1];
      absl::StrAppend(&out, back[i].text_before,
                      LiveTrajectoryInput::Format(
                          back[i].line, t.position().empty() ? nullptr : &t.position()[3 * i],
                          t.orientation().empty() ? nullptr : &t.orientation()[4 * i]));
    }
  }
  return times_match;
}

// `stream` of a live input: lines sent as they arrive, frames written (with the lines between
// them) as they come back (LiveOutput). Exit code.
int StreamLive(const Args& a, const std::string& input, const v1::StreamConfig& config,
               const Connection& connection) {
  std::optional<FileFormat> format;
  if (!ReadFormatOption(a, format)) return 2;
  if (Get(a, "times") || Get(a, "rate")) {
    return Fail(absl::StrCat(input, ": a live input has its times on its lines (--times and "
                             "--rate are for KITTI files)"), 2);
  }
  LiveOutput output;
  if (!output.Open(a)) return 1;
  const int fd = open(input.c_str(), O_RDONLY);
  if (fd < 0) return Fail(absl::StrCat("cannot read ", input, ": ", std::strerror(errno)));
  LiveSource source(
      LiveTrajectoryInput(fd, format, !config.invalid_frames_as_missing(), ValidateFramePose),
      Basename(input));
  bool times_match = true;
  StreamTally tally;
  ReplayHooks hooks;
  hooks.frame = [&](size_t k) { return source.Frame(k); };
  if (Get(a, "realtime")) {
    hooks.before_send = PaceByFileTime([&](size_t k) { return source.frames.Time(k); });
  }
  hooks.on_response = [&](const v1::StreamResponse& r, size_t) {
    std::string out;
    times_match = TextOfResponse(r, source.frames, out) && times_match;
    output.Write(out);
    for (const v1::TrackStreamStats& s : r.stats().tracks()) tally.Take(s);
  };
  hooks.on_reconnect = ReconnectNotice(source.name, tally);
  hooks.reopen_after_idle = true;  // a tracker between takes
  auto stub = v1::MotionSmoother::NewStub(connection.channel);
  size_t received = 0;
  const absl::Status status =
      ReplayWithReconnect(*stub, config, hooks, connection.auth_token, &received);
  close(fd);
  const size_t n = source.frames.end();
  if (!source.error.ok()) return Fail(absl::StrCat(input, ": ", source.error.message()));
  if (n == 0) return Fail(absl::StrCat(input, ": no frames"));
  if (int c = StreamEnd(input, status, "", received, n, times_match); c != 0) return c;
  output.Write(source.text_before);
  if (absl::Status s = output.Close(); !s.ok()) return Fail(std::string(s.message()));
  PrintStreamSummary(source.name, n, config, tally);
  return 0;
}

int StreamCommand(const Args& a) {
  if (a.positional.size() != 1) return Fail(absl::StrCat("stream takes one INPUT\n", kUsage), 2);
  const std::string input = a.positional[0];
  v1::StreamConfig config;
  if (!ReadStreamConfig(a, config) || !OutputsSpareTheInput(a, input)) return 2;
  if (IsLiveInput(input)) {
    std::optional<Connection> connection = Connect(a);
    return connection ? StreamLive(a, input, config, *connection) : 1;
  }
  int code = 0;
  std::optional<TrajectoryFile> trajectory = LoadInput(a, input, code, true);
  if (!trajectory) return code;
  std::optional<Connection> connection = Connect(a);
  if (!connection) return 1;
  auto stub = v1::MotionSmoother::NewStub(connection->channel);

  const std::string name = Basename(input);
  const size_t n = trajectory->time.size();
  std::vector<double> position(trajectory->position.size()),
      orientation(trajectory->orientation.size());
  bool times_match = true;
  StreamTally tally;
  ReplayHooks hooks;
  hooks.frame = [&](size_t k) -> std::optional<v1::StreamRequest> {
    if (k >= n) return std::nullopt;
    return FrameRequest(name, *trajectory, k);
  };
  if (Get(a, "realtime")) {
    hooks.before_send = PaceByFileTime([&](size_t k) { return trajectory->time[k]; });
  }
  hooks.on_response = [&](const v1::StreamResponse& r, size_t first) {
    size_t k = first;
    for (const v1::Track& t : r.frames()) {
      for (int i = 0; i < t.time_size() && k < n; ++i, ++k) {
        times_match = times_match && t.time(i) == trajectory->time[k];
        if (!position.empty()) std::copy_n(t.position().data() + 3 * i, 3, &position[3 * k]);
        if (!orientation.empty())
          std::copy_n(t.orientation().data() + 4 * i, 4, &orientation[4 * k]);
      }
    }
    for (const v1::TrackStreamStats& s : r.stats().tracks()) tally.Take(s);
  };
  hooks.on_reconnect = ReconnectNotice(name, tally);

  size_t received = 0;
  const absl::Status status =
      ReplayWithReconnect(*stub, config, hooks, connection->auth_token, &received);
  const std::string named = status.ok() || config.invalid_frames_as_missing()
                                ? ""
                                : NameInvalidFrame(*trajectory, status);
  if (int c = StreamEnd(input, status, named, received, n, times_match); c != 0) return c;
  if (int c = WriteOutput(a, *trajectory, position, orientation); c != 0) return c;
  PrintStreamSummary(name, n, config, tally);
  return 0;
}

// The options each command takes; another command's would be ignored, so they are refused.
constexpr const char* kSmoothOnly[] = {"jobs",        "input-list",     "share",
                                       "report",      "plot",           "pin",
                                       "joint",       "joints",         "exclude-joints",
                                       "plot-joints", "timeout",        "position-resolution",
                                       "orientation-resolution"};
constexpr const char* kStreamOnly[] = {"realtime",
                                       "lag",
                                       "lag-frames",
                                       "window",
                                       "one-euro-min-cutoff",
                                       "one-euro-speed",
                                       "one-euro-orientation-speed",
                                       "one-euro-derivative-cutoff"};
constexpr const char* kConnection[] = {"server", "tls-ca", "tls-cert", "tls-key",
                                       "tls-server-name", "auth-token-file"};

// The first option of `a` that `command` does not take, or "" (and for an unknown command).
std::string ForeignOption(const Args& a, const std::string& command) {
  auto in = [](const auto& list, const std::string& name) {
    return std::find(std::begin(list), std::end(list), name) != std::end(list);
  };
  for (const auto& [name, value] : a.named) {
    const bool foreign = command == "smooth"   ? in(kStreamOnly, name)
                         : command == "stream" ? in(kSmoothOnly, name)
                         : command == "health" && !in(kConnection, name);
    if (foreign) return name;
  }
  return "";
}

int HealthCommand(const Args& a) {
  const auto target = Get(a, "server");
  if (!target) return Fail(absl::StrCat("health needs --server HOST:PORT\n", kUsage), 2);
  std::optional<Connection> connection = Connect(a);
  if (!connection) return 1;
  const absl::Status s = CheckHealth(connection->channel, absl::Seconds(5));
  if (!s.ok()) return Fail(absl::StrCat(*target, ": ", s.message()));
  std::fprintf(stderr, "%s: SERVING\n", target->c_str());
  return 0;
}

}  // namespace
}  // namespace posefair

int main(int argc, char** argv) {
  using namespace posefair;
  RestartWithHugePageHeap(argv);
  // A capture's columns are tens to hundreds of megabytes, allocated and freed a few times
  // between parse, solve and write: freed memory stays mapped for the next phase instead of
  // being faulted in again (on a 72 000-frame BVH 7.1 s -> 5.8 s). Arrays of 4 MiB and more (a
  // long file's columns, the solvers' scratch) are mapped apart and returned when freed, so
  // one phase's scratch does not stay in the next one's peak (24 B/frame on a 1e6-frame file).
  RetainFreedHeap(size_t{1} << 30, size_t{4} << 20);
  if (argc < 2 || std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h") {
    std::fputs(kUsage, argc < 2 ? stderr : stdout);
    return argc < 2 ? 2 : 0;
  }
  const Args args = Parse(argc, argv);
  if (!args.error.empty()) return Fail(absl::StrCat(args.error, "\n", kUsage), 2);
  const std::string command = argv[1];
  if (const std::string foreign = ForeignOption(args, command); !foreign.empty()) {
    return Fail(absl::StrCat(foreign.size() == 1 ? "-" : "--", foreign, " is not an option of `",
                             command, "`\n", kUsage),
                2);
  }
  if (command == "smooth") return SmoothCommand(args);
  if (command == "stream") return StreamCommand(args);
  if (command == "health") return HealthCommand(args);
  return Fail(absl::StrCat("unknown command ", command, "\n", kUsage), 2);
}
