// posefair-server as a child process on a loopback port of its choosing, its stderr (startup
// line, one line per call) collected: for the process tests and the load generator.
#ifndef POSEFAIR_TESTS_SUPPORT_SERVER_PROCESS_H_
#define POSEFAIR_TESTS_SUPPORT_SERVER_PROCESS_H_

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace posefair::testing {

class ServerProcess {
 public:
  // Starts `binary --listen=127.0.0.1:0 --grace_seconds=120 extra...` and waits for the line
  // naming its port; port() is 0 if it never came.
  explicit ServerProcess(const char* binary, std::vector<std::string> extra = {}) {
    int fds[2];
    if (pipe(fds) != 0) return;
    pid_ = fork();
    if (pid_ == 0) {
      dup2(fds[1], 2);
      close(fds[0]);
      std::vector<std::string> args = {binary, "--listen=127.0.0.1:0", "--grace_seconds=120"};
      args.insert(args.end(), extra.begin(), extra.end());
      std::vector<char*> argv;
      for (std::string& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      execv(binary, argv.data());
      _exit(127);
    }
    close(fds[1]);
    err_ = fdopen(fds[0], "r");
    // The first line says where it listens: "... (port N) ...".
    char line[512];
    while (fgets(line, sizeof(line), err_) != nullptr) {
      log_ += line;
      const char* p = strstr(line, "(port ");
      if (p != nullptr) {
        port_ = atoi(p + 6);
        break;
      }
    }
    // Keep draining the log so the server never blocks on a full pipe.
    reader_ = std::thread([this] {
      char buf[512];
      while (fgets(buf, sizeof(buf), err_) != nullptr) {
        std::lock_guard<std::mutex> lock(mu_);
        log_ += buf;
      }
    });
  }
  ~ServerProcess() {
    if (pid_ > 0 && !waited_) {
      kill(pid_, SIGKILL);
      Wait();
    }
    if (reader_.joinable()) reader_.join();
    if (err_ != nullptr) fclose(err_);
  }
  ServerProcess(const ServerProcess&) = delete;
  ServerProcess& operator=(const ServerProcess&) = delete;

  int port() const { return port_; }
  pid_t pid() const { return pid_; }
  std::string address() const { return "127.0.0.1:" + std::to_string(port_); }
  void Signal(int sig) { kill(pid_, sig); }
  // Exit code, or 128 + the signal that ended it.
  int Wait() {
    int status = 0;
    waitpid(pid_, &status, 0);
    waited_ = true;
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  }
  // The whole log once the process has ended.
  std::string log() {
    if (reader_.joinable()) reader_.join();
    return log_so_far();
  }
  // What it has written so far.
  std::string log_so_far() {
    std::lock_guard<std::mutex> lock(mu_);
    return log_;
  }

 private:
  pid_t pid_ = -1;
  FILE* err_ = nullptr;
  int port_ = 0;
  bool waited_ = false;
  std::thread reader_;
  std::mutex mu_;
  std::string log_;
};

}  // namespace posefair::testing

#endif  // POSEFAIR_TESTS_SUPPORT_SERVER_PROCESS_H_
