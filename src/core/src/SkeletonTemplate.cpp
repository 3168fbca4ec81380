#include "skelfit/core/SkeletonTemplate.h"

#include <cmath>
#include <set>
#include <sstream>

#include "skelfit/core/Error.h"

namespace skelfit {
namespace {

// A norm this near 1 is unit to rounding: normalising it again could change its last bits.
constexpr double kUnitTolerance = 1e-14;

}  // namespace

int SkeletonTemplate::find(const std::string& name) const {
  for (size_t i = 0; i < articulations_.size(); ++i) {
    if (articulations_[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

std::vector<int> SkeletonTemplate::children(int index) const {
  std::vector<int> out;
  for (size_t i = 0; i < articulations_.size(); ++i) {
    if (articulations_[i].parent == index) out.push_back(static_cast<int>(i));
  }
  return out;
}

int SkeletonTemplate::dofCount() const {
  int count = 0;
  for (const auto& a : articulations_) count += static_cast<int>(a.dofs.size());
  return count;
}

int SkeletonTemplate::dofOffset(int index) const {
  int offset = 0;
  for (int i = 0; i < index; ++i) offset += static_cast<int>(articulations_.at(i).dofs.size());
  return offset;
}

int SkeletonTemplate::addArticulation(Articulation articulation) {
  auto fail = [&](const std::string& why) {
    throw InputError(ErrorKind::kInvalid, "",
                     "articulation '" + articulation.name + "': " + why);
  };
  if (articulation.name.empty()) fail("empty name");
  if (find(articulation.name) >= 0) fail("duplicate articulation name");
  if (articulations_.empty()) {
    if (articulation.parent != -1) fail("the first articulation must be the root");
  } else if (articulation.parent < 0 ||
             articulation.parent >= static_cast<int>(articulations_.size())) {
    fail("unknown parent");
  }
  for (auto& dof : articulation.dofs) {
    const double norm = dof.axis.norm();
    if (!std::isfinite(norm) || norm < 1e-9) fail("DOF '" + dof.name + "' has a zero axis");
    // Unit to rounding already (a fitted axis, a file written from one): kept bit for bit, so
    // that a skeleton written and read back is the same skeleton (its digest too).
    if (std::abs(norm - 1.0) > kUnitTolerance) dof.axis /= norm;
    if (!(dof.lowerLimit <= dof.upperLimit)) fail("DOF '" + dof.name + "' has lower > upper");
  }
  if (!(articulation.lengthScale > 0.0) || !std::isfinite(articulation.lengthScale)) {
    fail("length scale must be positive");
  }
  if (std::abs(articulation.restRotation.norm() - 1.0) > kUnitTolerance) {
    articulation.restRotation.normalize();
  }
  articulations_.push_back(std::move(articulation));
  return static_cast<int>(articulations_.size()) - 1;
}

bool SkeletonTemplate::isValid(std::string* why) const {
  auto fail = [&](const std::string& message) {
    if (why) *why = message;
    return false;
  };
  if (articulations_.empty()) return fail("the template has no articulation");
  std::set<std::string> names, labels;
  for (size_t i = 0; i < articulations_.size(); ++i) {
    const Articulation& a = articulations_[i];
    if (!names.insert(a.name).second) return fail("duplicate articulation name '" + a.name + "'");
    if (i == 0 && a.parent != -1) return fail("the first articulation must be the root");
    if (i > 0 && (a.parent < 0 || a.parent >= static_cast<int>(i))) {
      return fail("articulation '" + a.name + "' has an unknown parent or a cycle");
    }
    for (const Dof& dof : a.dofs) {
      if (std::abs(dof.axis.norm() - 1.0) > 1e-6) {
        return fail("articulation '" + a.name + "': DOF '" + dof.name + "' axis is not unit");
      }
      if (!(dof.lowerLimit <= dof.upperLimit)) {
        return fail("articulation '" + a.name + "': DOF '" + dof.name + "' has lower > upper");
      }
    }
    if (!a.symmetricWith.empty()) {
      const int mirror = find(a.symmetricWith);
      if (mirror < 0) {
        return fail("articulation '" + a.name + "' is symmetric with unknown '" + a.symmetricWith +
                    "'");
      }
      if (articulations_[mirror].symmetricWith != a.name) {
        return fail("symmetric pair '" + a.name + "'/'" + a.symmetricWith + "' is not mutual");
      }
    }
    for (const MarkerAttachment& m : a.markers) {
      if (!labels.insert(m.label).second) {
        return fail("marker '" + m.label + "' is attached to more than one segment");
      }
      if (!(m.weight >= 0.0) || !std::isfinite(m.weight)) {
        return fail("marker '" + m.label + "' has a negative or non-finite weight");
      }
    }
  }
  return true;
}

int SkeletonTemplate::segmentOfMarker(const std::string& label) const {
  for (size_t i = 0; i < articulations_.size(); ++i) {
    for (const auto& m : articulations_[i].markers) {
      if (m.label == label) return static_cast<int>(i);
    }
  }
  return -1;
}

std::vector<double> SkeletonTemplate::restDofValues() const {
  std::vector<double> values;
  values.reserve(dofCount());
  for (const auto& a : articulations_) {
    for (const auto& d : a.dofs) values.push_back(d.restValue);
  }
  return values;
}

Eigen::Isometry3d localTransform(const Articulation& articulation, const double* dofValues) {
  Eigen::Isometry3d transform = Eigen::Isometry3d::Identity();
  transform.translation() = articulation.lengthScale * articulation.restTranslation;
  Eigen::Matrix3d rotation = articulation.restRotation.toRotationMatrix();
  for (size_t k = 0; k < articulation.dofs.size(); ++k) {
    rotation = rotation * Eigen::AngleAxisd(dofValues[k], articulation.dofs[k].axis).toRotationMatrix();
  }
  transform.linear() = rotation;
  return transform;
}

void forwardKinematics(const SkeletonTemplate& skeleton, const Pose& pose,
                       std::vector<Eigen::Isometry3d>* segmentToLab) {
  const int n = skeleton.articulationCount();
  segmentToLab->resize(n);
  int offset = 0;
  for (int i = 0; i < n; ++i) {
    const Articulation& a = skeleton.articulation(i);
    const Eigen::Isometry3d local = localTransform(a, pose.dofValues.data() + offset);
    offset += static_cast<int>(a.dofs.size());
    if (a.parent < 0) {
      Eigen::Isometry3d root = Eigen::Isometry3d::Identity();
      root.translation() = pose.rootPosition;
      root.linear() = pose.rootOrientation.toRotationMatrix();
      (*segmentToLab)[i] = root * local;
    } else {
      (*segmentToLab)[i] = (*segmentToLab)[a.parent] * local;
    }
  }
}

std::vector<Eigen::Vector3d> jointPositions(const SkeletonTemplate& skeleton, const Pose& pose) {
  std::vector<Eigen::Isometry3d> transforms;
  forwardKinematics(skeleton, pose, &transforms);
  std::vector<Eigen::Vector3d> joints(transforms.size());
  for (size_t i = 0; i < transforms.size(); ++i) joints[i] = transforms[i].translation();
  return joints;
}

}  // namespace skelfit
