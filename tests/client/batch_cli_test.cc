// `posefair smooth` over many files (client/batch_command.h), run as a user runs it: a folder
// of mixed files with one malformed, several inputs, --server, the command-line errors, and the
// plain progress lines off a terminal (the terminal display: batch_progress_tty_test.py).
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/cli_runner.h"
#include "tests/support/server_process.h"
#include "tests/support/test_support.h"

namespace posefair {
namespace {

namespace fs = std::filesystem;
using ::posefair::testing::CliRun;
using ::posefair::testing::Posefair;
using ::posefair::testing::Scratch;
using ::testing::HasSubstr;
using ::testing::Not;

std::string Read(const fs::path& path) { return testing::ReadText(path.string()); }

// A fresh folder with the bundled TUM trajectory (whole and cut), the bundled BVH, a CSV and
// one malformed file.
fs::path MixedFolder(const std::string& name) {
  const fs::path dir = Scratch(name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string tum = Read(testing::BundledDataPath("freiburg1_xyz-groundtruth.txt"));
  std::ofstream(dir / "whole.txt", std::ios::binary) << tum;
  std::ofstream(dir / "cut.txt", std::ios::binary) << tum.substr(0, tum.find('\n', 20000) + 1);
  fs::copy_file(testing::BundledDataPath("cmu_131_01_walk_2s.bvh"), dir / "walk.bvh");
  std::ofstream csv(dir / "marker.csv");
  csv << "time,x,y,z\n";
  for (int i = 0; i < 500; ++i) csv << i * 0.01 << "," << std::sin(i * 0.03) << ",0," << i * 1e-3 << "\n";
  csv.close();
  std::ofstream(dir / "broken.txt") << "1305031098.6659 1.3563 0.6305\n";
  std::ofstream(dir / ".hidden.txt") << "not an input\n";
  return dir;
}

// The output of smoothing one file alone, for comparison.
std::string SmoothedAlone(const fs::path& input, const std::string& extra = "") {
  const std::string out = Scratch("alone_" + input.filename().string());
  const CliRun run = Posefair("smooth " + input.string() + " -o " + out + " " + extra);
  EXPECT_EQ(run.exit_code, 0) << run.err;
  return Read(out);
}

TEST(BatchCliTest, AFolderWithAMalformedFileSmoothsTheRestAndNamesTheFailure) {
  const fs::path in = MixedFolder("mixed_in");
  const fs::path out = Scratch("mixed_out");
  fs::remove_all(out);
  const CliRun run = Posefair("smooth " + in.string() + " -o " + out.string() + " --jobs 2");
  EXPECT_EQ(run.exit_code, 1) << run.err;
  EXPECT_THAT(run.err, HasSubstr("broken.txt: FAILED: "));
  EXPECT_THAT(run.err, HasSubstr("broken.txt: line 1: expected 8 columns, found 3"));
  EXPECT_THAT(run.err, HasSubstr("4 of 5 files smoothed"));
  EXPECT_THAT(run.err, HasSubstr("1 failed"));
  // Plain lines off a terminal: one per file, no status line.
  for (const char* name : {"whole.txt", "cut.txt", "walk.bvh", "marker.csv", "broken.txt"}) {
    EXPECT_THAT(run.err, HasSubstr(std::string("] ") + name + ": ")) << name;
  }
  EXPECT_THAT(run.err, Not(HasSubstr("\x1b[K")));
  EXPECT_FALSE(fs::exists(out / "broken.txt"));
  EXPECT_FALSE(fs::exists(out / ".hidden.txt"));
  for (const auto& e : fs::directory_iterator(out)) {
    EXPECT_THAT(e.path().string(), Not(HasSubstr(".partial")));
  }
  // Each output is what smoothing the file alone gives.
  for (const char* name : {"whole.txt", "cut.txt", "walk.bvh", "marker.csv"}) {
    EXPECT_EQ(Read(out / name), SmoothedAlone(in / name)) << name;
  }
}

TEST(BatchCliTest, SeveralInputsThroughAServerGiveTheInProcessOutputs) {
  const fs::path in = MixedFolder("server_in");
  fs::remove(in / "broken.txt");
  testing::ServerProcess server(POSEFAIR_SERVER);
  ASSERT_GT(server.port(), 0);
  const fs::path out = Scratch("server_out");
  fs::remove_all(out);
  const CliRun run = Posefair("smooth " + (in / "whole.txt").string() + " " +
                              (in / "walk.bvh").string() + " -o " + out.string() +
                              " --position-cutoff 5 --orientation-cutoff 5 --report " +
                              (out / "reports").string() +
                              " --server 127.0.0.1:" + std::to_string(server.port()));
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_THAT(run.err, HasSubstr("2 of 2 files smoothed"));
  const std::string cutoffs = "--position-cutoff 5 --orientation-cutoff 5";
  EXPECT_EQ(Read(out / "whole.txt"), SmoothedAlone(in / "whole.txt", cutoffs));
  EXPECT_EQ(Read(out / "walk.bvh"), SmoothedAlone(in / "walk.bvh", cutoffs));
  EXPECT_THAT(Read(out / "reports" / "whole.txt.json"), HasSubstr("\"cutoffHz\": 5"));
  EXPECT_TRUE(fs::exists(out / "reports" / "walk.bvh.json"));
}

TEST(BatchCliTest, CommandLineErrorsAreNamed) {
  const fs::path in = MixedFolder("errors_in");
  const std::string a = (in / "whole.txt").string(), b = (in / "cut.txt").string();
  EXPECT_THAT(Posefair("smooth " + a + " " + b).err, HasSubstr("give -o DIR"));
  EXPECT_THAT(Posefair("smooth " + a + " " + b + " -o " + b).err, HasSubstr("not one"));
  EXPECT_THAT(Posefair("smooth " + a + " " + a + " -o " + Scratch("dup")).err,
              HasSubstr("would both be written as whole.txt"));
  EXPECT_THAT(Posefair("smooth " + in.string() + " -o " + in.string()).err,
              HasSubstr("would be overwritten"));
  EXPECT_THAT(Posefair("smooth " + a + " " + b + " -o " + Scratch("p") + " --plot x.png").err,
              HasSubstr("--plot draws one file"));
  EXPECT_THAT(Posefair("smooth " + a + " " + Scratch("missing.txt") + " -o " + Scratch("m")).err,
              HasSubstr("missing.txt: no such file or folder"));
  const CliRun jobs = Posefair("smooth " + a + " " + b + " -o " + Scratch("j") + " --jobs 0");
  EXPECT_EQ(jobs.exit_code, 2);
  EXPECT_THAT(jobs.err, HasSubstr("--jobs: must be at least 1"));
}

}  // namespace
}  // namespace posefair
