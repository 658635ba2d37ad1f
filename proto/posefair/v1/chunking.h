// How chunked messages are cut (SmoothChunked both ways, SmoothStream's responses) and when a
// client chunks: the one frame count and size every client and the server use.
#ifndef POSEFAIR_PROTO_POSEFAIR_V1_CHUNKING_H_
#define POSEFAIR_PROTO_POSEFAIR_V1_CHUNKING_H_

namespace posefair::v1 {

// Frames per chunk: with every column (time, 3 position, 4 orientation, weight: 72 bytes a
// frame) 40000 frames are 2.9 MB, below gRPC's 4 MiB default message size with room for the
// encoding and diagnostics.
inline constexpr int kFramesPerChunk = 40'000;

// Clients send a request larger than this through SmoothChunked (3 MiB: a margin under the
// default 4 MiB for framing). The Python package reads both numbers from this file.
inline constexpr int kMaxUnchunkedRequestBytes = 3 << 20;

}  // namespace posefair::v1

#endif  // POSEFAIR_PROTO_POSEFAIR_V1_CHUNKING_H_
