// Proto <-> core for one track: views over the packed repeated fields (no element copies),
// options and diagnostics. The only place that knows both sides; it holds no math.
#ifndef POSEFAIR_SERVER_TRACK_CODEC_H_
#define POSEFAIR_SERVER_TRACK_CODEC_H_

#include "absl/status/statusor.h"
#include "core/batch/options.h"
#include "core/batch/summary.h"
#include "core/batch/track.h"
#include "posefair/v1/posefair.pb.h"

namespace posefair {

// Spans over the track's packed columns; valid while `track` is alive and unchanged.
TrackView ViewOf(const v1::Track& track);

// Sizes `out`'s columns like `in`'s (name and times copied, positions and orientations
// allocated, weights left out) and returns spans over them for the core to fill.
TrackOutput PrepareOutput(const v1::Track& in, v1::Track& out);

// INVALID_ARGUMENT naming the field for an enum value this server does not know.
absl::StatusOr<SmoothingOptions> FromProto(const v1::SmoothingOptions& options);

v1::TrackDiagnostics ToProto(const std::string& name, const TrackSummary& summary);

}  // namespace posefair

#endif  // POSEFAIR_SERVER_TRACK_CODEC_H_
