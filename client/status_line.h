// The last line of a terminal kept as a live status (a batch's progress bar, a long file's
// phase), with other stderr lines printed above it. Off where stderr is not a terminal.
#ifndef POSEFAIR_CLIENT_STATUS_LINE_H_
#define POSEFAIR_CLIENT_STATUS_LINE_H_

#include <condition_variable>
#include <functional>
#include <mutex>
#include <string>
#include <thread>

#include "absl/time/time.h"

namespace posefair {

// Whether stderr is a terminal that takes the status line (not TERM=dumb).
bool StderrIsTerminal();

// Prints `text` (whole lines) to stderr, above the status line when one is shown.
void PrintAboveStatus(const std::string& text);

// While alive, shows render() as the status line, redrawn every `period` and on Redraw();
// cleared when destroyed. On a stderr that is not a terminal it shows nothing.
//
// Example:
//   StatusLine status([&] { return absl::StrCat("reading ", name); });
class StatusLine {
 public:
  explicit StatusLine(std::function<std::string()> render,
                      absl::Duration period = absl::Milliseconds(200));
  ~StatusLine();
  StatusLine(const StatusLine&) = delete;
  StatusLine& operator=(const StatusLine&) = delete;

  // Redraws render() now (from any thread), e.g. when a file is done: a batch of short files
  // can finish between two periods.
  void Redraw();

 private:
  void Run();

  std::function<std::string()> render_;
  absl::Duration period_;
  bool shown_;
  std::mutex mu_;
  std::condition_variable wake_;
  bool stop_ = false;
  std::thread ticker_;
};

}  // namespace posefair

#endif  // POSEFAIR_CLIENT_STATUS_LINE_H_
