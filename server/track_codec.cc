// Field-by-field mapping between posefair.v1 messages and core views, options and summaries.
#include "server/track_codec.h"

#include <algorithm>

#include "absl/strings/str_cat.h"
#include "absl/strings/string_view.h"

namespace posefair {
namespace {

absl::Span<const double> View(const google::protobuf::RepeatedField<double>& f) {
  return absl::MakeConstSpan(f.data(), f.size());
}

absl::Span<double> Allocate(int size, google::protobuf::RepeatedField<double>* f) {
  f->Resize(size, 0.0);
  return absl::MakeSpan(f->mutable_data(), f->size());
}

v1::RobustLoss ToProto(RobustLoss loss) {
  switch (loss) {
    case RobustLoss::kNone:
      return v1::ROBUST_LOSS_NONE;
    case RobustLoss::kHuber:
      return v1::ROBUST_LOSS_HUBER;
    case RobustLoss::kCauchy:
      return v1::ROBUST_LOSS_CAUCHY;
  }
  return v1::ROBUST_LOSS_DEFAULT;
}

v1::Termination ToProto(TerminationType t) {
  switch (t) {
    case TerminationType::kConvergence:
      return v1::TERMINATION_CONVERGENCE;
    case TerminationType::kMaxIterations:
      return v1::TERMINATION_MAX_ITERATIONS;
    case TerminationType::kNoProgress:
      return v1::TERMINATION_NO_PROGRESS;
    case TerminationType::kCancelled:
      return v1::TERMINATION_CANCELLED;
  }
  return v1::TERMINATION_UNSPECIFIED;
}

v1::WeightChoice ToProto(WeightChoice c) {
  switch (c) {
    case WeightChoice::kNamed:
      return v1::WEIGHT_CHOICE_NAMED;
    case WeightChoice::kDefault:
      return v1::WEIGHT_CHOICE_DEFAULT;
    case WeightChoice::kAutomatic:
      return v1::WEIGHT_CHOICE_AUTOMATIC;
  }
  return v1::WEIGHT_CHOICE_UNSPECIFIED;
}

v1::SearchBound ToProto(SearchBound b) {
  switch (b) {
    case SearchBound::kNone:
      return v1::SEARCH_BOUND_NONE;
    case SearchBound::kLowestCutoff:
      return v1::SEARCH_BOUND_LOWEST_CUTOFF;
    case SearchBound::kHighestCutoff:
      return v1::SEARCH_BOUND_HIGHEST_CUTOFF;
  }
  return v1::SEARCH_BOUND_NONE;
}

void ToProto(const CurveSummary& c, v1::CurveDiagnostics* d) {
  d->set_distance(c.distance);
  d->set_energy_before(c.energy_before);
  d->set_energy_after(c.energy_after);
  d->set_objective(c.objective);
  d->set_gradient_norm(c.gradient_norm);
  d->set_iterations(c.iterations);
  d->set_converged(c.converged);
  d->set_rms_correction(c.rms_correction);
  d->set_max_correction(c.max_correction);
  d->set_smoothing_weight(c.smoothing_weight);
  d->set_cutoff_hz(c.cutoff_hz);
  d->set_automatic(c.automatic);
  d->set_gcv_score(c.gcv_score);
  d->set_effective_parameters(c.effective_parameters);
  d->set_robust_loss(ToProto(c.robust_loss));
  d->set_robust_scale(c.robust_scale);
  d->set_outliers(c.outliers);
  for (int64_t k : c.first_outliers) d->add_first_outliers(k);
  d->set_rounds(c.rounds);
  d->set_termination(ToProto(c.termination));
  d->set_termination_message(c.termination_message);
  d->set_outlier_threshold(c.outlier_threshold);
  d->set_weight_choice(ToProto(c.weight_choice));
  d->set_search_bound(ToProto(c.search_bound));
  d->set_search_lowest_cutoff_hz(c.search_lowest_cutoff_hz);
  d->set_search_highest_cutoff_hz(c.search_highest_cutoff_hz);
  d->set_default_pieces(c.default_pieces);
}

}  // namespace

TrackView ViewOf(const v1::Track& t, absl::Span<const uint8_t> pinned) {
  return TrackView{View(t.time()), View(t.position()), View(t.orientation()), View(t.weight()),
                   pinned};
}

absl::Status PinnedFlags(const v1::Track& t, int64_t frames, std::vector<uint8_t>& flags) {
  flags.clear();
  if (t.pinned_frames_size() == 0) return absl::OkStatus();
  flags.assign(static_cast<size_t>(frames), 0);
  int64_t previous = -1;
  for (int i = 0; i < t.pinned_frames_size(); ++i) {
    const int64_t k = t.pinned_frames(i);
    if (k < 0 || k >= frames) {
      return absl::InvalidArgumentError(absl::StrCat("field pinned_frames[", i, "]: frame ", k,
                                                     " is out of range (the track has ",
                                                     frames, " frames)"));
    }
    if (k <= previous) {
      return absl::InvalidArgumentError(
          absl::StrCat("field pinned_frames[", i, "]: frame ", k, " does not come after frame ",
                       previous, " (indices must increase)"));
    }
    flags[k] = 1;
    previous = k;
  }
  return absl::OkStatus();
}

absl::Status PinnedFlags(const v1::Track& t, std::vector<uint8_t>& flags) {
  return PinnedFlags(t, t.time_size(), flags);
}

v1::SmoothingOptions EffectiveOptions(const v1::SmoothingOptions& request, const v1::Track& t) {
  if (!t.has_options()) return request;
  const v1::SmoothingOptions& own = t.options();
  v1::SmoothingOptions o = request;
  const bool position_named = own.has_alpha() || own.has_position_cutoff_hz();
  const bool orientation_named = own.has_beta() || own.has_orientation_cutoff_hz();
  if (own.automatic()) {
    o.clear_alpha(), o.clear_beta(), o.clear_position_cutoff_hz(), o.clear_orientation_cutoff_hz();
    o.set_automatic(true);
  }
  if (position_named || orientation_named) o.set_automatic(false);
  if (position_named) {
    o.clear_alpha(), o.clear_position_cutoff_hz();
    if (own.has_alpha()) o.set_alpha(own.alpha());
    if (own.has_position_cutoff_hz()) o.set_position_cutoff_hz(own.position_cutoff_hz());
  }
  if (orientation_named) {
    o.clear_beta(), o.clear_orientation_cutoff_hz();
    if (own.has_beta()) o.set_beta(own.beta());
    if (own.has_orientation_cutoff_hz()) o.set_orientation_cutoff_hz(own.orientation_cutoff_hz());
  }
  if (own.method() != v1::METHOD_UNSPECIFIED) o.set_method(own.method());
  if (own.tolerance() != 0) o.set_tolerance(own.tolerance());
  if (own.max_iterations() != 0) o.set_max_iterations(own.max_iterations());
  if (own.output_sign() != v1::OUTPUT_SIGN_UNSPECIFIED) o.set_output_sign(own.output_sign());
  if (own.robust_loss() != v1::ROBUST_LOSS_DEFAULT) o.set_robust_loss(own.robust_loss());
  if (own.has_max_gap_seconds()) o.set_max_gap_seconds(own.max_gap_seconds());
  if (own.has_position_resolution()) o.set_position_resolution(own.position_resolution());
  if (own.has_orientation_resolution()) {
    o.set_orientation_resolution(own.orientation_resolution());
  }
  return o;
}

TrackOutput PrepareOutput(const v1::Track& in, v1::Track& out) {
  out.set_name(in.name());
  *out.mutable_time() = in.time();
  return TrackOutput{Allocate(in.position_size(), out.mutable_position()),
                     Allocate(in.orientation_size(), out.mutable_orientation())};
}

absl::StatusOr<SmoothingOptions> FromProto(const v1::SmoothingOptions& p) {
  // Proto3 enums are open: a newer client's value arrives as a number this server cannot
  // honour, and doing something else silently would be worse than saying so.
  auto unknown = [](absl::string_view field, int value) {
    return absl::InvalidArgumentError(
        absl::StrCat("options ", field, ": unknown value ", value, " (a newer client?)"));
  };
  if (!v1::Method_IsValid(p.method())) return unknown("method", p.method());
  if (!v1::OutputSign_IsValid(p.output_sign())) return unknown("output_sign", p.output_sign());
  if (!v1::RobustLoss_IsValid(p.robust_loss())) return unknown("robust_loss", p.robust_loss());
  SmoothingOptions o;
  if (p.has_alpha()) o.alpha = p.alpha();
  if (p.has_beta()) o.beta = p.beta();
  if (p.has_position_cutoff_hz()) o.position_cutoff_hz = p.position_cutoff_hz();
  if (p.has_orientation_cutoff_hz()) o.orientation_cutoff_hz = p.orientation_cutoff_hz();
  o.method = p.method() == v1::METHOD_GRADIENT_DESCENT ? Method::kGradientDescent : Method::kExact;
  o.tolerance = p.tolerance();
  o.max_iterations = p.max_iterations();
  o.output_sign = p.output_sign() == v1::OUTPUT_SIGN_MATCH_INPUT ? OutputSign::kMatchInput
                                                                 : OutputSign::kContinuous;
  o.automatic = p.automatic();
  switch (p.robust_loss()) {
    case v1::ROBUST_LOSS_NONE:
      o.robust_loss = RobustLoss::kNone;
      break;
    case v1::ROBUST_LOSS_HUBER:
      o.robust_loss = RobustLoss::kHuber;
      break;
    case v1::ROBUST_LOSS_CAUCHY:
      o.robust_loss = RobustLoss::kCauchy;
      break;
    default:  // DEFAULT: the mode's own choice
      break;
  }
  if (p.has_max_gap_seconds()) o.max_gap_seconds = p.max_gap_seconds();
  if (p.has_position_resolution()) o.position_resolution = p.position_resolution();
  if (p.has_orientation_resolution()) o.orientation_resolution = p.orientation_resolution();
  return o;
}

v1::TrackDiagnostics ToProto(const std::string& name, const TrackSummary& s) {
  v1::TrackDiagnostics d;
  d.set_name(name);
  if (s.position.present) ToProto(s.position, d.mutable_position());
  if (s.orientation.present) ToProto(s.orientation, d.mutable_orientation());
  d.set_input_sign_flips(static_cast<int32_t>(std::min<int64_t>(s.input_sign_flips, INT32_MAX)));
  d.set_solve_seconds(s.solve_seconds);
  d.set_frames(s.frames);
  d.set_instants(s.instants);
  d.set_pieces(s.pieces);
  d.set_unbridged_frames(s.unbridged_frames);
  d.set_median_step_seconds(s.median_step_seconds);
  return d;
}

}  // namespace posefair
