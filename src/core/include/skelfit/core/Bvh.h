#pragma once
// Biovision hierarchy (BVH) export of a fitted skeleton's motion, and a reader for checking it.
//
// The BVH hierarchy is the template's: one JOINT per articulation, with the template's names.
// A BVH joint frame is the articulation's segment frame, so for every articulation i
//
//   OFFSET_i   = u * p_i t_i                        (fitted bone, in the parent's frame)
//   R_i        = R_rest,i * Rot(a_0, q_0) * ... * Rot(a_k, q_k)   (the local rotation D_i)
//   End Site   = u * p_i e_i                        (Articulation::endSite, leaves only)
//
// with u the unit conversion from mm. The offsets are in the template's own frames (the
// humanoid's is Y up, Z forward), so the BVH rest pose is the template's rest pose. The root
// carries the lab pose and the change of frame C from the lab to the BVH world (Y up):
//
//   root position = u * C * (Pose::rootPosition + R_o * p_0 t_0),   root OFFSET = 0
//   root rotation = C * R_o * R_0,   R_o = Pose::rootOrientation
//
// with C = Rot(X, -90 deg), (x, y, z) -> (x, z, -y), for a Z-up lab and C = I for a Y-up lab.
// Every rotation is written as Z, X, Y Euler angles in degrees (CHANNELS ... Zrotation
// Xrotation Yrotation), meaning R = Rz(z) * Rx(x) * Ry(y): with
//
//   R(2,1) = sin x,   R(2,0) = -cos x sin y,   R(2,2) = cos x cos y,
//   R(0,1) = -sin z cos x,   R(1,1) = cos z cos x,
//
// x = atan2(R21, hypot(R01, R11)), y = atan2(-R20, R22), and z from Rz(z) = R Ry(-y) Rx(-x)
// (robust near the lock); at gimbal lock (cos x = 0) only z +- y is defined and y keeps its
// previous value (0 for the first frame). Of the two
// equivalent triples (z, x, y) and (z + 180, 180 - x, y + 180) the one nearest the previous
// frame is written, each angle unwrapped by whole turns, so the channels are continuous. The
// decomposition is exact for any template with any DOF axes: BVH forward kinematics,
//
//   W_root = T(OFFSET_0 + position) * R_0,   W_i = W_parent(i) * T(OFFSET_i) * R_i,
//
// reproduces the template's joint positions (C * lab position * u) to rounding of the printed
// digits.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "skelfit/core/SkeletonTemplate.h"

namespace skelfit {

/// Length unit of a BVH file.
enum class BvhUnits { kMillimetres, kCentimetres, kMetres };

/// Which lab axis points up in the poses given to writeBvh (BVH itself is Y up).
enum class LabUpAxis { kZ, kY };

/// How writeBvh encodes a motion.
struct BvhOptions {
  BvhUnits units = BvhUnits::kCentimetres;
  LabUpAxis labUp = LabUpAxis::kZ;
  /// Digits after the decimal point of offsets, positions and angles (degrees).
  int decimals = 6;

  /// False, and why, when the options cannot be used.
  bool isValid(std::string* why) const;
};

/// Millimetres per unit (1, 10 or 1000).
double millimetresPerUnit(BvhUnits units);

/// The rotation C from lab coordinates to the BVH world (Y up).
Eigen::Matrix3d labToBvhRotation(LabUpAxis labUp);

/// Euler angles (radians) of R = Rz(z) * Rx(x) * Ry(y), as (z, x, y). When `previous` is given,
/// the equivalent triple nearest to it (angles unwrapped by whole turns) is returned.
Eigen::Vector3d eulerZxy(const Eigen::Matrix3d& rotation,
                         const std::optional<Eigen::Vector3d>& previous = std::nullopt);
/// Rz(z) * Rx(x) * Ry(y) for angles (z, x, y) in radians.
Eigen::Matrix3d rotationZxy(const Eigen::Vector3d& angles);

/// The BVH text of a motion of a fitted template: one frame per pose, `rate` frames per second.
/// Throws std::invalid_argument for a pose whose DOF count does not match the template, a
/// non-finite value, a non-positive rate or invalid options.
std::string bvhText(const SkeletonTemplate& fitted, const std::vector<Pose>& poses, double rate,
                    const BvhOptions& options = {});

/// Writes bvhText(...) to a file atomically (the previous file survives a failed write).
void writeBvh(const SkeletonTemplate& fitted, const std::vector<Pose>& poses, double rate,
              const BvhOptions& options, const std::filesystem::path& file);

/// One channel of a BVH joint.
enum class BvhChannel { kXposition, kYposition, kZposition, kXrotation, kYrotation, kZrotation };

/// A joint of a BVH hierarchy, stored parents first.
struct BvhJoint {
  std::string name;
  int parent = -1;
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();  ///< file units
  std::vector<BvhChannel> channels;
  std::optional<Eigen::Vector3d> endSite;  ///< End Site offset, file units
  int firstChannel = 0;                    ///< index of its first value in a frame
};

/// A parsed BVH file.
struct BvhDocument {
  std::vector<BvhJoint> joints;
  double frameTime = 0.0;  ///< seconds
  int channelCount = 0;
  std::vector<std::vector<double>> frames;  ///< per frame, channelCount values (degrees, units)

  /// Index of the joint with this name, or -1.
  int find(const std::string& name) const;
};

/// Parses BVH text; `source` names it in errors. Throws InputError (kCorrupt, kTruncated,
/// kInvalid, kUnsupported) naming the problem.
BvhDocument parseBvh(const std::string& text, const std::string& source);
/// Reads a BVH file (InputError kIo when it cannot be read).
BvhDocument readBvh(const std::filesystem::path& file);

/// World transforms of every joint in one frame (file units, BVH world): rotations applied in
/// the order the channels are listed, root translation = OFFSET + position channels.
std::vector<Eigen::Isometry3d> bvhJointTransforms(const BvhDocument& bvh, int frame);
/// World positions of every joint in one frame (file units, BVH world).
std::vector<Eigen::Vector3d> bvhJointPositions(const BvhDocument& bvh, int frame);

}  // namespace skelfit
