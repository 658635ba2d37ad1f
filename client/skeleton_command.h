// `posefair smooth` on skeleton files (BVH, glTF, GLB): every animated joint one track of one
// request, per-joint options and pinned frames, the file written back, world-space diagnostics.
#ifndef POSEFAIR_CLIENT_SKELETON_COMMAND_H_
#define POSEFAIR_CLIENT_SKELETON_COMMAND_H_

#include <cstdint>
#include <optional>
#include <string>

#include "absl/time/time.h"
#include "client/cli_support.h"

namespace posefair {

enum class SkeletonFormat { kBvh, kGltf };

// The skeleton format of `path` by --format ("bvh", "gltf"), by extension (.bvh, .gltf, .glb)
// or by its first bytes (HIERARCHY, the GLB magic); nullopt for a trajectory file.
std::optional<SkeletonFormat> SkeletonFormatOf(const std::string& path,
                                               const std::optional<std::string>& format);

// Smooths the skeleton file `input` with `options` for every joint, --joint overrides on top,
// --joints / --exclude-joints choosing the joints and --pin the frames (keys) held; writes -o
// (a BVH also to stdout), the summary (Say) and --report / --plot, through `connection`; sets
// `frames` to the longest joint track's frame count once the file is read. Exit code.
int SmoothSkeleton(const Args& a, const std::string& input, SkeletonFormat format,
                   const Connection& connection, const v1::SmoothingOptions& options,
                   absl::Duration timeout, int64_t* frames);

}  // namespace posefair

#endif  // POSEFAIR_CLIENT_SKELETON_COMMAND_H_
