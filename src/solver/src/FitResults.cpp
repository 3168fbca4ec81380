#include "skelfit/solver/FitResults.h"

#include <cmath>
#include <limits>

namespace skelfit {

ProjectResults makeProjectResults(const MarkerTrial& trial, const LocalResult& local,
                                  const GlobalResult* global,
                                  const std::vector<GlobalMarker>* markers) {
  ProjectResults results;
  results.stage = global ? "global" : "local";
  const SkeletonTemplate& fitted = global ? global->skeleton : local.adjustment.skeleton;
  results.skeleton = fitted;
  for (const Articulation& a : fitted.articulations()) {
    if (a.parent < 0) continue;
    const std::string name = fitted.articulation(a.parent).name + "-" + a.name;
    BoneLengthRecord bone;
    bone.length = a.lengthScale * a.restTranslation.norm();
    if (global) {
      const auto sd = global->boneLengthSd.find(name);
      if (sd != global->boneLengthSd.end()) bone.standardDeviation = sd->second;
    }
    results.bones[name] = bone;
  }
  for (const JointEstimate& j : local.joints) {
    JointRecord record;
    record.coverage = j.coverage;
    if (j.estimated()) {
      record.precision = j.precision;
      record.rmsSpread = j.rmsSpread;
      record.arcDegrees = j.arcDegrees;
    }
    record.hinge = j.hinge;
    results.joints[j.name] = record;
  }
  // After the global stage, a joint's precision is the whole fit's (none where the prior places
  // it) and its coverage the share of frames the fit posed; the spread and arc stay the local
  // estimate's.
  if (global) {
    const double coverage = global->posedShare();
    for (auto& [name, record] : results.joints) {
      const GlobalResult::JointOffset* joint = global->jointOffset(name);
      record.precision = joint ? joint->precision : std::numeric_limits<double>::quiet_NaN();
      record.coverage = coverage;
    }
  }
  if (global && markers) {
    results.residualRms = global->rms;
    for (size_t k = 0; k < markers->size() && k < global->markerRms.size(); ++k) {
      results.markerRms[trial.labels().at((*markers)[k].trialMarker)] = global->markerRms[k];
    }
  }
  return results;
}

LabUpAxis detectLabUp(const std::vector<Pose>& poses, const std::vector<std::uint8_t>& posed) {
  Eigen::Vector3d up = Eigen::Vector3d::Zero();
  for (size_t f = 0; f < poses.size() && f < posed.size(); ++f) {
    if (posed[f]) up += poses[f].rootOrientation * Eigen::Vector3d::UnitY();
  }
  return std::abs(up.y()) > std::abs(up.z()) ? LabUpAxis::kY : LabUpAxis::kZ;
}

}  // namespace skelfit
