// StatusLine: one process-wide status line on stderr, guarded by one mutex with the lines
// printed above it.
#include "client/status_line.h"

#include <sys/ioctl.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace posefair {
namespace {

// Back to the line's start and erase it.
constexpr char kEraseLine[] = "\r\x1b[K";

// The line on screen now; empty when none. Guarded by screen_mu.
std::mutex screen_mu;
std::string on_screen;

// Terminal columns, for cutting the status to one line.
size_t Columns() {
  winsize size{};
  if (ioctl(STDERR_FILENO, TIOCGWINSZ, &size) == 0 && size.ws_col > 20) return size.ws_col;
  return 80;
}

void Show(const std::string& line) {  // screen_mu held
  std::fputs(kEraseLine, stderr);
  std::fputs(line.c_str(), stderr);
  std::fflush(stderr);
  on_screen = line;
}

}  // namespace

bool StderrIsTerminal() {
  const char* term = std::getenv("TERM");
  return isatty(STDERR_FILENO) == 1 && !(term != nullptr && std::strcmp(term, "dumb") == 0);
}

void PrintAboveStatus(const std::string& text) {
  std::lock_guard<std::mutex> lock(screen_mu);
  const std::string status = on_screen;
  if (!status.empty()) std::fputs(kEraseLine, stderr);
  std::fputs(text.c_str(), stderr);
  if (!status.empty()) Show(status);
  std::fflush(stderr);
}

StatusLine::StatusLine(std::function<std::string()> render, absl::Duration period)
    : render_(std::move(render)), period_(period), shown_(StderrIsTerminal()) {
  if (!shown_) return;
  Redraw();
  ticker_ = std::thread([this] { Run(); });
}

StatusLine::~StatusLine() {
  if (!shown_) return;
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  wake_.notify_all();
  ticker_.join();
  std::lock_guard<std::mutex> lock(screen_mu);
  std::fputs(kEraseLine, stderr);
  std::fflush(stderr);
  on_screen.clear();
}

void StatusLine::Redraw() {
  if (!shown_) return;
  std::string line = render_();
  if (line.size() > Columns() - 1) line.resize(Columns() - 1);
  std::lock_guard<std::mutex> lock(screen_mu);
  Show(line);
}

void StatusLine::Run() {
  std::unique_lock<std::mutex> lock(mu_);
  while (!stop_) {
    wake_.wait_for(lock, absl::ToChronoNanoseconds(period_), [this] { return stop_; });
    if (stop_) break;
    lock.unlock();
    Redraw();
    lock.lock();
  }
}

}  // namespace posefair
