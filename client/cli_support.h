// What the posefair CLI's commands share: its argument parser and option readers, the
// connection (in-process service or --server), the summary lines and whole-or-nothing writes.
#ifndef POSEFAIR_CLIENT_CLI_SUPPORT_H_
#define POSEFAIR_CLIENT_CLI_SUPPORT_H_

#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "google/protobuf/message.h"
#include "grpcpp/grpcpp.h"
#include "core/batch/track.h"
#include "posefair/v1/posefair.pb.h"
#include "server/motion_smoother_service.h"
#include "server/worker_pool.h"

namespace posefair {

// Arguments as `--name value`, `--name=value` or `-o value`, plus positionals. Hand-written
// because Abseil flags cannot have dashes in their names, and these are the documented ones.
// Options that may be given more than once (--joint) keep every value in `repeated`.
struct Args {
  std::vector<std::string> positional;
  std::map<std::string, std::string> named;
  std::map<std::string, std::vector<std::string>> repeated;
  std::string error;
};

Args Parse(int argc, char** argv);

std::optional<std::string> Get(const Args& a, const std::string& name);

// The smooth command's messages (summaries, notes, failures) go to stderr, or, on a thread
// that holds a MessageCapture (a file of a batch, smoothed beside others), into that capture,
// which the batch prints with the file's outcome so that files do not interleave.
void Say(const std::string& line);
template <typename... T>
void Say(const absl::FormatSpec<T...>& format, const T&... values) {
  Say(absl::StrFormat(format, values...));
}
class MessageCapture {
 public:
  MessageCapture();
  ~MessageCapture();
  MessageCapture(const MessageCapture&) = delete;
  MessageCapture& operator=(const MessageCapture&) = delete;
  // The lines said on this thread since construction, each ending in a newline.
  const std::string& text() const { return text_; }

 private:
  friend void Say(const std::string& line);
  std::string text_;
  MessageCapture* outer_;
};

// The phase of the file the calling thread is smoothing ("reading", "solving", "writing"),
// for a status line to show: recorded by the thread's PhaseWatch, ignored without one.
void Phase(const char* name);
class PhaseWatch {
 public:
  PhaseWatch();
  ~PhaseWatch();
  PhaseWatch(const PhaseWatch&) = delete;
  PhaseWatch& operator=(const PhaseWatch&) = delete;
  // The latest phase ("" before any) and how long it has lasted; any thread may ask.
  std::string phase() const { return phase_.load(); }
  absl::Duration elapsed() const { return absl::Now() - absl::FromUnixNanos(since_.load()); }

 private:
  friend void Phase(const char* name);
  std::atomic<const char*> phase_{""};
  std::atomic<int64_t> since_;
  PhaseWatch* outer_;
};

// Says "posefair: MESSAGE"; returns `code`.
int Fail(const std::string& message, int code = 1);

// False (message printed) when -o, --report or --plot names the regular file `input` is,
// through a link, a hard link or standard input: the capture would be replaced.
bool OutputsSpareTheInput(const Args& a, const std::string& input);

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

std::string Basename(const std::string& path);

// The smoothing options both commands take (weights, cutoffs, loss, gap split, solver
// bounds), and those of `smooth` only; false (message printed) on a bad value.
bool ReadSmoothingOptions(const Args& a, v1::SmoothingOptions& options);
bool ReadBatchOptions(const Args& a, v1::SmoothingOptions& options);

// The service: --server's, or one in this process (a worker per core, so the tracks of one
// request are smoothed in parallel). Batch smoothing calls the in-process service directly
// (SmoothColumns); streams go through gRPC's in-process channel, the same client code as remote.
struct Connection {
  std::string auth_token;
  std::unique_ptr<WorkerPool> pool;
  std::unique_ptr<MotionSmootherService> service;
  std::unique_ptr<grpc::Server> server;
  std::shared_ptr<grpc::Channel> channel;
};
std::optional<Connection> Connect(const Args& a);

// A track given as views over the caller's columns: name, pinned frames and own options in
// `meta` (its columns unused), the frames in `columns`; and where its results go.
struct ColumnTrack {
  v1::Track meta;
  TrackView columns;
};
struct SmoothedColumns {
  std::vector<double> position, orientation;  // sized like the input's columns
};
// Smooths `tracks` into `out` (one each, same order); diagnostics in order. In-process the core
// reads the columns where they are and writes the results into `out`; through --server they go
// into one request (the only copy).
absl::StatusOr<std::vector<v1::TrackDiagnostics>> SmoothColumns(
    const Connection& c, const std::vector<ColumnTrack>& tracks,
    const v1::SmoothingOptions& options, absl::Duration timeout,
    std::vector<SmoothedColumns>& out);

// One track's diagnostics as summary lines on stderr, and the words for how its weight was
// chosen and why its solve stopped.
void PrintSummary(const v1::TrackDiagnostics& d);
std::string WeightSource(const v1::CurveDiagnostics& c);
std::string Termination(const v1::CurveDiagnostics& c);


// Writes `message` as indented JSON to `path`; exit code.
int WriteJson(const std::string& path, const google::protobuf::Message& message);

// --report of a call that failed: its status, and TERMINATION_CANCELLED when the solve was
// stopped (cancelled, or its deadline passed). gRPC gives a failed call no response, so there
// are no per-curve diagnostics to report.
int WriteFailureReport(const std::string& path, const absl::Status& status);

// --pin's frames: "0,120-130" as sorted indices; false (message printed) when malformed.
bool ReadPins(const Args& a, std::vector<int64_t>& pins);

}  // namespace posefair

#endif  // POSEFAIR_CLIENT_CLI_SUPPORT_H_
