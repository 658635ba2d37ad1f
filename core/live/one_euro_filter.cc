// One filter step per observed frame; see the header for the on-sphere form.
#include "core/live/one_euro_filter.h"

#include <chrono>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "core/batch/internal/sign.h"

namespace posefair {
namespace {

constexpr double kPi = 3.14159265358979323846;

}  // namespace

absl::StatusOr<std::unique_ptr<OneEuroFilter>> OneEuroFilter::Create(StreamLayout layout,
                                                                     const OneEuroOptions& o) {
  auto positive = [](double v) { return std::isfinite(v) && v > 0; };
  if (!positive(o.min_cutoff_hz)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "option one_euro_min_cutoff_hz: must be finite and > 0, got ", o.min_cutoff_hz));
  }
  if (!(std::isfinite(o.speed_coefficient) && o.speed_coefficient >= 0)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "option one_euro_speed_coefficient: must be finite and >= 0, got ", o.speed_coefficient));
  }
  if (!(std::isfinite(o.orientation_speed_coefficient) && o.orientation_speed_coefficient >= 0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("option one_euro_orientation_speed_coefficient: must be finite and >= 0, got ",
                     o.orientation_speed_coefficient));
  }
  if (!positive(o.derivative_cutoff_hz)) {
    return absl::InvalidArgumentError(
        absl::StrCat("option one_euro_derivative_cutoff_hz: must be finite and > 0, got ",
                     o.derivative_cutoff_hz));
  }
  if (o.max_pending_frames < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("option max_pending_frames: must be >= 1, got ", o.max_pending_frames));
  }
  if (!layout.position && !layout.orientation) {
    return absl::InvalidArgumentError("track has neither position nor orientation values");
  }
  return std::unique_ptr<OneEuroFilter>(new OneEuroFilter(layout, o));
}

OneEuroFilter::OneEuroFilter(StreamLayout layout, const OneEuroOptions& options)
    : StreamSmoother(layout, options.invalid_as_missing), options_(options) {}

double OneEuroFilter::SmoothingFactor(double cutoff_hz, double dt) {
  return 1.0 / (1.0 + 1.0 / (2 * kPi * cutoff_hz * dt));
}

absl::Status OneEuroFilter::Accept(const StreamFrame& frame, double instant,
                                   std::vector<StreamFrame>& out) {
  const auto start = std::chrono::steady_clock::now();
  if (frame.weight > 0) {
    const Vec3 p(frame.position[0], frame.position[1], frame.position[2]);
    const Quat q =
        Quat(frame.orientation[0], frame.orientation[1], frame.orientation[2], frame.orientation[3])
            .normalized();
    if (!started_) {
      started_ = true;
      position_ = p;
      orientation_ = q;
      for (const StreamFrame& f : leading_) Emit(f, out);
      leading_.clear();
    } else if (const double dt = instant - previous_instant_; dt > 0) {
      const double ad = SmoothingFactor(options_.derivative_cutoff_hz, dt);
      if (layout().position) {
        velocity_ += ad * ((p - position_) / dt - velocity_);
        const double fc = options_.min_cutoff_hz + options_.speed_coefficient * velocity_.norm();
        position_ += SmoothingFactor(fc, dt) * (p - position_);
      }
      if (layout().orientation) {
        const Vec3 step = Log(orientation_.conjugate() * q);  // shortest, whatever q's sign
        angular_velocity_ += ad * (step / dt - angular_velocity_);
        const double fc = options_.min_cutoff_hz +
                          options_.orientation_speed_coefficient * angular_velocity_.norm();
        orientation_ = (orientation_ * Exp(SmoothingFactor(fc, dt) * step)).normalized();
      }
    }
    // dt == 0: another measurement of the instant just filtered keeps its value.
    previous_instant_ = instant;
  }
  if (!started_) {
    leading_.push_back(frame);
    if (leading_.size() > static_cast<size_t>(options_.max_pending_frames)) {
      out.push_back(leading_.front());  // nothing observed yet: as sent
      leading_.pop_front();
    }
    return absl::OkStatus();
  }
  Emit(frame, out);
  RecordSolve(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  return absl::OkStatus();
}

absl::Status OneEuroFilter::Drain(std::vector<StreamFrame>& out) {
  for (const StreamFrame& f : leading_) out.push_back(f);  // nothing was ever observed
  leading_.clear();
  return absl::OkStatus();
}

void OneEuroFilter::Emit(const StreamFrame& in, std::vector<StreamFrame>& out) {
  StreamFrame f = in;
  if (layout().position) f.position = {position_.x(), position_.y(), position_.z()};
  if (layout().orientation) {
    std::array<double, 4> q = {orientation_.w(), orientation_.x(), orientation_.y(),
                               orientation_.z()};
    SignOutput(options_.output_sign, in.weight > 0 ? in.orientation.data() : nullptr,
               last_out_q_ ? last_out_q_->data() : nullptr, q.data());
    f.orientation = q;
    last_out_q_ = q;
  }
  out.push_back(f);
}

}  // namespace posefair
