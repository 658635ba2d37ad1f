// A program run as a child to the end, measured from outside: wall and CPU seconds and its peak
// resident memory. For the benchmarks that time the CLI end to end.
#ifndef POSEFAIR_BENCH_CHILD_PROCESS_H_
#define POSEFAIR_BENCH_CHILD_PROCESS_H_

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

namespace posefair {

struct ChildRun {
  double wall_seconds = 0;
  double cpu_seconds = 0;   // user + system
  double peak_rss_bytes = 0;
};

// Runs `argv` (argv[0] the program) with stderr to /dev/null; exits the bench if it fails.
inline ChildRun RunChild(const std::vector<std::string>& argv) {
  const auto start = std::chrono::steady_clock::now();
  const pid_t pid = fork();
  if (pid == 0) {
    std::freopen("/dev/null", "w", stderr);
    std::vector<char*> args;
    for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    execv(args[0], args.data());
    _exit(127);
  }
  int status = 0;
  rusage usage{};
  wait4(pid, &status, 0, &usage);
  ChildRun run;
  run.wall_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    std::fprintf(stderr, "%s failed\n", argv[0].c_str());
    std::exit(1);
  }
  run.cpu_seconds = usage.ru_utime.tv_sec + usage.ru_utime.tv_usec * 1e-6 +
                    usage.ru_stime.tv_sec + usage.ru_stime.tv_usec * 1e-6;
  run.peak_rss_bytes = usage.ru_maxrss * 1024.0;
  return run;
}

}  // namespace posefair

#endif  // POSEFAIR_BENCH_CHILD_PROCESS_H_
