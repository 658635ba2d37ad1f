// glTF 2.0 and GLB animations (through Debian's tinygltf 2.7) as skeleton tracks, and the file
// written back with the smoothed keys in place and everything else as read.
#ifndef POSEFAIR_CLIENT_GLTF_FILE_H_
#define POSEFAIR_CLIENT_GLTF_FILE_H_

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "client/skeleton.h"

namespace posefair {

// What posefair reads of a glTF file: every animation's LINEAR translation and rotation
// channels, one track per animated node and animation (named after the node; "ANIMATION/NODE"
// when the file has several animations; a node whose translation and rotation keys differ
// gives "NODE.translation" and "NODE.rotation"), key times as they come. Rotations may be
// float or normalized integers (KHR_mesh_quantization) and are written back in the same
// component type; STEP channels, scale and morph weights are left as they are; CUBICSPLINE
// translation and rotation channels are refused (their tangents would need smoothing too).
// The rig is the node hierarchy with each node's rest translation and rotation; JointTrack::joint
// is the node index.
//
// Example:
//   absl::StatusOr<GltfFile> f = GltfFile::Read("walk.glb");
//   std::vector<JointTrack> out = Smooth(f->animation().tracks);
//   absl::Status s = f->Write("walk-smoothed.glb", out, {});
class GltfFile {
 public:
  // .glb (by its magic bytes) or .gltf with its buffers. InvalidArgument naming the
  // animation, channel and key for an accessor out of its buffer, a non-finite value, a
  // rotation far from unit or times that decrease.
  static absl::StatusOr<GltfFile> Read(const std::string& path);

  GltfFile(GltfFile&&);
  GltfFile& operator=(GltfFile&&);
  ~GltfFile();

  const SkeletonAnimation& animation() const;
  // The animation index each of animation().tracks comes from (forward kinematics combines
  // the tracks of one animation only).
  const std::vector<int>& track_animation() const;
  const std::vector<std::string>& animation_names() const;
  bool binary() const;

  // Writes the file to `path` (GLB when read as GLB) with each track of `smoothed` (named as
  // in animation().tracks, any subset) in place of the keys it came from, except the keys
  // `keep[i][k]` marks (keep empty, or per track empty: none kept), which keep their bytes.
  // Rotations take the sign of the key they replace. A .gltf's buffers go to OUTPUT-STEM.bin
  // (-N.bin for more) beside it; images are referenced as they were. The files appear whole
  // or not at all (written beside their names, then renamed).
  absl::Status Write(const std::string& path, const std::vector<JointTrack>& smoothed,
                     const std::vector<std::vector<uint8_t>>& keep) const;

 private:
  struct Impl;
  explicit GltfFile(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace posefair

#endif  // POSEFAIR_CLIENT_GLTF_FILE_H_
