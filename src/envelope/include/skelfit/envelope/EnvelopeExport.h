#pragma once
// Writing envelopes: the rest mesh as OBJ, PLY or STL, and the rigged, animated envelope with
// its skeleton as glTF 2.0 binary (.glb).
//
// glTF conventions. glTF is Y up, metres, and an asset faces +Z. The rest mesh and the bind pose
// are the skeleton's rest frame (the humanoid template's: Y up, Z forward, X to the actor's
// left), which already matches, converted from mm to m. Poses are in the lab; a Z-up lab (the
// gym's, most C3D labs') is turned into glTF's Y up by the rotation
//
//   (x, y, z)_lab -> (x, z, -y)_glTF   (-90 degrees about X),
//
// a Y-up lab is taken as is. The rotation is folded into the root joint's animated transform, so
// every joint node keeps the skeleton's local transforms: translation p_i t_i (m) and rotation
// R_i Rot(a_0, q_0) ... Rot(a_k, q_k); the root joint's translation is the root position.

#include <filesystem>
#include <vector>

#include "skelfit/core/SkeletonTemplate.h"
#include "skelfit/envelope/Envelope.h"

namespace skelfit::envelope {

/// Writes the rest-pose mesh (mm, the skeleton's rest frame) by extension: .obj (vertices,
/// normals, faces), .ply (binary little-endian) or .stl (binary), case-insensitive. The file is
/// written atomically. Throws InputError: kUnsupported for other extensions, kIo when it cannot
/// be written.
void writeMesh(const Envelope& envelope, const std::filesystem::path& file);

/// Which lab axis is up in the poses given to writeGlb.
enum class LabUpAxis { kZ, kY };

/// Writes the envelope, its skeleton and an animation as glTF 2.0 binary: one node per
/// articulation (named after it, in the skeleton's hierarchy), a mesh node skinned to them
/// (inverse bind matrices, JOINTS_0 / WEIGHTS_0), and, when poses are given, one animation with
/// a rotation channel per joint and a translation channel for the root, sampled at `rate` Hz
/// (linear interpolation). Throws InputError: kInvalid for a skeleton other than the envelope's,
/// poses of the wrong size or a non-positive rate; kIo when the file cannot be written.
void writeGlb(const Envelope& envelope, const SkeletonTemplate& skeleton,
              const std::vector<Pose>& poses, double rate, const std::filesystem::path& file,
              LabUpAxis labUp = LabUpAxis::kZ);

}  // namespace skelfit::envelope
