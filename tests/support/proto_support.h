// Test helper for the service and client suites: a test curve as a posefair.v1.Track.
#ifndef POSEFAIR_TESTS_SUPPORT_PROTO_SUPPORT_H_
#define POSEFAIR_TESTS_SUPPORT_PROTO_SUPPORT_H_

#include <string>

#include "posefair/v1/posefair.pb.h"
#include "tests/support/test_support.h"

namespace posefair::testing {

v1::Track ToTrack(const Curve& c, const std::string& name);

}  // namespace posefair::testing

#endif  // POSEFAIR_TESTS_SUPPORT_PROTO_SUPPORT_H_
