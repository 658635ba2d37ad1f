// The gathering and cutting rules of SmoothChunked.
#include "server/chunk_gatherer.h"

#include <algorithm>

#include "absl/strings/str_cat.h"
#include "proto/posefair/v1/chunking.h"

namespace posefair {
namespace {

grpc::Status Invalid(std::string message) {
  return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, std::move(message));
}

// Columns present in one chunk of a track must be present in all of them.
bool SameColumns(const v1::Track& t, const v1::Track& part) {
  return (t.position_size() > 0) == (part.position_size() > 0) &&
         (t.orientation_size() > 0) == (part.orientation_size() > 0) &&
         (t.weight_size() > 0) == (part.weight_size() > 0);
}

template <typename T>
void AppendRange(const google::protobuf::RepeatedField<T>& from, int begin, int end,
                 google::protobuf::RepeatedField<T>* to) {
  to->Add(from.begin() + begin, from.begin() + end);
}

}  // namespace

grpc::Status Exhausted(int64_t got, int64_t limit, const char* what, const char* flag,
                       const char* hint) {
  return grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED,
                      absl::StrCat(got, " ", what, " in one call; the limit is ", limit, " (--",
                                   flag, ")", hint));
}

grpc::Status TrackTooLong(const std::string& name, size_t index, int64_t frames, int64_t limit) {
  return grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED,
                      absl::StrCat("track \"", name, "\" (index ", index, "): ", frames,
                                   " frames or more; the limit is ", limit,
                                   " per track (--max_frames_per_track)"));
}

grpc::Status ChunkGatherer::Take(const v1::SmoothChunk& chunk, int64_t index, bool& new_track) {
  new_track = false;
  if (const size_t bytes = chunk.ByteSizeLong();
      static_cast<int64_t>(bytes) > limits_.max_message_bytes) {
    return grpc::Status(
        grpc::StatusCode::RESOURCE_EXHAUSTED,
        absl::StrCat("chunk ", index, " is ", bytes, " bytes, over the ", limits_.max_message_bytes,
                     "-byte message limit (--max_message_bytes): cut runs of ",
                     v1::kFramesPerChunk, " frames"));
  }
  if (index == 0) {
    options_ = chunk.options();
    // Options alone: the tracks follow in the next chunks.
    if (!chunk.has_track()) return grpc::Status::OK;
  } else if (chunk.has_options()) {
    return Invalid(absl::StrCat("chunk ", index, ": options belong in the first chunk only"));
  }
  const v1::Track& part = chunk.track();
  new_track = tracks_.empty() || tracks_.back().name() != part.name();
  if (new_track) {
    if (grpc::Status s = StartTrack(part.name(), index); !s.ok()) return s;
  } else if (!SameColumns(tracks_.back(), part)) {
    return Invalid(absl::StrCat("chunk ", index, ", track \"", part.name(), "\" (frame ",
                                tracks_.back().time_size(),
                                "): it carries other columns than the track's earlier chunks"));
  }
  v1::Track& t = tracks_.back();
  if (part.has_options()) {
    if (!new_track) {
      return Invalid(absl::StrCat("chunk ", index, ", track \"", part.name(),
                                  "\": a track's options belong in its first chunk only"));
    }
    *t.mutable_options() = part.options();
  }
  const int64_t offset = t.time_size();
  frames_ += part.time_size();
  if (t.time_size() + part.time_size() > limits_.max_frames_per_track) {
    return TrackTooLong(t.name(), tracks_.size() - 1, t.time_size() + part.time_size(),
                        limits_.max_frames_per_track);
  }
  if (frames_ > limits_.max_frames_per_chunked_call) {
    return Exhausted(frames_, limits_.max_frames_per_chunked_call, "frames",
                     "max_frames_per_chunked_call");
  }
  t.mutable_time()->MergeFrom(part.time());
  t.mutable_position()->MergeFrom(part.position());
  t.mutable_orientation()->MergeFrom(part.orientation());
  t.mutable_weight()->MergeFrom(part.weight());
  for (int64_t k : part.pinned_frames()) t.add_pinned_frames(offset + k);
  return grpc::Status::OK;
}

grpc::Status ChunkGatherer::StartTrack(const std::string& name, int64_t index) {
  if (!seen_.emplace(name, tracks_.size()).second) {
    return Invalid(absl::StrCat("chunk ", index, ": track \"", name,
                                "\" continues after another track (send each track's chunks "
                                "together)"));
  }
  if (static_cast<int>(tracks_.size()) >= limits_.max_tracks_per_request) {
    return Exhausted(tracks_.size() + 1, limits_.max_tracks_per_request, "tracks",
                     "max_tracks_per_request");
  }
  tracks_.emplace_back();
  tracks_.back().set_name(name);
  return grpc::Status::OK;
}

bool ChunkReplies::Next(v1::SmoothChunk* reply) {
  if (track_ >= tracks_->size()) return false;
  const v1::Track& r = (*tracks_)[track_];
  const int n = r.time_size();
  const int end = std::min(n, begin_ + v1::kFramesPerChunk);
  reply->Clear();
  v1::Track* t = reply->mutable_track();
  t->set_name(r.name());
  AppendRange(r.time(), begin_, end, t->mutable_time());
  if (r.position_size() > 0) AppendRange(r.position(), 3 * begin_, 3 * end, t->mutable_position());
  if (r.orientation_size() > 0) {
    AppendRange(r.orientation(), 4 * begin_, 4 * end, t->mutable_orientation());
  }
  if (end == n) {
    *reply->mutable_diagnostics() = (*diagnostics_)[track_];
    ++track_;
    begin_ = 0;
  } else {
    begin_ = end;
  }
  return true;
}

}  // namespace posefair
