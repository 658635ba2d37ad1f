// SmoothFiles: list the inputs, check the output folder, run the files on worker threads,
// show progress, print the table.
#include "client/batch_command.h"

#include <algorithm>
#include <atomic>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <optional>
#include <thread>

#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "absl/time/clock.h"
#include "client/status_line.h"

namespace posefair {
namespace {

namespace fs = std::filesystem;

struct Input {
  std::string path;
  std::string name;  // the output's name
  uint64_t bytes = 0;
};

// What became of one file.
struct Outcome {
  bool done = false;
  int code = 0;
  int64_t frames = 0;
  double seconds = 0;
  std::string reason;  // of a failure: the last thing the file's smoothing said
};

bool Hidden(const std::string& name) {
  return absl::StartsWith(name, ".") || absl::EndsWith(name, ".partial");
}

// The command's inputs: its positionals, then the lines of --input-list (blank and '#'
// lines left out); nullopt (message said) when the list cannot be read.
std::optional<std::vector<std::string>> InputPaths(const Args& a) {
  std::vector<std::string> paths = a.positional;
  const std::optional<std::string> list = Get(a, "input-list");
  if (!list) return paths;
  std::ifstream in(*list);
  if (!in) {
    Fail(absl::StrCat("--input-list ", *list, ": cannot read it"), 2);
    return std::nullopt;
  }
  for (std::string line; std::getline(in, line);) {
    absl::string_view path = absl::StripAsciiWhitespace(line);
    if (!path.empty() && path[0] != '#') paths.emplace_back(path);
  }
  return paths;
}

// --share K/N: this run's share of the inputs, every N-th from the K-th (a Kubernetes Indexed
// Job's completion index K of N); all of them without it. False (message said) if malformed.
bool TakeShare(const Args& a, std::vector<Input>& inputs) {
  const std::optional<std::string> share = Get(a, "share");
  if (!share) return true;
  const std::vector<std::string> parts = absl::StrSplit(*share, '/');
  int k, n;
  if (parts.size() != 2 || !absl::SimpleAtoi(parts[0], &k) || !absl::SimpleAtoi(parts[1], &n) ||
      n < 1 || k < 0 || k >= n) {
    Fail(absl::StrCat("--share ", *share, ": use K/N with 0 <= K < N"), 2);
    return false;
  }
  std::vector<Input> mine;
  for (size_t i = 0; i < inputs.size(); ++i) {
    if (static_cast<int>(i % n) == k) mine.push_back(inputs[i]);
  }
  inputs = std::move(mine);
  return true;
}

// The inputs, folders expanded; nullopt (message said) when one is missing or two share a name.
std::optional<std::vector<Input>> ListInputs(const std::vector<std::string>& paths) {
  std::vector<Input> inputs;
  std::error_code error;
  for (const std::string& path : paths) {
    if (fs::is_directory(path, error)) {
      std::vector<Input> folder;
      for (const fs::directory_entry& e : fs::directory_iterator(path, error)) {
        const std::string name = e.path().filename().string();
        if (e.is_regular_file(error) && !Hidden(name)) {
          folder.push_back({e.path().string(), name, e.file_size(error)});
        }
      }
      std::sort(folder.begin(), folder.end(),
                [](const Input& x, const Input& y) { return x.name < y.name; });
      inputs.insert(inputs.end(), folder.begin(), folder.end());
    } else if (fs::is_regular_file(path, error)) {
      inputs.push_back({path, fs::path(path).filename().string(), fs::file_size(path, error)});
    } else {
      Fail(absl::StrCat(path, ": no such file or folder"), 2);
      return std::nullopt;
    }
  }
  std::map<std::string, std::string> seen;
  for (const Input& in : inputs) {
    auto [it, added] = seen.emplace(in.name, in.path);
    if (!added) {
      Fail(absl::StrCat(in.path, " and ", it->second, " would both be written as ", in.name), 2);
      return std::nullopt;
    }
  }
  return inputs;
}

// The folder `flag` names, made if missing; nullopt (message said) when it cannot be.
std::optional<fs::path> OutputFolder(const Args& a, const std::string& flag) {
  const std::optional<std::string> dir = Get(a, flag);
  if (!dir) return std::nullopt;
  std::error_code error;
  fs::create_directories(*dir, error);
  if (!fs::is_directory(*dir, error)) {
    Fail(absl::StrCat("-", flag.size() > 1 ? "-" : "", flag, " ", *dir,
                      ": several inputs are written into a folder, and this is not one"), 2);
    return std::nullopt;
  }
  return fs::path(*dir);
}

std::string Quantity(double n) {
  if (n >= 1e6) return absl::StrFormat("%.2f M", n / 1e6);
  if (n >= 1e3) return absl::StrFormat("%.1f k", n / 1e3);
  return absl::StrFormat("%.0f ", n);
}

std::string Clock(double seconds) {
  const int s = static_cast<int>(seconds + 0.5);
  return absl::StrFormat("%d:%02d", s / 60, s % 60);
}

// The batch's shared state: outcomes, what is running, and the progress line's text.
class Batch {
 public:
  explicit Batch(std::vector<Input> inputs) : inputs_(std::move(inputs)), outcomes_(inputs_.size()) {
    for (const Input& in : inputs_) bytes_total_ += in.bytes;
  }

  const std::vector<Input>& inputs() const { return inputs_; }
  const std::vector<Outcome>& outcomes() const { return outcomes_; }

  void Start(size_t i, const PhaseWatch* watch) {
    std::lock_guard<std::mutex> lock(mu_);
    running_[i] = watch;
  }

  // Records a file's end; off a terminal, says it in one line.
  void Finish(size_t i, Outcome outcome) {
    std::string line;
    {
      std::lock_guard<std::mutex> lock(mu_);
      running_.erase(i);
      outcome.done = true;
      outcomes_[i] = outcome;
      ++finished_;
      bytes_done_ += inputs_[i].bytes;
      if (outcome.code == 0) frames_done_ += outcome.frames;
      line = absl::StrFormat("[%d/%d] %s: ", finished_, inputs_.size(), inputs_[i].name);
      absl::StrAppend(&line, outcome.code == 0
                                 ? absl::StrFormat("%d frames in %.2f s", outcome.frames,
                                                   outcome.seconds)
                                 : absl::StrCat("FAILED: ", outcome.reason));
    }
    if (!StderrIsTerminal() || outcome.code != 0) PrintAboveStatus(line + "\n");
  }

  // The progress line: a bar by bytes, files and frames done, rate, time left, what runs.
  std::string Render() {
    std::lock_guard<std::mutex> lock(mu_);
    const double elapsed = absl::ToDoubleSeconds(absl::Now() - start_);
    const double part = bytes_total_ > 0 ? double(bytes_done_) / double(bytes_total_)
                                         : double(finished_) / double(inputs_.size());
    constexpr int kWidth = 24;
    const int filled = static_cast<int>(part * kWidth);
    std::string line = absl::StrCat("[", std::string(filled, '#'), std::string(kWidth - filled, '.'),
                                    "] ", finished_, "/", inputs_.size(), " files, ",
                                    Quantity(double(frames_done_)), "frames, ",
                                    Quantity(frames_done_ / std::max(elapsed, 1e-9)), "frames/s");
    if (part > 0) absl::StrAppend(&line, ", ", Clock(elapsed * (1 - part) / part), " left");
    for (const auto& [i, watch] : running_) {
      absl::StrAppend(&line, "; ", inputs_[i].name, " ", watch->phase());
    }
    return line;
  }

 private:
  std::vector<Input> inputs_;
  std::vector<Outcome> outcomes_;
  uint64_t bytes_total_ = 0;
  std::mutex mu_;
  std::map<size_t, const PhaseWatch*> running_;
  size_t finished_ = 0;
  uint64_t bytes_done_ = 0;
  int64_t frames_done_ = 0;
  absl::Time start_ = absl::Now();
};

// The reason a file failed: the last "posefair: ..." line its smoothing said.
std::string ReasonOf(const std::string& said) {
  std::string reason = "failed";
  for (absl::string_view line : absl::StrSplit(said, '\n', absl::SkipEmpty())) {
    if (absl::ConsumePrefix(&line, "posefair: ")) reason = std::string(line);
  }
  return reason;
}

void SmoothOne(const Args& a, const FileSmoother& smooth, const fs::path& out,
               const std::optional<fs::path>& reports, Batch& batch, size_t i) {
  const Input& in = batch.inputs()[i];
  Args file_args = a;
  file_args.named["o"] = (out / in.name).string();
  if (reports) file_args.named["report"] = (*reports / (in.name + ".json")).string();
  PhaseWatch watch;
  batch.Start(i, &watch);
  MessageCapture said;
  const absl::Time start = absl::Now();
  Outcome o;
  o.code = smooth(file_args, in.path, &o.frames);
  o.seconds = absl::ToDoubleSeconds(absl::Now() - start);
  if (o.code != 0) o.reason = ReasonOf(said.text());
  batch.Finish(i, o);
}

void PrintTable(const Batch& batch, double seconds) {
  size_t width = 4, failed = 0;
  int64_t frames = 0;
  for (const Input& in : batch.inputs()) width = std::max(width, in.name.size());
  std::string table = absl::StrFormat("%-*s %10s %9s  %s\n", width, "file", "frames", "seconds",
                                      "result");
  for (size_t i = 0; i < batch.inputs().size(); ++i) {
    const Outcome& o = batch.outcomes()[i];
    failed += o.code != 0;
    frames += o.code == 0 ? o.frames : 0;
    absl::StrAppend(&table, absl::StrFormat("%-*s %10s %9.2f  %s\n", width, batch.inputs()[i].name,
                                            o.frames > 0 ? absl::StrCat(o.frames) : "-", o.seconds,
                                            o.code == 0 ? "ok" : "FAILED: " + o.reason));
  }
  absl::StrAppend(&table, absl::StrFormat("%d of %d files smoothed, %d frames in %.2f s (%s"
                                          "frames/s)%s\n",
                                          batch.inputs().size() - failed, batch.inputs().size(),
                                          frames, seconds, Quantity(frames / std::max(seconds, 1e-9)),
                                          failed ? absl::StrCat("; ", failed, " failed") : ""));
  PrintAboveStatus(table);
}

}  // namespace

bool IsBatch(const Args& a) {
  std::error_code error;
  return a.positional.size() > 1 || Get(a, "input-list") || Get(a, "share") ||
         (a.positional.size() == 1 && fs::is_directory(a.positional[0], error));
}

int SmoothFiles(const Args& a, const FileSmoother& smooth) {
  if (Get(a, "plot")) return Fail("--plot draws one file: not with several inputs", 2);
  if (!Get(a, "o")) return Fail("-o: several inputs are written into a folder: give -o DIR", 2);
  int jobs = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  if (!NumberOption(a, "jobs", [&](double v) { jobs = static_cast<int>(v); })) return 2;
  if (jobs < 1) return Fail("--jobs: must be at least 1", 2);
  const std::optional<std::vector<std::string>> paths = InputPaths(a);
  if (!paths) return 2;
  std::optional<std::vector<Input>> inputs = ListInputs(*paths);
  if (!inputs) return 2;
  if (inputs->empty()) return Fail("no input files", 2);
  if (!TakeShare(a, *inputs)) return 2;
  if (inputs->empty()) {
    Say("posefair: no inputs in share %s: nothing to do", *Get(a, "share"));
    return 0;
  }
  const std::optional<fs::path> out = OutputFolder(a, "o");
  if (!out) return 2;
  const std::optional<fs::path> reports = OutputFolder(a, "report");
  if (Get(a, "report") && !reports) return 2;
  std::error_code error;
  for (const Input& in : *inputs) {
    if (fs::equivalent(fs::path(in.path).parent_path(), *out, error)) {
      return Fail(absl::StrCat(in.path, ": the output folder is its own: it would be overwritten"), 2);
    }
  }
  Batch batch(*std::move(inputs));
  const absl::Time start = absl::Now();
  {
    StatusLine status([&batch] { return batch.Render(); });
    std::atomic<size_t> next{0};
    std::vector<std::thread> workers;
    const size_t n = batch.inputs().size();
    for (int w = 0; w < std::min<int>(jobs, static_cast<int>(n)); ++w) {
      workers.emplace_back([&] {
        for (size_t i; (i = next.fetch_add(1)) < n;) {
          SmoothOne(a, smooth, *out, reports, batch, i);
          status.Redraw();
        }
      });
    }
    for (std::thread& t : workers) t.join();
  }
  PrintTable(batch, absl::ToDoubleSeconds(absl::Now() - start));
  for (const Outcome& o : batch.outcomes()) {
    if (o.code != 0) return 1;
  }
  return 0;
}

}  // namespace posefair
