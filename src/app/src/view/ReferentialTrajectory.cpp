#include "skelfit/app/view/ReferentialTrajectory.h"

#include <algorithm>
#include <cmath>

#include "skelfit/app/document/Document.h"
#include "skelfit/app/jobs/FitSolution.h"

namespace skelfit::app {

namespace {

// The local stage's floor on a referential point's weight.
constexpr double kMinPointWeight = 1e-3;

}  // namespace

std::optional<Eigen::Isometry3d> ReferentialTrajectory::poseAt(int frame) const {
  if (frame < 0 || frame >= referential.frameCount() || !referential.has(frame)) return {};
  return referential.labFromSegment(frame);
}

std::vector<Eigen::Vector3d> ReferentialTrajectory::placedAt(int frame) const {
  const std::optional<Eigen::Isometry3d> pose = poseAt(frame);
  if (!pose) return {};
  std::vector<Eigen::Vector3d> placed;
  placed.reserve(local.size());
  for (const Eigen::Vector3d& p : local) placed.push_back(isKnown(p) ? *pose * p : p);
  return placed;
}

std::optional<ReferentialTrajectory> referentialTrajectory(const Document& document, int marker,
                                                           int segment, std::string* why) {
  auto fail = [why](const std::string& text) {
    if (why) *why = text;
    return std::nullopt;
  };
  if (!document.hasTrial() || !document.skeletonTemplate()) {
    return fail("no trial with a skeleton template is open");
  }
  const MarkerTrial& trial = *document.trial();
  const SkeletonTemplate& skeleton = *document.skeletonTemplate();
  if (marker < 0 || marker >= trial.markerCount()) return fail("no marker is selected");
  if (segment < 0 || segment >= skeleton.articulationCount()) return fail("no such segment");

  // The last fit's assignment when it was made on this template, else the document's.
  const std::shared_ptr<const FitSolution>& fit = document.fitSolution();
  const bool useFit = fit &&
                      static_cast<int>(fit->local.assignments.size()) == trial.markerCount() &&
                      static_cast<int>(fit->local.joints.size()) == skeleton.articulationCount();
  const double noisyFactor =
      useFit ? fit->request.local.noisyWeight : document.solverSettings().local.noisyWeight;
  std::vector<const Track*> tracks;
  std::vector<double> weights;
  std::vector<Track> markerTracks;
  std::vector<double> markerWeights;
  for (int m = 0; m < trial.markerCount(); ++m) {
    int s = document.segmentOfMarker(m);
    double weight = document.weightOfMarker(m);
    bool noisy = document.isMarkerNoisy(m);
    if (useFit) {
      const MarkerAssignment& assignment = fit->local.assignments[static_cast<size_t>(m)];
      s = assignment.segment;
      weight = assignment.weight;
      noisy = assignment.noisy;
    }
    if (s != segment || trial.seenCount(m) == 0) continue;
    Track track(static_cast<size_t>(trial.frameCount()));
    for (int f = 0; f < trial.frameCount(); ++f) track[f] = trial.position(f, m);
    markerTracks.push_back(std::move(track));
    markerWeights.push_back(std::max(weight * (noisy ? noisyFactor : 1.0), kMinPointWeight));
  }
  for (size_t i = 0; i < markerTracks.size(); ++i) {
    tracks.push_back(&markerTracks[i]);
    weights.push_back(markerWeights[i]);
  }
  if (tracks.size() < 3 && useFit) {
    std::vector<int> joints = {segment};
    for (int child : skeleton.children(segment)) joints.push_back(child);
    for (int joint : joints) {
      const JointEstimate& estimate = fit->local.joints[static_cast<size_t>(joint)];
      if (!estimate.estimated()) continue;
      tracks.push_back(&estimate.positions);
      weights.push_back(1.0);
    }
  }
  const std::string name = skeleton.articulation(segment).name;
  if (tracks.size() < 3) {
    return fail("segment " + name + " has fewer than three markers" +
                (useFit ? std::string(" and estimated joints") : std::string(" (fit it first)")));
  }

  ReferentialTrajectory result;
  result.marker = marker;
  result.segment = segment;
  std::string problem;
  if (!result.referential.calibrate(tracks, weights, &problem)) {
    return fail("segment " + name + ": " + problem);
  }
  result.local.assign(static_cast<size_t>(trial.frameCount()), unknownPosition());
  for (int f = 0; f < trial.frameCount(); ++f) {
    if (trial.isMissing(f, marker) || !result.referential.has(f)) continue;
    result.local[f] = result.referential.labFromSegment(f).inverse() * trial.position(f, marker);
  }

  if (useFit) {
    for (const JointEstimate& joint : fit->local.joints) {
      for (const JointDirection& direction : joint.directions) {
        if (direction.referential != segment) continue;
        for (const CentreFit& centre : direction.fits) {
          if (centre.marker != marker || !centre.fit.valid) continue;
          result.fit = centre.fit;
          result.joint = joint.articulation;
          result.jointLocal = direction.local;
          return result;
        }
      }
    }
  }
  return result;
}

}  // namespace skelfit::app
