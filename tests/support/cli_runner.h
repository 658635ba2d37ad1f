// Runs the posefair CLI (POSEFAIR_CLI, set by the test's target) as a user would, with
// scratch files per test process: what the CLI suites share.
#ifndef POSEFAIR_TESTS_SUPPORT_CLI_RUNNER_H_
#define POSEFAIR_TESTS_SUPPORT_CLI_RUNNER_H_

#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "gtest/gtest.h"

namespace posefair::testing {

struct CliRun {
  int exit_code;
  std::string err;
};

// ctest runs the tests of this file in parallel processes: every scratch file is per process.
inline std::string Scratch(const std::string& name) {
  return ::testing::TempDir() + "/posefair_cli_" + std::to_string(getpid()) + "_" + name;
}

inline CliRun Posefair(const std::string& args) {
  const std::string err_file = Scratch("stderr.txt");
  const std::string command = std::string(POSEFAIR_CLI) + " " + args + " 2>" + err_file;
  const int status = std::system(command.c_str());
  std::ifstream in(err_file);
  std::stringstream ss;
  ss << in.rdbuf();
  return CliRun{WEXITSTATUS(status), ss.str()};
}

inline std::string Write(const std::string& name, const std::string& text) {
  const std::string path = Scratch(name);
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

// A file's bytes ("" when it cannot be read).
inline std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

inline std::vector<std::string> Lines(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

}  // namespace posefair::testing

#endif  // POSEFAIR_TESTS_SUPPORT_CLI_RUNNER_H_
