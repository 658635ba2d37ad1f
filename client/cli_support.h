// What the posefair CLI's commands share: its argument parser and option readers, the
// connection (in-process service or --server), the summary lines and whole-or-nothing writes.
#ifndef POSEFAIR_CLIENT_CLI_SUPPORT_H_
#define POSEFAIR_CLIENT_CLI_SUPPORT_H_

#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "google/protobuf/message.h"
#include "grpcpp/grpcpp.h"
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

// Prints "posefair: MESSAGE" to stderr; returns `code`.
int Fail(const std::string& message, int code = 1);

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

// The options both commands take, and those of `smooth` only; false (message printed) on a
// bad value.
bool ReadSmoothingOptions(const Args& a, v1::SmoothingOptions& options);
bool ReadBatchOptions(const Args& a, v1::SmoothingOptions& options);

// The service: --server's, or one in this process behind gRPC's in-process channel, which is
// the same service behind the same client code as a remote one (a worker per core, so the
// tracks of one request are smoothed in parallel).
struct Connection {
  std::string auth_token;
  std::unique_ptr<WorkerPool> pool;
  std::unique_ptr<MotionSmootherService> service;
  std::unique_ptr<grpc::Server> server;
  std::shared_ptr<grpc::Channel> channel;
};
std::optional<Connection> Connect(const Args& a);

// One track's diagnostics as summary lines on stderr, and the words for how its weight was
// chosen and why its solve stopped.
void PrintSummary(const v1::TrackDiagnostics& d);
std::string WeightSource(const v1::CurveDiagnostics& c);
std::string Termination(const v1::CurveDiagnostics& c);

// Writes `text` to `path` whole or not at all (to PATH.partial, then renamed); exit code.
int WriteOutputFile(const std::string& path, const std::string& text);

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
