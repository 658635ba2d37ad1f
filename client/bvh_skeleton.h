// A BVH file as a skeleton animation (one track per joint with channels) and the smoothed
// tracks written back into the file's channels as continuous Euler angles.
#ifndef POSEFAIR_CLIENT_BVH_SKELETON_H_
#define POSEFAIR_CLIENT_BVH_SKELETON_H_

#include <cstdint>
#include <vector>

#include "absl/types/span.h"
#include "client/bvh_file.h"
#include "client/skeleton.h"

namespace posefair {

// The rig is the file's joints (End Sites included, as the end effectors), rest translation
// the OFFSET, animated translations added to it. Each joint with channels is one track named
// after it, at times k * frame_time: its local rotation Ra(a1) Rb(a2) Rc(a3) in the header's
// order as a unit quaternion, its position channels as positions (file units).
SkeletonAnimation BvhAnimation(const BvhFile& file);

// The file's values with the channels of `smoothed`'s joints (tracks of BvhAnimation, any
// subset) replaced, `replace` marking those channels. Rotations go back as Euler angles in
// the joint's order: of the equivalent triples, each frame's is the one nearest the previous
// frame's written angles moved by the file's own step between the two frames with its wraps
// taken out (frame 0's: nearest the file's own). So no +-180 degree or gimbal jumps are
// introduced, the input's wraps come out unwrapped, and through a near-gimbal passage the
// angles follow the file's branch (an unsmoothed track comes back as read, mod 360). Frames
// with keep_line set (empty: none) keep the file's values.
std::vector<double> BvhValues(const BvhFile& file, const std::vector<JointTrack>& smoothed,
                              absl::Span<const uint8_t> keep_line, std::vector<uint8_t>& replace);

}  // namespace posefair

#endif  // POSEFAIR_CLIENT_BVH_SKELETON_H_
