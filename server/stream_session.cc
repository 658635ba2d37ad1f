// StreamConfig to core options (0 = default, as the proto says), Track runs to frames and
// back, and the stats.
#include "server/stream_session.h"

#include <algorithm>

#include "absl/strings/str_cat.h"
#include "core/live/fixed_lag_smoother.h"
#include "core/live/one_euro_filter.h"
#include "server/track_codec.h"

namespace posefair {
namespace {

// 0 means "the default" for the proto3 doubles of the config; other values go to the core,
// which refuses the bad ones by name.
double OrDefault(double value, double fallback) { return value == 0 ? fallback : value; }

void FillStats(const std::string& name, const StreamSmoother& s,
               const std::vector<int64_t>& rejected, v1::TrackStreamStats* t) {
  const StreamCounters& c = s.counters();
  t->set_name(name);
  t->set_frames_in(c.frames_in);
  t->set_frames_out(c.frames_out);
  t->set_invalid_frames(c.invalid_frames);
  t->set_lag_seconds(c.frames_out > 0 ? c.newest_time - c.last_out_time : 0);
  t->set_pending_frames(s.pending());
  t->set_solve_seconds_per_frame(c.frames_in > 0 ? c.solve_seconds / c.frames_in : 0);
  t->set_last_solve_seconds(c.last_solve_seconds);
  t->set_iterations_per_solve(c.solves > 0 ? static_cast<double>(c.iterations) / c.solves : 0);
  t->set_rejected_frames(c.rejected_frames);
  t->set_tracking_losses(c.tracking_losses);
  t->mutable_rejected_frame_indices()->Add(rejected.begin(), rejected.end());
  if (const auto* f = dynamic_cast<const FixedLagSmoother*>(&s)) {
    t->set_alpha(f->alpha().value_or(0));
    t->set_beta(f->beta().value_or(0));
  }
}

// The first option set that a 1-euro stream cannot use, or null: it has no energy weight, no
// solver and no loss; only output_sign applies.
const char* FixedLagOnly(const v1::SmoothingOptions& o) {
  if (o.has_alpha()) return "alpha";
  if (o.has_beta()) return "beta";
  if (o.has_position_cutoff_hz()) return "position_cutoff_hz";
  if (o.has_orientation_cutoff_hz()) return "orientation_cutoff_hz";
  if (o.automatic()) return "automatic";
  if (o.method() != v1::METHOD_UNSPECIFIED) return "method";
  if (o.tolerance() != 0) return "tolerance";
  if (o.max_iterations() != 0) return "max_iterations";
  if (o.robust_loss() != v1::ROBUST_LOSS_DEFAULT) return "robust_loss";
  if (o.has_max_gap_seconds()) return "max_gap_seconds";
  if (o.has_position_resolution()) return "position_resolution";
  if (o.has_orientation_resolution()) return "orientation_resolution";
  return nullptr;
}

}  // namespace

absl::StatusOr<std::unique_ptr<StreamSession>> StreamSession::Create(
    const v1::StreamConfig& config, const StreamLimits& limits, std::function<bool()> cancelled) {
  std::unique_ptr<StreamSession> s(new StreamSession(config, limits, std::move(cancelled)));
  if (config.track_names_size() > limits.max_tracks) {
    return absl::ResourceExhaustedError(absl::StrCat(
        config.track_names_size(), " tracks in one stream; the limit is ", limits.max_tracks,
        " (--max_tracks_per_request)"));
  }
  if (config.options().max_iterations() > limits.max_iterations) {
    return absl::ResourceExhaustedError(absl::StrCat("config options max_iterations ",
                                                     config.options().max_iterations(),
                                                     "; the limit is ", limits.max_iterations,
                                                     " (--max_iterations)"));
  }
  // Options are checked now, not at a track's first frames, so a bad config fails at once.
  if (absl::StatusOr<std::unique_ptr<StreamSmoother>> probe = s->MakeSmoother({true, true});
      !probe.ok()) {
    return probe.status();
  }
  for (const std::string& name : config.track_names()) {
    if (s->by_name_.count(name) > 0) {
      return absl::InvalidArgumentError(absl::StrCat("config track_names: \"", name, "\" twice"));
    }
    s->tracks_.push_back(std::make_unique<TrackState>());
    s->tracks_.back()->name = name;
    s->by_name_[name] = s->tracks_.back().get();
  }
  return s;
}

absl::StatusOr<std::unique_ptr<StreamSmoother>> StreamSession::MakeSmoother(
    StreamLayout layout, TrackState* track) const {
  const v1::StreamConfig& c = config_;
  absl::StatusOr<SmoothingOptions> parsed = FromProto(c.options());
  if (!parsed.ok()) return parsed.status();
  SmoothingOptions smoothing = *std::move(parsed);
  smoothing.cancelled = cancelled_;
  if (c.method() == v1::STREAM_METHOD_ONE_EURO) {
    OneEuroOptions o;
    o.min_cutoff_hz = OrDefault(c.one_euro_min_cutoff_hz(), o.min_cutoff_hz);
    o.speed_coefficient = OrDefault(c.one_euro_speed_coefficient(), o.speed_coefficient);
    o.derivative_cutoff_hz = OrDefault(c.one_euro_derivative_cutoff_hz(), o.derivative_cutoff_hz);
    if (c.has_one_euro_orientation_speed_coefficient()) {
      o.orientation_speed_coefficient = c.one_euro_orientation_speed_coefficient();
    }
    o.output_sign = smoothing.output_sign;
    o.invalid_as_missing = c.invalid_frames_as_missing();
    o.max_pending_frames = limits_.max_pending_frames;
    absl::StatusOr<std::unique_ptr<OneEuroFilter>> f = OneEuroFilter::Create(layout, o);
    if (!f.ok()) return f.status();
    if (const char* field = FixedLagOnly(c.options())) {
      return absl::InvalidArgumentError(
          absl::StrCat("config options ", field,
                       ": fixed-lag only (the 1-euro filter takes output_sign and its one_euro_* "
                       "settings)"));
    }
    return std::unique_ptr<StreamSmoother>(std::move(*f));
  }
  if (c.method() != v1::STREAM_METHOD_UNSPECIFIED && c.method() != v1::STREAM_METHOD_FIXED_LAG) {
    return absl::InvalidArgumentError(absl::StrCat("config method: unknown value ", c.method()));
  }
  FixedLagOptions o;
  o.smoothing = smoothing;
  if (c.has_lag_seconds() || c.has_lag_frames()) o.lag_seconds = c.lag_seconds();
  o.lag_frames = c.has_lag_frames() ? c.lag_frames() : 0;
  o.window_seconds = c.window_seconds();
  o.invalid_as_missing = c.invalid_frames_as_missing();
  o.max_pending_frames = limits_.max_pending_frames;
  if (track != nullptr) {
    o.weighed = [track](const FrameWeights& w) {
      if (w.rejected && track->rejected.size() < kMaxListedRejectedFrames) {
        track->rejected.push_back(w.frame);
      }
    };
  }
  absl::StatusOr<std::unique_ptr<FixedLagSmoother>> f = FixedLagSmoother::Create(layout, o);
  if (!f.ok()) return f.status();
  return std::unique_ptr<StreamSmoother>(std::move(*f));
}

absl::StatusOr<StreamSession::TrackState*> StreamSession::TrackFor(const v1::Track& run) {
  auto it = by_name_.find(run.name());
  if (it == by_name_.end()) {
    if (config_.track_names_size() > 0) {
      return absl::InvalidArgumentError(
          absl::StrCat("track \"", run.name(), "\": not among the config's track_names"));
    }
    if (static_cast<int>(tracks_.size()) >= limits_.max_tracks) {
      return absl::ResourceExhaustedError(absl::StrCat(
          "track \"", run.name(), "\": more than ", limits_.max_tracks,
          " tracks in one stream (--max_tracks_per_request)"));
    }
    tracks_.push_back(std::make_unique<TrackState>());
    tracks_.back()->name = run.name();
    it = by_name_.emplace(run.name(), tracks_.back().get()).first;
  }
  return it->second;
}

absl::Status StreamSession::Take(const v1::StreamRequest& request) {
  for (const v1::Track& run : request.frames()) {
    absl::StatusOr<TrackState*> found = TrackFor(run);
    if (!found.ok()) return found.status();
    TrackState& t = **found;
    const int n = run.time_size();
    if (n == 0) continue;
    const int64_t first = t.smoother ? t.smoother->counters().frames_in : 0;
    auto error = [&](const std::string& what) {
      return absl::InvalidArgumentError(
          absl::StrCat("track \"", t.name, "\", frame ", first, ": ", what));
    };
    const StreamLayout layout{run.position_size() > 0, run.orientation_size() > 0};
    if ((layout.position && run.position_size() != 3 * n) ||
        (layout.orientation && run.orientation_size() != 4 * n) ||
        (run.weight_size() != 0 && run.weight_size() != n)) {
      return error(absl::StrCat("field position/orientation/weight: ", run.position_size(), "/",
                                run.orientation_size(), "/", run.weight_size(), " values for ", n,
                                " times (3, 4 and 1 per frame, or none)"));
    }
    if (run.pinned_frames_size() != 0 || run.has_options()) {
      return error("field pinned_frames/options: batch only (Smooth, SmoothChunked)");
    }
    if (!t.smoother) {
      absl::StatusOr<std::unique_ptr<StreamSmoother>> s = MakeSmoother(layout, &t);
      if (!s.ok()) return error(std::string(s.status().message()));
      t.smoother = std::move(*s);
    } else if (layout.position != t.smoother->layout().position ||
               layout.orientation != t.smoother->layout().orientation) {
      return error("carries other columns than the track's first frames");
    }
    const TrackView view = ViewOf(run);
    std::vector<StreamFrame> frames(n);
    for (int k = 0; k < n; ++k) {
      StreamFrame& f = frames[k];
      f.time = view.time[k];
      f.weight = view.weight.empty() ? 1.0 : view.weight[k];
      if (layout.position) std::copy_n(&view.position[3 * k], 3, f.position.data());
      if (layout.orientation) std::copy_n(&view.orientation[4 * k], 4, f.orientation.data());
    }
    // One arrival: the fixed-lag window is re-solved once for the run, not once per frame.
    if (absl::Status s = t.smoother->Push(absl::MakeConstSpan(frames), t.out); !s.ok()) {
      t.touched = true;
      return absl::Status(s.code(), absl::StrCat("track \"", t.name, "\", ", s.message()));
    }
    t.touched = true;
  }
  return absl::OkStatus();
}

absl::Status StreamSession::Finish() {
  for (const auto& t : tracks_) {
    if (!t->smoother) continue;
    if (absl::Status s = t->smoother->Flush(t->out); !s.ok()) {
      return absl::Status(s.code(), absl::StrCat("track \"", t->name, "\": ", s.message()));
    }
  }
  finished_ = true;
  for (const auto& t : tracks_) t->touched = true;  // the last response reports them all
  return absl::OkStatus();
}

bool StreamSession::NextResponse(int max_frames, v1::StreamResponse* response) {
  int room = max_frames;
  if (next_track_ >= tracks_.size()) next_track_ = 0;
  for (; next_track_ < tracks_.size() && room > 0; ++next_track_) {
    TrackState& t = *tracks_[next_track_];
    const size_t take = std::min<size_t>(room, t.out.size() - t.sent);
    if (take == 0) continue;
    v1::Track* run = response->add_frames();
    run->set_name(t.name);
    const bool p = t.smoother->layout().position, q = t.smoother->layout().orientation;
    for (size_t k = t.sent; k < t.sent + take; ++k) {
      const StreamFrame& f = t.out[k];
      run->add_time(f.time);
      if (p) run->mutable_position()->Add(f.position.begin(), f.position.end());
      if (q) run->mutable_orientation()->Add(f.orientation.begin(), f.orientation.end());
    }
    t.sent += take;
    room -= static_cast<int>(take);
    if (t.sent < t.out.size()) break;  // full; this track continues in the next response
    t.out.clear();
    t.sent = 0;
  }
  bool more = false;
  for (const auto& t : tracks_) more = more || t->sent < t->out.size();
  if (!more) next_track_ = 0;
  // Stats go with the last response of a batch, for the tracks touched since the last stats.
  if (!more) {
    for (const auto& t : tracks_) {
      if (!t->touched || !t->smoother) continue;
      FillStats(t->name, *t->smoother, t->rejected, response->mutable_stats()->add_tracks());
      t->rejected.clear();
      t->touched = false;
    }
  }
  return response->frames_size() > 0 || (finished_ && response->stats().tracks_size() > 0);
}

int64_t StreamSession::frames_in() const {
  int64_t n = 0;
  for (const auto& t : tracks_) n += t->smoother ? t->smoother->counters().frames_in : 0;
  return n;
}

}  // namespace posefair
