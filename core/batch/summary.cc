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

const char* WeightChoiceName(WeightChoice choice) {
  switch (choice) {
    case WeightChoice::kNamed:
      return "NAMED";
    case WeightChoice::kDefault:
      return "DEFAULT";
    case WeightChoice::kAutomatic:
      return "AUTOMATIC";
  }
  return "UNKNOWN";
}

const char* SearchBoundName(SearchBound bound) {
  switch (bound) {
    case SearchBound::kNone:
      return "NONE";
    case SearchBound::kLowestCutoff:
      return "LOWEST_CUTOFF";
    case SearchBound::kHighestCutoff:
      return "HIGHEST_CUTOFF";
  }
  return "UNKNOWN";
}

}  // namespace posefair
