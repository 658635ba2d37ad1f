// Names of the summary's enums, as the wire and the CLI's report spell them.
#include "core/batch/summary.h"

namespace posefair {

const char* TerminationTypeName(TerminationType type) {
  switch (type) {
    case TerminationType::kConvergence:
      return "CONVERGENCE";
    case TerminationType::kMaxIterations:
      return "MAX_ITERATIONS";
    case TerminationType::kNoProgress:
      return "NO_PROGRESS";
    case TerminationType::kCancelled:
      return "CANCELLED";
  }
  return "UNKNOWN";
}

}  // namespace posefair
