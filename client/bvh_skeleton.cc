// Channels <-> tracks for BVH: degrees and Euler orders on one side, quaternions on the other.
#include "client/bvh_skeleton.h"

#include <cmath>

#include "client/parallel_for.h"

namespace posefair {
namespace {

constexpr double kDegree = 3.14159265358979323846 / 180;

}  // namespace

SkeletonAnimation BvhAnimation(const BvhFile& file) {
  SkeletonAnimation a;
  const int64_t n = file.frames;
  const int c = file.channels;
  for (size_t ji = 0; ji < file.joints.size(); ++ji) {
    const BvhJoint& j = file.joints[ji];
    Rig::Joint r;
    r.name = j.name;
    r.parent = j.parent;
    r.translation = Eigen::Vector3d(j.offset[0], j.offset[1], j.offset[2]);
    r.animation_adds_to_rest = true;
    a.rig.joints.push_back(std::move(r));
    if (!j.has_position() && !j.has_rotation()) continue;
    JointTrack t;
    t.name = j.name;
    t.joint = static_cast<int>(ji);
    t.time.resize(n);
    if (j.has_position()) t.position.resize(3 * n);
    if (j.has_rotation()) t.orientation.resize(4 * n);
    a.tracks.push_back(std::move(t));
  }
  ParallelFor(n, [&](int64_t begin, int64_t end) {
    for (JointTrack& t : a.tracks) {
      const BvhJoint& j = file.joints[t.joint];
      for (int64_t k = begin; k < end; ++k) {
        const double* row = &file.values[k * c];
        t.time[k] = k * file.frame_time;
        for (int d = 0; d < 3 && j.has_position(); ++d) t.position[3 * k + d] = row[j.position_channel[d]];
        if (!j.has_rotation()) continue;
        EulerAngles e;
        for (int i = 0; i < 3; ++i) e[i] = row[j.rotation_channel[i]] * kDegree;
        const Eigen::Quaterniond q = QuaternionFromEuler(e, j.rotation_order);
        double* o = &t.orientation[4 * k];
        o[0] = q.w(), o[1] = q.x(), o[2] = q.y(), o[3] = q.z();
      }
    }
  });
  return a;
}

std::vector<double> BvhValues(const BvhFile& file, const std::vector<JointTrack>& smoothed,
                              absl::Span<const uint8_t> keep_line, std::vector<uint8_t>& replace) {
  std::vector<double> values = file.values;
  replace.assign(file.channels, 0);
  const int c = file.channels;
  for (const JointTrack& t : smoothed) {
    const BvhJoint& j = file.joints[t.joint];
    for (int d = 0; d < 3; ++d) {
      if (!t.position.empty()) replace[j.position_channel[d]] = 1;
      if (!t.orientation.empty()) replace[j.rotation_channel[d]] = 1;
    }
  }
  // Each track writes its own channels: the tracks go to the cores in turn.
  ParallelFor(static_cast<int64_t>(smoothed.size()), [&](int64_t first, int64_t last) {
  for (int64_t ti = first; ti < last; ++ti) {
    const JointTrack& t = smoothed[ti];
    const BvhJoint& j = file.joints[t.joint];
    for (int64_t k = 0; k < file.frames; ++k) {
      if (!keep_line.empty() && keep_line[k]) continue;
      if (!t.position.empty()) {
        for (int d = 0; d < 3; ++d) values[k * c + j.position_channel[d]] = t.position[3 * k + d];
      }
    }
    if (t.orientation.empty()) continue;
    // The reference for frame k: frame k-1's written angles moved by the file's own step
    // from k-1 to k, wraps taken out (remainder mod 360 degrees).
    EulerAngles written;
    for (int i = 0; i < 3; ++i) written[i] = file.values[j.rotation_channel[i]] * kDegree;
    for (int64_t k = 0; k < file.frames; ++k) {
      double* row = &values[k * c];
      const double* in = &file.values[k * c];
      EulerAngles reference = written;
      for (int i = 0; i < 3 && k > 0; ++i) {
        const int ch = j.rotation_channel[i];
        reference[i] += std::remainder(in[ch] - in[ch - c], 360.0) * kDegree;
      }
      if (!keep_line.empty() && keep_line[k]) {
        for (int i = 0; i < 3; ++i) written[i] = in[j.rotation_channel[i]] * kDegree;
        continue;
      }
      const double* o = &t.orientation[4 * k];
      written = EulerNearest(Eigen::Quaterniond(o[0], o[1], o[2], o[3]), j.rotation_order, reference);
      for (int i = 0; i < 3; ++i) row[j.rotation_channel[i]] = written[i] / kDegree;
    }
  }
  }, /*grain=*/1);
  return values;
}

}  // namespace posefair
