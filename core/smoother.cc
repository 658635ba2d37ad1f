// Orchestrates one track: validation, per-curve weight resolution, initial guess, solve,
// scatter from instants to frames, output signs and the summary figures.
#include "core/smoother.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/curve_fairing.h"
#include "core/cutoff.h"
#include "core/initial_guess.h"
#include "core/quaternion.h"
#include "core/sign.h"
#include "core/timeline.h"
#include "core/validation.h"

namespace posefair {
namespace {

SolverControl ControlFor(const SmoothingOptions& o) {
  SolverControl c;
  c.tolerance = o.tolerance > 0 ? o.tolerance : kDefaultTolerance;
  c.max_iterations = o.max_iterations > 0 ? o.max_iterations
                     : o.method == Method::kExact ? kDefaultExactIterations
                                                  : kDefaultGradientDescentIterations;
  c.cancelled = o.cancelled;
  return c;
}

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


// The weight a curve is smoothed with, recorded in its summary with its cutoff.
absl::StatusOr<double> BeginCurve(const std::optional<double>& weight,
                                  const std::optional<double>& cutoff_hz, double h,
                                  const char* cutoff_name, CurveSummary& s) {
  absl::StatusOr<double> w = ResolveSmoothingWeight(weight, cutoff_hz, h, cutoff_name);
  if (!w.ok()) return w.status();
  s.present = true;
  s.smoothing_weight = *w;
  s.cutoff_hz = h > 0 ? CutoffFromWeight(*w, h) : 0;
  return w;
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
  s.energy_before = r.start.energy;
  s.gradient_norm = r.gradient_norm;
  TakeTerms(r.end, s);
}

absl::Status FairPositions(const TrackView& in, const SmoothingOptions& o, const Timeline& tl,
                           double h, absl::Span<double> out, CurveSummary& s) {
  const absl::StatusOr<double> alpha =
      BeginCurve(o.alpha, o.position_cutoff_hz, h, "position_cutoff_hz", s);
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
  if (tl.size() < 3) {
    buffer.Scatter();
    for (size_t k = 0; k < in.frames(); ++k) {
      if (in.weight.empty() || in.weight[k] > 0) std::copy_n(&in.position[3 * k], 3, &out[3 * k]);
    }
  } else {
    absl::StatusOr<SolverReport> r = FairPositionInstants(problem, {}, o.method, ControlFor(o), x);
    if (!r.ok()) return r.status();
    CopySolverReport(*r, s);
    buffer.Scatter();
  }
  return absl::OkStatus();
}

absl::Status FairOrientations(const TrackView& in, const SmoothingOptions& o, const Timeline& tl,
                              double h, absl::Span<double> out, CurveSummary& s) {
  const absl::StatusOr<double> beta =
      BeginCurve(o.beta, o.orientation_cutoff_hz, h, "orientation_cutoff_hz", s);
  if (!beta.ok()) return beta.status();
  const OrientationProblem problem{&tl, in.orientation, in.weight, *beta};
  InstantBuffer buffer(tl, 4, out);
  absl::Span<double> x = buffer.values();
  InitialOrientations(problem, x);
  if (tl.size() < 3) {
    buffer.Scatter();
    for (size_t k = 0; k < in.frames(); ++k) {
      if (in.weight.empty() || in.weight[k] > 0) {
        StoreQuat(LoadQuat(&in.orientation[4 * k]).normalized(), &out[4 * k]);
      }
    }
  } else {
    absl::StatusOr<SolverReport> r =
        FairOrientationInstants(problem, {}, o.method, ControlFor(o), x);
    if (!r.ok()) return r.status();
    CopySolverReport(*r, s);
    buffer.Scatter();
  }
  ApplyOutputSign(o.output_sign, in.orientation, in.weight, out);
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<TrackSummary> SmoothTrack(const TrackView& in, const SmoothingOptions& options,
                                         const TrackOutput& out) {
  const auto start = std::chrono::steady_clock::now();
  if (absl::Status s = ValidateOptions(options); !s.ok()) return s;
  if (absl::Status s = ValidateTrack(in); !s.ok()) return s;
  if (out.position.size() != in.position.size() ||
      out.orientation.size() != in.orientation.size()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "output columns must match the input's sizes (position ", out.position.size(), " vs ",
        in.position.size(), ", orientation ", out.orientation.size(), " vs ",
        in.orientation.size(), ")"));
  }
  TrackSummary summary;
  summary.frames = static_cast<int64_t>(in.frames());
  if (in.frames() == 0) return summary;
  const Timeline tl(in.time);
  summary.instants = tl.size();
  if (absl::Status s = CheckDetermined(tl, in.weight); !s.ok()) return s;
  const double h = tl.MedianStep();
  if (!in.position.empty()) {
    if (absl::Status s = FairPositions(in, options, tl, h, out.position, summary.position);
        !s.ok()) {
      return s;
    }
  }
  if (!in.orientation.empty()) {
    summary.input_sign_flips = CountSignFlips(in.orientation, in.weight);
    if (absl::Status s =
            FairOrientations(in, options, tl, h, out.orientation, summary.orientation);
        !s.ok()) {
      return s;
    }
  }
  summary.solve_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return summary;
}

}  // namespace posefair
