// RETURN_IF_ERROR and ASSIGN_OR_RETURN: the early returns of absl::Status code, which this
// Abseil (20220623) does not ship. Every layer above uses them; they live in the lowest.
//
// Example:
//
//   absl::StatusOr<TrackSummary> Smooth(...) {
//     RETURN_IF_ERROR(ValidateTrack(in, options));
//     ASSIGN_OR_RETURN(const double weight, ResolveSmoothingWeight(...));
//     ...
//   }
#ifndef POSEFAIR_CORE_NUMERICS_STATUS_MACROS_H_
#define POSEFAIR_CORE_NUMERICS_STATUS_MACROS_H_

#include <utility>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

// Evaluates `expr` (an absl::Status) once; returns it from the enclosing function unless OK.
#define RETURN_IF_ERROR(expr)                                               \
  do {                                                                      \
    if (::absl::Status posefair_status_ = (expr); !posefair_status_.ok()) { \
      return posefair_status_;                                              \
    }                                                                       \
  } while (false)

// Evaluates `rexpr` (an absl::StatusOr<T>) once; returns its status unless OK, else declares
// or assigns `lhs` from its value (moved). `lhs` may be a declaration: `const auto x`.
#define ASSIGN_OR_RETURN(lhs, rexpr) \
  POSEFAIR_ASSIGN_OR_RETURN_IMPL_(POSEFAIR_STATUS_CONCAT_(posefair_statusor_, __LINE__), lhs, rexpr)

#define POSEFAIR_ASSIGN_OR_RETURN_IMPL_(statusor, lhs, rexpr) \
  auto statusor = (rexpr);                                    \
  if (!statusor.ok()) return std::move(statusor).status();    \
  lhs = std::move(statusor).value()
#define POSEFAIR_STATUS_CONCAT_(a, b) POSEFAIR_STATUS_CONCAT_INNER_(a, b)
#define POSEFAIR_STATUS_CONCAT_INNER_(a, b) a##b

#endif  // POSEFAIR_CORE_NUMERICS_STATUS_MACROS_H_
