#include "skelfit/app/document/TemplateEditing.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <functional>
#include <vector>

#include "skelfit/core/Error.h"

namespace skelfit::app {

namespace {

[[noreturn]] void refuse(const std::string& problem) {
  throw InputError(ErrorKind::kInvalid, "", problem);
}

void checkIndex(const SkeletonTemplate& skeleton, int index) {
  if (index < 0 || index >= skeleton.articulationCount()) refuse("no such articulation");
}

// Template files take names without spaces or control characters.
bool isPlainName(const std::string& name) {
  return std::none_of(name.begin(), name.end(),
                      [](unsigned char c) { return std::isspace(c) != 0 || std::iscntrl(c) != 0; });
}

void checkName(const SkeletonTemplate& skeleton, const std::string& name, int except) {
  if (name.empty()) refuse("an articulation needs a name");
  if (!isPlainName(name)) refuse("'" + name + "': names cannot contain spaces");
  const int other = skeleton.find(name);
  if (other >= 0 && other != except) refuse("an articulation is already named '" + name + "'");
}

// A template from articulations whose parent indices refer to the same vector (in any order with
// a single root): stored parents-first by a depth-first walk that keeps the siblings' order.
// Articulations not reached from the root are dropped. Checked as a whole before it is returned.
SkeletonTemplate storedParentsFirst(const std::string& name,
                                    const std::vector<Articulation>& articulations) {
  std::vector<std::vector<int>> children(articulations.size());
  int root = -1;
  for (size_t i = 0; i < articulations.size(); ++i) {
    const int parent = articulations[i].parent;
    if (parent < 0) {
      root = static_cast<int>(i);
    } else {
      children[static_cast<size_t>(parent)].push_back(static_cast<int>(i));
    }
  }
  SkeletonTemplate result;
  result.setName(name);
  if (root < 0) refuse("the template has no root");
  std::vector<int> newIndex(articulations.size(), -1);
  std::function<void(int)> visit = [&](int old) {
    Articulation copy = articulations[static_cast<size_t>(old)];
    copy.parent = copy.parent < 0 ? -1 : newIndex[static_cast<size_t>(copy.parent)];
    newIndex[static_cast<size_t>(old)] = result.addArticulation(std::move(copy));
    for (int child : children[static_cast<size_t>(old)]) visit(child);
  };
  visit(root);
  std::string why;
  if (!result.isValid(&why)) refuse(why);
  return result;
}

void checkDof(const Articulation& articulation, int except, const Dof& value) {
  if (value.name.empty()) refuse("a DOF needs a name");
  if (!isPlainName(value.name)) refuse("'" + value.name + "': names cannot contain spaces");
  for (size_t k = 0; k < articulation.dofs.size(); ++k) {
    if (static_cast<int>(k) != except && articulation.dofs[k].name == value.name) {
      refuse("articulation '" + articulation.name + "' already has a DOF named '" + value.name +
             "'");
    }
  }
  const double norm = value.axis.norm();
  if (!std::isfinite(norm) || norm < 1e-9) refuse("DOF '" + value.name + "' needs a non-zero axis");
  if (std::isnan(value.lowerLimit) || std::isnan(value.upperLimit) ||
      !(value.lowerLimit <= value.upperLimit)) {
    refuse("DOF '" + value.name + "': the lower limit must not exceed the upper limit");
  }
  if (!std::isfinite(value.restValue)) refuse("DOF '" + value.name + "' needs a finite rest value");
  if (value.restValue < value.lowerLimit || value.restValue > value.upperLimit) {
    refuse("DOF '" + value.name + "': the rest value must lie within the limits");
  }
}

// Template files require mirrors to have as many DOFs as each other.
void checkMirrorDofs(const SkeletonTemplate& skeleton, int index) {
  const Articulation& a = skeleton.articulation(index);
  const int mirror = skeleton.find(a.symmetricWith);
  if (mirror < 0) return;
  const Articulation& other = skeleton.articulation(mirror);
  if (other.dofs.size() != a.dofs.size()) {
    refuse("'" + a.name + "' would have " + std::to_string(a.dofs.size()) +
           " DOFs and its mirror '" + other.name + "' " + std::to_string(other.dofs.size()) +
           ": mirrors need the same DOFs (unpair them first)");
  }
}

}  // namespace

std::vector<int> subtreeOf(const SkeletonTemplate& skeleton, int index) {
  std::vector<int> members{index};
  // Parents-first storage: one pass in order finds every descendant.
  std::vector<char> inside(static_cast<size_t>(skeleton.articulationCount()), 0);
  inside[static_cast<size_t>(index)] = 1;
  for (int i = index + 1; i < skeleton.articulationCount(); ++i) {
    const int parent = skeleton.articulation(i).parent;
    if (parent >= 0 && inside[static_cast<size_t>(parent)]) {
      inside[static_cast<size_t>(i)] = 1;
      members.push_back(i);
    }
  }
  return members;
}

SkeletonTemplate withChildArticulation(const SkeletonTemplate& skeleton, int parent,
                                       const std::string& name) {
  checkIndex(skeleton, parent);
  checkName(skeleton, name, -1);
  SkeletonTemplate result = skeleton;
  Articulation articulation;
  articulation.name = name;
  articulation.parent = parent;
  result.addArticulation(std::move(articulation));
  return result;
}

SkeletonTemplate withoutArticulation(const SkeletonTemplate& skeleton, int index) {
  checkIndex(skeleton, index);
  if (skeleton.articulation(index).parent < 0) refuse("the root articulation cannot be removed");
  const std::vector<int> removed = subtreeOf(skeleton, index);
  std::vector<char> gone(static_cast<size_t>(skeleton.articulationCount()), 0);
  for (int i : removed) gone[static_cast<size_t>(i)] = 1;
  std::vector<Articulation> kept;
  std::vector<int> newIndex(gone.size(), -1);
  for (int i = 0; i < skeleton.articulationCount(); ++i) {
    if (gone[static_cast<size_t>(i)]) continue;
    Articulation copy = skeleton.articulation(i);
    if (copy.parent >= 0) copy.parent = newIndex[static_cast<size_t>(copy.parent)];
    const int mirror = skeleton.find(copy.symmetricWith);
    if (mirror >= 0 && gone[static_cast<size_t>(mirror)]) copy.symmetricWith.clear();
    newIndex[static_cast<size_t>(i)] = static_cast<int>(kept.size());
    kept.push_back(std::move(copy));
  }
  return storedParentsFirst(skeleton.name(), kept);
}

SkeletonTemplate withArticulationName(const SkeletonTemplate& skeleton, int index,
                                      const std::string& name) {
  checkIndex(skeleton, index);
  checkName(skeleton, name, index);
  const std::string old = skeleton.articulation(index).name;
  SkeletonTemplate result = skeleton;
  for (int i = 0; i < result.articulationCount(); ++i) {
    if (result.articulation(i).symmetricWith == old) result.articulation(i).symmetricWith = name;
  }
  result.articulation(index).name = name;
  return result;
}

SkeletonTemplate withParent(const SkeletonTemplate& skeleton, int index, int parent) {
  checkIndex(skeleton, index);
  checkIndex(skeleton, parent);
  const Articulation& moved = skeleton.articulation(index);
  if (moved.parent < 0) refuse("the root articulation cannot be moved");
  if (moved.parent == parent) refuse("'" + moved.name + "' is already under that parent");
  for (int member : subtreeOf(skeleton, index)) {
    if (member == parent) {
      refuse("'" + moved.name + "' cannot go under '" + skeleton.articulation(parent).name +
             "': that is inside its own subtree");
    }
  }
  std::vector<Articulation> articulations = skeleton.articulations();
  articulations[static_cast<size_t>(index)].parent = parent;
  return storedParentsFirst(skeleton.name(), articulations);
}

SkeletonTemplate withRestTranslation(const SkeletonTemplate& skeleton, int index,
                                     const Eigen::Vector3d& translation) {
  checkIndex(skeleton, index);
  if (!translation.allFinite()) refuse("the rest translation must be finite");
  SkeletonTemplate result = skeleton;
  result.articulation(index).restTranslation = translation;
  return result;
}

SkeletonTemplate withRestRotation(const SkeletonTemplate& skeleton, int index,
                                  const Eigen::Quaterniond& rotation) {
  checkIndex(skeleton, index);
  const double norm = rotation.norm();
  if (!rotation.coeffs().allFinite() || !(norm > 1e-9)) {
    refuse("the rest rotation must be a finite, non-zero quaternion");
  }
  SkeletonTemplate result = skeleton;
  result.articulation(index).restRotation = rotation.normalized();
  return result;
}

Eigen::Vector3d restRotationAngles(const Eigen::Quaterniond& rotation) {
  // eulerAngles(2, 1, 0) gives (z, y, x) with R = Rz Ry Rx.
  const Eigen::Vector3d zyx = rotation.toRotationMatrix().eulerAngles(2, 1, 0);
  return {zyx[2], zyx[1], zyx[0]};
}

Eigen::Quaterniond rotationFromAngles(const Eigen::Vector3d& angles) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(angles.z(), Eigen::Vector3d::UnitZ()) *
                            Eigen::AngleAxisd(angles.y(), Eigen::Vector3d::UnitY()) *
                            Eigen::AngleAxisd(angles.x(), Eigen::Vector3d::UnitX()));
}

SkeletonTemplate withDof(const SkeletonTemplate& skeleton, int index, int dof, const Dof& value) {
  checkIndex(skeleton, index);
  const Articulation& articulation = skeleton.articulation(index);
  if (dof < 0 || dof >= static_cast<int>(articulation.dofs.size())) refuse("no such DOF");
  checkDof(articulation, dof, value);
  SkeletonTemplate result = skeleton;
  Dof& target = result.articulation(index).dofs[static_cast<size_t>(dof)];
  target = value;
  target.axis.normalize();
  return result;
}

SkeletonTemplate withAddedDof(const SkeletonTemplate& skeleton, int index, const Dof& value) {
  checkIndex(skeleton, index);
  checkDof(skeleton.articulation(index), -1, value);
  SkeletonTemplate result = skeleton;
  result.articulation(index).dofs.push_back(value);
  result.articulation(index).dofs.back().axis.normalize();
  checkMirrorDofs(result, index);
  return result;
}

SkeletonTemplate withoutDof(const SkeletonTemplate& skeleton, int index, int dof) {
  checkIndex(skeleton, index);
  const Articulation& articulation = skeleton.articulation(index);
  if (dof < 0 || dof >= static_cast<int>(articulation.dofs.size())) refuse("no such DOF");
  SkeletonTemplate result = skeleton;
  auto& dofs = result.articulation(index).dofs;
  dofs.erase(dofs.begin() + dof);
  checkMirrorDofs(result, index);
  return result;
}

SkeletonTemplate withSymmetricPartner(const SkeletonTemplate& skeleton, int index,
                                      const std::string& partner) {
  checkIndex(skeleton, index);
  const int mirror = partner.empty() ? -1 : skeleton.find(partner);
  if (!partner.empty() && mirror < 0) refuse("no articulation is named '" + partner + "'");
  if (mirror == index) refuse("an articulation cannot be its own mirror");
  SkeletonTemplate result = skeleton;
  auto unpair = [&result](int i) {
    Articulation& a = result.articulation(i);
    const int old = result.find(a.symmetricWith);
    if (old >= 0 && result.articulation(old).symmetricWith == a.name) {
      result.articulation(old).symmetricWith.clear();
    }
    a.symmetricWith.clear();
  };
  unpair(index);
  if (mirror >= 0) {
    unpair(mirror);
    result.articulation(index).symmetricWith = result.articulation(mirror).name;
    result.articulation(mirror).symmetricWith = result.articulation(index).name;
    checkMirrorDofs(result, index);
  }
  return result;
}

}  // namespace skelfit::app
