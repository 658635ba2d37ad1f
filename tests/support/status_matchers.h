// GoogleMock matchers for absl::Status and absl::StatusOr, so a failing test prints the status.
//
// Example:
//
//   EXPECT_THAT(SmoothTrack(in, options, out), IsOk());
//   EXPECT_THAT(service.Smooth(...), StatusIs(absl::StatusCode::kInvalidArgument, "frame 17"));
#ifndef POSEFAIR_TESTS_SUPPORT_STATUS_MATCHERS_H_
#define POSEFAIR_TESTS_SUPPORT_STATUS_MATCHERS_H_

#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "gmock/gmock.h"

namespace posefair {
namespace internal_status {

inline const absl::Status& GetStatus(const absl::Status& s) { return s; }
template <typename T>
const absl::Status& GetStatus(const absl::StatusOr<T>& s) {
  return s.status();
}

}  // namespace internal_status

// Matches an OK absl::Status or absl::StatusOr; on a mismatch the status is printed.
MATCHER(IsOk, "is OK") {
  const absl::Status& s = internal_status::GetStatus(arg);
  if (!s.ok()) *result_listener << "status: " << s;
  return s.ok();
}

// Matches a status with this code whose message contains `substring`.
MATCHER_P2(StatusIs, code, substring,
           "has code " + absl::StatusCodeToString(code) + " and a message containing \"" +
               std::string(substring) + "\"") {
  const absl::Status& s = internal_status::GetStatus(arg);
  *result_listener << "status: " << s;
  return s.code() == code && s.message().find(substring) != absl::string_view::npos;
}

}  // namespace posefair

#endif  // POSEFAIR_TESTS_SUPPORT_STATUS_MATCHERS_H_
