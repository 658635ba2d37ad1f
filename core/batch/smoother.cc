// Orchestrates one track: validation, the split at long gaps, per-curve weight resolution
// (fixed or automatic, plain or robust), initial guess, solve, scatter from instants to frames,
// output signs and the summary figures.
#include "core/batch/smoother.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/batch/internal/adaptive_fairing.h"
#include "core/batch/internal/curve_fairing.h"
#include "core/batch/internal/gaps.h"
#include "core/batch/internal/initial_guess.h"
#include "core/batch/internal/robust_loss.h"
#include "core/batch/internal/sign.h"
#include "core/batch/internal/smoothing_weight.h"
#include "core/batch/internal/validation.h"
#include "core/numerics/cutoff.h"
#include "core/numerics/internal/timeline.h"
#include "core/numerics/quaternion.h"
#include "core/numerics/status_macros.h"

namespace posefair {

namespace {

SolverControl ControlFor(const SmoothingOptions& o) {
  SolverControl c;
  c.tolerance = o.tolerance > 0 ? o.tolerance : kDefaultTolerance;
  c.max_iterations = o.max_iterations > 0         ? o.max_iterations
                     : o.method == Method::kExact ? kDefaultExactIterations
                                                  : kDefaultGradientDescentIterations;
  c.cancelled = o.cancelled;
  c.run_jobs = o.run_jobs;
  return c;
}

// Seconds since construction, for the summary's solve times.
class Stopwatch {
 public:
  double Seconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }

 private:
  const std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

// Where the unknowns live: the output itself when every frame is its own instant (no copy),
// otherwise a per-instant buffer scattered to the frames at the end.
class InstantBuffer {
 public:
  InstantBuffer(const Timeline& tl, int width, absl::Span<double> out)
      : tl_(tl), width_(width), out_(out) {
    if (tl.has_repeated_times()) owned_.resize(width * tl.size());
  }
  absl::Span<double> values() { return owned_.empty() ? out_ : absl::MakeSpan(owned_); }
  void Scatter() {
    if (owned_.empty()) return;
    for (int64_t j = 0; j < tl_.size(); ++j) {
      for (int64_t k = tl_.FrameBegin(j); k < tl_.FrameBegin(j + 1); ++k) {
        std::copy_n(&owned_[width_ * j], width_, &out_[width_ * k]);
      }
    }
  }

 private:
  const Timeline& tl_;
  int width_;
  absl::Span<double> out_;
  std::vector<double> owned_;
};

// Checks that the weights determine the curve: something observed, and two observed instants
// when there are gaps to fill (otherwise any line through the one point would do).
absl::Status CheckDetermined(const Timeline& tl, absl::Span<const double> weight) {
  if (weight.empty()) return absl::OkStatus();
  const std::vector<uint8_t> observed = ObservedInstants(tl, weight);
  const int64_t count = std::count(observed.begin(), observed.end(), 1);
  if (count == 0) {
    return absl::InvalidArgumentError("field weight: every frame has weight 0 (nothing observed)");
  }
  if (count < 2 && count < tl.size() && tl.size() >= 3) {
    return absl::InvalidArgumentError(
        "field weight: only one instant has positive weight, too few to fill the missing frames");
  }
  return absl::OkStatus();
}

// The instants a pinned frame holds (empty when none is pinned), with x set there to the first
// pinned frame's value: `width` 3 copies the position; 4 a unit quaternion, signed into the
// hemisphere of x's start so the curve's sign stays continuous.
std::vector<uint8_t> HoldPinned(const Timeline& tl, absl::Span<const uint8_t> pinned,
                                absl::Span<const double> data, int width, absl::Span<double> x) {
  std::vector<uint8_t> fixed;
  if (std::find_if(pinned.begin(), pinned.end(), [](uint8_t p) { return p != 0; }) ==
      pinned.end()) {
    return fixed;
  }
  fixed.assign(tl.size(), 0);
  for (int64_t j = 0; j < tl.size(); ++j) {
    for (int64_t k = tl.FrameBegin(j); k < tl.FrameBegin(j + 1) && !fixed[j]; ++k) {
      if (pinned[k] == 0) continue;
      fixed[j] = 1;
      if (width == 3) {
        std::copy_n(&data[3 * k], 3, &x[3 * j]);
      } else {
        Quat q = LoadQuat(&data[4 * k]).normalized();
        if (q.dot(LoadQuat(&x[4 * j])) < 0) q.coeffs() = -q.coeffs();
        StoreQuat(q, &x[4 * j]);
      }
    }
  }
  return fixed;
}

// The instants the solve holds at x's start: the pinned ones (HoldPinned) and, on a timeline
// of fewer than 3 instants, the missing ones too. There D is the whole objective (E needs three
// instants), so it leaves a missing instant free; it keeps the initial guess (the nearest
// observed value), and each observed one is solved to the optimum of its frames' D.
std::vector<uint8_t> HeldInstants(const Timeline& tl, const TrackView& in,
                                  absl::Span<const double> data, int width, absl::Span<double> x) {
  std::vector<uint8_t> fixed = HoldPinned(tl, in.pinned, data, width, x);
  if (tl.size() >= 3 || in.weight.empty()) return fixed;
  const std::vector<uint8_t> observed = ObservedInstants(tl, in.weight);
  if (fixed.empty()) fixed.assign(tl.size(), 0);
  for (int64_t j = 0; j < tl.size(); ++j) fixed[j] |= !observed[j];
  return fixed;
}

// The mean of the positive frame weights (1 without weights): the scale of D that a
// smoothing weight is measured against.
double TypicalWeight(absl::Span<const double> weight) {
  double sum = 0;
  int64_t count = 0;
  for (double w : weight) {
    if (w > 0) sum += w, ++count;
  }
  return count > 0 ? sum / count : 1.0;
}

// The weight a curve is smoothed with, recorded in its summary with its cutoff; refused when it
// is stronger than double precision resolves (smoothing_weight.h), naming what set it.
absl::StatusOr<double> BeginCurve(const std::optional<double>& weight,
                                  const std::optional<double>& cutoff_hz, double h,
                                  const char* weight_name, const char* cutoff_name,
                                  absl::Span<const double> frame_weight, CurveSummary& s) {
  ASSIGN_OR_RETURN(const double w, ResolveSmoothingWeight(weight, cutoff_hz, h, cutoff_name));
  const char* source = weight      ? weight_name
                       : cutoff_hz ? cutoff_name
                                   : "weight (the default cutoff)";
  RETURN_IF_ERROR(CheckStrength(w, h, TypicalWeight(frame_weight), source));
  s.present = true;
  s.weight_choice = weight || cutoff_hz ? WeightChoice::kNamed : WeightChoice::kDefault;
  s.smoothing_weight = w;
  s.cutoff_hz = h > 0 ? CutoffFromWeight(w, h) : 0;
  return w;
}

// The guarantee that a solve never returns a non-finite value. FailedPrecondition naming
// the curve and the frame otherwise (the input is beyond what double precision resolves).
absl::Status CheckFinite(absl::Span<const double> out, int width, const char* curve) {
  for (size_t i = 0; i < out.size(); ++i) {
    if (!std::isfinite(out[i])) {
      return absl::FailedPreconditionError(
          absl::StrCat(curve, " curve: the solve gave a non-finite value at frame ", i / width,
                       "; the input is beyond what double precision resolves at this strength"));
    }
  }
  return absl::OkStatus();
}

// "position curve: " before a solver's error, so the default mode's failures name the curve.
absl::Status InCurve(const absl::Status& status, const char* curve) {
  if (status.ok() || status.code() == absl::StatusCode::kCancelled) return status;
  return absl::Status(status.code(), absl::StrCat(curve, " curve: ", status.message()));
}

// D, E and the corrections at the output.
void TakeTerms(const ObjectiveTerms& t, CurveSummary& s) {
  s.distance = t.distance;
  s.energy_after = t.energy;
  s.objective = t.objective;
  s.rms_correction = t.rms_residual();
  s.max_correction = t.max_residual;
}

void CopySolverReport(const SolverReport& r, CurveSummary& s) {
  s.iterations = r.iterations;
  s.converged = r.converged;
  s.termination = r.termination;
  s.termination_message = r.message;
  s.energy_before = r.start.energy;
  s.gradient_norm = r.gradient_norm;
  s.rounds = 1;
  TakeTerms(r.end, s);
}

// How one curve is faired: automatic when asked or when neither its weight nor its cutoff is
// named; robust as asked, else exactly when automatic (options.h).

AdaptivePlan PlanFor(const SmoothingOptions& o, const std::optional<double>& weight,
                     const std::optional<double>& cutoff_hz,
                     const std::optional<double>& resolution, const Timeline& tl, double h,
                     absl::Span<const uint8_t> fixed) {
  AdaptivePlan plan;
  plan.fixed = fixed;
  plan.scale_floor = resolution.value_or(0);
  const bool enough = tl.size() >= kMinAutomaticInstants;
  plan.automatic = (o.automatic || (!weight && !cutoff_hz)) && enough;
  plan.loss = o.robust_loss.value_or(plan.automatic ? RobustLoss::kHuber : RobustLoss::kNone);
  plan.median_step = h;
  return plan;
}

// The plan asks for the adaptive rounds (automatic strength or a robust loss), not the paper's
// single solve.
bool IsAdaptive(const AdaptivePlan& plan) {
  return plan.automatic || plan.loss != RobustLoss::kNone;
}

void CopyAdaptiveFit(const AdaptivePlan& plan, const AdaptiveFit& fit, double h, CurveSummary& s) {
  const int rounds = fit.rounds;
  CopySolverReport(fit.report, s);
  s.rounds = rounds;
  s.smoothing_weight = fit.weight;
  s.cutoff_hz = h > 0 ? CutoffFromWeight(fit.weight, h) : 0;
  s.automatic = plan.automatic;
  if (plan.automatic) {
    s.weight_choice = WeightChoice::kAutomatic;
    s.search_lowest_cutoff_hz = fit.lowest_cutoff_hz;
    s.search_highest_cutoff_hz = fit.highest_cutoff_hz;
    s.search_bound = fit.search_bound;
  }
  s.gcv_score = fit.gcv_score;
  s.effective_parameters = fit.effective_parameters;
  s.robust_loss = plan.loss;
  s.robust_scale = fit.robust_scale;
  s.outlier_threshold = OutlierThreshold(plan.loss, fit.robust_scale);
  s.outliers = static_cast<int64_t>(fit.outliers.size());
  s.first_outliers.assign(
      fit.outliers.begin(),
      fit.outliers.begin() + std::min<size_t>(fit.outliers.size(), kMaxListedOutliers));
}

// The adaptive rounds when the plan asks for them, the paper's single solve otherwise; the
// result goes into the curve's summary.
template <typename Adaptive, typename Plain>
absl::Status SolveCurve(const AdaptivePlan& plan, double h, Adaptive adaptive, Plain plain,
                        CurveSummary& s) {
  if (IsAdaptive(plan)) {
    absl::StatusOr<AdaptiveFit> fit = adaptive();
    if (!fit.ok()) return fit.status();
    CopyAdaptiveFit(plan, *fit, h, s);
    return absl::OkStatus();
  }
  absl::StatusOr<SolverReport> r = plain();
  if (!r.ok()) return r.status();
  CopySolverReport(*r, s);
  return absl::OkStatus();
}

absl::Status FairPositions(const TrackView& in, const SmoothingOptions& o, const Timeline& tl,
                           double h, absl::Span<double> out, CurveSummary& s) {
  const absl::StatusOr<double> alpha =
      BeginCurve(o.alpha, o.position_cutoff_hz, h, "alpha", "position_cutoff_hz", in.weight, s);
  if (!alpha.ok()) return alpha.status();
  const PositionProblem problem{&tl, in.position, in.weight, *alpha};
  InstantBuffer buffer(tl, 3, out);
  absl::Span<double> x = buffer.values();
  // Without weights or repeated times the initial guess is the data itself: no pass needed.
  const bool data_is_start = in.weight.empty() && !tl.has_repeated_times();
  if (data_is_start) {
    std::copy(in.position.begin(), in.position.end(), x.begin());
  } else {
    InitialPositions(problem, x);
  }
  const std::vector<uint8_t> fixed = HeldInstants(tl, in, in.position, 3, x);
  const AdaptivePlan plan =
      PlanFor(o, o.alpha, o.position_cutoff_hz, o.position_resolution, tl, h, fixed);
  RETURN_IF_ERROR(InCurve(
      SolveCurve(
          plan, h,
          [&] { return FairPositionsAdaptive(problem, plan, o.method, ControlFor(o), x); },
          [&] { return FairPositionInstants(problem, fixed, o.method, ControlFor(o), x); }, s),
      "position"));
  buffer.Scatter();
  return absl::OkStatus();
}

absl::Status FairOrientations(const TrackView& in, const SmoothingOptions& o, const Timeline& tl,
                              double h, absl::Span<double> out, CurveSummary& s) {
  const absl::StatusOr<double> beta =
      BeginCurve(o.beta, o.orientation_cutoff_hz, h, "beta", "orientation_cutoff_hz", in.weight, s);
  if (!beta.ok()) return beta.status();
  const OrientationProblem problem{&tl, in.orientation, in.weight, *beta};
  InstantBuffer buffer(tl, 4, out);
  absl::Span<double> x = buffer.values();
  InitialOrientations(problem, x);
  const std::vector<uint8_t> fixed = HeldInstants(tl, in, in.orientation, 4, x);
  const AdaptivePlan plan =
      PlanFor(o, o.beta, o.orientation_cutoff_hz, o.orientation_resolution, tl, h, fixed);
  RETURN_IF_ERROR(InCurve(
      SolveCurve(
          plan, h,
          [&] { return FairOrientationsAdaptive(problem, plan, o.method, ControlFor(o), x); },
          [&] { return FairOrientationInstants(problem, fixed, o.method, ControlFor(o), x); }, s),
      "orientation"));
  buffer.Scatter();
  return absl::OkStatus();
}

// One curve of a piece, fitted into `out` (`width` values a frame) by `fair`, with its wall
// time in the summary; nothing when the track does not carry the curve.
template <typename Fair>
absl::Status SmoothCurve(absl::Span<const double> data, int width, const char* curve, Fair fair,
                         absl::Span<double> out, CurveSummary& s) {
  if (data.empty()) return absl::OkStatus();
  const Stopwatch watch;
  RETURN_IF_ERROR(fair());
  RETURN_IF_ERROR(CheckFinite(out, width, curve));
  s.solve_seconds = watch.Seconds();
  return absl::OkStatus();
}

// The two curves go to options.run_jobs when both are adaptive on a piece of at least
// kParallelCurveFrames frames (options.h).
bool CurvesAtOnce(const TrackView& in, const SmoothingOptions& o, const Timeline& tl, double h) {
  if (!o.run_jobs || in.position.empty() || in.orientation.empty() ||
      static_cast<int64_t>(in.frames()) < kParallelCurveFrames) {
    return false;
  }
  const AdaptivePlan p =
      PlanFor(o, o.alpha, o.position_cutoff_hz, o.position_resolution, tl, h, {});
  const AdaptivePlan q =
      PlanFor(o, o.beta, o.orientation_cutoff_hz, o.orientation_resolution, tl, h, {});
  return IsAdaptive(p) && IsAdaptive(q);
}

// One piece (the whole track when nothing splits it): both curves over its own timeline. h is
// the whole track's median step, so cutoffs mean the same weight in every piece. The curves
// share only the read-only input, so running them at once gives the same output.
absl::Status SmoothPiece(const TrackView& in, const SmoothingOptions& options, double h,
                         const TrackOutput& out, TrackSummary& summary) {
  summary.frames = static_cast<int64_t>(in.frames());
  summary.pieces = 1;
  const Timeline tl(in.time);
  summary.instants = tl.size();
  RETURN_IF_ERROR(CheckDetermined(tl, in.weight));
  absl::Status position, orientation;
  auto positions = [&] {
    position = SmoothCurve(
        in.position, 3, "position",
        [&] { return FairPositions(in, options, tl, h, out.position, summary.position); },
        out.position, summary.position);
  };
  auto orientations = [&] {
    orientation = SmoothCurve(
        in.orientation, 4, "orientation",
        [&] { return FairOrientations(in, options, tl, h, out.orientation, summary.orientation); },
        out.orientation, summary.orientation);
  };
  if (CurvesAtOnce(in, options, tl, h)) {
    // The longer job first: a pool's caller runs it, and a worker that takes the positions is
    // free again well before the orientations end (not blocked waiting on them).
    options.run_jobs({orientations, positions});
  } else {
    positions();
    if (position.ok()) orientations();
  }
  RETURN_IF_ERROR(position);
  return orientation;
}

// Folds a piece's curve summary (frames starting at `first_frame`, `observed` frames of
// positive weight) into the track's. Weight, cutoff and the GCV figures are the largest
// piece's; sums add up; corrections combine as root mean squares.
void MergeCurve(const CurveSummary& piece, int64_t first_frame, int64_t observed, bool largest,
                int64_t& observed_so_far, CurveSummary& track) {
  if (!piece.present) return;
  const bool first = !track.present;
  track.present = true;
  track.distance += piece.distance;
  track.solve_seconds += piece.solve_seconds;
  track.default_pieces += piece.weight_choice == WeightChoice::kDefault;
  track.energy_before += piece.energy_before;
  track.energy_after += piece.energy_after;
  track.objective += piece.objective;
  track.gradient_norm = std::hypot(track.gradient_norm, piece.gradient_norm);
  track.iterations = std::max(track.iterations, piece.iterations);
  track.rounds = std::max(track.rounds, piece.rounds);
  // A piece too short to solve (under 3 instants) has nothing to converge. The track reports
  // the termination of the piece that stopped worst (the enum's order).
  const bool piece_converged = piece.converged || piece.iterations == 0;
  track.converged = (first || track.converged) && piece_converged;
  if (first || (!piece_converged && piece.termination > track.termination)) {
    track.termination = piece_converged ? TerminationType::kConvergence : piece.termination;
    track.termination_message = piece.termination_message;
  }
  const double total = static_cast<double>(observed_so_far + observed);
  if (total > 0) {
    track.rms_correction =
        std::sqrt((track.rms_correction * track.rms_correction * observed_so_far +
                   piece.rms_correction * piece.rms_correction * observed) /
                  total);
  }
  observed_so_far += observed;
  track.max_correction = std::max(track.max_correction, piece.max_correction);
  track.effective_parameters += piece.effective_parameters;
  if (largest || first) {
    track.automatic = piece.automatic;
    track.robust_loss = piece.robust_loss;
    track.weight_choice = piece.weight_choice;
    track.search_lowest_cutoff_hz = piece.search_lowest_cutoff_hz;
    track.search_highest_cutoff_hz = piece.search_highest_cutoff_hz;
    track.search_bound = piece.search_bound;
    track.smoothing_weight = piece.smoothing_weight;
    track.cutoff_hz = piece.cutoff_hz;
    track.gcv_score = piece.gcv_score;
    track.robust_scale = piece.robust_scale;
    track.outlier_threshold = piece.outlier_threshold;
  }
  track.outliers += piece.outliers;
  for (int64_t k : piece.first_outliers) {
    if (static_cast<int>(track.first_outliers.size()) < kMaxListedOutliers) {
      track.first_outliers.push_back(first_frame + k);
    }
  }
}

// Piece i of a split track: its frames' views into the input and the output.
struct Piece {
  size_t begin = 0;
  size_t frames = 0;
  TrackView in;
  TrackOutput out;
};

Piece PieceOf(const TrackView& in, const TrackOutput& out, const Timeline& tl,
              const TrackPieces& split, size_t i) {
  Piece p;
  p.begin = tl.FrameBegin(split.pieces[i].first);
  p.frames = tl.FrameBegin(split.pieces[i].second) - p.begin;
  auto slice = [&p](auto span, size_t width) {
    return span.empty() ? span : span.subspan(width * p.begin, width * p.frames);
  };
  p.in = TrackView{in.time.subspan(p.begin, p.frames), slice(in.position, 3),
                   slice(in.orientation, 4), slice(in.weight, 1), slice(in.pinned, 1)};
  p.out = TrackOutput{slice(out.position, 3), slice(out.orientation, 4)};
  return p;
}

// Smooths the pieces, each on its own: at once through options.run_jobs (the longest first,
// which a pool's caller runs), else in order until one fails. The pieces partition the frames, so
// their scratch at once is at most what the track would take unsplit.
std::vector<absl::Status> SmoothEachPiece(const std::vector<Piece>& pieces,
                                          const SmoothingOptions& options, double h,
                                          std::vector<TrackSummary>& summaries) {
  std::vector<absl::Status> status(pieces.size());
  summaries.assign(pieces.size(), TrackSummary());
  auto job = [&](size_t i) {
    return [&, i] {
      status[i] = SmoothPiece(pieces[i].in, options, h, pieces[i].out, summaries[i]);
    };
  };
  if (options.run_jobs && pieces.size() > 1) {
    std::vector<size_t> order(pieces.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::stable_sort(order.begin(), order.end(),
                     [&](size_t a, size_t b) { return pieces[a].frames > pieces[b].frames; });
    std::vector<std::function<void()>> jobs;
    for (size_t i : order) jobs.push_back(job(i));
    options.run_jobs(std::move(jobs));
    return status;
  }
  for (size_t i = 0; i < pieces.size() && (i == 0 || status[i - 1].ok()); ++i) job(i)();
  return status;
}

// Smooths each piece on its own, then gives the frames inside long gaps the value of the
// nearer piece end. A failure names the first piece, in track order, that failed.
absl::Status SmoothPieces(const TrackView& in, const SmoothingOptions& options, const Timeline& tl,
                          double median_step, const TrackPieces& split, const TrackOutput& out,
                          TrackSummary& summary) {
  summary.frames = static_cast<int64_t>(in.frames());
  summary.instants = tl.size();
  summary.pieces = static_cast<int64_t>(split.pieces.size());
  std::vector<Piece> pieces;
  size_t largest = 0;
  for (size_t i = 0; i < split.pieces.size(); ++i) {
    pieces.push_back(PieceOf(in, out, tl, split, i));
    if (pieces[i].frames > pieces[largest].frames) largest = i;
  }
  std::vector<TrackSummary> results;
  const std::vector<absl::Status> status =
      SmoothEachPiece(pieces, options, median_step, results);
  int64_t observed_position = 0, observed_orientation = 0;
  for (size_t i = 0; i < pieces.size(); ++i) {
    const Piece& p = pieces[i];
    if (!status[i].ok()) {
      if (pieces.size() == 1) return status[i];
      return absl::Status(status[i].code(),
                          absl::StrCat("piece ", i, " (frames ", p.begin, " to ",
                                       p.begin + p.frames - 1, "): ", status[i].message()));
    }
    int64_t observed = 0;
    for (size_t k = 0; k < p.frames; ++k) observed += p.in.weight.empty() || p.in.weight[k] > 0;
    MergeCurve(results[i].position, p.begin, observed, i == largest, observed_position,
               summary.position);
    MergeCurve(results[i].orientation, p.begin, observed, i == largest, observed_orientation,
               summary.orientation);
  }
  for (const auto& [j, source] : split.held) {
    const int64_t from = tl.FrameBegin(source);
    for (int64_t k = tl.FrameBegin(j); k < tl.FrameBegin(j + 1); ++k) {
      ++summary.unbridged_frames;
      if (!out.position.empty()) std::copy_n(&out.position[3 * from], 3, &out.position[3 * k]);
      if (!out.orientation.empty()) {
        std::copy_n(&out.orientation[4 * from], 4, &out.orientation[4 * k]);
      }
    }
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<TrackSummary> SmoothTrack(const TrackView& in, const SmoothingOptions& options,
                                         const TrackOutput& out) {
  const Stopwatch watch;
  RETURN_IF_ERROR(ValidateOptions(options));
  RETURN_IF_ERROR(ValidateTrack(in));
  if (out.position.size() != in.position.size() ||
      out.orientation.size() != in.orientation.size()) {
    return absl::InvalidArgumentError(
        absl::StrCat("output columns must match the input's sizes (position ", out.position.size(),
                     " vs ", in.position.size(), ", orientation ", out.orientation.size(), " vs ",
                     in.orientation.size(), ")"));
  }
  TrackSummary summary;
  summary.frames = static_cast<int64_t>(in.frames());
  if (in.frames() == 0) return summary;
  const Timeline tl(in.time);
  // The track's one median step: for the default mode's split, every piece's search range and
  // the summary.
  const double median_step = tl.MedianStep();
  const std::optional<double> max_gap = MaxGap(options, median_step);
  std::optional<TrackPieces> split;
  if (max_gap) {
    split = SplitAtGaps(tl, in.weight, *max_gap);
    if (split->pieces.size() > 1 || !split->held.empty()) {
      RETURN_IF_ERROR(SmoothPieces(in, options, tl, median_step, *split, out, summary));
    } else {
      split.reset();
    }
  }
  if (!split) {
    RETURN_IF_ERROR(SmoothPiece(in, options, median_step, out, summary));
  }
  summary.median_step_seconds = median_step;
  if (!in.orientation.empty()) {
    summary.input_sign_flips = CountSignFlips(in.orientation, in.weight);
    ApplyOutputSign(options.output_sign, in.orientation, in.weight, out.orientation);
  }
  summary.solve_seconds = watch.Seconds();
  return summary;
}

absl::Status ValidateFramePose(size_t index, const double* position, const double* orientation) {
  return ValidateFrame(index, 0, std::nullopt, 1, position, orientation);
}

}  // namespace posefair
