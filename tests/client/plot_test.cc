// The before/after plot: gnuplot renders a real PNG and SVG of a bundled trajectory and its
// smoothed output; a missing gnuplot or a wrong extension is a clear error.
#include "client/plot.h"

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/test_support.h"

namespace posefair::testing {
namespace {

using ::testing::HasSubstr;

std::string ReadAll(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

// A plot of `in` smoothed to `out` (both outlive the result: it holds spans).
PlotInput PlotOf(const std::string& title, const Curve& in, const Curve& out) {
  PlotInput plot;
  plot.title = title;
  plot.time = in.time;
  plot.position_in = in.position;
  plot.position_out = out.position;
  plot.orientation_in = in.orientation;
  plot.orientation_out = out.orientation;
  return plot;
}

class PlotTest : public ::testing::Test {
 protected:
  void SetUp() override {
    in_ = FreiburgXyz();
    AddNoise(in_, 3, 0.002, 0.01);
    in_.position[3 * 1000] += 0.05;  // a glitch to mark
    out_ = Smooth(in_, SmoothingOptions(), &summary_);
    plot_ = PlotOf("freiburg1_xyz", in_, out_);
    plot_.position_outlier_threshold = summary_.position.outlier_threshold;
    dir_ = ::testing::TempDir();
  }
  Curve in_, out_;
  TrackSummary summary_;
  PlotInput plot_;
  std::string dir_;
};

TEST_F(PlotTest, RendersAPng) {
  const std::string path = dir_ + "/plot_test.png";
  std::filesystem::remove(path);
  const absl::Status s = WritePlot(path, plot_);
  ASSERT_TRUE(s.ok()) << s;  // gnuplot-nox is installed by scripts/setup.sh
  const std::string png = ReadAll(path);
  ASSERT_GT(png.size(), 20000u);
  EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  // The IHDR chunk: 1400 x 1050 pixels.
  EXPECT_EQ(png.substr(12, 4), "IHDR");
  EXPECT_EQ(static_cast<unsigned char>(png[18]) * 256 + static_cast<unsigned char>(png[19]), 1400);
  EXPECT_EQ(png.substr(png.size() - 8, 4), "IEND");
}

TEST_F(PlotTest, RendersAnSvgWithEveryPanel) {
  const std::string path = dir_ + "/plot_test.svg";
  ASSERT_TRUE(WritePlot(path, plot_).ok());
  const std::string svg = ReadAll(path);
  EXPECT_THAT(svg, HasSubstr("<svg"));
  EXPECT_THAT(svg, HasSubstr("</svg>"));
  EXPECT_THAT(svg, HasSubstr("position"));
  EXPECT_THAT(svg, HasSubstr("orientation (unit quaternion)"));
  EXPECT_THAT(svg, HasSubstr("outliers: 1 position"));  // the glitch, marked
}

// A long track is drawn thinned (an SVG holds an element per point), but its spikes are not:
// a glitch far from any kept row still shows in the correction panel.
TEST_F(PlotTest, LongTracksStaySmallAndKeepTheirSpikes) {
  Curve in = SyntheticCurve(60000, 0.001);
  AddNoise(in, 5, 0.0005, 0.002);
  in.position[3 * 31337 + 1] += 0.2;  // not on a multiple of the stride
  SmoothingOptions named;
  named.position_cutoff_hz = named.orientation_cutoff_hz = 6;
  Curve out = Smooth(in, named);
  // No outlier marks: they would stretch the axis to the spike on their own.
  const PlotInput plot = PlotOf("long", in, out);
  const std::string path = dir_ + "/plot_long.svg";
  ASSERT_TRUE(WritePlot(path, plot).ok());
  const std::string svg = ReadAll(path);
  EXPECT_LT(svg.size(), 4u << 20) << "60k frames";
  // The correction panel's axis reaches the spike (~200 mm): the largest tick label says so.
  double top_tick = 0;
  for (size_t at = svg.find("<text>"); at != std::string::npos; at = svg.find("<text>", at + 1)) {
    top_tick = std::max(top_tick, std::atof(svg.c_str() + at + 6));
  }
  EXPECT_GE(top_tick, 150);
}

TEST_F(PlotTest, ClearErrors) {
  PlotOptions missing;
  missing.gnuplot = "/nonexistent/gnuplot";
  const absl::Status s = WritePlot(dir_ + "/x.png", plot_, missing);
  EXPECT_EQ(s.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(s.message(), HasSubstr("apt-get install gnuplot-nox"));
  EXPECT_EQ(WritePlot(dir_ + "/x.jpg", plot_).code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace posefair::testing
