// Input rules for tracks and options; messages name "frame K" and the field so a user can find
// the line in their file.
#include "core/batch/internal/validation.h"

#include <cmath>
#include <optional>

#include "absl/strings/str_cat.h"
#include "core/numerics/status_macros.h"

namespace posefair {
namespace {

absl::Status FrameError(size_t frame, const char* field, const std::string& what) {
  return absl::InvalidArgumentError(absl::StrCat("frame ", frame, ", field ", field, ": ", what));
}

absl::Status LengthError(const char* field, size_t got, size_t per_frame, size_t frames) {
  return absl::InvalidArgumentError(
      absl::StrCat("field ", field, ": has ", got, " values, expected ", per_frame, " per frame (",
                   per_frame * frames, " for ", frames, " frames) or none"));
}

absl::Status CheckWeight(const std::optional<double>& value, const char* name) {
  if (value && !(std::isfinite(*value) && *value >= 0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("option ", name, ": must be finite and >= 0, got ", *value));
  }
  return absl::OkStatus();
}

absl::Status CheckCutoff(const std::optional<double>& value, const char* name) {
  if (value && !(std::isfinite(*value) && *value > 0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("option ", name, ": must be finite and > 0 Hz, got ", *value));
  }
  return absl::OkStatus();
}

}  // namespace

absl::Status ValidateFrame(size_t k, double time, std::optional<double> previous_time, double w,
                           const double* position, const double* orientation) {
  if (!std::isfinite(time)) {
    return FrameError(k, "time", absl::StrCat("not finite (", time, ")"));
  }
  if (previous_time && time < *previous_time) {
    return FrameError(k, "time",
                      absl::StrCat(time, " s is before the previous frame's ", *previous_time,
                                   " s (times must not decrease)"));
  }
  if (!std::isfinite(w) || w < 0) {
    return FrameError(k, "weight", absl::StrCat("must be finite and >= 0, got ", w));
  }
  if (w == 0) return absl::OkStatus();  // a missing frame: its values are ignored
  if (position != nullptr) {
    for (int d = 0; d < 3; ++d) {
      if (!std::isfinite(position[d])) {
        return FrameError(k, "position",
                          absl::StrCat("component ", std::string(1, "xyz"[d]), " not finite (",
                                       position[d], ")"));
      }
      if (std::abs(position[d]) > kMaxCoordinate) {
        return FrameError(
            k, "position",
            absl::StrCat("component ", std::string(1, "xyz"[d]), " is ", position[d], ", beyond ",
                         kMaxCoordinate, ", the largest magnitude solved in double precision"));
      }
    }
  }
  if (orientation != nullptr) {
    double n2 = 0;
    for (int d = 0; d < 4; ++d) {
      const double v = orientation[d];
      if (!std::isfinite(v)) {
        return FrameError(
            k, "orientation",
            absl::StrCat("component ", std::string(1, "wxyz"[d]), " not finite (", v, ")"));
      }
      n2 += v * v;
    }
    if (n2 == 0) return FrameError(k, "orientation", "zero quaternion");
    const double norm = std::sqrt(n2);
    if (std::abs(norm - 1) > kQuaternionNormTolerance) {
      return FrameError(k, "orientation",
                        absl::StrCat("norm ", norm, " is off from 1 by more than ",
                                     kQuaternionNormTolerance, " (not a unit quaternion)"));
    }
  }
  return absl::OkStatus();
}

absl::Status ValidateTrack(const TrackView& t) {
  const size_t n = t.frames();
  if (!t.position.empty() && t.position.size() != 3 * n) {
    return LengthError("position", t.position.size(), 3, n);
  }
  if (!t.orientation.empty() && t.orientation.size() != 4 * n) {
    return LengthError("orientation", t.orientation.size(), 4, n);
  }
  if (!t.weight.empty() && t.weight.size() != n) {
    return LengthError("weight", t.weight.size(), 1, n);
  }
  if (!t.pinned.empty() && t.pinned.size() != n) {
    return LengthError("pinned", t.pinned.size(), 1, n);
  }
  if (n > 0 && t.position.empty() && t.orientation.empty()) {
    return absl::InvalidArgumentError("track has neither position nor orientation values");
  }
  for (size_t k = 0; k < n; ++k) {
    const absl::Status s = ValidateFrame(
        k, t.time[k], k > 0 ? std::optional<double>(t.time[k - 1]) : std::nullopt,
        t.weight.empty() ? 1.0 : t.weight[k], t.position.empty() ? nullptr : &t.position[3 * k],
        t.orientation.empty() ? nullptr : &t.orientation[4 * k]);
    if (!s.ok()) return s;
    if (!t.pinned.empty() && t.pinned[k] != 0 && !t.weight.empty() && t.weight[k] == 0) {
      return FrameError(k, "pinned", "a pinned frame must be observed (its weight is 0)");
    }
  }
  return absl::OkStatus();
}

absl::Status ValidateOptions(const SmoothingOptions& o) {
  RETURN_IF_ERROR(CheckWeight(o.alpha, "alpha"));
  RETURN_IF_ERROR(CheckWeight(o.beta, "beta"));
  RETURN_IF_ERROR(CheckCutoff(o.position_cutoff_hz, "position_cutoff_hz"));
  RETURN_IF_ERROR(CheckCutoff(o.orientation_cutoff_hz, "orientation_cutoff_hz"));
  if (o.alpha && o.position_cutoff_hz) {
    return absl::InvalidArgumentError(
        "options alpha and position_cutoff_hz: give one or the other, not both");
  }
  if (o.beta && o.orientation_cutoff_hz) {
    return absl::InvalidArgumentError(
        "options beta and orientation_cutoff_hz: give one or the other, not both");
  }
  if (o.automatic && NamesAWeight(o)) {
    return absl::InvalidArgumentError(
        "option automatic: the weights are chosen from the data; leave alpha, beta and the "
        "cutoffs unset");
  }
  if (o.max_gap_seconds && !(*o.max_gap_seconds > 0 && std::isfinite(*o.max_gap_seconds))) {
    return absl::InvalidArgumentError(
        absl::StrCat("option max_gap_seconds: must be finite and > 0, got ", *o.max_gap_seconds));
  }
  for (const auto& [value, name] : {std::pair{o.position_resolution, "position_resolution"},
                                    std::pair{o.orientation_resolution, "orientation_resolution"}}) {
    if (value && !(*value >= 0 && std::isfinite(*value))) {
      return absl::InvalidArgumentError(
          absl::StrCat("option ", name, ": must be finite and >= 0, got ", *value));
    }
  }
  if (!(o.tolerance >= 0) || !std::isfinite(o.tolerance)) {
    return absl::InvalidArgumentError(
        absl::StrCat("option tolerance: must be finite and >= 0, got ", o.tolerance));
  }
  if (o.max_iterations < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("option max_iterations: must be >= 0, got ", o.max_iterations));
  }
  return absl::OkStatus();
}

}  // namespace posefair
