// A skeleton animation as the service sees it (one track per animated joint, local curves)
// and as an animator checks it: forward kinematics to world positions, and how far
// smoothing moved each joint there.
#ifndef POSEFAIR_CLIENT_SKELETON_H_
#define POSEFAIR_CLIENT_SKELETON_H_

#include <string>
#include <vector>

#include <Eigen/Geometry>

namespace posefair {

// The joints' hierarchy and rest pose. Class invariant: every parent index is -1 or another
// joint's.
struct Rig {
  struct Joint {
    std::string name;
    int parent = -1;
    Eigen::Vector3d translation = Eigen::Vector3d::Zero();  // rest, relative to the parent
    Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
    // An animated translation adds to the rest one (BVH's position channels on an OFFSET)
    // instead of replacing it (glTF's translation channel).
    bool animation_adds_to_rest = false;
  };
  std::vector<Joint> joints;
};

// One joint's animated local curves at its own key times: what one wire track carries.
struct JointTrack {
  std::string name;  // unique within the animation
  int joint = -1;    // index into Rig::joints
  std::vector<double> time;         // seconds, increasing
  std::vector<double> position;     // x, y, z per key, or empty
  std::vector<double> orientation;  // w, x, y, z per key, or empty
};

struct SkeletonAnimation {
  Rig rig;
  std::vector<JointTrack> tracks;
};

// Per joint of the rig: how far its world position moved from `before` to `after` (tracks
// in the same order with the same times), sampled at every key time of any track, curves
// interpolated between keys (linear, slerp) and held beyond their ends; file units.
struct JointDisplacement {
  std::string name;
  double rms = 0;
  double max = 0;
  double max_time = 0;  // seconds, where max is reached
};
// Tracks by pointer, so a caller's subset of the animation is not copied.
using TrackSet = std::vector<const JointTrack*>;
std::vector<JointDisplacement> WorldDisplacements(const Rig& rig, const TrackSet& before,
                                                  const TrackSet& after);

// World positions of every rig joint at time t (3 per joint), for tests and plots.
std::vector<double> WorldPositions(const Rig& rig, const TrackSet& tracks, double t);
std::vector<double> WorldPositions(const Rig& rig, const std::vector<JointTrack>& tracks, double t);

}  // namespace posefair

#endif  // POSEFAIR_CLIENT_SKELETON_H_
