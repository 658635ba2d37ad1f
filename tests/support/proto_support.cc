// Curve -> Track: the columns copied as they are.
#include "tests/support/proto_support.h"

namespace posefair::testing {

v1::Track ToTrack(const Curve& c, const std::string& name) {
  v1::Track t;
  t.set_name(name);
  t.mutable_time()->Add(c.time.begin(), c.time.end());
  t.mutable_position()->Add(c.position.begin(), c.position.end());
  t.mutable_orientation()->Add(c.orientation.begin(), c.orientation.end());
  t.mutable_weight()->Add(c.weight.begin(), c.weight.end());
  return t;
}

}  // namespace posefair::testing
