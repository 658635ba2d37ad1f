// SmoothStream over a real loopback server: exactly-once per track in order with own times,
// results equal to the core's live smoothers, the flush on half-close, errors naming track and
// frame, invalid frames as missing, stats, flow control against a slow reader, cancellation.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <functional>
#include <map>
#include <mutex>
#include <numeric>
#include <thread>

#include "client/live_stream.h"
#include "core/numerics/cutoff.h"
#include "core/live/fixed_lag_smoother.h"
#include "core/live/one_euro_filter.h"
#include "server/stream_session.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/proto_support.h"
#include "tests/support/service_fixture.h"
#include "tests/support/test_support.h"

namespace posefair::testing {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::IsEmpty;

// What came back: frames per track in arrival order, and the last stats per track.
struct Received {
  std::mutex mu;
  std::map<std::string, v1::Track> tracks;
  std::map<std::string, v1::TrackStreamStats> stats;  // the last per track
  std::map<std::string, std::vector<int64_t>> rejected;  // listed over all stats
  int responses = 0;

  LiveStream::ResponseHandler Handler() {
    return [this](const v1::StreamResponse& r) {
      std::lock_guard<std::mutex> lock(mu);
      ++responses;
      for (const v1::Track& t : r.frames()) {
        v1::Track& all = tracks[t.name()];
        all.set_name(t.name());
        all.mutable_time()->MergeFrom(t.time());
        all.mutable_position()->MergeFrom(t.position());
        all.mutable_orientation()->MergeFrom(t.orientation());
      }
      for (const v1::TrackStreamStats& s : r.stats().tracks()) {
        stats[s.name()] = s;
        rejected[s.name()].insert(rejected[s.name()].end(), s.rejected_frame_indices().begin(),
                                  s.rejected_frame_indices().end());
      }
    };
  }
};

// Frames [begin, end) of c as one run of track `name`.
v1::Track FramesOf(const Curve& c, const std::string& name, size_t begin, size_t end) {
  v1::Track t;
  t.set_name(name);
  for (size_t k = begin; k < end; ++k) {
    t.add_time(c.time[k]);
    if (!c.position.empty()) t.mutable_position()->Add(&c.position[3 * k], &c.position[3 * k + 3]);
    if (!c.orientation.empty()) {
      t.mutable_orientation()->Add(&c.orientation[4 * k], &c.orientation[4 * k + 4]);
    }
    if (!c.weight.empty()) t.add_weight(c.weight[k]);
  }
  return t;
}

class StreamTest : public ServiceFixture {
 protected:
  // Sends the curves interleaved in runs of 1, 2, 3, ... frames, then finishes.
  absl::Status Stream(const v1::StreamConfig& config,
                      const std::vector<std::pair<std::string, const Curve*>>& curves,
                      Received& received) {
    absl::StatusOr<std::unique_ptr<LiveStream>> s =
        LiveStream::Open(*stub_, config, received.Handler());
    if (!s.ok()) return s.status();
    std::vector<size_t> next(curves.size(), 0);
    for (size_t run = 1, more = 1; more;) {
      more = 0;
      v1::StreamRequest request;
      for (size_t i = 0; i < curves.size(); ++i) {
        const size_t end = std::min(curves[i].second->frames(), next[i] + run);
        if (end > next[i]) *request.add_frames() = FramesOf(*curves[i].second, curves[i].first, next[i], end);
        next[i] = end;
        more |= end < curves[i].second->frames();
      }
      run = run % 5 + 1;
      if (!(*s)->Send(request)) break;
    }
    return (*s)->Finish();
  }
};

v1::StreamConfig FixedLag(double lag) {
  v1::StreamConfig c;
  c.set_method(v1::STREAM_METHOD_FIXED_LAG);
  c.set_lag_seconds(lag);
  c.mutable_options()->set_alpha(1e-6);
  c.mutable_options()->set_beta(2e-6);
  return c;
}

void ExpectSameFrames(const v1::Track& got, const Curve& sent, const Curve& expected) {
  ASSERT_EQ(got.time_size(), static_cast<int>(sent.frames())) << got.name();
  for (int k = 0; k < got.time_size(); ++k) ASSERT_EQ(got.time(k), sent.time[k]) << k;
  ASSERT_EQ(got.position_size(), static_cast<int>(expected.position.size()));
  ASSERT_EQ(got.orientation_size(), static_cast<int>(expected.orientation.size()));
  for (size_t i = 0; i < expected.position.size(); ++i) {
    EXPECT_NEAR(got.position(i), expected.position[i], 1e-12) << got.name() << " " << i;
  }
  for (size_t i = 0; i < expected.orientation.size(); ++i) {
    EXPECT_NEAR(got.orientation(i), expected.orientation[i], 1e-12) << got.name() << " " << i;
  }
}

TEST_F(StreamTest, EveryFrameOnceInOrderAndEqualToTheCore) {
  Curve head = SyntheticCurve(400, 0.01);
  AddNoise(head, 1, 0.002, 0.01);
  Curve hand = SyntheticCurve(250, 0.004, false, true);  // orientation only, another rate
  AddNoise(hand, 2, 0, 0.02);
  Received got;
  const v1::StreamConfig config = FixedLag(0.05);
  ASSERT_TRUE(Stream(config, {{"head", &head}, {"hand", &hand}}, got).ok());
  FixedLagOptions o;
  o.smoothing.alpha = 1e-6;
  o.smoothing.beta = 2e-6;
  o.lag_seconds = 0.05;
  auto core_head = FixedLagSmoother::Create({true, true}, o);
  auto core_hand = FixedLagSmoother::Create({false, true}, o);
  // Stream() sends runs of 1, 2, ..., 5 frames per message: each run is one arrival.
  ExpectSameFrames(got.tracks["head"], head, RunStream(**core_head, head, {1, 2, 3, 4, 5}));
  ExpectSameFrames(got.tracks["hand"], hand, RunStream(**core_hand, hand, {1, 2, 3, 4, 5}));
  const v1::TrackStreamStats& s = got.stats["head"];
  EXPECT_EQ(s.frames_in(), 400);
  EXPECT_EQ(s.frames_out(), 400);
  EXPECT_EQ(s.pending_frames(), 0);
  EXPECT_EQ(s.alpha(), 1e-6);
  EXPECT_GT(s.solve_seconds_per_frame(), 0);
}

// lag_seconds set to 0 is a lag of 0 (each frame as it arrives), as the core's; unset, the
// default 0.1 s. An explicit 0 had been taken for unset: a client asking for no lag got 0.1 s.
TEST_F(StreamTest, ALagSetToZeroIsNoLag) {
  Curve head = SyntheticCurve(300, 0.01);
  AddNoise(head, 4, 0.002, 0.01);
  for (const bool set : {true, false}) {
    v1::StreamConfig config = FixedLag(0);
    if (!set) config.clear_lag_seconds();
    Received got;
    ASSERT_TRUE(Stream(config, {{"head", &head}}, got).ok());
    FixedLagOptions o;
    o.smoothing.alpha = 1e-6;
    o.smoothing.beta = 2e-6;
    o.lag_seconds = set ? 0.0 : 0.1;
    auto core = FixedLagSmoother::Create({true, true}, o);
    ASSERT_TRUE(core.ok());
    ExpectSameFrames(got.tracks["head"], head, RunStream(**core, head, {1, 2, 3, 4, 5}));
  }
}

// Automatic strength through the service: the same frames as the core's automatic fixed-lag
// smoother, the chosen weights in the stats; the 1-euro filter has no weight to choose.
TEST_F(StreamTest, AutomaticStrengthEqualsTheCore) {
  Curve head = SyntheticCurve(400, 0.01);  // 4 s: the weights are chosen at 2 s
  AddNoise(head, 3, 0.004, 0.02);
  Received got;
  v1::StreamConfig config;
  config.set_lag_seconds(0.05);
  config.mutable_options()->set_automatic(true);
  ASSERT_TRUE(Stream(config, {{"head", &head}}, got).ok());
  FixedLagOptions o;
  o.smoothing.automatic = true;
  o.lag_seconds = 0.05;
  auto core = FixedLagSmoother::Create({true, true}, o);
  ASSERT_TRUE(core.ok());
  ExpectSameFrames(got.tracks["head"], head, RunStream(**core, head, {1, 2, 3, 4, 5}));
  EXPECT_EQ((*core)->tunings(), 1);
  EXPECT_EQ(got.stats["head"].alpha(), *(*core)->alpha());
  EXPECT_EQ(got.stats["head"].beta(), *(*core)->beta());
  EXPECT_NE(*(*core)->alpha(), WeightFromCutoff(kDefaultCutoffHz, 0.01));  // it chose

  config.set_method(v1::STREAM_METHOD_ONE_EURO);
  const absl::Status euro = Stream(config, {{"head", &head}}, got);
  EXPECT_EQ(euro.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(euro.message(), HasSubstr("automatic: fixed-lag only"));
}

TEST_F(StreamTest, OneEuroEqualsTheCoreAndAnswersEveryMessage) {
  Curve head = SyntheticCurve(300, 0.01);
  AddNoise(head, 3, 0.002, 0.01);
  v1::StreamConfig config;
  config.set_method(v1::STREAM_METHOD_ONE_EURO);
  config.set_one_euro_min_cutoff_hz(2);
  config.add_track_names("head");
  Received got;
  ASSERT_TRUE(Stream(config, {{"head", &head}}, got).ok());
  OneEuroOptions o;
  o.min_cutoff_hz = 2;
  auto core = OneEuroFilter::Create({true, true}, o);
  ExpectSameFrames(got.tracks["head"], head, RunStream(**core, head, {1, 2, 3, 4, 5}));
}

TEST_F(StreamTest, BadFrameEndsTheStreamNamingTrackFrameAndField) {
  Curve head = SyntheticCurve(100, 0.01);
  head.position[3 * 57 + 1] = NAN;
  Received got;
  const absl::Status s = Stream(FixedLag(0.05), {{"head", &head}}, got);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(s.message(), HasSubstr("track \"head\", frame 57, field position"));
  // The frames final before it came back (57 - 5 of them at a 0.05 s lag), none twice.
  EXPECT_EQ(got.tracks["head"].time_size(), 52);
}

// A track that never observes anything has no optimum: its frames come back as sent, and
// the other tracks as smoothed (the server had crashed; an error would end every track).
TEST_F(StreamTest, ATrackWithNothingObservedComesBackAsSent) {
  const Curve head = SyntheticCurve(60, 0.01);
  Curve lost = head;
  lost.weight.assign(lost.frames(), 0);
  for (const bool named : {false, true}) {
    v1::StreamConfig config = FixedLag(0.05);
    if (!named) config.clear_options();
    Received got;
    const absl::Status s = Stream(config, {{"head", &head}, {"lost", &lost}}, got);
    ASSERT_TRUE(s.ok()) << s;
    ExpectSameFrames(got.tracks["lost"], lost, lost);
    EXPECT_EQ(got.tracks["head"].time_size(), static_cast<int>(head.frames()));
  }
}

TEST_F(StreamTest, InvalidFramesAsMissingAreCountedAndStillComeBack) {
  Curve head = SyntheticCurve(100, 0.01);
  head.position[3 * 20] = INFINITY;
  head.orientation[4 * 40] = 7;  // not unit
  v1::StreamConfig config = FixedLag(0.05);
  config.set_invalid_frames_as_missing(true);
  Received got;
  ASSERT_TRUE(Stream(config, {{"head", &head}}, got).ok());
  EXPECT_EQ(got.tracks["head"].time_size(), 100);
  EXPECT_EQ(got.stats["head"].invalid_frames(), 2);
  for (double v : got.tracks["head"].position()) EXPECT_TRUE(std::isfinite(v));
}

// A stream naming no weight gets the robust loss: glitches are counted and listed in its stats,
// and a config naming robust_loss NONE has none.
TEST_F(StreamTest, GlitchesAreRejectedAndCounted) {
  Curve head = SyntheticCurve(600, 0.01);
  AddNoise(head, 21, 0.002, 0.01);
  for (size_t k : {100, 250, 400, 550}) head.position[3 * k] += 0.05;
  v1::StreamConfig defaults = FixedLag(0.05);
  defaults.mutable_options()->clear_alpha();
  defaults.mutable_options()->clear_beta();
  Received got;
  ASSERT_TRUE(Stream(defaults, {{"head", &head}}, got).ok());
  EXPECT_EQ(got.tracks["head"].time_size(), 600);
  EXPECT_EQ(got.stats["head"].rejected_frames(), 4);
  EXPECT_THAT(got.rejected["head"], ElementsAre(100, 250, 400, 550));
  v1::StreamConfig plain = defaults;
  plain.mutable_options()->set_robust_loss(v1::ROBUST_LOSS_NONE);
  Received least_squares;
  ASSERT_TRUE(Stream(plain, {{"head", &head}}, least_squares).ok());
  EXPECT_EQ(least_squares.stats["head"].rejected_frames(), 0);
  EXPECT_THAT(least_squares.rejected["head"], IsEmpty());
}

// The stats list at most kMaxListedRejectedFrames of the frames rejected since the track's last
// stats, the first ones, while rejected_frames counts them all: a request of 300 frames with
// 100 glitches after 1000 frames one at a time, against the core's own flags on the same
// arrivals.
TEST_F(StreamTest, RejectedFramesAreListedUpToTheLimit) {
  Curve head = SyntheticCurve(1300, 0.001);
  AddNoise(head, 22, 0.002, 0.01);
  for (size_t k = 1000; k < 1300; k += 3) head.position[3 * k] += 0.05;
  v1::StreamConfig config = FixedLag(0.05);
  config.mutable_options()->set_robust_loss(v1::ROBUST_LOSS_HUBER);
  std::vector<std::pair<size_t, size_t>> arrivals;
  for (size_t k = 0; k < 1000; ++k) arrivals.push_back({k, k + 1});
  arrivals.push_back({1000, 1300});

  FixedLagOptions core_options;
  core_options.lag_seconds = 0.05;
  core_options.smoothing.alpha = config.options().alpha();
  core_options.smoothing.beta = config.options().beta();
  core_options.smoothing.robust_loss = RobustLoss::kHuber;
  std::vector<int64_t> flagged;
  core_options.weighed = [&](const FrameWeights& w) {
    if (w.rejected) flagged.push_back(w.frame);
  };
  absl::StatusOr<std::unique_ptr<FixedLagSmoother>> core =
      FixedLagSmoother::Create({true, true}, core_options);
  ASSERT_TRUE(core.ok()) << core.status();
  std::vector<StreamFrame> out;
  for (const auto& [begin, end] : arrivals) {
    std::vector<StreamFrame> frames;
    for (size_t k = begin; k < end; ++k) frames.push_back(FrameOf(head, k));
    ASSERT_TRUE((*core)->Push(absl::MakeConstSpan(frames), out).ok());
  }
  const auto in_last = std::find_if(flagged.begin(), flagged.end(),
                                    [](int64_t k) { return k >= 1000; });
  ASSERT_GT(flagged.end() - in_last, static_cast<std::ptrdiff_t>(kMaxListedRejectedFrames))
      << "the case must reject more frames in its last request than the stats list";

  Received got;
  absl::StatusOr<std::unique_ptr<LiveStream>> s = LiveStream::Open(*stub_, config, got.Handler());
  ASSERT_TRUE(s.ok()) << s.status();
  for (const auto& [begin, end] : arrivals) {
    v1::StreamRequest request;
    *request.add_frames() = FramesOf(head, "head", begin, end);
    ASSERT_TRUE((*s)->Send(request));
  }
  ASSERT_TRUE((*s)->Finish().ok());
  EXPECT_EQ(got.tracks["head"].time_size(), 1300);
  EXPECT_EQ(got.stats["head"].rejected_frames(), static_cast<int64_t>(flagged.size()));
  std::vector<int64_t> listed(flagged.begin(), in_last);  // before it, one per stats
  listed.insert(listed.end(), in_last, in_last + kMaxListedRejectedFrames);
  EXPECT_EQ(got.rejected["head"], listed);
}

TEST_F(StreamTest, ConfigAndFramingErrors) {
  Curve head = SyntheticCurve(20, 0.01);
  Received got;
  v1::StreamConfig bad = FixedLag(-1);
  EXPECT_THAT(Stream(bad, {{"head", &head}}, got).message(), HasSubstr("lag_seconds"));
  bad = FixedLag(0.05);
  bad.add_track_names("left");
  const absl::Status unknown = Stream(bad, {{"head", &head}}, got);
  EXPECT_EQ(unknown.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(unknown.message(), HasSubstr("\"head\": not among the config's track_names"));
  bad = FixedLag(0.05);
  bad.set_one_euro_min_cutoff_hz(-2);
  bad.set_method(v1::STREAM_METHOD_ONE_EURO);
  EXPECT_THAT(Stream(bad, {{"head", &head}}, got).message(), HasSubstr("one_euro_min_cutoff_hz"));
  bad = FixedLag(0.05);
  bad.mutable_options()->set_output_sign(static_cast<v1::OutputSign>(7));
  const absl::Status newer = Stream(bad, {{"head", &head}}, got);
  EXPECT_EQ(newer.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(newer.message(), HasSubstr("output_sign: unknown value 7"));

  // Columns that change within a track, and a config sent twice.
  absl::StatusOr<std::unique_ptr<LiveStream>> s =
      LiveStream::Open(*stub_, FixedLag(0.05), got.Handler());
  ASSERT_TRUE(s.ok());
  v1::StreamRequest request;
  *request.add_frames() = FramesOf(head, "head", 0, 5);
  ASSERT_TRUE((*s)->Send(request));
  request.clear_frames();
  v1::Track no_position = FramesOf(head, "head", 5, 8);
  no_position.clear_position();
  *request.add_frames() = no_position;
  (*s)->Send(request);
  const absl::Status columns = (*s)->Finish();
  EXPECT_EQ(columns.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(columns.message(), HasSubstr("track \"head\", frame 5: carries other columns"));

  // Pinned frames and per-track options are batch only.
  for (int field = 0; field < 2; ++field) {
    s = LiveStream::Open(*stub_, FixedLag(0.05), got.Handler());
    ASSERT_TRUE(s.ok());
    v1::StreamRequest pinned;
    v1::Track* run = pinned.add_frames();
    *run = FramesOf(head, "head", 0, 5);
    if (field == 0) run->add_pinned_frames(2);
    if (field == 1) run->mutable_options()->set_position_cutoff_hz(3);
    (*s)->Send(pinned);
    const absl::Status batch_only = (*s)->Finish();
    EXPECT_EQ(batch_only.code(), absl::StatusCode::kInvalidArgument);
    EXPECT_THAT(batch_only.message(), HasSubstr("pinned_frames/options: batch only"));
  }

  s = LiveStream::Open(*stub_, FixedLag(0.05), got.Handler());
  ASSERT_TRUE(s.ok());
  v1::StreamRequest again;
  *again.mutable_config() = FixedLag(0.05);
  (*s)->Send(again);
  EXPECT_THAT((*s)->Finish().message(), HasSubstr("message 1: the config belongs in the first"));
}

TEST_F(StreamTest, FirstMessageWithoutConfigIsRefused) {
  grpc::ClientContext context;
  auto call = stub_->SmoothStream(&context);
  v1::StreamRequest request;
  *request.add_frames() = FramesOf(SyntheticCurve(5, 0.01), "head", 0, 5);
  call->Write(request);
  call->WritesDone();
  const grpc::Status s = call->Finish();
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(s.error_message(), HasSubstr("first message must carry the config"));
}

// A client that does not read stalls the server's writes, which stalls its reads, which stalls
// the client's writes: what is in flight stays bounded by the transport's windows.
TEST_F(StreamTest, SlowReaderIsHeldBackByFlowControl) {
  const Curve c = SyntheticCurve(1000, 0.001);
  v1::StreamConfig config;
  config.set_method(v1::STREAM_METHOD_ONE_EURO);  // every message answered at once
  std::atomic<bool> reading{false};
  std::atomic<int> frames_back{0};
  absl::StatusOr<std::unique_ptr<LiveStream>> s =
      LiveStream::Open(*stub_, config, [&](const v1::StreamResponse& r) {
        while (!reading) std::this_thread::sleep_for(std::chrono::milliseconds(5));
        for (const v1::Track& t : r.frames()) frames_back += t.time_size();
      });
  ASSERT_TRUE(s.ok());
  constexpr int kMessages = 600;  // ~38 MB of responses, far beyond any window or buffer
  std::atomic<int> sent{0};
  std::thread writer([&] {
    for (int m = 0; m < kMessages; ++m) {
      v1::StreamRequest request;
      v1::Track t = FramesOf(c, "head", 0, c.frames());
      for (double& time : *t.mutable_time()) time += m;  // consecutive seconds
      *request.add_frames() = std::move(t);
      if (!(*s)->Send(request)) return;
      ++sent;
    }
  });
  std::this_thread::sleep_for(std::chrono::seconds(2));
  const int sent_while_stalled = sent;
  EXPECT_LT(sent_while_stalled, kMessages / 2) << "the writer was never held back";
  std::printf("messages sent while the reader stalled: %d of %d\n", sent_while_stalled, kMessages);
  reading = true;
  writer.join();
  ASSERT_TRUE((*s)->Finish().ok());
  EXPECT_EQ(frames_back, kMessages * 1000);
}

// A draining server ends live streams at their next message, after flushing every frame it
// has read, with UNAVAILABLE: the client reconnects elsewhere and has lost nothing it knows of.
TEST_F(StreamTest, DrainingFlushesThenEndsWithUnavailable) {
  const Curve c = SyntheticCurve(200, 0.01);
  Received got;
  absl::StatusOr<std::unique_ptr<LiveStream>> s =
      LiveStream::Open(*stub_, FixedLag(0.1), got.Handler());
  ASSERT_TRUE(s.ok());
  v1::StreamRequest request;
  *request.add_frames() = FramesOf(c, "head", 0, 100);
  ASSERT_TRUE((*s)->Send(request));
  // Once the first message is in (its final frames are back), the server starts draining.
  const auto t0 = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - t0 < std::chrono::seconds(5)) {
    {
      std::lock_guard<std::mutex> lock(got.mu);
      if (got.tracks["head"].time_size() >= 90) break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  service_->StartDraining();
  request.clear_frames();
  *request.add_frames() = FramesOf(c, "head", 100, 120);
  (*s)->Send(request);
  const absl::Status status = (*s)->Finish();
  EXPECT_EQ(status.code(), absl::StatusCode::kUnavailable) << status;
  EXPECT_EQ(got.tracks["head"].time_size(), 120);
}

TEST_F(StreamTest, StreamLimits) {
  ServiceLimits limits;
  limits.max_streams = 2;
  limits.max_stream_pending_frames = 30;
  limits.max_iterations = 1000;
  Start(limits);
  // Two streams open; the third is refused, and once one ends a new one gets in.
  Received a, b, c, d;
  auto first = LiveStream::Open(*stub_, FixedLag(0.05), a.Handler());
  auto second = LiveStream::Open(*stub_, FixedLag(0.05), b.Handler());
  ASSERT_TRUE(first.ok() && second.ok());
  v1::StreamRequest request;
  *request.add_frames() = FramesOf(SyntheticCurve(10, 0.01), "head", 0, 10);
  ASSERT_TRUE((*first)->Send(request));
  ASSERT_TRUE((*second)->Send(request));
  // Open returns once the call is started on the client; the server may take up the calls in
  // any order, so the third is opened once both hold their slots.
  const auto t_open = std::chrono::steady_clock::now();
  while (service_->in_flight() < 2 &&
         std::chrono::steady_clock::now() - t_open < std::chrono::seconds(5)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  auto third = LiveStream::Open(*stub_, FixedLag(0.05), c.Handler());
  ASSERT_TRUE(third.ok());
  const absl::Status refused = (*third)->Finish();
  EXPECT_EQ(refused.code(), absl::StatusCode::kResourceExhausted) << refused;
  EXPECT_THAT(refused.message(), HasSubstr("2 live streams are open"));
  ASSERT_TRUE((*first)->Finish().ok());
  // The server gives a slot back when its reactor is done, just after the client has the
  // status: wait until only the second stream is left.
  const auto t_free = std::chrono::steady_clock::now();
  while (service_->in_flight() > 1 &&
         std::chrono::steady_clock::now() - t_free < std::chrono::seconds(5)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  // A lag of 10 s at 100 Hz would hold 1000 frames; the limit makes them come back after 30.
  const Curve long_lag = SyntheticCurve(200, 0.01);
  auto fourth = LiveStream::Open(*stub_, FixedLag(10), d.Handler());
  ASSERT_TRUE(fourth.ok());
  request.clear_frames();
  *request.add_frames() = FramesOf(long_lag, "head", 0, 200);
  ASSERT_TRUE((*fourth)->Send(request));
  int before_end = 0;  // what came back before the half-close
  const auto t0 = std::chrono::steady_clock::now();
  while (before_end < 170 && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(5)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
    std::lock_guard<std::mutex> lock(d.mu);
    before_end = d.tracks["head"].time_size();
  }
  EXPECT_EQ(before_end, 170);  // 200 in, at most 30 held
  ASSERT_TRUE((*fourth)->Finish().ok());
  EXPECT_EQ(d.tracks["head"].time_size(), 200);
  ASSERT_TRUE((*second)->Finish().ok());
  // Iterations beyond the limit are refused at the config.
  v1::StreamConfig greedy = FixedLag(0.05);
  greedy.mutable_options()->set_max_iterations(5000);
  Received e;
  auto fifth = LiveStream::Open(*stub_, greedy, e.Handler());
  ASSERT_TRUE(fifth.ok());
  EXPECT_EQ((*fifth)->Finish().code(), absl::StatusCode::kResourceExhausted);
}

// Waits up to 5 s for `done`.
bool WaitFor(const std::function<bool()>& done) {
  const auto t0 = std::chrono::steady_clock::now();
  while (!done() && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(5)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return done();
}

// Waits for the server to have started a call, then for it to have none in flight.
bool WaitForTheServerToEndIt(const MotionSmootherService& service) {
  return WaitFor([&] { return service.in_flight() > 0; }) &&
         WaitFor([&] { return service.in_flight() == 0; });
}

class IdleStreamTest : public StreamTest {
 protected:
  void SetUp() override {
    ServiceLimits limits;
    limits.stream_idle_timeout_seconds = 0.3;
    Start(limits);
  }
  const Curve c = SyntheticCurve(100, 0.01);
};

TEST_F(IdleStreamTest, SilentClientIsFlushedAndEndedAfterTheIdleTimeout) {
  Received got;
  auto s = LiveStream::Open(*stub_, FixedLag(0.1), got.Handler());
  ASSERT_TRUE(s.ok());
  v1::StreamRequest request;
  *request.add_frames() = FramesOf(c, "head", 0, 100);
  ASSERT_TRUE((*s)->Send(request));
  // The client neither sends nor half-closes: the server ends the call on its own.
  ASSERT_TRUE(WaitForTheServerToEndIt(*service_));
  const absl::Status status = (*s)->Finish();
  EXPECT_EQ(status.code(), absl::StatusCode::kDeadlineExceeded) << status;
  EXPECT_THAT(status.message(), HasSubstr("stream_idle_timeout_seconds"));
  // The lag's worth of pending frames came back too: every frame read is answered.
  EXPECT_EQ(got.tracks["head"].time_size(), 100);

  // A stream that never sends its first message is ended the same way.
  Received none;
  auto silent = LiveStream::Open(*stub_, FixedLag(0.1), none.Handler());
  ASSERT_TRUE(silent.ok());
  ASSERT_TRUE(WaitForTheServerToEndIt(*service_));
  EXPECT_EQ((*silent)->Finish().code(), absl::StatusCode::kDeadlineExceeded);
}

TEST_F(IdleStreamTest, StreamThatKeepsSendingOutlivesTheIdleTimeout) {
  Received got;
  auto s = LiveStream::Open(*stub_, FixedLag(0.1), got.Handler());
  ASSERT_TRUE(s.ok());
  // 1 s of messages 0.1 s apart: more than three timeouts in all, never one without a message.
  for (size_t k = 0; k < 100; k += 10) {
    v1::StreamRequest request;
    *request.add_frames() = FramesOf(c, "head", k, k + 10);
    ASSERT_TRUE((*s)->Send(request)) << k;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_TRUE((*s)->Finish().ok());
  EXPECT_EQ(got.tracks["head"].time_size(), 100);
}

TEST_F(StreamTest, CancelledStreamEndsItsHandler) {
  const Curve c = SyntheticCurve(200, 0.01);
  Received got;
  absl::StatusOr<std::unique_ptr<LiveStream>> s = LiveStream::Open(*stub_, FixedLag(0.1), got.Handler());
  ASSERT_TRUE(s.ok());
  v1::StreamRequest request;
  *request.add_frames() = FramesOf(c, "head", 0, 100);
  ASSERT_TRUE((*s)->Send(request));
  (*s)->Cancel();
  EXPECT_EQ((*s)->Finish().code(), absl::StatusCode::kCancelled);
  const auto t0 = std::chrono::steady_clock::now();
  while (service_->in_flight() > 0 && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(5)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  EXPECT_EQ(service_->in_flight(), 0);
}

// A 1-euro stream takes output_sign and its one_euro_* settings; a fixed-lag option (a weight
// it would ignore) is refused, naming it.
TEST_F(StreamTest, OneEuroRefusesFixedLagOptions) {
  const Curve head = SyntheticCurve(50, 0.01);
  Received got;
  v1::StreamConfig c;
  c.set_method(v1::STREAM_METHOD_ONE_EURO);
  c.mutable_options()->set_alpha(1e-6);
  const absl::Status s = Stream(c, {{"head", &head}}, got);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(s.message(), HasSubstr("config options alpha: fixed-lag only"));
  c.mutable_options()->clear_alpha();
  c.mutable_options()->set_output_sign(v1::OUTPUT_SIGN_MATCH_INPUT);
  Received ok;
  EXPECT_TRUE(Stream(c, {{"head", &head}}, ok).ok());
}

}  // namespace
}  // namespace posefair::testing
