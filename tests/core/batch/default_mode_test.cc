// The default mode (no weight named) on the kinds of real trajectory it meets: low-rate tracks
// and irregular keyframes stay whole and get smoothed, choices at an end of GCV's range say so,
// each curve says where its weight came from, and a clean file's rounding is not outliers.
#include <cmath>
#include <random>
#include <string>

#include "core/batch/smoother.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/status_matchers.h"
#include "tests/support/test_support.h"

namespace posefair::testing {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180;

// SyntheticCurve's motion played `slower` times slower at the steps `times`.
Curve SlowMotion(const std::vector<double>& times, double slower) {
  Curve c;
  for (double t : times) {
    // Frame 1 of a two-frame curve with step t / slower is the motion at that time.
    const Curve at = SyntheticCurve(2, t / slower);
    c.time.push_back(t);
    c.position.insert(c.position.end(), at.position.begin() + 3, at.position.end());
    c.orientation.insert(c.orientation.end(), at.orientation.begin() + 4, at.orientation.end());
  }
  return c;
}

// The default mode's summary of SlowMotion(times, slower) with seeded noise.
TrackSummary DefaultModeSummary(const std::vector<double>& times, double slower, unsigned seed,
                                double sigma_m, double sigma_rad) {
  Curve track = SlowMotion(times, slower);
  AddNoise(track, seed, sigma_m, sigma_rad);
  TrackSummary s;
  Smooth(track, SmoothingOptions(), &s);
  return s;
}

std::vector<double> UniformTimes(int n, double step, double start = 0) {
  std::vector<double> t;
  for (int k = 0; k < n; ++k) t.push_back(start + k * step);
  return t;
}

TEST(DefaultModeTest, ALowRateTrackIsOnePieceAndSmoothed) {
  // A georeferenced track at 0.7 Hz: every step (1.4 s) is longer than the 1 s floor.
  const Curve clean = SlowMotion(UniformTimes(400, 1.4, 1.7e9), 20);
  Curve noisy = clean;
  AddNoise(noisy, 11, 0.01, 1 * kDeg);
  TrackSummary s;
  const Curve out = Smooth(noisy, SmoothingOptions(), &s);
  EXPECT_EQ(s.pieces, 1);
  EXPECT_EQ(s.unbridged_frames, 0);
  EXPECT_EQ(s.position.weight_choice, WeightChoice::kAutomatic);
  EXPECT_EQ(s.orientation.weight_choice, WeightChoice::kAutomatic);
  EXPECT_LT(PositionRmse(out, clean), 0.7 * PositionRmse(noisy, clean));
  EXPECT_LT(AngleRms(out, clean), 0.7 * AngleRms(noisy, clean));
}

TEST(DefaultModeTest, IrregularKeyframesAreOnePiece) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> step(0.5, 3.0);
  std::vector<double> times{0};
  for (int k = 1; k < 32; ++k) times.push_back(times.back() + step(rng));
  const TrackSummary s = DefaultModeSummary(times, 40, 6, 0.005, 0.5 * kDeg);
  EXPECT_EQ(s.pieces, 1);
  EXPECT_EQ(s.position.weight_choice, WeightChoice::kAutomatic);
  EXPECT_GT(s.position.rms_correction, 0);
}

TEST(DefaultModeTest, ALossFarBeyondTheTracksRhythmStillSplits) {
  struct Case {
    double step, jump;
    int pieces;
  };
  // 100 Hz: the 1 s floor rules (0.5 s bridged, 2 s split); 1 Hz: ten steps rule.
  for (const Case c : {Case{0.01, 0.5, 1}, Case{0.01, 2, 2}, Case{1, 5, 1}, Case{1, 60, 2}}) {
    std::vector<double> times = UniformTimes(100, c.step);
    const std::vector<double> after = UniformTimes(100, c.step, times.back() + c.jump);
    times.insert(times.end(), after.begin(), after.end());
    const TrackSummary s = DefaultModeSummary(times, c.step * 50, 3, 0.002, 0.2 * kDeg);
    EXPECT_EQ(s.pieces, c.pieces) << "step " << c.step << " s, loss " << c.jump << " s";
  }
}

// A split track reports its longest piece's choice and loss, and counts the short pieces that
// got the default cutoff.
TEST(DefaultModeTest, ASplitTrackCountsItsShortPieces) {
  std::vector<double> times = UniformTimes(500, 0.01);
  const std::vector<double> after = UniformTimes(5, 0.01, 8);  // after a 3 s loss
  times.insert(times.end(), after.begin(), after.end());
  const TrackSummary s = DefaultModeSummary(times, 1, 2, 0.002, 0.3 * kDeg);
  ASSERT_EQ(s.pieces, 2);
  EXPECT_EQ(s.position.weight_choice, WeightChoice::kAutomatic);
  EXPECT_EQ(s.position.robust_loss, RobustLoss::kHuber);  // the long piece's, not the last's
  EXPECT_TRUE(s.position.automatic);
  EXPECT_EQ(s.position.default_pieces, 1);
  EXPECT_EQ(s.orientation.default_pieces, 1);
}

TEST(DefaultModeTest, EachCurveSaysWhereItsWeightCameFrom) {
  Curve in = SyntheticCurve(300, 0.01);
  AddNoise(in, 4, 0.002, 0.3 * kDeg);
  SmoothingOptions named;
  named.position_cutoff_hz = 5;  // orientation: nothing named, so automatic
  TrackSummary s;
  Smooth(in, named, &s);
  EXPECT_EQ(s.position.weight_choice, WeightChoice::kNamed);
  EXPECT_EQ(s.orientation.weight_choice, WeightChoice::kAutomatic);
  EXPECT_GT(s.orientation.search_highest_cutoff_hz, s.orientation.search_lowest_cutoff_hz);
  EXPECT_NEAR(s.orientation.search_highest_cutoff_hz, 0.9 * 50, 1e-6);

  // Fewer instants than GCV needs: the default cutoff, not "as asked".
  TrackSummary few;
  Smooth(Frames(in, 0, kMinAutomaticInstants - 1), SmoothingOptions(), &few);
  EXPECT_EQ(few.position.weight_choice, WeightChoice::kDefault);
  EXPECT_EQ(few.position.search_bound, SearchBound::kNone);
  EXPECT_STREQ(WeightChoiceName(few.position.weight_choice), "DEFAULT");
}

TEST(DefaultModeTest, ChoicesAtAnEndOfTheSearchSaySo) {
  // Noise-free motion wants no smoothing: the highest cutoff.
  TrackSummary clean;
  Smooth(SyntheticCurve(2000, 0.005), SmoothingOptions(), &clean);
  EXPECT_EQ(clean.position.search_bound, SearchBound::kHighestCutoff)
      << "cutoff " << clean.position.cutoff_hz;
  EXPECT_NEAR(clean.position.cutoff_hz, clean.position.search_highest_cutoff_hz,
              0.02 * clean.position.search_highest_cutoff_hz);

  // Noise about a straight line wants the stiffest weight: the lowest cutoff.
  Curve line = SyntheticCurve(2000, 0.1, /*position=*/true, /*orientation=*/false);
  for (size_t k = 0; k < line.frames(); ++k) {
    for (int d = 0; d < 3; ++d) line.position[3 * k + d] = 0.1 * d * line.time[k];
  }
  AddNoise(line, 8, 0.002, 0);
  SmoothingOptions plain;
  plain.robust_loss = RobustLoss::kNone;
  TrackSummary stiff;
  Smooth(line, plain, &stiff);
  EXPECT_EQ(stiff.position.search_bound, SearchBound::kLowestCutoff)
      << "cutoff " << stiff.position.cutoff_hz;

  // A noisy curve has an interior optimum.
  Curve noisy = SyntheticCurve(2000, 0.01);
  AddNoise(noisy, 9, 0.002, 0.5 * kDeg);
  TrackSummary interior;
  Smooth(noisy, SmoothingOptions(), &interior);
  EXPECT_EQ(interior.position.search_bound, SearchBound::kNone);
  EXPECT_EQ(interior.orientation.search_bound, SearchBound::kNone);
}

// A clean 200 Hz capture printed with 6 decimals (1 um, and 2e-6 rad for the quaternion).
Curve PrintedCleanCapture() {
  Curve c = SyntheticCurve(16702, 0.005);
  for (double& v : c.position) v = std::round(v * 1e6) / 1e6;
  for (double& v : c.orientation) v = std::round(v * 1e6) / 1e6;
  return c;
}

TEST(DefaultModeTest, ACleanFilesRoundingIsNotOutliers) {
  const Curve clean = PrintedCleanCapture();
  SmoothingOptions o;
  o.position_resolution = 1e-6;
  o.orientation_resolution = 2e-6;
  TrackSummary s;
  Smooth(clean, o, &s);
  const double frames = static_cast<double>(clean.frames());
  std::printf("outliers: %lld position, %lld orientation of %.0f frames; noise %.3g m, %.3g rad\n",
              static_cast<long long>(s.position.outliers),
              static_cast<long long>(s.orientation.outliers), frames, s.position.robust_scale,
              s.orientation.robust_scale);
  EXPECT_LE(s.position.outliers, 0.01 * frames);
  EXPECT_LE(s.orientation.outliers, 0.01 * frames);
  // The floor holds: the scale is at least one printed step, outliers 5.6 steps beyond.
  EXPECT_GE(s.position.robust_scale, 1e-6);
  EXPECT_GE(s.orientation.robust_scale, 2e-6);
  EXPECT_GE(s.position.outlier_threshold, 5.6 * 1e-6 * (1 - 1e-12));
}

TEST(DefaultModeTest, TheFloorLeavesRealNoiseAlone) {
  Curve noisy = SyntheticCurve(3000, 0.005);
  AddNoise(noisy, 12, 0.002, 0.5 * kDeg);
  SmoothingOptions floored;
  floored.position_resolution = 1e-6;
  floored.orientation_resolution = 2e-6;
  TrackSummary plain, with_floor;
  const Curve a = Smooth(noisy, SmoothingOptions(), &plain);
  const Curve b = Smooth(noisy, floored, &with_floor);
  EXPECT_EQ(a.position, b.position);  // 2 mm noise is far above a 1 um floor
  EXPECT_EQ(plain.position.outliers, with_floor.position.outliers);
}

// A 1 Hz vehicle on a curve: the end frames' residuals carry the end condition's share of the
// acceleration (cm), which the robust loss must not take for glitches.
TEST(DefaultModeTest, TheEndsOfAFastLowRateTrackAreNotOutliers) {
  Curve clean;
  for (int k = 0; k < 600; ++k) {
    const double angle = 10.0 * k / 70;  // 10 m/s on a 70 m circle: 1.4 m/s^2
    clean.time.push_back(k);
    clean.position.insert(clean.position.end(), {70 * std::cos(angle), 70 * std::sin(angle), 0});
  }
  Curve noisy = clean;
  AddNoise(noisy, 21, 0.002, 0);
  TrackSummary robust, plain;
  const Curve a = Smooth(noisy, SmoothingOptions(), &robust);
  SmoothingOptions o;
  o.alpha = robust.position.smoothing_weight;  // the same weight, least squares
  const Curve b = Smooth(noisy, o, &plain);
  EXPECT_LT(PositionRmse(a, clean), 1.05 * PositionRmse(b, clean))
      << robust.position.outliers << " outliers, first " << (robust.position.first_outliers.empty() ? -1 : robust.position.first_outliers[0]) << " cutoff " << robust.position.cutoff_hz;
  for (int64_t k : robust.position.first_outliers) {
    EXPECT_TRUE(k >= 4 && k < 596) << "frame " << k << " of an end";
  }
}

TEST(DefaultModeTest, ResolutionsAreValidated) {
  const Curve in = SyntheticCurve(50, 0.01);
  Curve out = in;
  for (const double bad : {-1e-6, std::nan(""), HUGE_VAL}) {
    SmoothingOptions o;
    o.orientation_resolution = bad;
    EXPECT_THAT(SmoothTrack(in.view(), o,
                            TrackOutput{absl::MakeSpan(out.position),
                                        absl::MakeSpan(out.orientation)}),
                StatusIs(absl::StatusCode::kInvalidArgument, "orientation_resolution"));
  }
}

// A steady turn about one axis with heading noise only (an IMU's or a compass's): the truth is
// a geodesic, so GCV goes to the stiff end of its range. There the orientation solver had
// crawled through max_iterations (0.06 rad RMS off against 0.005 of noise: the rows with the
// cross term were indefinite), noise along one axis made the isotropic robust scale 0.44 of
// the noise's and 1-127 clean frames outliers (RobustScale now takes the noisiest axis), and
// on 30 s of it the chordal start cut through the sphere and the output was 1.06 rad RMS off
// (ChordalStart now softens such a chord).
TEST(DefaultModeTest, ASteadyTurnWithHeadingNoiseComesOutOnItsGeodesic) {
  struct Case {
    int frames;
    double step, rate;  // s, rad/s
  };
  for (const Case c : {Case{300, 0.01, 1}, Case{10000, 0.001, 2}, Case{3000, 0.01, 1}}) {
    for (unsigned seed : {1u, 2u}) {
      Curve truth;
      const Curve noisy = SteadyTurn(c.frames, c.step, 0, c.rate, 0.005, seed, &truth);
      TrackSummary s;
      const Curve out = Smooth(noisy, SmoothingOptions(), &s);
      const std::string where =
          std::to_string(c.frames) + " frames, seed " + std::to_string(seed);
      EXPECT_TRUE(s.orientation.converged) << where << ": " << s.orientation.termination_message;
      EXPECT_LT(AngleRms(out, truth), 0.15 * AngleRms(noisy, truth)) << where;
      EXPECT_EQ(s.orientation.outliers, 0) << where << ", scale " << s.orientation.robust_scale;
      EXPECT_NEAR(s.orientation.robust_scale, 0.005, 0.0008) << where;
    }
  }
}

}  // namespace
}  // namespace posefair::testing
