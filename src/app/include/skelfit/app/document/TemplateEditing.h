#pragma once
// Edits of a skeleton template as pure functions: each returns the edited copy, or throws
// InputError (kInvalid) saying why the edit is refused (duplicate name, cycle, bad axis...). The
// studio's template panel wraps the result in an undo command; the functions know nothing of Qt.

#include <Eigen/Core>
#include <string>

#include "skelfit/core/SkeletonTemplate.h"

namespace skelfit::app {

/// Adds an articulation without DOFs at the parent's joint (zero rest translation) under
/// `parent`. Names (of articulations and DOFs) must be unique, not empty and without spaces, as
/// template files require.
SkeletonTemplate withChildArticulation(const SkeletonTemplate& skeleton, int parent,
                                       const std::string& name);

/// Removes an articulation and its whole subtree (with the markers riding on them); symmetric
/// partners of removed articulations lose their pairing. The root cannot be removed.
SkeletonTemplate withoutArticulation(const SkeletonTemplate& skeleton, int index);

/// Renames an articulation; symmetric partners follow the new name.
SkeletonTemplate withArticulationName(const SkeletonTemplate& skeleton, int index,
                                      const std::string& name);

/// Moves an articulation (with its subtree) under another parent. Refused for the root, for a
/// parent inside the moved subtree (a cycle) and when the parent does not change. The rest
/// translation and rotation keep their values (they are now relative to the new parent). The
/// articulations are stored again parents-first (depth first from the root), siblings in their
/// previous storage order.
SkeletonTemplate withParent(const SkeletonTemplate& skeleton, int index, int parent);

/// Sets the rest translation (mm, in the parent's frame); components must be finite.
SkeletonTemplate withRestTranslation(const SkeletonTemplate& skeleton, int index,
                                     const Eigen::Vector3d& translation);

/// Sets the rest rotation (normalised; a zero or non-finite quaternion is refused).
SkeletonTemplate withRestRotation(const SkeletonTemplate& skeleton, int index,
                                  const Eigen::Quaterniond& rotation);

/// The rest rotation as angles about the parent's X, then Y, then Z axes (radians): R = Rz Ry Rx.
Eigen::Vector3d restRotationAngles(const Eigen::Quaterniond& rotation);
/// The rotation of restRotationAngles() angles.
Eigen::Quaterniond rotationFromAngles(const Eigen::Vector3d& angles);

/// Replaces DOF `dof` of an articulation. The axis is normalised (a zero or non-finite axis is
/// refused), limits must be ordered with the rest value between them, the name not empty and
/// unique within the articulation.
SkeletonTemplate withDof(const SkeletonTemplate& skeleton, int index, int dof, const Dof& value);
/// Appends a DOF (checked as withDof()). Refused for an articulation with a mirror (template
/// files require mirrors to have the same number of DOFs), as is withoutDof().
SkeletonTemplate withAddedDof(const SkeletonTemplate& skeleton, int index, const Dof& value);
/// Removes DOF `dof` of an articulation.
SkeletonTemplate withoutDof(const SkeletonTemplate& skeleton, int index, int dof);

/// Pairs two articulations as mirrors of each other (both sides, dropping their previous
/// partners' pairing); an empty partner name removes the articulation's pairing. Refused when
/// the two have different numbers of DOFs.
SkeletonTemplate withSymmetricPartner(const SkeletonTemplate& skeleton, int index,
                                      const std::string& partner);

/// Articulation `index` and all its descendants.
std::vector<int> subtreeOf(const SkeletonTemplate& skeleton, int index);

}  // namespace skelfit::app
