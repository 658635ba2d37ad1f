// Forward kinematics over a rig with sampled local curves: world = parent world * local, in
// an order that visits parents first.
#include "client/skeleton.h"

#include <algorithm>
#include <cmath>

#include "client/parallel_for.h"

namespace posefair {
namespace {

// Parents before children, whatever order the rig lists them in.
std::vector<int> ParentsFirst(const Rig& rig) {
  const int n = static_cast<int>(rig.joints.size());
  std::vector<int> order, depth(n, -1);
  auto depth_of = [&](int j) {
    int d = 0;
    for (int p = rig.joints[j].parent; p >= 0 && d <= n; p = rig.joints[p].parent) ++d;
    return d;
  };
  for (int j = 0; j < n; ++j) depth[j] = depth_of(j), order.push_back(j);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return depth[a] < depth[b]; });
  return order;
}

// A curve's value at t: the key's at a key, linear (slerp) between, held beyond the ends.
// `cursor` remembers the last bracket for increasing t.
void Sample(const std::vector<double>& time, const std::vector<double>& v, int width, double t,
            size_t& cursor, double* out) {
  const size_t n = time.size();
  while (cursor + 1 < n && time[cursor + 1] <= t) ++cursor;
  if (t <= time[0] || cursor + 1 >= n || t == time[cursor]) {  // before, after, or at a key
    const size_t k = t <= time[0] ? 0 : cursor + 1 >= n ? n - 1 : cursor;
    std::copy_n(&v[width * k], width, out);
    return;
  }
  const double u = (t - time[cursor]) / (time[cursor + 1] - time[cursor]);
  const double* a = &v[width * cursor];
  const double* b = &v[width * (cursor + 1)];
  if (width == 3) {
    for (int d = 0; d < 3; ++d) out[d] = a[d] + u * (b[d] - a[d]);
    return;
  }
  const Eigen::Quaterniond qa(a[0], a[1], a[2], a[3]), qb(b[0], b[1], b[2], b[3]);
  const Eigen::Quaterniond q = qa.slerp(u, qb);
  out[0] = q.w(), out[1] = q.x(), out[2] = q.y(), out[3] = q.z();
}

// Samples every track at increasing times and does the forward kinematics.
class Poser {
 public:
  Poser(const Rig& rig, const TrackSet& tracks)
      : rig_(rig), tracks_(tracks), order_(ParentsFirst(rig)), cursors_(2 * tracks.size(), 0) {}

  // World positions at t, 3 per joint; t must not decrease between calls.
  const std::vector<double>& At(double t) {
    const size_t n = rig_.joints.size();
    local_t_.resize(n);
    local_r_.resize(n);
    for (size_t j = 0; j < n; ++j) {
      local_t_[j] = rig_.joints[j].translation;
      local_r_[j] = rig_.joints[j].rotation;
    }
    for (size_t i = 0; i < tracks_.size(); ++i) {
      const JointTrack& tr = *tracks_[i];
      if (tr.time.empty()) continue;
      double v[4];
      if (!tr.position.empty()) {
        Sample(tr.time, tr.position, 3, t, cursors_[2 * i], v);
        const Eigen::Vector3d p(v[0], v[1], v[2]);
        const Rig::Joint& j = rig_.joints[tr.joint];
        local_t_[tr.joint] = j.animation_adds_to_rest ? j.translation + p : p;
      }
      if (!tr.orientation.empty()) {
        Sample(tr.time, tr.orientation, 4, t, cursors_[2 * i + 1], v);
        local_r_[tr.joint] = Eigen::Quaterniond(v[0], v[1], v[2], v[3]).normalized();
      }
    }
    world_t_.resize(n);
    world_r_.resize(n);
    world_.resize(3 * n);
    for (int j : order_) {
      const int p = rig_.joints[j].parent;
      if (p < 0) {
        world_t_[j] = local_t_[j], world_r_[j] = local_r_[j];
      } else {
        world_t_[j] = world_t_[p] + world_r_[p] * local_t_[j];
        world_r_[j] = world_r_[p] * local_r_[j];
      }
      for (int d = 0; d < 3; ++d) world_[3 * j + d] = world_t_[j][d];
    }
    return world_;
  }

 private:
  const Rig& rig_;
  const TrackSet& tracks_;
  const std::vector<int> order_;
  std::vector<size_t> cursors_;
  std::vector<Eigen::Vector3d> local_t_, world_t_;
  std::vector<Eigen::Quaterniond> local_r_, world_r_;
  std::vector<double> world_;
};

}  // namespace

std::vector<JointDisplacement> WorldDisplacements(const Rig& rig, const TrackSet& before,
                                                  const TrackSet& after) {
  std::vector<double> times;
  for (const JointTrack* t : before) times.insert(times.end(), t->time.begin(), t->time.end());
  std::sort(times.begin(), times.end());
  times.erase(std::unique(times.begin(), times.end()), times.end());
  const size_t n = rig.joints.size();
  std::vector<JointDisplacement> out(n);
  const int64_t count = static_cast<int64_t>(times.size());
  const int64_t parts = ParallelParts(count);
  // Each part's sums and maxima, merged in time order below (the earliest max wins ties).
  std::vector<std::vector<JointDisplacement>> part_max(parts, std::vector<JointDisplacement>(n));
  std::vector<std::vector<double>> part_sum(parts, std::vector<double>(n, 0));
  ParallelForParts(count, [&](int64_t part, int64_t begin, int64_t end) {
    Poser a(rig, before), b(rig, after);
    for (int64_t i = begin; i < end; ++i) {
      const double t = times[i];
      const std::vector<double>& wa = a.At(t);
      const std::vector<double>& wb = b.At(t);
      for (size_t j = 0; j < n; ++j) {
        const double d = std::hypot(wa[3 * j] - wb[3 * j], wa[3 * j + 1] - wb[3 * j + 1],
                                    wa[3 * j + 2] - wb[3 * j + 2]);
        part_sum[part][j] += d * d;
        JointDisplacement& m = part_max[part][j];
        if (d > m.max) m.max = d, m.max_time = t;
      }
    }
  });
  std::vector<double> sum(n, 0);
  for (int64_t part = 0; part < parts; ++part) {
    for (size_t j = 0; j < n; ++j) {
      sum[j] += part_sum[part][j];
      if (part_max[part][j].max > out[j].max) out[j] = part_max[part][j];
    }
  }
  for (size_t j = 0; j < n; ++j) {
    out[j].name = rig.joints[j].name;
    out[j].rms = times.empty() ? 0 : std::sqrt(sum[j] / times.size());
  }
  return out;
}

std::vector<double> WorldPositions(const Rig& rig, const TrackSet& tracks, double t) {
  Poser p(rig, tracks);
  return p.At(t);
}

std::vector<double> WorldPositions(const Rig& rig, const std::vector<JointTrack>& tracks, double t) {
  TrackSet set;
  for (const JointTrack& track : tracks) set.push_back(&track);
  return WorldPositions(rig, set, t);
}

}  // namespace posefair
