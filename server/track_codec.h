// Proto <-> core for one track: views over the packed repeated fields (no element copies),
// options and diagnostics. The only place that knows both sides; it holds no math.
#ifndef POSEFAIR_SERVER_TRACK_CODEC_H_
#define POSEFAIR_SERVER_TRACK_CODEC_H_

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "core/batch/options.h"
#include "core/batch/summary.h"
#include "core/batch/track.h"
#include "posefair/v1/posefair.pb.h"

namespace posefair {

// Spans over the track's packed columns; valid while `track` is alive and unchanged. `pinned`
// (from PinnedFlags) becomes the view's pinned column.
TrackView ViewOf(const v1::Track& track, absl::Span<const uint8_t> pinned = {});

// The track's pinned_frames as one flag per frame (left empty when none is pinned).
// INVALID_ARGUMENT naming the entry for an index out of range or not after the one before.
absl::Status PinnedFlags(const v1::Track& track, std::vector<uint8_t>& flags);
// The same for a track whose columns are held elsewhere: `frames` of them.
absl::Status PinnedFlags(const v1::Track& track, int64_t frames, std::vector<uint8_t>& flags);

// The request's options with the track's own over them (the rule at Track.options in
// posefair.proto); the request's unchanged when the track has none.
v1::SmoothingOptions EffectiveOptions(const v1::SmoothingOptions& request, const v1::Track& track);

// Sizes `out`'s columns like `in`'s (name and times copied, positions and orientations
// allocated, weights left out) and returns spans over them for the core to fill.
TrackOutput PrepareOutput(const v1::Track& in, v1::Track& out);

// INVALID_ARGUMENT naming the field for an enum value this server does not know.
absl::StatusOr<SmoothingOptions> FromProto(const v1::SmoothingOptions& options);

v1::TrackDiagnostics ToProto(const std::string& name, const TrackSummary& summary);

}  // namespace posefair

#endif  // POSEFAIR_SERVER_TRACK_CODEC_H_
