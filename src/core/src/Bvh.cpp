#include "skelfit/core/Bvh.h"

#include <charconv>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <system_error>

#include "skelfit/core/Error.h"
#include "skelfit/core/Resources.h"
#include "skelfit/core/TrialIO.h"

namespace skelfit {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDegreesPerRadian = 180.0 / kPi;
// Largest BVH file readBvh accepts.
constexpr size_t kMaxBvhBytes = size_t{1} << 30;
// Deepest hierarchy readBvh accepts.
constexpr int kMaxDepth = 256;

// Appends a number in fixed notation, independent of the C locale; never "-0.000".
void appendNumber(std::string* out, double value, int decimals) {
  char buffer[64];
  const auto result =
      std::to_chars(buffer, buffer + sizeof(buffer), value, std::chars_format::fixed, decimals);
  if (result.ec != std::errc()) throw std::invalid_argument("BVH: number out of range");
  std::string_view text(buffer, static_cast<size_t>(result.ptr - buffer));
  if (!text.empty() && text.front() == '-' &&
      text.find_first_not_of("-0.") == std::string_view::npos) {
    text.remove_prefix(1);
  }
  out->append(text);
}

void appendVector(std::string* out, const Eigen::Vector3d& v, int decimals) {
  for (int k = 0; k < 3; ++k) {
    if (k > 0) out->push_back(' ');
    appendNumber(out, v[k], decimals);
  }
}

// The nearest value to `reference` of angle + 2 pi k.
double unwrapNear(double angle, double reference) {
  return angle + 2.0 * kPi * std::round((reference - angle) / (2.0 * kPi));
}

// Articulations in depth-first order (the order of the BVH hierarchy and of the channels).
std::vector<int> depthFirstOrder(const SkeletonTemplate& skeleton) {
  std::vector<int> order;
  std::vector<int> stack = {0};
  while (!stack.empty()) {
    const int i = stack.back();
    stack.pop_back();
    order.push_back(i);
    const std::vector<int> children = skeleton.children(i);
    for (auto it = children.rbegin(); it != children.rend(); ++it) stack.push_back(*it);
  }
  return order;
}

void appendIndent(std::string* out, int depth) { out->append(static_cast<size_t>(depth), '\t'); }

void appendJoint(const SkeletonTemplate& skeleton, int index, int depth, double unit,
                 const BvhOptions& options, std::string* out) {
  const Articulation& a = skeleton.articulation(index);
  appendIndent(out, depth);
  out->append(depth == 0 ? "ROOT " : "JOINT ").append(a.name).append("\n");
  appendIndent(out, depth);
  out->append("{\n");
  appendIndent(out, depth + 1);
  out->append("OFFSET ");
  // The root's offset is folded into its position channels.
  const Eigen::Vector3d offset = depth == 0
                                     ? Eigen::Vector3d::Zero()
                                     : Eigen::Vector3d(unit * a.lengthScale * a.restTranslation);
  appendVector(out, offset, options.decimals);
  out->append("\n");
  appendIndent(out, depth + 1);
  out->append(depth == 0
                  ? "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
                  : "CHANNELS 3 Zrotation Xrotation Yrotation\n");
  const std::vector<int> children = skeleton.children(index);
  for (int child : children) appendJoint(skeleton, child, depth + 1, unit, options, out);
  if (children.empty()) {
    appendIndent(out, depth + 1);
    out->append("End Site\n");
    appendIndent(out, depth + 1);
    out->append("{\n");
    appendIndent(out, depth + 2);
    out->append("OFFSET ");
    const Eigen::Vector3d end =
        a.endSite ? Eigen::Vector3d(unit * a.lengthScale * *a.endSite) : Eigen::Vector3d::Zero();
    appendVector(out, end, options.decimals);
    out->append("\n");
    appendIndent(out, depth + 1);
    out->append("}\n");
  }
  appendIndent(out, depth);
  out->append("}\n");
}

Eigen::Matrix3d localRotation(const Articulation& articulation, const double* dofValues) {
  Eigen::Matrix3d rotation = articulation.restRotation.toRotationMatrix();
  for (size_t k = 0; k < articulation.dofs.size(); ++k) {
    rotation =
        rotation * Eigen::AngleAxisd(dofValues[k], articulation.dofs[k].axis).toRotationMatrix();
  }
  return rotation;
}

void checkPoses(const SkeletonTemplate& skeleton, const std::vector<Pose>& poses, double rate,
                const BvhOptions& options) {
  std::string why;
  if (!options.isValid(&why)) throw std::invalid_argument("BVH: " + why);
  if (!(rate > 0.0) || !std::isfinite(rate)) throw std::invalid_argument("BVH: rate must be > 0");
  if (skeleton.articulationCount() == 0) throw std::invalid_argument("BVH: empty template");
  const size_t dofs = static_cast<size_t>(skeleton.dofCount());
  for (size_t f = 0; f < poses.size(); ++f) {
    const Pose& pose = poses[f];
    const std::string where = "BVH: pose " + std::to_string(f) + ": ";
    if (pose.dofValues.size() != dofs) {
      throw std::invalid_argument(where + std::to_string(pose.dofValues.size()) +
                                  " DOF values for a template with " + std::to_string(dofs));
    }
    for (double q : pose.dofValues) {
      if (!std::isfinite(q)) throw std::invalid_argument(where + "non-finite DOF value");
    }
    if (!pose.rootPosition.allFinite() || !pose.rootOrientation.coeffs().allFinite() ||
        pose.rootOrientation.norm() < 1e-9) {
      throw std::invalid_argument(where + "non-finite root position or orientation");
    }
  }
}

// A whitespace tokenizer that remembers line numbers.
class Tokens {
 public:
  Tokens(const std::string& text, std::string source) : text_(text), source_(std::move(source)) {}

  bool atEnd() {
    skipSpace();
    return position_ >= text_.size();
  }
  std::string_view next(const char* expected) {
    skipSpace();
    if (position_ >= text_.size()) {
      fail(ErrorKind::kTruncated, std::string("file ends where ") + expected + " is expected");
    }
    const size_t begin = position_;
    while (position_ < text_.size() && !isSpace(text_[position_])) ++position_;
    return std::string_view(text_).substr(begin, position_ - begin);
  }
  void expect(std::string_view word) {
    const std::string_view token = next(std::string(word).c_str());
    if (token != word && endedInToken()) {
      fail(ErrorKind::kTruncated, "file ends inside '" + std::string(word) + "'");
    }
    if (token != word) {
      fail(ErrorKind::kCorrupt,
           "expected '" + std::string(word) + "', found '" + std::string(token) + "'");
    }
  }
  // The rest of the current line, trimmed (joint names may contain spaces).
  std::string restOfLine(const char* expected) {
    while (position_ < text_.size() && (text_[position_] == ' ' || text_[position_] == '\t')) {
      ++position_;
    }
    const size_t begin = position_;
    while (position_ < text_.size() && text_[position_] != '\n' && text_[position_] != '\r') {
      ++position_;
    }
    std::string line = text_.substr(begin, position_ - begin);
    while (!line.empty() && isSpace(line.back())) line.pop_back();
    if (line.empty()) fail(ErrorKind::kCorrupt, std::string("missing ") + expected);
    return line;
  }
  double number(const char* expected) {
    const std::string_view token = next(expected);
    double value = 0.0;
    const char* begin = token.data();
    const char* end = token.data() + token.size();
    if (begin != end && *begin == '+') ++begin;
    const auto result = std::from_chars(begin, end, value);
    if ((result.ec != std::errc() || result.ptr != end) && endedInToken()) {
      fail(ErrorKind::kTruncated, std::string("file ends inside ") + expected);
    }
    if (result.ec != std::errc() || result.ptr != end) {
      fail(ErrorKind::kCorrupt,
           std::string("expected ") + expected + ", found '" + std::string(token) + "'");
    }
    if (!std::isfinite(value)) fail(ErrorKind::kInvalid, std::string("non-finite ") + expected);
    return value;
  }
  long long integer(const char* expected) {
    const std::string_view token = next(expected);
    long long value = 0;
    const auto result = std::from_chars(token.data(), token.data() + token.size(), value);
    if (result.ec != std::errc() || result.ptr != token.data() + token.size()) {
      fail(ErrorKind::kCorrupt,
           std::string("expected ") + expected + ", found '" + std::string(token) + "'");
    }
    return value;
  }
  // True when the file stopped in the middle of the last token read (no separator after it).
  bool endedInToken() const {
    return position_ >= text_.size() && !text_.empty() && !isSpace(text_.back());
  }
  // Bytes not read yet (for sanity checks before allocating).
  size_t bytesLeft() const { return text_.size() - position_; }

  [[noreturn]] void fail(ErrorKind kind, const std::string& problem) const {
    throw InputError(kind, source_, "line " + std::to_string(line()) + ": " + problem);
  }

 private:
  static bool isSpace(char c) {
    return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\f' || c == '\v';
  }
  void skipSpace() {
    while (position_ < text_.size() && isSpace(text_[position_])) ++position_;
  }
  int line() const {
    int count = 1;
    for (size_t i = 0; i < position_ && i < text_.size(); ++i) count += text_[i] == '\n';
    return count;
  }

  const std::string& text_;
  std::string source_;
  size_t position_ = 0;
};

BvhChannel parseChannel(Tokens* tokens) {
  const std::string_view name = tokens->next("a channel name");
  if (name == "Xposition") return BvhChannel::kXposition;
  if (name == "Yposition") return BvhChannel::kYposition;
  if (name == "Zposition") return BvhChannel::kZposition;
  if (name == "Xrotation") return BvhChannel::kXrotation;
  if (name == "Yrotation") return BvhChannel::kYrotation;
  if (name == "Zrotation") return BvhChannel::kZrotation;
  if (tokens->endedInToken())
    tokens->fail(ErrorKind::kTruncated, "file ends inside a channel name");
  tokens->fail(ErrorKind::kCorrupt, "unknown channel '" + std::string(name) + "'");
}

Eigen::Vector3d parseOffset(Tokens* tokens) {
  tokens->expect("OFFSET");
  Eigen::Vector3d offset;
  for (int k = 0; k < 3; ++k) offset[k] = tokens->number("an OFFSET coordinate");
  return offset;
}

}  // namespace

bool BvhOptions::isValid(std::string* why) const {
  auto fail = [&](const std::string& message) {
    if (why) *why = message;
    return false;
  };
  if (units != BvhUnits::kMillimetres && units != BvhUnits::kCentimetres &&
      units != BvhUnits::kMetres) {
    return fail("unknown units");
  }
  if (labUp != LabUpAxis::kZ && labUp != LabUpAxis::kY) return fail("unknown lab up axis");
  if (decimals < 1 || decimals > 12) return fail("decimals must be within [1, 12]");
  return true;
}

double millimetresPerUnit(BvhUnits units) {
  switch (units) {
    case BvhUnits::kMillimetres:
      return 1.0;
    case BvhUnits::kCentimetres:
      return 10.0;
    case BvhUnits::kMetres:
      return 1000.0;
  }
  throw std::invalid_argument("BVH: unknown units");
}

Eigen::Matrix3d labToBvhRotation(LabUpAxis labUp) {
  if (labUp == LabUpAxis::kY) return Eigen::Matrix3d::Identity();
  Eigen::Matrix3d rotation;
  rotation << 1, 0, 0,  //
      0, 0, 1,          //
      0, -1, 0;
  return rotation;
}

Eigen::Matrix3d rotationZxy(const Eigen::Vector3d& angles) {
  return (Eigen::AngleAxisd(angles[0], Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(angles[1], Eigen::Vector3d::UnitX()) *
          Eigen::AngleAxisd(angles[2], Eigen::Vector3d::UnitY()))
      .toRotationMatrix();
}

Eigen::Vector3d eulerZxy(const Eigen::Matrix3d& r, const std::optional<Eigen::Vector3d>& previous) {
  const double cosX = std::hypot(r(0, 1), r(1, 1));
  const double x = std::atan2(r(2, 1), cosX);
  // At gimbal lock y is free: keep the previous one. Otherwise y from the third row, which is
  // accurate to eps / cos x; z is then taken from R * Ry(-y) * Rx(-x) = Rz(z), which absorbs the
  // error of y (near the lock a change of y is a change of z), so R is reproduced to rounding.
  const double y = cosX < 1e-9 ? (previous ? (*previous)[2] : 0.0) : std::atan2(-r(2, 0), r(2, 2));
  const Eigen::Matrix3d m = r * Eigen::AngleAxisd(-y, Eigen::Vector3d::UnitY()).toRotationMatrix() *
                            Eigen::AngleAxisd(-x, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::Vector3d first(std::atan2(m(1, 0), m(0, 0)), x, y);
  if (!previous) return first;
  const Eigen::Vector3d second(first[0] + kPi, kPi - first[1], first[2] + kPi);
  Eigen::Vector3d best = first;
  double bestDistance = std::numeric_limits<double>::infinity();
  for (const Eigen::Vector3d& candidate : {first, second}) {
    Eigen::Vector3d unwrapped;
    for (int k = 0; k < 3; ++k) unwrapped[k] = unwrapNear(candidate[k], (*previous)[k]);
    const double distance = (unwrapped - *previous).squaredNorm();
    if (distance < bestDistance) {
      bestDistance = distance;
      best = unwrapped;
    }
  }
  return best;
}

std::string bvhText(const SkeletonTemplate& fitted, const std::vector<Pose>& poses, double rate,
                    const BvhOptions& options) {
  checkPoses(fitted, poses, rate, options);
  const double unit = 1.0 / millimetresPerUnit(options.units);
  const Eigen::Matrix3d labToBvh = labToBvhRotation(options.labUp);
  std::string out = "HIERARCHY\n";
  appendJoint(fitted, 0, 0, unit, options, &out);
  out += "MOTION\nFrames: " + std::to_string(poses.size()) + "\nFrame Time: ";
  appendNumber(&out, 1.0 / rate, 9);
  out += "\n";

  const std::vector<int> order = depthFirstOrder(fitted);
  std::vector<int> dofOffset(fitted.articulationCount());
  for (int i = 0; i < fitted.articulationCount(); ++i) dofOffset[i] = fitted.dofOffset(i);
  std::vector<std::optional<Eigen::Vector3d>> previous(fitted.articulationCount());
  out.reserve(out.size() + poses.size() * order.size() * 3 * (options.decimals + 6));
  for (const Pose& pose : poses) {
    bool first = true;
    auto separate = [&] {
      if (!first) out.push_back(' ');
      first = false;
    };
    for (int i : order) {
      const Articulation& a = fitted.articulation(i);
      Eigen::Matrix3d rotation = localRotation(a, pose.dofValues.data() + dofOffset[i]);
      if (a.parent < 0) {
        const Eigen::Matrix3d orientation = pose.rootOrientation.normalized().toRotationMatrix();
        const Eigen::Vector3d position =
            unit * labToBvh *
            (pose.rootPosition + orientation * (a.lengthScale * a.restTranslation));
        separate();
        appendVector(&out, position, options.decimals);
        rotation = labToBvh * orientation * rotation;
      }
      const Eigen::Vector3d angles = eulerZxy(rotation, previous[i]);
      previous[i] = angles;
      separate();
      appendVector(&out, kDegreesPerRadian * angles, options.decimals);
    }
    out += "\n";
  }
  return out;
}

void writeBvh(const SkeletonTemplate& fitted, const std::vector<Pose>& poses, double rate,
              const BvhOptions& options, const std::filesystem::path& file) {
  writeFileAtomically(file, bvhText(fitted, poses, rate, options));
}

int BvhDocument::find(const std::string& name) const {
  for (size_t i = 0; i < joints.size(); ++i) {
    if (joints[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

BvhDocument parseBvh(const std::string& text, const std::string& source) {
  Tokens tokens(text, source);
  BvhDocument bvh;
  tokens.expect("HIERARCHY");
  tokens.expect("ROOT");
  // Iterative descent: a stack of open joints (-1 marks an open End Site).
  struct Open {
    int joint;
    bool endSite;
  };
  std::vector<Open> stack;
  auto openJoint = [&](int parent) {
    BvhJoint joint;
    joint.name = tokens.restOfLine("joint name");
    joint.parent = parent;
    if (joint.name.back() == '{') {  // "JOINT Name {" on one line
      joint.name.pop_back();
      while (!joint.name.empty() && (joint.name.back() == ' ' || joint.name.back() == '\t')) {
        joint.name.pop_back();
      }
      if (joint.name.empty()) tokens.fail(ErrorKind::kCorrupt, "missing joint name");
    } else {
      tokens.expect("{");
    }
    joint.offset = parseOffset(&tokens);
    tokens.expect("CHANNELS");
    const long long count = tokens.integer("a channel count");
    if (count < 0 || count > 6) {
      tokens.fail(ErrorKind::kCorrupt, "channel count " + std::to_string(count) + " not in [0, 6]");
    }
    for (long long k = 0; k < count; ++k) joint.channels.push_back(parseChannel(&tokens));
    joint.firstChannel = bvh.channelCount;
    bvh.channelCount += static_cast<int>(count);
    for (const BvhJoint& other : bvh.joints) {
      if (other.name == joint.name)
        tokens.fail(ErrorKind::kInvalid, "duplicate joint '" + joint.name + "'");
    }
    bvh.joints.push_back(std::move(joint));
    stack.push_back({static_cast<int>(bvh.joints.size()) - 1, false});
    if (static_cast<int>(stack.size()) > kMaxDepth) {
      tokens.fail(ErrorKind::kUnsupported, "hierarchy deeper than " + std::to_string(kMaxDepth));
    }
  };
  openJoint(-1);
  while (!stack.empty()) {
    const std::string_view token = tokens.next("JOINT, End Site or '}'");
    if (token == "}") {
      stack.pop_back();
    } else if (stack.back().endSite) {
      tokens.fail(ErrorKind::kCorrupt, "an End Site holds only its OFFSET");
    } else if (token == "JOINT") {
      openJoint(stack.back().joint);
    } else if (token == "End") {
      tokens.expect("Site");
      tokens.expect("{");
      BvhJoint& joint = bvh.joints[stack.back().joint];
      if (joint.endSite) tokens.fail(ErrorKind::kCorrupt, "two End Sites in '" + joint.name + "'");
      joint.endSite = parseOffset(&tokens);
      stack.push_back({stack.back().joint, true});
    } else {
      tokens.fail(ErrorKind::kCorrupt, "unexpected '" + std::string(token) + "' in the hierarchy");
    }
  }
  tokens.expect("MOTION");
  tokens.expect("Frames:");
  const long long frames = tokens.integer("the frame count");
  tokens.expect("Frame");
  tokens.expect("Time:");
  bvh.frameTime = tokens.number("the frame time");
  if (!(bvh.frameTime > 0.0)) tokens.fail(ErrorKind::kInvalid, "frame time must be positive");
  if (frames < 0) tokens.fail(ErrorKind::kCorrupt, "negative frame count");
  // Every value takes at least two bytes ("0 "): refuse counts the file cannot hold.
  const long long values = frames * static_cast<long long>(bvh.channelCount);
  if (frames > static_cast<long long>(tokens.bytesLeft()) ||
      values > static_cast<long long>(tokens.bytesLeft() / 2 + 1)) {
    tokens.fail(ErrorKind::kTruncated, "the motion announces " + std::to_string(frames) +
                                           " frames, more than the file holds");
  }
  bvh.frames.resize(static_cast<size_t>(frames));
  for (auto& frame : bvh.frames) {
    frame.resize(static_cast<size_t>(bvh.channelCount));
    for (double& value : frame) value = tokens.number("a channel value");
  }
  if (!tokens.atEnd()) tokens.fail(ErrorKind::kCorrupt, "values after the last frame");
  return bvh;
}

BvhDocument readBvh(const std::filesystem::path& file) {
  return parseBvh(readTextFile(file, kMaxBvhBytes), file.string());
}

std::vector<Eigen::Isometry3d> bvhJointTransforms(const BvhDocument& bvh, int frame) {
  if (frame < 0 || frame >= static_cast<int>(bvh.frames.size())) {
    throw std::out_of_range("BVH: frame " + std::to_string(frame) + " out of range");
  }
  const std::vector<double>& values = bvh.frames[frame];
  std::vector<Eigen::Isometry3d> world(bvh.joints.size());
  for (size_t i = 0; i < bvh.joints.size(); ++i) {
    const BvhJoint& joint = bvh.joints[i];
    Eigen::Vector3d translation = joint.offset;
    Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
    for (size_t k = 0; k < joint.channels.size(); ++k) {
      const double v = values[joint.firstChannel + k];
      const double angle = v / kDegreesPerRadian;
      switch (joint.channels[k]) {
        case BvhChannel::kXposition:
          translation.x() += v;
          break;
        case BvhChannel::kYposition:
          translation.y() += v;
          break;
        case BvhChannel::kZposition:
          translation.z() += v;
          break;
        case BvhChannel::kXrotation:
          rotation =
              rotation * Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitX()).toRotationMatrix();
          break;
        case BvhChannel::kYrotation:
          rotation =
              rotation * Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitY()).toRotationMatrix();
          break;
        case BvhChannel::kZrotation:
          rotation =
              rotation * Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()).toRotationMatrix();
          break;
      }
    }
    Eigen::Isometry3d local = Eigen::Isometry3d::Identity();
    local.translation() = translation;
    local.linear() = rotation;
    world[i] = joint.parent < 0 ? local : world[joint.parent] * local;
  }
  return world;
}

std::vector<Eigen::Vector3d> bvhJointPositions(const BvhDocument& bvh, int frame) {
  const std::vector<Eigen::Isometry3d> world = bvhJointTransforms(bvh, frame);
  std::vector<Eigen::Vector3d> positions(world.size());
  for (size_t i = 0; i < world.size(); ++i) positions[i] = world[i].translation();
  return positions;
}

}  // namespace skelfit
