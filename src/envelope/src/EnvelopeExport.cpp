// Mesh writers (OBJ, PLY, STL) and the glTF 2.0 binary export of the rigged envelope.

#include "skelfit/envelope/EnvelopeExport.h"

#include <tiny_gltf.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cstring>
#include <sstream>

#include "skelfit/core/Error.h"
#include "skelfit/core/TrialIO.h"

namespace skelfit::envelope {
namespace {

constexpr double kMetresPerMm = 1e-3;

std::string lowerExtension(const std::filesystem::path& file) {
  std::string extension = file.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  return extension;
}

void appendNumber(std::string* out, float value) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  out->append(buffer, result.ptr);
}

template <typename T>
void appendBinary(std::string* out, T value) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));  // little-endian hosts only (x86, ARM)
  out->append(bytes, sizeof(T));
}

std::string objText(const Envelope& envelope) {
  std::string out = "# SkelFit envelope, rest pose, mm\n";
  for (const Eigen::Vector3f& v : envelope.vertices) {
    out += "v ";
    appendNumber(&out, v.x());
    out += ' ';
    appendNumber(&out, v.y());
    out += ' ';
    appendNumber(&out, v.z());
    out += '\n';
  }
  for (const Eigen::Vector3f& n : envelope.normals) {
    out += "vn ";
    appendNumber(&out, n.x());
    out += ' ';
    appendNumber(&out, n.y());
    out += ' ';
    appendNumber(&out, n.z());
    out += '\n';
  }
  const bool withNormals = envelope.normals.size() == envelope.vertices.size();
  for (const auto& t : envelope.triangles) {
    out += 'f';
    for (int k = 0; k < 3; ++k) {
      const std::string index = std::to_string(t[k] + 1);
      out += ' ' + index;
      if (withNormals) out += "//" + index;
    }
    out += '\n';
  }
  return out;
}

std::string plyBytes(const Envelope& envelope) {
  std::string out = "ply\nformat binary_little_endian 1.0\ncomment SkelFit envelope, mm\n";
  out += "element vertex " + std::to_string(envelope.vertices.size()) + "\n";
  out += "property float x\nproperty float y\nproperty float z\n";
  out += "element face " + std::to_string(envelope.triangles.size()) + "\n";
  out += "property list uchar int vertex_indices\nend_header\n";
  for (const Eigen::Vector3f& v : envelope.vertices) {
    for (int k = 0; k < 3; ++k) appendBinary(&out, v[k]);
  }
  for (const auto& t : envelope.triangles) {
    appendBinary<unsigned char>(&out, 3);
    for (int k = 0; k < 3; ++k) appendBinary<int32_t>(&out, t[k]);
  }
  return out;
}

std::string stlBytes(const Envelope& envelope) {
  std::string out(80, '\0');
  const char header[] = "SkelFit envelope, rest pose, mm";
  std::memcpy(out.data(), header, sizeof header - 1);
  appendBinary<uint32_t>(&out, static_cast<uint32_t>(envelope.triangles.size()));
  for (const auto& t : envelope.triangles) {
    const Eigen::Vector3f& a = envelope.vertices[t[0]];
    const Eigen::Vector3f& b = envelope.vertices[t[1]];
    const Eigen::Vector3f& c = envelope.vertices[t[2]];
    const Eigen::Vector3f n = (b - a).cross(c - a).normalized();
    for (const Eigen::Vector3f* p : {&n, &a, &b, &c}) {
      for (int k = 0; k < 3; ++k) appendBinary(&out, (*p)[k]);
    }
    appendBinary<uint16_t>(&out, 0);
  }
  return out;
}

// Appends raw data as a buffer view (4-byte aligned) and an accessor over it; returns the
// accessor's index.
int addAccessor(tinygltf::Model* model, const void* data, size_t bytes, size_t count,
                int componentType, int type, int target) {
  tinygltf::Buffer& buffer = model->buffers.front();
  while (buffer.data.size() % 4 != 0) buffer.data.push_back(0);
  tinygltf::BufferView view;
  view.buffer = 0;
  view.byteOffset = buffer.data.size();
  view.byteLength = bytes;
  view.target = target;
  const auto* begin = static_cast<const unsigned char*>(data);
  buffer.data.insert(buffer.data.end(), begin, begin + bytes);
  model->bufferViews.push_back(view);
  tinygltf::Accessor accessor;
  accessor.bufferView = static_cast<int>(model->bufferViews.size()) - 1;
  accessor.byteOffset = 0;
  accessor.componentType = componentType;
  accessor.count = count;
  accessor.type = type;
  model->accessors.push_back(accessor);
  return static_cast<int>(model->accessors.size()) - 1;
}

void setBounds(tinygltf::Accessor* accessor, const std::vector<float>& values, int width) {
  accessor->minValues.assign(width, std::numeric_limits<double>::infinity());
  accessor->maxValues.assign(width, -std::numeric_limits<double>::infinity());
  for (size_t i = 0; i < values.size(); ++i) {
    const int k = static_cast<int>(i % width);
    accessor->minValues[k] = std::min<double>(accessor->minValues[k], values[i]);
    accessor->maxValues[k] = std::max<double>(accessor->maxValues[k], values[i]);
  }
}

// The root's lab transform as glTF sees it.
Eigen::Quaterniond labToGltf(LabUpAxis labUp) {
  if (labUp == LabUpAxis::kY) return Eigen::Quaterniond::Identity();
  return Eigen::Quaterniond(Eigen::AngleAxisd(-M_PI / 2, Eigen::Vector3d::UnitX()));
}

// Local joint transform (translation in m, rotation) for a pose; the root carries the root
// position and orientation, turned into glTF's frame.
void jointTransform(const SkeletonTemplate& skeleton, int index, const Pose& pose,
                    const Eigen::Quaterniond& toGltf, Eigen::Vector3d* translation,
                    Eigen::Quaterniond* rotation) {
  const Articulation& a = skeleton.articulation(index);
  const Eigen::Isometry3d local =
      localTransform(a, pose.dofValues.data() + skeleton.dofOffset(index));
  Eigen::Quaterniond q(local.linear());
  Eigen::Vector3d t = local.translation();
  if (a.parent < 0) {
    t = toGltf * (pose.rootPosition + pose.rootOrientation * t);
    q = toGltf * pose.rootOrientation * q;
  }
  *translation = t * kMetresPerMm;
  *rotation = q.normalized();
}

}  // namespace

void writeMesh(const Envelope& envelope, const std::filesystem::path& file) {
  const std::string extension = lowerExtension(file);
  std::string bytes;
  if (extension == ".obj") {
    bytes = objText(envelope);
  } else if (extension == ".ply") {
    bytes = plyBytes(envelope);
  } else if (extension == ".stl") {
    bytes = stlBytes(envelope);
  } else {
    throw InputError(ErrorKind::kUnsupported, file.string(),
                     "unknown mesh extension '" + extension + "' (use .obj, .ply or .stl)");
  }
  writeFileAtomically(file, bytes);
}

void writeGlb(const Envelope& envelope, const SkeletonTemplate& skeleton,
              const std::vector<Pose>& poses, double rate, const std::filesystem::path& file,
              LabUpAxis labUp) {
  // Checks the skeleton against the envelope and the poses' sizes.
  skinningTransforms(envelope, skeleton, restPose(skeleton));
  for (size_t f = 0; f < poses.size(); ++f) {
    if (static_cast<int>(poses[f].dofValues.size()) != skeleton.dofCount()) {
      throw InputError(ErrorKind::kInvalid, file.string(),
                       "pose " + std::to_string(f) + " has " +
                           std::to_string(poses[f].dofValues.size()) + " DOF values, expected " +
                           std::to_string(skeleton.dofCount()));
    }
  }
  if (!poses.empty() && !(rate > 0.0 && std::isfinite(rate))) {
    throw InputError(ErrorKind::kInvalid, file.string(), "the frame rate must be positive");
  }
  const int jointCount = skeleton.articulationCount();
  const size_t vertexCount = envelope.vertices.size();
  if (jointCount > 65535) {
    throw InputError(ErrorKind::kInvalid, file.string(), "too many joints for glTF skinning");
  }

  tinygltf::Model model;
  model.asset.version = "2.0";
  model.asset.generator = "SkelFit";
  model.buffers.emplace_back();

  // Joint nodes at the rest pose, in the skeleton's hierarchy (node i is articulation i).
  const Pose rest = restPose(skeleton);
  for (int i = 0; i < jointCount; ++i) {
    tinygltf::Node node;
    node.name = skeleton.articulation(i).name;
    Eigen::Vector3d t;
    Eigen::Quaterniond q;
    jointTransform(skeleton, i, rest, Eigen::Quaterniond::Identity(), &t, &q);
    node.translation = {t.x(), t.y(), t.z()};
    node.rotation = {q.x(), q.y(), q.z(), q.w()};
    node.children = skeleton.children(i);
    model.nodes.push_back(node);
  }

  // The mesh: positions and normals (m), joints and weights, triangles.
  std::vector<float> positions, normals, weights;
  std::vector<uint16_t> joints;
  positions.reserve(3 * vertexCount);
  for (const Eigen::Vector3f& v : envelope.vertices) {
    for (int k = 0; k < 3; ++k) positions.push_back(static_cast<float>(v[k] * kMetresPerMm));
  }
  for (const Eigen::Vector3f& n : envelope.normals) {
    for (int k = 0; k < 3; ++k) normals.push_back(n[k]);
  }
  for (const VertexInfluences& influence : envelope.influences) {
    for (int k = 0; k < 4; ++k) {
      joints.push_back(static_cast<uint16_t>(influence.joints[k]));
      weights.push_back(influence.weights[k]);
    }
  }
  std::vector<uint32_t> indices;
  for (const auto& t : envelope.triangles) {
    for (int k = 0; k < 3; ++k) indices.push_back(static_cast<uint32_t>(t[k]));
  }
  tinygltf::Primitive primitive;
  primitive.mode = TINYGLTF_MODE_TRIANGLES;
  primitive.attributes["POSITION"] =
      addAccessor(&model, positions.data(), positions.size() * sizeof(float), vertexCount,
                  TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, TINYGLTF_TARGET_ARRAY_BUFFER);
  setBounds(&model.accessors.back(), positions, 3);
  if (normals.size() == positions.size()) {
    primitive.attributes["NORMAL"] = addAccessor(
        &model, normals.data(), normals.size() * sizeof(float), vertexCount,
        TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, TINYGLTF_TARGET_ARRAY_BUFFER);
  }
  primitive.attributes["JOINTS_0"] = addAccessor(
      &model, joints.data(), joints.size() * sizeof(uint16_t), vertexCount,
      TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, TINYGLTF_TYPE_VEC4, TINYGLTF_TARGET_ARRAY_BUFFER);
  primitive.attributes["WEIGHTS_0"] =
      addAccessor(&model, weights.data(), weights.size() * sizeof(float), vertexCount,
                  TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC4, TINYGLTF_TARGET_ARRAY_BUFFER);
  primitive.indices = addAccessor(&model, indices.data(), indices.size() * sizeof(uint32_t),
                                  indices.size(), TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT,
                                  TINYGLTF_TYPE_SCALAR, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
  tinygltf::Material material;
  material.name = "skin";
  material.pbrMetallicRoughness.baseColorFactor = {0.85, 0.68, 0.58, 1.0};
  material.pbrMetallicRoughness.metallicFactor = 0.0;
  material.pbrMetallicRoughness.roughnessFactor = 0.7;
  model.materials.push_back(material);
  primitive.material = 0;
  tinygltf::Mesh mesh;
  mesh.name = "envelope";
  mesh.primitives.push_back(primitive);
  model.meshes.push_back(mesh);

  // The skin: inverse bind matrices of the rest pose, in metres, column-major.
  std::vector<float> inverseBind;
  for (int i = 0; i < jointCount; ++i) {
    Eigen::Isometry3d bind = envelope.bindTransforms[i];
    bind.translation() *= kMetresPerMm;
    const Eigen::Matrix4f m = bind.inverse().matrix().cast<float>();
    for (int c = 0; c < 4; ++c) {
      for (int r = 0; r < 4; ++r) inverseBind.push_back(m(r, c));
    }
  }
  tinygltf::Skin skin;
  skin.name = skeleton.name();
  skin.inverseBindMatrices =
      addAccessor(&model, inverseBind.data(), inverseBind.size() * sizeof(float), jointCount,
                  TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_MAT4, 0);
  model.bufferViews.back().target = 0;
  skin.skeleton = 0;
  for (int i = 0; i < jointCount; ++i) skin.joints.push_back(i);
  model.skins.push_back(skin);

  tinygltf::Node meshNode;
  meshNode.name = "envelope";
  meshNode.mesh = 0;
  meshNode.skin = 0;
  model.nodes.push_back(meshNode);

  tinygltf::Scene scene;
  scene.name = skeleton.name();
  scene.nodes = {0, jointCount};
  model.scenes.push_back(scene);
  model.defaultScene = 0;

  // The animation: one rotation sampler per joint and a translation sampler for the root.
  if (!poses.empty()) {
    const Eigen::Quaterniond toGltf = labToGltf(labUp);
    const size_t frames = poses.size();
    std::vector<float> times(frames);
    for (size_t f = 0; f < frames; ++f) times[f] = static_cast<float>(f / rate);
    const int input = addAccessor(&model, times.data(), times.size() * sizeof(float), frames,
                                  TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_SCALAR, 0);
    setBounds(&model.accessors.back(), times, 1);
    std::vector<std::vector<float>> rotations(jointCount);
    std::vector<float> rootTranslations;
    std::vector<Eigen::Quaterniond> previous(jointCount, Eigen::Quaterniond::Identity());
    for (size_t f = 0; f < frames; ++f) {
      for (int i = 0; i < jointCount; ++i) {
        Eigen::Vector3d t;
        Eigen::Quaterniond q;
        jointTransform(skeleton, i, poses[f], toGltf, &t, &q);
        // Keep consecutive keys in the same hemisphere, so linear interpolation takes the short
        // way.
        if (f > 0 && q.dot(previous[i]) < 0) q.coeffs() = -q.coeffs();
        previous[i] = q;
        for (double c : {q.x(), q.y(), q.z(), q.w()}) {
          rotations[i].push_back(static_cast<float>(c));
        }
        if (skeleton.articulation(i).parent < 0) {
          for (int k = 0; k < 3; ++k) rootTranslations.push_back(static_cast<float>(t[k]));
        }
      }
    }
    tinygltf::Animation animation;
    animation.name = "trial";
    const auto addChannel = [&](int node, const char* path, const std::vector<float>& values,
                                int type) {
      tinygltf::AnimationSampler sampler;
      sampler.input = input;
      sampler.output = addAccessor(&model, values.data(), values.size() * sizeof(float), frames,
                                   TINYGLTF_COMPONENT_TYPE_FLOAT, type, 0);
      sampler.interpolation = "LINEAR";
      animation.samplers.push_back(sampler);
      tinygltf::AnimationChannel channel;
      channel.sampler = static_cast<int>(animation.samplers.size()) - 1;
      channel.target_node = node;
      channel.target_path = path;
      animation.channels.push_back(channel);
    };
    for (int i = 0; i < jointCount; ++i) {
      addChannel(i, "rotation", rotations[i], TINYGLTF_TYPE_VEC4);
      if (skeleton.articulation(i).parent < 0) {
        addChannel(i, "translation", rootTranslations, TINYGLTF_TYPE_VEC3);
      }
    }
    model.animations.push_back(animation);
  }

  tinygltf::TinyGLTF writer;
  std::ostringstream stream;
  if (!writer.WriteGltfSceneToStream(&model, stream, false, true)) {
    throw InputError(ErrorKind::kIo, file.string(), "glTF serialisation failed");
  }
  writeFileAtomically(file, stream.str());
}

}  // namespace skelfit::envelope
