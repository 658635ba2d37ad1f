// glTF and GLB through GltfFile: a file with a mesh, a skin, two animations (one with
// normalized-integer rotations, one with a STEP channel), extras and an unknown extension
// round-trips with only the smoothed keys changed; the shared Blender export reads; bad
// accessors and rotations are named by animation, channel and key.
#include "client/gltf_file.h"

#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <thread>

#include <tiny_gltf.h>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/support/test_support.h"

namespace posefair {
namespace {

using ::testing::HasSubstr;

// Appends `data` as a new buffer view (and accessor) of buffer 0.
int AddAccessor(tinygltf::Model& m, const void* data, size_t bytes, int component_type,
                int type, size_t count, bool normalized = false) {
  tinygltf::Buffer& b = m.buffers[0];
  while (b.data.size() % 4) b.data.push_back(0);
  tinygltf::BufferView v;
  v.buffer = 0;
  v.byteOffset = b.data.size();
  v.byteLength = bytes;
  const unsigned char* p = static_cast<const unsigned char*>(data);
  b.data.insert(b.data.end(), p, p + bytes);
  m.bufferViews.push_back(v);
  tinygltf::Accessor a;
  a.bufferView = static_cast<int>(m.bufferViews.size()) - 1;
  a.componentType = component_type;
  a.type = type;
  a.count = count;
  a.normalized = normalized;
  m.accessors.push_back(a);
  return static_cast<int>(m.accessors.size()) - 1;
}

int AddChannel(tinygltf::Model& m, tinygltf::Animation& anim, int node, const char* path,
               int input, int output, const char* interpolation = "LINEAR") {
  tinygltf::AnimationSampler s;
  s.input = input;
  s.output = output;
  s.interpolation = interpolation;
  anim.samplers.push_back(s);
  tinygltf::AnimationChannel c;
  c.sampler = static_cast<int>(anim.samplers.size()) - 1;
  c.target_node = node;
  c.target_path = path;
  anim.channels.push_back(c);
  (void)m;
  return static_cast<int>(anim.channels.size()) - 1;
}

constexpr int kKeys = 60;

// Nodes: 0 root (mesh, skin), 1 hips (child of 0), 2 hand (child of 1). Animation "walk":
// hips translation + float rotation at shared times, hand rotation quantized (SHORT) at its
// own times, hand scale (STEP). Animation "wave": hand float rotation.
tinygltf::Model TestModel() {
  tinygltf::Model m;
  m.asset.version = "2.0";
  m.asset.generator = "posefair test";
  m.buffers.resize(1);
  const float triangle[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  const int positions = AddAccessor(m, triangle, sizeof(triangle), TINYGLTF_COMPONENT_TYPE_FLOAT,
                                    TINYGLTF_TYPE_VEC3, 3);
  m.accessors[positions].minValues = {0, 0, 0};
  m.accessors[positions].maxValues = {1, 1, 0};
  tinygltf::Mesh mesh;
  mesh.name = "tri";
  tinygltf::Primitive prim;
  prim.attributes["POSITION"] = positions;
  mesh.primitives.push_back(prim);
  m.meshes.push_back(mesh);
  m.nodes.resize(3);
  m.nodes[0].name = "root";
  m.nodes[0].mesh = 0;
  m.nodes[0].skin = 0;
  m.nodes[0].children = {1};
  m.nodes[1].name = "hips";
  m.nodes[1].translation = {0, 1, 0};
  m.nodes[1].children = {2};
  m.nodes[2].name = "hand";
  m.nodes[2].translation = {0.5, 0, 0};
  m.nodes[2].extras = tinygltf::Value(tinygltf::Value::Object{{"keep", tinygltf::Value(7)}});
  tinygltf::Skin skin;
  skin.joints = {1, 2};
  m.skins.push_back(skin);
  m.scenes.resize(1);
  m.scenes[0].nodes = {0};
  m.extensionsUsed = {"EXT_posefair_unknown"};
  m.extensions["EXT_posefair_unknown"] =
      tinygltf::Value(tinygltf::Value::Object{{"answer", tinygltf::Value(42)}});

  float t[kKeys], t2[kKeys], tr[3 * kKeys], rot[4 * kKeys], scale[3 * kKeys];
  int16_t q16[4 * kKeys];
  for (int k = 0; k < kKeys; ++k) {
    t[k] = k / 30.0f;
    t2[k] = k / 24.0f + (k % 2) * 0.01f;  // non-uniform
    tr[3 * k] = std::sin(k * 0.1f), tr[3 * k + 1] = 1, tr[3 * k + 2] = 0.01f * k;
    const Eigen::Quaterniond q(Eigen::AngleAxisd(0.03 * k, Eigen::Vector3d(0, 1, 0)));
    rot[4 * k] = q.x(), rot[4 * k + 1] = q.y(), rot[4 * k + 2] = q.z(), rot[4 * k + 3] = q.w();
    const Eigen::Quaterniond h(Eigen::AngleAxisd(0.02 * k, Eigen::Vector3d(1, 0, 0)));
    q16[4 * k] = static_cast<int16_t>(std::lround(h.x() * 32767));
    q16[4 * k + 1] = static_cast<int16_t>(std::lround(h.y() * 32767));
    q16[4 * k + 2] = static_cast<int16_t>(std::lround(h.z() * 32767));
    q16[4 * k + 3] = static_cast<int16_t>(std::lround(h.w() * 32767));
    scale[3 * k] = scale[3 * k + 1] = scale[3 * k + 2] = 1 + 0.001f * k;
  }
  const int times = AddAccessor(m, t, sizeof(t), TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_SCALAR, kKeys);
  m.accessors[times].minValues = {0};
  m.accessors[times].maxValues = {t[kKeys - 1]};
  const int times2 = AddAccessor(m, t2, sizeof(t2), TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_SCALAR, kKeys);
  tinygltf::Animation walk, wave;
  walk.name = "walk";
  wave.name = "wave";
  AddChannel(m, walk, 1, "translation", times,
             AddAccessor(m, tr, sizeof(tr), TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, kKeys));
  AddChannel(m, walk, 1, "rotation", times,
             AddAccessor(m, rot, sizeof(rot), TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC4, kKeys));
  AddChannel(m, walk, 2, "rotation", times2,
             AddAccessor(m, q16, sizeof(q16), TINYGLTF_COMPONENT_TYPE_SHORT, TINYGLTF_TYPE_VEC4, kKeys, true));
  AddChannel(m, walk, 2, "scale", times,
             AddAccessor(m, scale, sizeof(scale), TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, kKeys),
             "STEP");
  AddChannel(m, wave, 2, "rotation", times,
             AddAccessor(m, rot, sizeof(rot), TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC4, kKeys));
  m.animations = {walk, wave};
  return m;
}

std::string Save(const tinygltf::Model& m, const std::string& name, bool binary) {
  const std::string path = ::testing::TempDir() + name;
  tinygltf::TinyGLTF w;
  EXPECT_TRUE(w.WriteGltfSceneToFile(&m, path, false, true, true, binary));
  return path;
}

tinygltf::Model Load(const std::string& path, bool binary) {
  tinygltf::Model m;
  tinygltf::TinyGLTF r;
  std::string err, warn;
  EXPECT_TRUE(binary ? r.LoadBinaryFromFile(&m, &err, &warn, path)
                     : r.LoadASCIIFromFile(&m, &err, &warn, path))
      << err;
  return m;
}

std::vector<unsigned char> AccessorBytes(const tinygltf::Model& m, int accessor) {
  const tinygltf::Accessor& a = m.accessors[accessor];
  const tinygltf::BufferView& v = m.bufferViews[a.bufferView];
  const auto begin = m.buffers[v.buffer].data.begin() + v.byteOffset + a.byteOffset;
  return std::vector<unsigned char>(begin, begin + v.byteLength);
}

class GltfFileTest : public ::testing::TestWithParam<bool> {};

TEST_P(GltfFileTest, RoundTripChangesOnlyTheSmoothedKeys) {
  const bool binary = GetParam();
  const tinygltf::Model model = TestModel();
  const std::string in = Save(model, binary ? "in.glb" : "in.gltf", binary);
  absl::StatusOr<GltfFile> f = GltfFile::Read(in);
  ASSERT_TRUE(f.ok()) << f.status();
  EXPECT_EQ(f->binary(), binary);
  const std::vector<JointTrack>& tracks = f->animation().tracks;
  ASSERT_EQ(tracks.size(), 3u);
  EXPECT_EQ(tracks[0].name, "walk/hips");
  EXPECT_EQ(tracks[1].name, "walk/hand");
  EXPECT_EQ(tracks[2].name, "wave/hand");
  EXPECT_EQ(tracks[0].position.size(), 3u * kKeys);
  EXPECT_EQ(tracks[0].orientation.size(), 4u * kKeys);
  EXPECT_TRUE(tracks[1].position.empty());
  EXPECT_NEAR(tracks[1].time[1], 1 / 24.0 + 0.01, 1e-6);
  EXPECT_EQ(f->animation().rig.joints[2].parent, 1);
  EXPECT_NEAR(tracks[1].orientation[4 * 10], std::cos(0.1), 1e-4);  // w first, decoded

  // Move the hips up 1 cm and turn the quantized hand a little; keep hips key 5 as it was.
  std::vector<JointTrack> out = {tracks[0], tracks[1]};
  for (size_t k = 0; k < kKeys; ++k) out[0].position[3 * k + 1] += 0.01;
  for (size_t k = 0; k < kKeys; ++k) {
    Eigen::Quaterniond q(out[1].orientation[4 * k], out[1].orientation[4 * k + 1],
                         out[1].orientation[4 * k + 2], out[1].orientation[4 * k + 3]);
    q = q * Eigen::AngleAxisd(0.01, Eigen::Vector3d(0, 0, 1));
    out[1].orientation[4 * k] = -q.w(), out[1].orientation[4 * k + 1] = -q.x();  // other sign
    out[1].orientation[4 * k + 2] = -q.y(), out[1].orientation[4 * k + 3] = -q.z();
  }
  std::vector<std::vector<uint8_t>> keep(2);
  keep[0].assign(kKeys, 0);
  keep[0][5] = 1;
  const std::string path = ::testing::TempDir() + (binary ? "out.glb" : "out.gltf");
  ASSERT_TRUE(f->Write(path, out, keep).ok());
  const tinygltf::Model back = Load(path, binary);
  EXPECT_EQ(back.meshes.size(), 1u);
  EXPECT_EQ(back.skins.size(), 1u);
  EXPECT_EQ(back.skins[0].joints, (std::vector<int>{1, 2}));
  EXPECT_EQ(back.animations.size(), 2u);
  EXPECT_EQ(back.nodes[2].extras.Get("keep").GetNumberAsInt(), 7);
  EXPECT_EQ(back.extensions.at("EXT_posefair_unknown").Get("answer").GetNumberAsInt(), 42);
  EXPECT_EQ(back.animations[0].samplers[3].interpolation, "STEP");
  const int hips_t = model.animations[0].samplers[0].output;
  const int hand_q = model.animations[0].samplers[2].output;
  EXPECT_EQ(back.accessors[hand_q].componentType, TINYGLTF_COMPONENT_TYPE_SHORT);
  EXPECT_TRUE(back.accessors[hand_q].normalized);
  for (int a = 0; a < static_cast<int>(model.accessors.size()); ++a) {
    if (a == hips_t || a == hand_q) continue;
    EXPECT_EQ(AccessorBytes(back, a), AccessorBytes(model, a)) << "accessor " << a;
  }
  absl::StatusOr<GltfFile> again = GltfFile::Read(path);
  ASSERT_TRUE(again.ok()) << again.status();
  const std::vector<JointTrack>& t2 = again->animation().tracks;
  for (size_t k = 0; k < kKeys; ++k) {
    const double want = k == 5 ? tracks[0].position[3 * k + 1] : tracks[0].position[3 * k + 1] + 0.01;
    EXPECT_NEAR(t2[0].position[3 * k + 1], want, 1e-6) << k;
    const Eigen::Quaterniond a(t2[1].orientation[4 * k], t2[1].orientation[4 * k + 1],
                               t2[1].orientation[4 * k + 2], t2[1].orientation[4 * k + 3]);
    const Eigen::Quaterniond b(tracks[1].orientation[4 * k], tracks[1].orientation[4 * k + 1],
                               tracks[1].orientation[4 * k + 2], tracks[1].orientation[4 * k + 3]);
    EXPECT_NEAR(a.angularDistance(b), 0.01, 2e-4) << k;
    EXPECT_GT(a.dot(b), 0) << "the sign of the key it replaces";
  }
}

// -o /dev/null: a GLB is written into the device, which stays one; a .gltf, which needs its
// buffers beside it, is refused by name.
TEST_P(GltfFileTest, ADeviceIsWrittenInPlaceOrRefused) {
  const bool binary = GetParam();
  const std::string in = Save(TestModel(), binary ? "dev.glb" : "dev.gltf", binary);
  absl::StatusOr<GltfFile> f = GltfFile::Read(in);
  ASSERT_TRUE(f.ok()) << f.status();
  const absl::Status s = f->Write("/dev/null", f->animation().tracks, {});
  if (binary) {
    EXPECT_TRUE(s.ok()) << s;
  } else {
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << s;
    EXPECT_THAT(std::string(s.message()), ::testing::HasSubstr("regular file"));
  }
  struct stat info {};
  ASSERT_EQ(stat("/dev/null", &info), 0);
  EXPECT_TRUE(S_ISCHR(info.st_mode));
}

// A file read through a FIFO (as from a pipe) gives what the file gives: tinygltf's own file
// loaders had refused it ("Invalid file size").
TEST_P(GltfFileTest, ReadsThroughAPipe) {
  const bool binary = GetParam();
  const std::string in = Save(TestModel(), binary ? "fifo_in.glb" : "fifo_in.gltf", binary);
  const std::string fifo = ::testing::TempDir() + (binary ? "model_glb.fifo" : "model_gltf.fifo");
  std::remove(fifo.c_str());
  ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
  std::thread writer([&] {
    std::ifstream from(in, std::ios::binary);
    std::ofstream(fifo, std::ios::binary) << from.rdbuf();
  });
  absl::StatusOr<GltfFile> piped = GltfFile::Read(fifo);
  writer.join();
  absl::StatusOr<GltfFile> direct = GltfFile::Read(in);
  ASSERT_TRUE(piped.ok()) << piped.status();
  ASSERT_TRUE(direct.ok()) << direct.status();
  EXPECT_EQ(piped->binary(), binary);
  ASSERT_EQ(piped->animation().tracks.size(), direct->animation().tracks.size());
  for (size_t i = 0; i < direct->animation().tracks.size(); ++i) {
    EXPECT_EQ(piped->animation().tracks[i].orientation, direct->animation().tracks[i].orientation);
  }
  std::remove(fifo.c_str());
}

INSTANTIATE_TEST_SUITE_P(TextAndBinary, GltfFileTest, ::testing::Bool());

TEST(GltfFileErrorsTest, BadAccessorsAndRotationsAreNamed) {
  tinygltf::Model m = TestModel();
  m.accessors[m.animations[0].samplers[1].output].count = 100000;  // beyond its buffer
  absl::StatusOr<GltfFile> f = GltfFile::Read(Save(m, "bad1.glb", true));
  ASSERT_FALSE(f.ok());
  EXPECT_THAT(std::string(f.status().message()),
              HasSubstr("animation \"walk\", channel 1 (node \"hips\" rotation), accessor"));
  EXPECT_THAT(std::string(f.status().message()), HasSubstr("beyond buffer view"));

  m = TestModel();
  tinygltf::Accessor& a = m.accessors[m.animations[1].samplers[0].output];
  tinygltf::BufferView& v = m.bufferViews[a.bufferView];
  float half = 0.5f;
  std::memcpy(&m.buffers[0].data[v.byteOffset + 16 * 7 + 12], &half, 4);  // key 7's w
  f = GltfFile::Read(Save(m, "bad2.glb", true));
  ASSERT_FALSE(f.ok());
  EXPECT_THAT(std::string(f.status().message()),
              HasSubstr("animation \"wave\", channel 0 (node \"hand\" rotation), key 7: rotation norm"));

  m = TestModel();
  m.animations[0].samplers[0].interpolation = "CUBICSPLINE";
  f = GltfFile::Read(Save(m, "bad3.gltf", false));
  ASSERT_FALSE(f.ok());
  EXPECT_THAT(std::string(f.status().message()), HasSubstr("CUBICSPLINE samplers are not supported"));
}

TEST(GltfFileSharedTest, ReadsBlendersExportOfTheCmuTake) {
  const std::string path = testing::SharedDataPath("cmu_131_01_walk_blender.glb");
  if (path.empty()) GTEST_SKIP() << "../shared/data is not here";
  absl::StatusOr<GltfFile> f = GltfFile::Read(path);
  ASSERT_TRUE(f.ok()) << f.status();
  EXPECT_TRUE(f->binary());
  EXPECT_EQ(f->animation().rig.joints.size(), 32u);
  EXPECT_GE(f->animation().tracks.size(), 31u);
  for (const JointTrack& t : f->animation().tracks) EXPECT_EQ(t.time.size(), 994u) << t.name;
}

}  // namespace
}  // namespace posefair
