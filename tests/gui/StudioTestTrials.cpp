#include "StudioTestTrials.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <vector>

#include "skelfit/core/MarkerSet.h"
#include "skelfit/core/Resources.h"
#include "skelfit/core/SkeletonTemplate.h"
#include "skelfit/core/TrialIO.h"

namespace skelfit::test {

MarkerTrial makeStudioTrial(const StudioTrialOptions& options) {
  SkeletonTemplate skeleton = loadTemplate("humanoid");
  const MarkerSet markerSet = loadMarkerSet("cmu41");

  std::vector<std::string> labels;
  for (const MarkerSetEntry& entry : markerSet.entries()) {
    labels.push_back(options.labelPrefix + entry.label);
  }
  MarkerTrial trial(labels, options.frames, options.rate);

  // Template frame (Y up, Z forward, X left) to lab (Z up, X forward, Y left).
  Eigen::Matrix3d templateToLab;
  templateToLab << 0, 0, 1,  //
      1, 0, 0,               //
      0, 1, 0;

  Pose pose;
  pose.dofValues = skeleton.restDofValues();
  std::vector<Eigen::Isometry3d> segmentToLab;
  for (int f = 0; f < options.frames; ++f) {
    const double t = f / options.rate;
    pose.rootPosition = Eigen::Vector3d(0.0, 950.0 + 15.0 * std::sin(4.0 * t), 200.0 * t);
    int dof = 0;
    for (const Articulation& articulation : skeleton.articulations()) {
      for (const Dof& d : articulation.dofs) {
        const double lower = std::isfinite(d.lowerLimit) ? d.lowerLimit : -0.5;
        const double upper = std::isfinite(d.upperLimit) ? d.upperLimit : 0.5;
        const double swing = 0.25 * (upper - lower) * std::sin(1.7 * t + 0.9 * dof);
        pose.dofValues[dof] = std::clamp(d.restValue + swing, lower, upper);
        ++dof;
      }
    }
    forwardKinematics(skeleton, pose, &segmentToLab);
    for (int m = 0; m < markerSet.size(); ++m) {
      const MarkerSetEntry& entry = markerSet.entries()[m];
      const int segment = skeleton.find(entry.segment);
      if (segment < 0 || !entry.localPosition) continue;
      if (m == options.gapMarker && f >= options.gapBegin && f < options.gapEnd) continue;
      const Eigen::Vector3d inTemplate = segmentToLab[segment] * *entry.localPosition;
      trial.setPosition(f, m, templateToLab * inTemplate);
    }
  }
  return trial;
}

std::vector<StudioRigidSet> studioTrialRigidSets(const StudioTrialOptions& options) {
  const SkeletonTemplate skeleton = loadTemplate("humanoid");
  const MarkerSet markerSet = loadMarkerSet("cmu41");
  std::vector<StudioRigidSet> sets;  // in order of first mention
  auto join = [&](int segment, const std::string& label) {
    const std::string& name = skeleton.articulation(segment).name;
    const auto found = std::find_if(sets.begin(), sets.end(),
                                    [&name](const StudioRigidSet& s) { return s.segment == name; });
    if (found == sets.end()) {
      sets.push_back({name, {label}});
    } else {
      found->labels.push_back(label);
    }
  };
  for (const MarkerSetEntry& entry : markerSet.entries()) {
    const int segment = skeleton.find(entry.segment);
    if (segment < 0 || !entry.localPosition) continue;
    join(segment, options.labelPrefix + entry.label);
  }
  // A marker on the axis of a hinge below its segment keeps its distances to the child's markers
  // too: it belongs to the child's set as well.
  for (const MarkerSetEntry& entry : markerSet.entries()) {
    const int segment = skeleton.find(entry.segment);
    if (segment < 0 || !entry.localPosition) continue;
    for (int child : skeleton.children(segment)) {
      const Articulation& hinge = skeleton.articulation(child);
      if (hinge.dofs.size() != 1) continue;
      const Eigen::Vector3d axis = hinge.restRotation * hinge.dofs[0].axis;
      const Eigen::Vector3d offset = *entry.localPosition - hinge.restTranslation;
      if ((offset - offset.dot(axis) * axis).norm() < 0.5) {
        join(child, options.labelPrefix + entry.label);
      }
    }
  }
  return sets;
}

void writeStudioTrial(const std::filesystem::path& file, const StudioTrialOptions& options) {
  writeC3d(makeStudioTrial(options), file);
}

GymOptions studioGymOptions() {
  GymOptions options;
  options.seed = 31;
  options.durationSeconds = 8.0;
  options.rate = 60.0;
  options.noiseMm = 0.3;
  return options;
}

GymTrial writeStudioGym(const std::filesystem::path& file, const GymOptions& options) {
  GymTrial gym = generateGym(options);
  writeC3d(gym.trial, file);
  return gym;
}

}  // namespace skelfit::test
