// glTF through tinygltf: the model is kept whole; only the bytes of the smoothed channels'
// output accessors change. Images are neither decoded nor re-encoded.
#include "client/gltf_file.h"

#include <stdlib.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>

#include <tiny_gltf.h>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "client/file_io.h"

namespace posefair {
namespace {

// Accepted distance of a key's quaternion norm from 1: floats, and normalized integers
// (one step of an 8-bit component is 1/127).
constexpr double kFloatNormTolerance = 1e-3;
constexpr double kQuantizedNormTolerance = 0.03;

struct Source {
  int animation = 0;
  int channel = 0;
  bool rotation = false;
  int input = -1;
  int output = -1;
};

// One accessor's elements in its buffer: components of `type` each, `stride` bytes apart.
struct AccessorView {
  unsigned char* base = nullptr;
  size_t stride = 0;
  int type = 0;  // TINYGLTF_COMPONENT_TYPE_*
  bool normalized = false;
  size_t count = 0;

  double Get(size_t k, int c) const {
    const unsigned char* p = base + k * stride;
    switch (type) {
      case TINYGLTF_COMPONENT_TYPE_FLOAT: {
        float f;
        std::memcpy(&f, p + 4 * c, 4);
        return f;
      }
      case TINYGLTF_COMPONENT_TYPE_BYTE:
        return std::max(static_cast<int8_t>(p[c]) / 127.0, -1.0);
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
        return p[c] / 255.0;
      case TINYGLTF_COMPONENT_TYPE_SHORT: {
        int16_t v;
        std::memcpy(&v, p + 2 * c, 2);
        return std::max(v / 32767.0, -1.0);
      }
      default: {
        uint16_t v;
        std::memcpy(&v, p + 2 * c, 2);
        return v / 65535.0;
      }
    }
  }

  void Set(size_t k, int c, double v) const {
    unsigned char* p = base + k * stride;
    switch (type) {
      case TINYGLTF_COMPONENT_TYPE_FLOAT: {
        const float f = static_cast<float>(v);
        std::memcpy(p + 4 * c, &f, 4);
        return;
      }
      case TINYGLTF_COMPONENT_TYPE_BYTE:
        p[c] = static_cast<uint8_t>(static_cast<int8_t>(std::lround(std::clamp(v, -1.0, 1.0) * 127)));
        return;
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
        p[c] = static_cast<uint8_t>(std::lround(std::clamp(v, 0.0, 1.0) * 255));
        return;
      case TINYGLTF_COMPONENT_TYPE_SHORT: {
        const int16_t s = static_cast<int16_t>(std::lround(std::clamp(v, -1.0, 1.0) * 32767));
        std::memcpy(p + 2 * c, &s, 2);
        return;
      }
      default: {
        const uint16_t s = static_cast<uint16_t>(std::lround(std::clamp(v, 0.0, 1.0) * 65535));
        std::memcpy(p + 2 * c, &s, 2);
        return;
      }
    }
  }
};

absl::Status Invalid(const std::string& where, const std::string& what) {
  return absl::InvalidArgumentError(absl::StrCat(where, ": ", what));
}

// The accessor's elements, checked to lie inside their buffer view and buffer. `components`
// per element; `rotation` admits normalized integers, everything else must be float.
absl::StatusOr<AccessorView> View(tinygltf::Model& m, int index, int components, bool rotation,
                                  const std::string& where) {
  if (index < 0 || index >= static_cast<int>(m.accessors.size())) {
    return Invalid(where, absl::StrCat("accessor ", index, " does not exist"));
  }
  const tinygltf::Accessor& a = m.accessors[index];
  const std::string at = absl::StrCat(where, ", accessor ", index);
  if (a.sparse.isSparse) return Invalid(at, "sparse accessors are not supported");
  if (tinygltf::GetNumComponentsInType(a.type) != components) {
    return Invalid(at, absl::StrCat("has ", tinygltf::GetNumComponentsInType(a.type),
                                    " components per element, expected ", components));
  }
  AccessorView v;
  v.type = a.componentType;
  v.normalized = a.normalized;
  v.count = a.count;
  const bool quantized = v.type == TINYGLTF_COMPONENT_TYPE_BYTE ||
                         v.type == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE ||
                         v.type == TINYGLTF_COMPONENT_TYPE_SHORT ||
                         v.type == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT;
  if (v.type != TINYGLTF_COMPONENT_TYPE_FLOAT && !(rotation && quantized && a.normalized)) {
    return Invalid(at, rotation ? "rotations must be float or normalized integers"
                                : "must be float");
  }
  if (a.bufferView < 0 || a.bufferView >= static_cast<int>(m.bufferViews.size())) {
    return Invalid(at, absl::StrCat("buffer view ", a.bufferView, " does not exist"));
  }
  const tinygltf::BufferView& bv = m.bufferViews[a.bufferView];
  if (bv.buffer < 0 || bv.buffer >= static_cast<int>(m.buffers.size())) {
    return Invalid(at, absl::StrCat("buffer ", bv.buffer, " does not exist"));
  }
  tinygltf::Buffer& b = m.buffers[bv.buffer];
  const size_t element = tinygltf::GetComponentSizeInBytes(v.type) * components;
  v.stride = bv.byteStride > 0 ? bv.byteStride : element;
  const size_t begin = bv.byteOffset + a.byteOffset;
  const size_t end = a.count == 0 ? begin : begin + v.stride * (a.count - 1) + element;
  if (end > bv.byteOffset + bv.byteLength || end > b.data.size()) {
    return Invalid(at, absl::StrCat("its ", a.count, " elements end at byte ", end,
                                    ", beyond buffer view ", a.bufferView, " (",
                                    bv.byteOffset + bv.byteLength, ") or buffer ", bv.buffer,
                                    " (", b.data.size(), " bytes)"));
  }
  v.base = b.data.data() + begin;
  return v;
}

bool NoImageDecoding(tinygltf::Image*, const int, std::string*, std::string*, int, int,
                     const unsigned char*, int, void*) {
  return true;
}

bool NoImageWriting(const std::string*, const std::string*, const tinygltf::Image*, bool,
                    std::string*, void*) {
  return false;  // not written: the image keeps its uri (or buffer view) as read
}

std::string NodeName(const tinygltf::Model& m, int node) {
  const std::string& n = m.nodes[node].name;
  return n.empty() ? absl::StrCat("node ", node) : n;
}

}  // namespace

struct GltfFile::Impl {
  tinygltf::Model model;
  bool binary = false;
  SkeletonAnimation animation;
  std::vector<int> track_animation;
  std::vector<std::string> animation_names;
  std::vector<std::vector<Source>> sources;  // per track, the channels it came from
  std::map<std::string, size_t> by_name;

  absl::Status BuildRig();
  absl::Status BuildTracks();
  absl::Status TakeChannel(int a, int c, std::map<std::pair<int, int>, std::vector<Source>>& by_node);
  absl::Status ReadCurve(const Source& s, JointTrack& t);
  absl::Status WriteCurve(tinygltf::Model& m, const Source& s, const JointTrack& t,
                          const std::vector<uint8_t>& keep) const;
};

absl::Status GltfFile::Impl::BuildRig() {
  Rig& rig = animation.rig;
  rig.joints.resize(model.nodes.size());
  for (size_t n = 0; n < model.nodes.size(); ++n) {
    const tinygltf::Node& node = model.nodes[n];
    Rig::Joint& j = rig.joints[n];
    j.name = NodeName(model, static_cast<int>(n));
    if (node.translation.size() == 3) {
      j.translation = Eigen::Vector3d(node.translation[0], node.translation[1], node.translation[2]);
    }
    if (node.rotation.size() == 4) {
      j.rotation = Eigen::Quaterniond(node.rotation[3], node.rotation[0], node.rotation[1],
                                      node.rotation[2]).normalized();
    }
    if (node.matrix.size() == 16) {
      Eigen::Matrix4d m;
      for (int i = 0; i < 16; ++i) m(i % 4, i / 4) = node.matrix[i];  // column-major
      j.translation = m.block<3, 1>(0, 3);
      Eigen::Matrix3d r = m.block<3, 3>(0, 0);
      for (int c = 0; c < 3; ++c) r.col(c).normalize();  // scale left out
      j.rotation = Eigen::Quaterniond(r).normalized();
    }
    for (int child : node.children) {
      if (child < 0 || child >= static_cast<int>(model.nodes.size()) || rig.joints[child].parent >= 0) {
        return Invalid(absl::StrCat("node ", n), absl::StrCat("child ", child, " is not a node of one parent"));
      }
      rig.joints[child].parent = static_cast<int>(n);
    }
  }
  return absl::OkStatus();
}

absl::Status GltfFile::Impl::TakeChannel(int a, int c,
                                         std::map<std::pair<int, int>, std::vector<Source>>& by_node) {
  const tinygltf::Animation& anim = model.animations[a];
  const tinygltf::AnimationChannel& ch = anim.channels[c];
  if (ch.target_path != "translation" && ch.target_path != "rotation") return absl::OkStatus();
  const std::string where = absl::StrCat("animation \"", animation_names[a], "\", channel ", c);
  if (ch.sampler < 0 || ch.sampler >= static_cast<int>(anim.samplers.size())) {
    return Invalid(where, absl::StrCat("sampler ", ch.sampler, " does not exist"));
  }
  if (ch.target_node < 0 || ch.target_node >= static_cast<int>(model.nodes.size())) {
    return Invalid(where, absl::StrCat("target node ", ch.target_node, " does not exist"));
  }
  const tinygltf::AnimationSampler& s = anim.samplers[ch.sampler];
  if (s.interpolation == "STEP") return absl::OkStatus();
  if (s.interpolation == "CUBICSPLINE") {
    return Invalid(absl::StrCat(where, " (node \"", NodeName(model, ch.target_node), "\" ",
                                ch.target_path, ")"),
                   "CUBICSPLINE samplers are not supported (their tangents would need smoothing "
                   "too); export with LINEAR interpolation");
  }
  if (!s.interpolation.empty() && s.interpolation != "LINEAR") {
    return Invalid(where, absl::StrCat("unknown interpolation '", s.interpolation, "'"));
  }
  by_node[{a, ch.target_node}].push_back(Source{a, c, ch.target_path == "rotation", s.input, s.output});
  return absl::OkStatus();
}

absl::Status GltfFile::Impl::ReadCurve(const Source& s, JointTrack& t) {
  const tinygltf::AnimationChannel& ch = model.animations[s.animation].channels[s.channel];
  const std::string where = absl::StrCat("animation \"", animation_names[s.animation],
                                         "\", channel ", s.channel, " (node \"",
                                         NodeName(model, ch.target_node), "\" ", ch.target_path, ")");
  absl::StatusOr<AccessorView> in = View(model, s.input, 1, false, where);
  if (!in.ok()) return in.status();
  const int width = s.rotation ? 4 : 3;
  absl::StatusOr<AccessorView> out = View(model, s.output, width, s.rotation, where);
  if (!out.ok()) return out.status();
  if (out->count != in->count) {
    return Invalid(where, absl::StrCat(in->count, " key times but ", out->count, " values"));
  }
  const size_t n = in->count;
  if (t.time.empty()) {
    t.time.resize(n);
    for (size_t k = 0; k < n; ++k) {
      t.time[k] = in->Get(k, 0);
      if (!std::isfinite(t.time[k]) || (k > 0 && t.time[k] < t.time[k - 1])) {
        return Invalid(absl::StrCat(where, ", key ", k),
                       absl::StrCat("time ", t.time[k], " is not finite or before the key before"));
      }
    }
  }
  std::vector<double>& v = s.rotation ? t.orientation : t.position;
  v.resize(width * n);
  const double tolerance =
      out->type == TINYGLTF_COMPONENT_TYPE_FLOAT ? kFloatNormTolerance : kQuantizedNormTolerance;
  for (size_t k = 0; k < n; ++k) {
    double e[4];
    for (int c = 0; c < width; ++c) {
      e[c] = out->Get(k, c);
      if (!std::isfinite(e[c])) {
        return Invalid(absl::StrCat(where, ", key ", k), "a value is not finite");
      }
    }
    if (!s.rotation) {
      std::copy_n(e, 3, &v[3 * k]);
      continue;
    }
    const double norm = std::sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2] + e[3] * e[3]);
    if (!(std::abs(norm - 1) <= tolerance)) {
      return Invalid(absl::StrCat(where, ", key ", k),
                     absl::StrCat("rotation norm ", norm, " is far from 1 (more than ", tolerance, ")"));
    }
    // glTF stores x, y, z, w; tracks carry w, x, y, z, unit.
    v[4 * k] = e[3] / norm, v[4 * k + 1] = e[0] / norm, v[4 * k + 2] = e[1] / norm,
    v[4 * k + 3] = e[2] / norm;
  }
  return absl::OkStatus();
}

absl::Status GltfFile::Impl::BuildTracks() {
  for (size_t a = 0; a < model.animations.size(); ++a) {
    const std::string& n = model.animations[a].name;
    animation_names.push_back(n.empty() ? absl::StrCat("animation ", a) : n);
  }
  std::map<std::pair<int, int>, std::vector<Source>> by_node;
  for (size_t a = 0; a < model.animations.size(); ++a) {
    for (size_t c = 0; c < model.animations[a].channels.size(); ++c) {
      if (absl::Status s = TakeChannel(static_cast<int>(a), static_cast<int>(c), by_node); !s.ok()) {
        return s;
      }
    }
  }
  std::map<std::string, int> name_count;
  for (const auto& [key, s] : by_node) ++name_count[NodeName(model, key.second)];
  for (const auto& [key, channels] : by_node) {
    const auto [a, node] = key;
    std::string name = NodeName(model, node);
    if (name_count[name] > 1 && model.animations.size() == 1) name = absl::StrCat(name, " (node ", node, ")");
    if (model.animations.size() > 1) name = absl::StrCat(animation_names[a], "/", name);
    const bool shared_times = channels.size() == 2 && channels[0].input == channels[1].input &&
                              channels[0].rotation != channels[1].rotation;
    std::vector<std::vector<Source>> groups;
    if (channels.size() == 1 || shared_times) {
      groups.push_back(channels);
    } else {
      for (const Source& s : channels) groups.push_back({s});
    }
    for (const std::vector<Source>& g : groups) {
      JointTrack t;
      t.joint = node;
      t.name = groups.size() == 1 ? name
                                  : absl::StrCat(name, g[0].rotation ? ".rotation" : ".translation");
      if (by_name.count(t.name)) t.name = absl::StrCat(t.name, " (channel ", g[0].channel, ")");
      for (const Source& s : g) {
        if (absl::Status st = ReadCurve(s, t); !st.ok()) return st;
      }
      by_name[t.name] = animation.tracks.size();
      animation.tracks.push_back(std::move(t));
      track_animation.push_back(a);
      sources.push_back(g);
    }
  }
  return absl::OkStatus();
}

absl::Status GltfFile::Impl::WriteCurve(tinygltf::Model& m, const Source& s, const JointTrack& t,
                                        const std::vector<uint8_t>& keep) const {
  const std::string where = absl::StrCat("track \"", t.name, "\"");
  const int width = s.rotation ? 4 : 3;
  absl::StatusOr<AccessorView> out = View(m, s.output, width, s.rotation, where);
  if (!out.ok()) return out.status();
  const std::vector<double>& v = s.rotation ? t.orientation : t.position;
  if (v.size() != width * out->count) {
    return Invalid(where, absl::StrCat(v.size() / width, " keys, the file has ", out->count));
  }
  for (size_t k = 0; k < out->count; ++k) {
    if (!keep.empty() && keep[k]) continue;
    if (!s.rotation) {
      for (int c = 0; c < 3; ++c) out->Set(k, c, v[3 * k + c]);
      continue;
    }
    Eigen::Quaterniond q(v[4 * k], v[4 * k + 1], v[4 * k + 2], v[4 * k + 3]);
    q.normalize();
    const Eigen::Quaterniond read =
        Eigen::Quaterniond(out->Get(k, 3), out->Get(k, 0), out->Get(k, 1), out->Get(k, 2)).normalized();
    // A key that comes back as it was read keeps its bytes (normalising and rounding to the
    // component type again could move its last bit).
    if (std::min((q.coeffs() - read.coeffs()).norm(), (q.coeffs() + read.coeffs()).norm()) < 1e-15) {
      continue;
    }
    if (q.dot(read) < 0) q.coeffs() = -q.coeffs();
    out->Set(k, 0, q.x()), out->Set(k, 1, q.y()), out->Set(k, 2, q.z()), out->Set(k, 3, q.w());
  }
  tinygltf::Accessor& a = m.accessors[s.output];
  if (!a.minValues.empty() || !a.maxValues.empty()) {
    a.minValues.assign(width, INFINITY);
    a.maxValues.assign(width, -INFINITY);
    for (size_t k = 0; k < out->count; ++k) {
      for (int c = 0; c < width; ++c) {
        const double e = out->Get(k, c);
        a.minValues[c] = std::min(a.minValues[c], e);
        a.maxValues[c] = std::max(a.maxValues[c], e);
      }
    }
  }
  return absl::OkStatus();
}

GltfFile::GltfFile(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
GltfFile::GltfFile(GltfFile&&) = default;
GltfFile& GltfFile::operator=(GltfFile&&) = default;
GltfFile::~GltfFile() = default;

const SkeletonAnimation& GltfFile::animation() const { return impl_->animation; }
const std::vector<int>& GltfFile::track_animation() const { return impl_->track_animation; }
const std::vector<std::string>& GltfFile::animation_names() const { return impl_->animation_names; }
bool GltfFile::binary() const { return impl_->binary; }

namespace {

std::string DirectoryOf(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  return slash == std::string::npos ? "." : path.substr(0, slash);
}

}  // namespace

absl::StatusOr<GltfFile> GltfFile::Read(const std::string& path) {
  // The bytes first (a pipe too), then tinygltf on them, buffers relative to the file's folder
  // as its own file loaders take them.
  absl::StatusOr<std::string> bytes = ReadWholeFile(path);
  if (!bytes.ok()) return bytes.status();
  auto impl = std::make_unique<Impl>();
  impl->binary = absl::StartsWith(*bytes, "glTF");
  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(NoImageDecoding, nullptr);
  std::string err, warn;
  const std::string base_dir = DirectoryOf(path);
  const auto size = static_cast<unsigned int>(bytes->size());
  const bool ok =
      impl->binary
          ? loader.LoadBinaryFromMemory(&impl->model, &err, &warn,
                                        reinterpret_cast<const unsigned char*>(bytes->data()),
                                        size, base_dir)
          : loader.LoadASCIIFromString(&impl->model, &err, &warn, bytes->data(), size, base_dir);
  if (!ok) {
    return absl::InvalidArgumentError(absl::StrCat("not a glTF file (tinygltf: ", err, ")"));
  }
  if (absl::Status s = impl->BuildRig(); !s.ok()) return s;
  if (absl::Status s = impl->BuildTracks(); !s.ok()) return s;
  return GltfFile(std::move(impl));
}

namespace {

std::string StemOf(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  std::string name = slash == std::string::npos ? path : path.substr(slash + 1);
  const size_t dot = name.find_last_of('.');
  return dot == std::string::npos || dot == 0 ? name : name.substr(0, dot);
}

std::string BaseOf(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

// A .gltf and its buffers written into a fresh directory beside `path`, then renamed into
// place (buffers first): the .gltf appears only when everything it names is there.
absl::Status WriteTextGltf(tinygltf::Model& m, const std::string& path) {
  struct stat info {};
  if (stat(path.c_str(), &info) == 0 && !S_ISREG(info.st_mode)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "cannot write ", path, ": a .gltf and its buffers are written beside each other, so the "
        "output must be a regular file's path"));
  }
  const std::string dir = DirectoryOf(path), stem = StemOf(path);
  bool external = false;
  int count = 0;
  std::vector<std::string> names;
  for (tinygltf::Buffer& b : m.buffers) {
    if (b.uri.empty() || absl::StartsWith(b.uri, "data:")) continue;
    external = true;
    b.uri = count == 0 ? absl::StrCat(stem, ".bin") : absl::StrCat(stem, "-", count, ".bin");
    names.push_back(b.uri);
    ++count;
  }
  std::string scratch = absl::StrCat(dir, "/.", stem, "-XXXXXX");
  if (mkdtemp(scratch.data()) == nullptr) {
    return absl::PermissionDeniedError(absl::StrCat("cannot write in ", dir));
  }
  tinygltf::TinyGLTF writer;
  writer.SetImageWriter(NoImageWriting, nullptr);
  const std::string staged = absl::StrCat(scratch, "/", BaseOf(path));
  bool ok = writer.WriteGltfSceneToFile(&m, staged, false, !external, true, false);
  for (const std::string& n : names) {
    ok = ok && std::rename(absl::StrCat(scratch, "/", n).c_str(), absl::StrCat(dir, "/", n).c_str()) == 0;
  }
  ok = ok && std::rename(staged.c_str(), path.c_str()) == 0;
  for (const std::string& n : names) std::remove(absl::StrCat(scratch, "/", n).c_str());
  std::remove(staged.c_str());
  rmdir(scratch.c_str());
  if (!ok) return absl::InternalError(absl::StrCat("cannot write ", path));
  return absl::OkStatus();
}

absl::Status WriteBinaryGltf(tinygltf::Model& m, const std::string& path) {
  tinygltf::TinyGLTF writer;
  writer.SetImageWriter(NoImageWriting, nullptr);
  std::ostringstream out;
  if (!writer.WriteGltfSceneToStream(&m, out, false, true)) {
    return absl::InternalError(absl::StrCat("cannot write ", path, ": the GLB did not serialise"));
  }
  return WriteFileAtomically(path, out.str());
}

}  // namespace

absl::Status GltfFile::Write(const std::string& path, const std::vector<JointTrack>& smoothed,
                             const std::vector<std::vector<uint8_t>>& keep) const {
  tinygltf::Model m = impl_->model;
  static const std::vector<uint8_t> kNone;
  for (size_t i = 0; i < smoothed.size(); ++i) {
    const auto it = impl_->by_name.find(smoothed[i].name);
    if (it == impl_->by_name.end()) {
      return absl::InvalidArgumentError(absl::StrCat("track \"", smoothed[i].name, "\" is not in the file"));
    }
    const std::vector<uint8_t>& k = i < keep.size() ? keep[i] : kNone;
    for (const Source& s : impl_->sources[it->second]) {
      if (absl::Status st = impl_->WriteCurve(m, s, smoothed[i], k); !st.ok()) return st;
    }
  }
  return impl_->binary ? WriteBinaryGltf(m, path) : WriteTextGltf(m, path);
}

}  // namespace posefair
