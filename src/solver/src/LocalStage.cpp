#include "skelfit/solver/LocalStage.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "skelfit/core/Error.h"
#include "skelfit/core/JsonDocument.h"
#include "skelfit/solver/Faults.h"

namespace skelfit {

// ---------------------------------------------------------------------------------------------
// Settings

bool LocalSettings::isValid(std::string* why) const {
  auto fail = [&](const std::string& message) {
    if (why) *why = message;
    return false;
  };
  std::string inner;
  if (!spread.isValid(&inner)) return fail("spread: " + inner);
  if (!(threshold > 0.0) || !std::isfinite(threshold)) return fail("threshold must be positive");
  if (expectedSetCount < 0) return fail("expectedSetCount must be >= 0");
  if (minSetSize < 1) return fail("minSetSize must be >= 1");
  if (!(centreOutlierMm > 0.0)) return fail("centreOutlierMm must be positive");
  if (!(maxAxisDeviation > 0.0 && maxAxisDeviation <= 90.0)) {
    return fail("maxAxisDeviation must be within (0, 90]");
  }
  if (!(noisyWeight >= 0.0 && noisyWeight <= 1.0)) return fail("noisyWeight must be within 0..1");
  if (densityCells < 0 || densityCells > 100) return fail("densityCells must be within 0..100");
  if (!(planarityThreshold >= 0.0 && planarityThreshold < 1.0)) {
    return fail("planarityThreshold must be within 0..1");
  }
  if (!(virtualReferentialWeight > 0.0 && virtualReferentialWeight <= 1.0)) {
    return fail("virtualReferentialWeight must be within (0, 1]");
  }
  if (!(virtualPrecisionMm > 0.0)) return fail("virtualPrecisionMm must be positive");
  if (!(refinePrecisionMm >= 0.0)) return fail("refinePrecisionMm must be >= 0");
  if (passes < 1 || passes > 5) return fail("passes must be within 1..5");
  if (minFitFrames < 5) return fail("minFitFrames must be >= 5");
  if (maxFitFrames != 0 && maxFitFrames < minFitFrames) {
    return fail("maxFitFrames must be 0 or >= minFitFrames");
  }
  if (!(minArcDegrees >= 0.0) || !(maxPrecisionMm > 0.0)) {
    return fail("minArcDegrees must be >= 0 and maxPrecisionMm > 0");
  }
  for (const MarkerOverride& o : overrides) {
    if (o.label.empty()) return fail("an override has an empty label");
    if (!(o.weight < 0.0 || (o.weight >= 0.0 && std::isfinite(o.weight)))) {
      return fail("override '" + o.label + "' has a bad weight");
    }
  }
  if (!adjustment.isValid(&inner)) return fail(inner);
  return true;
}

std::string localSettingsToJson(const LocalSettings& s) {
  nlohmann::ordered_json j;
  j["spread"] = {{"lowerPercentile", s.spread.lowerPercentile},
                 {"upperPercentile", s.spread.upperPercentile},
                 {"minCommonFrames", s.spread.minCommonFrames},
                 {"frameStride", s.spread.frameStride}};
  j["threshold"] = s.threshold;
  j["expectedSetCount"] = s.expectedSetCount;
  j["robustSpread"] = s.robustSpread;
  j["minSetSize"] = s.minSetSize;
  nlohmann::ordered_json overrides = nlohmann::ordered_json::array();
  for (const MarkerOverride& o : s.overrides) {
    overrides.push_back(
        {{"label", o.label}, {"segment", o.segment}, {"weight", o.weight}, {"noisy", o.noisy}});
  }
  j["overrides"] = overrides;
  j["fitExtras"] = s.fitExtras;
  j["centreWeighting"] = s.centreWeighting == CentreWeighting::kRadius ? "radius" : "information";
  j["centreOutlierMm"] = s.centreOutlierMm;
  j["maxAxisDeviation"] = s.maxAxisDeviation;
  j["noisyWeight"] = s.noisyWeight;
  j["densityCells"] = s.densityCells;
  j["planarityThreshold"] = s.planarityThreshold;
  j["templateHinges"] = s.templateHinges;
  j["hingesMidway"] = s.hingesMidway;
  j["virtualReferentialWeight"] = s.virtualReferentialWeight;
  j["virtualPrecisionMm"] = s.virtualPrecisionMm;
  j["passes"] = s.passes;
  j["refinePrecisionMm"] = s.refinePrecisionMm;
  j["minFitFrames"] = s.minFitFrames;
  j["maxFitFrames"] = s.maxFitFrames;
  j["minArcDegrees"] = s.minArcDegrees;
  j["maxPrecisionMm"] = s.maxPrecisionMm;
  const AdjustmentSettings& a = s.adjustment;
  j["adjustment"] = {{"enabled", a.enabled},
                     {"symmetric", a.symmetric},
                     {"calibrationFrames", a.calibrationFrames},
                     {"lengthPriorWeight", a.lengthPriorWeight},
                     {"unobservedPriorFactor", a.unobservedPriorFactor},
                     {"dofPriorWeight", a.dofPriorWeight},
                     {"rootOrientationWeight", a.rootOrientationWeight},
                     {"minScale", a.minScale},
                     {"maxScale", a.maxScale},
                     {"maxIterations", a.maxIterations},
                     {"poseIterations", a.poseIterations},
                     {"threads", a.threads}};
  return j.dump(2);
}

namespace {

nlohmann::ordered_json parseLocalSettings(const std::string& text, const std::string& source) {
  try {
    return parseJsonDocument(text, source);
  } catch (const InputError& error) {
    throw InputError(error.kind(), source, "local settings: " + error.problem());
  }
}

/// Missing keys keep `s`'s values.
LocalSettings localSettingsFromObject(const nlohmann::ordered_json& j, LocalSettings s,
                                      const std::string& source) {
  try {
    auto get = [](const nlohmann::json& object, const char* key, auto& value) {
      if (object.contains(key)) value = object.at(key).get<std::decay_t<decltype(value)>>();
    };
    if (j.contains("spread")) {
      const auto& p = j.at("spread");
      get(p, "lowerPercentile", s.spread.lowerPercentile);
      get(p, "upperPercentile", s.spread.upperPercentile);
      get(p, "minCommonFrames", s.spread.minCommonFrames);
      get(p, "frameStride", s.spread.frameStride);
    }
    get(j, "threshold", s.threshold);
    get(j, "expectedSetCount", s.expectedSetCount);
    get(j, "robustSpread", s.robustSpread);
    get(j, "minSetSize", s.minSetSize);
    if (j.contains("overrides")) {
      for (const auto& o : j.at("overrides")) {
        MarkerOverride override;
        get(o, "label", override.label);
        get(o, "segment", override.segment);
        get(o, "weight", override.weight);
        get(o, "noisy", override.noisy);
        s.overrides.push_back(override);
      }
    }
    if (j.contains("centreWeighting")) {
      const std::string mode = j.at("centreWeighting").get<std::string>();
      if (mode != "radius" && mode != "information") {
        throw InputError(ErrorKind::kInvalid, source,
                         "centreWeighting must be \"radius\" or \"information\"");
      }
      s.centreWeighting =
          mode == "radius" ? CentreWeighting::kRadius : CentreWeighting::kInformation;
    }
    get(j, "fitExtras", s.fitExtras);
    get(j, "centreOutlierMm", s.centreOutlierMm);
    get(j, "maxAxisDeviation", s.maxAxisDeviation);
    get(j, "noisyWeight", s.noisyWeight);
    get(j, "densityCells", s.densityCells);
    get(j, "planarityThreshold", s.planarityThreshold);
    get(j, "templateHinges", s.templateHinges);
    get(j, "hingesMidway", s.hingesMidway);
    get(j, "virtualReferentialWeight", s.virtualReferentialWeight);
    get(j, "virtualPrecisionMm", s.virtualPrecisionMm);
    get(j, "passes", s.passes);
    get(j, "refinePrecisionMm", s.refinePrecisionMm);
    get(j, "minFitFrames", s.minFitFrames);
    get(j, "maxFitFrames", s.maxFitFrames);
    get(j, "minArcDegrees", s.minArcDegrees);
    get(j, "maxPrecisionMm", s.maxPrecisionMm);
    if (j.contains("adjustment")) {
      const auto& a = j.at("adjustment");
      AdjustmentSettings& t = s.adjustment;
      get(a, "enabled", t.enabled);
      get(a, "symmetric", t.symmetric);
      get(a, "calibrationFrames", t.calibrationFrames);
      get(a, "lengthPriorWeight", t.lengthPriorWeight);
      get(a, "unobservedPriorFactor", t.unobservedPriorFactor);
      get(a, "dofPriorWeight", t.dofPriorWeight);
      get(a, "rootOrientationWeight", t.rootOrientationWeight);
      get(a, "minScale", t.minScale);
      get(a, "maxScale", t.maxScale);
      get(a, "maxIterations", t.maxIterations);
      get(a, "poseIterations", t.poseIterations);
      get(a, "threads", t.threads);
    }
  } catch (const nlohmann::json::exception& error) {
    throw InputError(ErrorKind::kInvalid, source,
                     std::string("bad local settings: ") + error.what());
  }
  std::string why;
  if (!s.isValid(&why)) throw InputError(ErrorKind::kInvalid, source, why);
  return s;
}

}  // namespace

LocalSettings localSettingsFromJson(const std::string& text, const std::string& source) {
  return localSettingsFromObject(parseLocalSettings(text, source), LocalSettings{}, source);
}

LocalSettings localSettingsFromProject(const std::string& text, const std::string& source) {
  const nlohmann::ordered_json j = parseLocalSettings(text, source);
  LocalSettings defaults;
  if (j.is_object() && !j.contains("hingesMidway")) defaults.hingesMidway = false;
  return localSettingsFromObject(j, defaults, source);
}

const JointEstimate* LocalResult::joint(const std::string& name) const {
  for (const auto& j : joints) {
    if (j.name == name) return &j;
  }
  return nullptr;
}

// ---------------------------------------------------------------------------------------------
// Joint estimation

namespace {

using Clock = std::chrono::steady_clock;

double secondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

class JointEstimator {
 public:
  JointEstimator(const MarkerTrial& trial, const SkeletonTemplate& skeleton,
                 const std::vector<MarkerAssignment>& assignments, const LocalSettings& settings)
      : trial_(trial), skeleton_(skeleton), assignments_(assignments), settings_(settings) {
    const int frames = trial.frameCount();
    tracks_.resize(trial.markerCount());
    for (int m = 0; m < trial.markerCount(); ++m) {
      tracks_[m].resize(frames);
      for (int f = 0; f < frames; ++f) tracks_[m][f] = trial.position(f, m);
    }
    markersOf_.resize(skeleton.articulationCount());
    for (int m = 0; m < trial.markerCount(); ++m) {
      const int s = assignments[m].segment;
      if (s >= 0 && s < skeleton.articulationCount() && trial.seenCount(m) > 0) {
        markersOf_[s].push_back(m);
      }
    }
    joints_.resize(skeleton.articulationCount());
    referentialsOf_.resize(skeleton.articulationCount());
    for (int a = 0; a < skeleton.articulationCount(); ++a) {
      joints_[a].articulation = a;
      joints_[a].name = skeleton.articulation(a).name;
      joints_[a].positions.assign(frames, unknownPosition());
      joints_[a].precision = std::numeric_limits<double>::infinity();
    }
  }

  std::vector<JointEstimate> run() {
    for (int pass = 0; pass < settings_.passes; ++pass) {
      pass_ = pass;
      if (pass > 0) virtuals_ = joints_;
      for (int j = 0; j < skeleton_.articulationCount(); ++j) {
        if (skeleton_.articulation(j).parent < 0) continue;
        // Later passes only revisit joints the earlier ones could not pin.
        if (pass > 0 && virtuals_[j].estimated() &&
            !(virtuals_[j].precision > settings_.refinePrecisionMm)) {
          continue;
        }
        estimate(j);
      }
      estimateRoot();
    }
    if (settings_.hingesMidway) placeHingesMidway();
    return joints_;
  }

  std::vector<double> markerDeformation() {
    std::vector<double> out(trial_.markerCount(), 0.0);
    virtuals_ = joints_;
    pass_ = settings_.passes;
    for (int s = 0; s < skeleton_.articulationCount(); ++s) {
      if (markersOf_[s].empty()) continue;
      const Referential* ref = referential(s, -1);
      if (!ref) continue;
      for (size_t i = 0; i < ref->points.size(); ++i) {
        if (ref->points[i] >= 0) out[ref->points[i]] = ref->frame.rmsDeformation()[i];
      }
    }
    return out;
  }

 private:
  struct Referential {
    SegmentReferential frame;
    std::vector<int> points;  // trial marker, or -1 - joint for a virtual marker
    bool usesVirtual = false;
    double quality = 1.0;  // min over virtual markers of min(1, (virtualPrecisionMm / precision)^2)
  };

  // Track of a joint usable as a virtual marker in the current pass.
  const Track* virtualTrack(int joint) const {
    const auto& source = pass_ == 0 ? joints_ : virtuals_;
    if (joint < 0 || joint >= static_cast<int>(source.size()) || !source[joint].estimated()) {
      return nullptr;
    }
    return &source[joint].positions;
  }

  double virtualPrecision(int joint) const {
    const auto& source = pass_ == 0 ? joints_ : virtuals_;
    const double p = source[joint].precision;
    return std::isfinite(p) && p > 0.0 ? p : 1e6;
  }

  double markerWeight(int m) const {
    return assignments_[m].weight * (assignments_[m].noisy ? settings_.noisyWeight : 1.0);
  }

  // The referential of a segment with the joint `exclude` not used as a virtual marker.
  const Referential* referential(int segment, int exclude) {
    std::vector<int> points = markersOf_[segment];
    if (points.size() < 3) {
      std::vector<int> candidates = {segment};
      for (int c : skeleton_.children(segment)) candidates.push_back(c);
      for (int joint : candidates) {
        if (joint != exclude && virtualTrack(joint)) points.push_back(-1 - joint);
      }
    }
    std::ostringstream key;
    key << pass_ << ':' << segment;
    for (int p : points) key << ',' << p;
    auto found = cache_.find(key.str());
    if (found != cache_.end()) return found->second.get();
    std::unique_ptr<Referential> ref;
    if (points.size() >= 3) {
      ref = std::make_unique<Referential>();
      ref->points = points;
      std::vector<const Track*> tracks;
      std::vector<double> weights;
      for (int p : points) {
        if (p >= 0) {
          tracks.push_back(&tracks_[p]);
          weights.push_back(std::max(markerWeight(p), 1e-3));
        } else {
          tracks.push_back(virtualTrack(-1 - p));
          weights.push_back(1.0);
          ref->usesVirtual = true;
          const double precision = virtualPrecision(-1 - p);
          ref->quality = std::min(
              ref->quality, std::min(1.0, std::pow(settings_.virtualPrecisionMm / precision, 2)));
        }
      }
      if (!ref->frame.calibrate(tracks, weights, nullptr)) ref.reset();
    }
    const Referential* out = ref.get();
    cache_[key.str()] = std::move(ref);
    return out;
  }

  // The gauge reference of a joint's track in a referential: its mean when it is fixed there
  // (the hip in the thigh's referential), the centre of the circle it describes when it moves
  // (the hip around the knee axis in the shank's referential: that centre is the point of the
  // axis nearest the hip, whatever the tilt of the fitted axis).
  bool referencePoint(const Track* track, const Referential& ref, Eigen::Vector3d* point) const {
    if (!track) return false;
    std::vector<Eigen::Vector3d> local;
    for (int f = 0; f < ref.frame.frameCount(); ++f) {
      if (!ref.frame.has(f) || !isKnown((*track)[f])) continue;
      local.push_back(ref.frame.labFromSegment(f).inverse() * (*track)[f]);
    }
    if (local.empty()) return false;
    if (settings_.maxFitFrames > 0 && static_cast<int>(local.size()) > settings_.maxFitFrames) {
      std::vector<Eigen::Vector3d> sample(settings_.maxFitFrames);
      for (size_t k = 0; k < sample.size(); ++k) {
        sample[k] = local[k * local.size() / sample.size()];
      }
      local.swap(sample);
    }
    const std::vector<double> ones(local.size(), 1.0);
    const PlaneFit plane = fitPlane(local, ones);
    *point = plane.centroid;
    if (plane.extents[2] > 5.0 && static_cast<int>(local.size()) >= settings_.minFitFrames) {
      const RotationFit circle = fitCircle(local, ones);
      if (circle.valid) *point = circle.centre;
    }
    return true;
  }

  // Fits the given markers around joint j in the referential of segment refSegment.
  bool fitDirection(int j, int refSegment, const Referential& ref, const std::vector<int>& markers,
                    JointDirection* direction) {
    direction->referential = refSegment;
    direction->usesVirtualMarkers = ref.usesVirtual;
    const bool hinge = settings_.templateHinges && skeleton_.articulation(j).dofs.size() == 1;
    const int frames = trial_.frameCount();
    std::vector<Eigen::Vector3d> points;
    for (int m : markers) {
      std::vector<int> usable;
      for (int f = 0; f < frames; ++f) {
        if (ref.frame.has(f) && !trial_.isMissing(f, m)) usable.push_back(f);
      }
      if (static_cast<int>(usable.size()) < settings_.minFitFrames) continue;
      const size_t take = settings_.maxFitFrames > 0
                              ? std::min<size_t>(usable.size(), settings_.maxFitFrames)
                              : usable.size();
      points.resize(take);
      for (size_t k = 0; k < take; ++k) {
        const int f = usable[k * usable.size() / take];
        points[k] = ref.frame.labFromSegment(f).inverse() * tracks_[m][f];
      }
      const std::vector<double> weights = settings_.densityCells > 0
                                              ? densityWeights(points, settings_.densityCells)
                                              : std::vector<double>(points.size(), 1.0);
      const PlaneFit plane = fitPlane(points, weights);
      const bool circle = hinge || plane.planarity < settings_.planarityThreshold;
      CentreFit fit;
      fit.marker = m;
      fit.label = trial_.labels()[m];
      fit.referential = refSegment;
      fit.frames = static_cast<int>(take);
      fit.fit = circle ? fitCircle(points, weights) : fitSphere(points, weights);
      // A centre farther than 1.5 m, or a radius smaller than the fit residual, is no centre.
      if (fit.fit.valid && fit.fit.radius < 1500.0 && fit.fit.radius > 2.0 * fit.fit.rmsResidual) {
        fit.weight = settings_.centreWeighting == CentreWeighting::kRadius
                         ? markerWeight(m) / fit.fit.radius
                         : markerWeight(m) * fit.fit.information.trace() / 3.0;
      }
      direction->fits.push_back(fit);
    }
    // A hinge's circles must agree on the axis.
    if (hinge) {
      Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
      for (const CentreFit& fit : direction->fits) {
        if (fit.weight > 0.0 && fit.fit.circle) {
          scatter += fit.weight * fit.fit.axis * fit.fit.axis.transpose();
        }
      }
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> axes(scatter);
      const Eigen::Vector3d mean = axes.eigenvectors().col(2);
      const double limit = std::cos(settings_.maxAxisDeviation * M_PI / 180.0);
      for (CentreFit& fit : direction->fits) {
        if (fit.weight > 0.0 && fit.fit.circle && std::abs(fit.fit.axis.dot(mean)) < limit) {
          fit.weight = 0.0;
        }
      }
    }
    Eigen::Vector3d reference = Eigen::Vector3d::Zero();
    const int parentJoint = skeleton_.articulation(j).parent;
    if (!referencePoint(joints_[parentJoint].estimated() ? &joints_[parentJoint].positions
                                                         : virtualTrack(parentJoint),
                        ref, &reference)) {
      reference.setZero();
    }
    // Combine centres (points) and axes (lines): eq. 9 with the hinge gauge.
    Eigen::Vector3d local = Eigen::Vector3d::Zero();
    Eigen::Matrix3d information = Eigen::Matrix3d::Zero();
    Eigen::Vector3d gaugeAxis = Eigen::Vector3d::Zero();
    auto combine = [&]() {
      Eigen::Matrix3d normal = Eigen::Matrix3d::Zero();
      Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
      bool anyLine = false, allLines = true;
      // For a template hinge every constraint is projected on the plane normal to the mean axis,
      // so that the nearly parallel axes are never intersected.
      Eigen::Matrix3d projector = Eigen::Matrix3d::Identity();
      if (hinge) {
        Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
        for (const CentreFit& fit : direction->fits) {
          if (fit.weight > 0.0 && fit.fit.circle) {
            scatter += fit.weight * fit.fit.axis * fit.fit.axis.transpose();
          }
        }
        if (scatter.trace() > 0.0) {
          const Eigen::Vector3d axis =
              Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(scatter).eigenvectors().col(2);
          projector -= axis * axis.transpose();
        }
      }
      for (const CentreFit& fit : direction->fits) {
        if (!(fit.weight > 0.0)) continue;
        Eigen::Matrix3d w;
        if (settings_.centreWeighting == CentreWeighting::kRadius) {
          w = fit.weight * (fit.fit.circle
                                ? Eigen::Matrix3d(Eigen::Matrix3d::Identity() -
                                                  fit.fit.axis * fit.fit.axis.transpose())
                                : Eigen::Matrix3d(Eigen::Matrix3d::Identity()));
        } else {
          w = markerWeight(fit.marker) * fit.fit.information;
        }
        w = projector * w * projector;
        normal += w;
        rhs += w * fit.fit.centre;
        anyLine = anyLine || fit.fit.circle;
        allLines = allLines && fit.fit.circle;
      }
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(normal);
      const Eigen::Vector3d values = eigen.eigenvalues();
      local.setZero();
      information.setZero();
      gaugeAxis.setZero();

      if (!(values[2] > 0.0)) return false;
      // A template hinge always leaves its axis to the gauge; otherwise a direction is
      // undetermined when the lines are too close to parallel (under about 13 degrees apart).
      for (int i = 0; i < 3; ++i) {
        const Eigen::Vector3d v = eigen.eigenvectors().col(i);
        const bool gauge = hinge && anyLine
                               ? i == 0
                               : (allLines && i == 0 && values[0] <= 0.05 * values[2]) ||
                                     values[i] <= 1e-9 * values[2];
        if (!gauge) {
          local += v * (v.dot(rhs) / values[i]);
          information += values[i] * v * v.transpose();
        } else {
          local += v * v.dot(reference);
          gaugeAxis = v;
          information += 1e-6 * values[2] * v * v.transpose();
        }
      }
      return true;
    };
    // Drop, one at a time, centres that disagree with the others by more than centreOutlierMm.
    for (;;) {
      if (!combine()) return false;
      int worst = -1, used = 0;
      double worstDistance = settings_.centreOutlierMm;
      for (size_t k = 0; k < direction->fits.size(); ++k) {
        const CentreFit& fit = direction->fits[k];
        if (!(fit.weight > 0.0)) continue;
        ++used;
        Eigen::Vector3d offset = local - fit.fit.centre;
        if (fit.fit.circle) offset -= offset.dot(fit.fit.axis) * fit.fit.axis;
        if (offset.norm() > worstDistance) {
          worstDistance = offset.norm();
          worst = static_cast<int>(k);
        }
      }
      if (worst < 0 || used <= 1) break;
      direction->fits[worst].weight = 0.0;
      direction->fits[worst].rejected = true;
    }
    const double factor = ref.usesVirtual ? settings_.virtualReferentialWeight * ref.quality : 1.0;
    direction->information = factor * information;
    direction->hingeAxis = gaugeAxis;
    direction->local = local;
    direction->weight = direction->information.trace() / 3.0;
    return true;
  }

  void estimate(int j) {
    JointEstimate& joint = joints_[j];
    const int parent = skeleton_.articulation(j).parent;
    std::vector<JointDirection> directions;
    std::vector<const Referential*> frames;
    // Direction A: the child's markers in the parent's referential (or the grandparent's when the
    // parent carries markers but cannot have a referential).
    if (!markersOf_[j].empty()) {
      int refSegment = parent;
      const Referential* ref = referential(parent, j);
      if (!ref && !markersOf_[parent].empty() && skeleton_.articulation(parent).parent >= 0) {
        refSegment = skeleton_.articulation(parent).parent;
        ref = referential(refSegment, j);
      }
      JointDirection direction;
      if (ref && fitDirection(j, refSegment, *ref, markersOf_[j], &direction)) {
        directions.push_back(std::move(direction));
        frames.push_back(ref);
      }
    }
    // Direction B: the parent's markers in the child's referential.
    if (!markersOf_[parent].empty()) {
      const Referential* ref = referential(j, j);
      JointDirection direction;
      if (ref && fitDirection(j, j, *ref, markersOf_[parent], &direction)) {
        directions.push_back(std::move(direction));
        frames.push_back(ref);
      }
    }
    if (directions.empty()) return;
    referentialsOf_[j] = frames;
    combinePositions(j, directions, frames);
    joint.method = "fit";
    joint.hinge = false;
    double inverse = 0.0;
    joint.arcDegrees = 0.0;
    for (const JointDirection& d : directions) {
      joint.hinge = joint.hinge || d.hingeAxis.squaredNorm() > 0.0;
      for (const CentreFit& fit : d.fits) {
        if (!(fit.weight > 0.0)) continue;
        joint.arcDegrees = std::max(joint.arcDegrees, fit.fit.arcDegrees);
        if (std::isfinite(fit.fit.precision) && fit.fit.precision > 0.0) {
          inverse += 1.0 / (fit.fit.precision * fit.fit.precision);
        }
      }
    }
    joint.precision =
        inverse > 0.0 ? 1.0 / std::sqrt(inverse) : std::numeric_limits<double>::infinity();
    joint.directions = std::move(directions);
  }

  // Joint j's positions per frame, coverage and spread from its directions in their
  // referentials.
  void combinePositions(int j, const std::vector<JointDirection>& directions,
                        const std::vector<const Referential*>& frames) {
    JointEstimate& joint = joints_[j];
    bool gaugeFixed = false;
    for (const JointDirection& d : directions) {
      gaugeFixed = gaugeFixed || d.hingeAxis.squaredNorm() > 0.0;
    }
    const int count = trial_.frameCount();
    joint.positions.assign(count, unknownPosition());
    int known = 0;
    double spreadSum = 0.0, spreadWeight = 0.0;
    for (int f = 0; f < count; ++f) {
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      Eigen::Matrix3d weight = Eigen::Matrix3d::Zero();
      int available = 0;
      for (size_t d = 0; d < directions.size(); ++d) {
        if (!frames[d]->frame.has(f)) continue;
        const Eigen::Isometry3d& t = frames[d]->frame.labFromSegment(f);
        // Gauge-fixed directions (hinges) are averaged with scalar weights: their nearly
        // parallel axes must not be intersected.
        const Eigen::Matrix3d w =
            gaugeFixed
                ? Eigen::Matrix3d(directions[d].weight * Eigen::Matrix3d::Identity())
                : Eigen::Matrix3d(t.linear() * directions[d].information * t.linear().transpose());
        sum += w * (t * directions[d].local);
        weight += w;
        ++available;
      }
      if (available == 0) continue;
      const Eigen::Vector3d x = weight.ldlt().solve(sum);
      if (!isKnown(x)) continue;
      joint.positions[f] = x;
      ++known;
      // Spread of the individual centres and axes around the joint.
      for (size_t d = 0; d < directions.size(); ++d) {
        if (!frames[d]->frame.has(f)) continue;
        const Eigen::Isometry3d& t = frames[d]->frame.labFromSegment(f);
        for (const CentreFit& fit : directions[d].fits) {
          if (!(fit.weight > 0.0)) continue;
          Eigen::Vector3d offset = x - t * fit.fit.centre;
          if (fit.fit.circle) {
            const Eigen::Vector3d axis = t.linear() * fit.fit.axis;
            offset -= offset.dot(axis) * axis;
          }
          spreadSum += fit.weight * offset.squaredNorm();
          spreadWeight += fit.weight;
        }
      }
    }
    joint.coverage = static_cast<double>(known) / std::max(1, count);
    joint.rmsSpread = spreadWeight > 0.0 ? std::sqrt(spreadSum / spreadWeight) : 0.0;
  }

  // A hinge's place along its axis is a gauge: neither segment's markers see it, and
  // fitDirection puts it at the axis's point nearest the parent joint. With its parent and one
  // child joint estimated, it is moved along the axis to midway between them (the knee between
  // the hip and the ankle, global::HingePlaneCost's convention): where the axis meets the line
  // from the hip to the ankle of the extended leg. The point nearest the hip moves with the
  // fitted axis's direction error times the thigh's length; this one hardly moves, the levers of
  // the thigh and the shank cancelling.
  void placeHingesMidway() {
    for (int j = 0; j < skeleton_.articulationCount(); ++j) {
      JointEstimate& joint = joints_[j];
      const int parent = skeleton_.articulation(j).parent;
      if (!joint.estimated() || !joint.hinge || joint.method != "fit" || parent < 0 ||
          !joints_[parent].estimated() ||
          referentialsOf_[j].size() != joint.directions.size()) {
        continue;
      }
      int child = -1;
      for (int c : skeleton_.children(j)) {
        if (!joints_[c].estimated()) continue;
        child = child == -1 ? c : -2;
      }
      if (child < 0) continue;
      bool moved = false;
      for (size_t d = 0; d < joint.directions.size(); ++d) {
        JointDirection& direction = joint.directions[d];
        if (direction.hingeAxis.squaredNorm() == 0.0) continue;
        Eigen::Vector3d above, below;
        if (!referencePoint(&joints_[parent].positions, *referentialsOf_[j][d], &above) ||
            !referencePoint(&joints_[child].positions, *referentialsOf_[j][d], &below)) {
          continue;
        }
        const Eigen::Vector3d u = direction.hingeAxis.normalized();
        direction.local += u * u.dot(0.5 * (above + below) - direction.local);
        moved = true;
      }
      if (moved) combinePositions(j, joint.directions, referentialsOf_[j]);
    }
  }

  // The root joint: midpoint of its symmetric children.
  void estimateRoot() {
    const int root = 0;
    const auto children = skeleton_.children(root);
    for (int a : children) {
      const int b = skeleton_.find(skeleton_.articulation(a).symmetricWith);
      if (b <= a || skeleton_.articulation(b).parent != root) continue;
      if (!joints_[a].estimated() || !joints_[b].estimated()) continue;
      JointEstimate& joint = joints_[root];
      int known = 0;
      for (int f = 0; f < trial_.frameCount(); ++f) {
        const Eigen::Vector3d& p = joints_[a].positions[f];
        const Eigen::Vector3d& q = joints_[b].positions[f];
        if (isKnown(p) && isKnown(q)) {
          joint.positions[f] = 0.5 * (p + q);
          ++known;
        } else {
          joint.positions[f] = unknownPosition();
        }
      }
      joint.coverage = static_cast<double>(known) / std::max(1, trial_.frameCount());
      joint.method = "midpoint";
      joint.precision = 0.5 * std::hypot(joints_[a].precision, joints_[b].precision);
      joint.rmsSpread = 0.5 * std::hypot(joints_[a].rmsSpread, joints_[b].rmsSpread);
      joint.arcDegrees = std::min(joints_[a].arcDegrees, joints_[b].arcDegrees);
      return;
    }
  }

  const MarkerTrial& trial_;
  const SkeletonTemplate& skeleton_;
  const std::vector<MarkerAssignment>& assignments_;
  const LocalSettings& settings_;
  std::vector<Track> tracks_;
  std::vector<std::vector<int>> markersOf_;
  std::vector<JointEstimate> joints_;
  std::vector<JointEstimate> virtuals_;
  // Per joint, the referentials of its directions (owned by cache_).
  std::vector<std::vector<const Referential*>> referentialsOf_;
  int pass_ = 0;
  std::map<std::string, std::unique_ptr<Referential>> cache_;
};

}  // namespace

namespace {

void jointWarnings(const std::vector<JointEstimate>& joints, const LocalSettings& settings,
                   std::vector<std::string>* warnings) {
  {
    for (const JointEstimate& j : joints) {
      if (!j.estimated() || j.method != "fit") continue;
      std::ostringstream out;
      out.precision(3);
      if (j.arcDegrees < settings.minArcDegrees) {
        out << "local stage: joint " << j.name << ": the gym moves it over only " << j.arcDegrees
            << " degrees (< " << settings.minArcDegrees << "); its centre cannot be trusted";
        warnings->push_back(out.str());
      } else if (j.precision > settings.maxPrecisionMm) {
        out << "local stage: joint " << j.name << ": precision " << j.precision
            << " mm (eq. 11) is worse than " << settings.maxPrecisionMm
            << " mm; exercise it over a wider range";
        warnings->push_back(out.str());
      }
    }
  }
}

}  // namespace

std::vector<JointEstimate> estimateJoints(const MarkerTrial& trial,
                                          const SkeletonTemplate& skeleton,
                                          const std::vector<MarkerAssignment>& assignments,
                                          const LocalSettings& settings,
                                          std::vector<std::string>* warnings) {
  JointEstimator estimator(trial, skeleton, assignments, settings);
  std::vector<JointEstimate> joints = estimator.run();
  if (warnings) jointWarnings(joints, settings, warnings);
  return joints;
}

std::vector<BoneEstimate> estimateBones(const SkeletonTemplate& skeleton,
                                        const std::vector<JointEstimate>& joints) {
  std::vector<BoneEstimate> bones;
  for (int c = 0; c < skeleton.articulationCount(); ++c) {
    const int p = skeleton.articulation(c).parent;
    if (p < 0) continue;
    BoneEstimate bone;
    bone.name = skeleton.articulation(p).name + "-" + skeleton.articulation(c).name;
    bone.parent = p;
    bone.child = c;
    std::vector<double> lengths;
    if (c < static_cast<int>(joints.size()) && p < static_cast<int>(joints.size())) {
      const Track& a = joints[p].positions;
      const Track& b = joints[c].positions;
      for (size_t f = 0; f < std::min(a.size(), b.size()); ++f) {
        if (isKnown(a[f]) && isKnown(b[f])) lengths.push_back((a[f] - b[f]).norm());
      }
    }
    bone.frames = static_cast<int>(lengths.size());
    if (!lengths.empty()) {
      double sum = 0.0, squares = 0.0;
      for (double l : lengths) sum += l;
      bone.mean = sum / lengths.size();
      for (double l : lengths) squares += (l - bone.mean) * (l - bone.mean);
      bone.deviation = std::sqrt(squares / lengths.size());
      std::nth_element(lengths.begin(), lengths.begin() + lengths.size() / 2, lengths.end());
      bone.median = lengths[lengths.size() / 2];
    }
    bones.push_back(bone);
  }
  return bones;
}

// ---------------------------------------------------------------------------------------------
// The whole stage

namespace {

PartitionResult partitionFor(const SpreadMatrix& spreads, const LocalSettings& settings) {
  return settings.expectedSetCount > 0
             ? searchThreshold(spreads, settings.expectedSetCount, settings.robustSpread,
                               settings.minSetSize)
             : partitionMarkers(spreads, settings.threshold, settings.robustSpread,
                                settings.minSetSize);
}

}  // namespace

std::vector<std::vector<int>> faultGroupsForFit(const MarkerTrial& trial,
                                                const SkeletonTemplate& skeleton,
                                                const MarkerSet& markerSet,
                                                const LocalSettings& settings) {
  const MarkerMatch match = markerSet.match(trial.labels());
  bool others = !settings.overrides.empty();
  for (int m = 0; m < trial.markerCount() && settings.fitExtras && !others; ++m) {
    others = match.entryOfMarker[m] < 0 && !trial.isModelOutput(m) &&
             !std::binary_search(match.derived.begin(), match.derived.end(), m);
  }
  if (!others) return markerSetGroups(trial, markerSet);
  const PartitionResult partition =
      partitionFor(computeSpreadMatrix(trial, settings.spread), settings);
  const std::vector<MarkerAssignment> assignments = assignMarkers(
      trial, markerSet, skeleton, partition, settings.overrides, nullptr, settings.fitExtras);
  std::map<int, std::vector<int>> bySegment;
  for (int m = 0; m < trial.markerCount(); ++m) {
    if (assignments[m].segment >= 0) bySegment[assignments[m].segment].push_back(m);
  }
  std::vector<std::vector<int>> groups;
  for (auto& [segment, markers] : bySegment) groups.push_back(std::move(markers));
  return groups;
}

namespace {

// A marker whose label disagrees with every rigid set it is in (a marker on a joint axis is rigid
// with both segments: no warning for it), and overrides naming no segment of the template.
void warnAboutAssociations(const MarkerTrial& trial, const SkeletonTemplate& skeleton,
                           const LocalSettings& settings, LocalResult* result) {
  for (const MarkerOverride& o : settings.overrides) {
    if (!o.segment.empty() && skeleton.find(o.segment) < 0) {
      result->warnings.push_back("override of " + o.label + ": the template has no segment '" +
                                 o.segment + "'");
    }
  }
  for (int m = 0; m < trial.markerCount(); ++m) {
    const int labelled = result->assignments[m].segment;
    bool agrees = false, disagrees = false;
    std::string other;
    for (const SetAssociation& set : result->associations) {
      if (set.markers.size() < 2 || set.segment < 0 ||
          !std::binary_search(set.markers.begin(), set.markers.end(), m)) {
        continue;
      }
      if (set.segment == labelled) {
        agrees = true;
      } else {
        disagrees = true;
        other = skeleton.articulation(set.segment).name;
      }
    }
    if (labelled >= 0 && disagrees && !agrees) {
      result->warnings.push_back("marker " + trial.labels()[m] + " is rigid only with markers of " +
                                 other + " but is on " + skeleton.articulation(labelled).name +
                                 " (mislabelled, or theta too large)");
    }
  }
}

// "PELA, PELP, ... and 37 more".
std::string someOf(const std::vector<std::string>& labels) {
  std::string names;
  const size_t shown = std::min<size_t>(labels.size(), 8);
  for (size_t i = 0; i < shown; ++i) names += (i ? ", " : "") + labels[i];
  if (shown < labels.size()) names += " and " + std::to_string(labels.size() - shown) + " more";
  return names;
}

// "3 points <which> are" (one: "point ... is").
std::string points(size_t count, const std::string& which = "outside the marker set") {
  return std::to_string(count) + (count == 1 ? " point " : " points ") + which +
         (count == 1 ? " is" : " are");
}

// The trial's points that the fit leaves out (copies, points on no segment, derived points, and
// with fitExtras false those outside the marker set) and those it fits through their rigid sets.
void warnAboutPointsOffTheMarkerSet(const MarkerTrial& trial, const MarkerSet& markerSet,
                                    const MarkerMatch& match, const LocalSettings& settings,
                                    LocalResult* result) {
  std::vector<std::string> leftOut;  // outside the marker set, with fitExtras false
  std::vector<std::string> derived;  // the marker set's derived points
  for (int m = 0; m < trial.markerCount(); ++m) {
    const MarkerAssignment& assignment = result->assignments[m];
    // Model outputs (angles, forces, a centre of mass) were never markers: listed by `skelfit
    // info` and in report.json's markers, not one warning each.
    if (assignment.segment >= 0 || trial.isModelOutput(m)) continue;
    if (assignment.source == "derived point") {
      derived.push_back(trial.labels()[m]);
      continue;
    }
    if (!settings.fitExtras && assignment.duplicateOf < 0 && assignment.source.empty() &&
        match.entryOfMarker[m] < 0) {
      leftOut.push_back(trial.labels()[m]);
    } else if (assignment.duplicateOf >= 0) {
      result->warnings.push_back("marker " + trial.labels()[m] + " is an exact copy of " +
                                 trial.labels()[assignment.duplicateOf] +
                                 " (the same position in every frame where both are seen); it "
                                 "is ignored");
    } else {
      result->warnings.push_back("marker " + trial.labels()[m] +
                                 " is on no segment; it is ignored");
    }
  }
  // Points the marker set does not name, fitted as markers of the segment of their rigid sets:
  // one line, since a processed file's virtual points are rigid with their segments too and,
  // taken for markers, bias the fit (Plug-in Gait's walk with Nexus's segment axes fitted so,
  // before plugin-gait listed them as derived points: joints 14.4 mm mean from the fit of its
  // markers alone).
  std::vector<std::string> byRigidSet;
  for (int m = 0; m < trial.markerCount(); ++m) {
    if (result->assignments[m].source == "partition") byRigidSet.push_back(trial.labels()[m]);
  }
  if (!byRigidSet.empty()) {
    result->warnings.push_back(
        points(byRigidSet.size()) + " fitted as markers of the segments of their rigid sets (" +
        someOf(byRigidSet) +
        "); a point that is not a marker (a virtual point of another program) biases the fit: "
        "leave it out with a manual association, or all of them with fitExtras false "
        "(skelfit fit --extras none)");
  }
  if (!leftOut.empty()) {
    result->warnings.push_back(points(leftOut.size()) +
                               " left out of the fit (fitExtras false): " + someOf(leftOut));
  }
  if (!derived.empty()) {
    result->warnings.push_back(
        points(derived.size(), "that " + markerSet.name() +
                                   " lists as its protocol's derived points (computed, not "
                                   "markers)") +
        " left out of the fit: " + someOf(derived) +
        "; a manual association puts one on a segment");
  }
}

// The per-marker report: segment, weight, the sphere and circle fits it took part in and their
// RMS residual, its deformation.
std::vector<MarkerReport> markerReports(const MarkerTrial& trial, const SkeletonTemplate& skeleton,
                                        const LocalResult& result,
                                        const std::vector<double>& deformation) {
  std::vector<double> residualSum(trial.markerCount(), 0.0);
  std::vector<int> fitCount(trial.markerCount(), 0);
  for (const JointEstimate& j : result.joints) {
    for (const JointDirection& d : j.directions) {
      for (const CentreFit& fit : d.fits) {
        if (fit.marker < 0 || !fit.fit.valid) continue;
        residualSum[fit.marker] += fit.fit.rmsResidual * fit.fit.rmsResidual;
        ++fitCount[fit.marker];
      }
    }
  }
  std::vector<MarkerReport> markers;
  for (int m = 0; m < trial.markerCount(); ++m) {
    MarkerReport marker;
    marker.label = trial.labels()[m];
    const MarkerAssignment& a = result.assignments[m];
    if (a.segment >= 0) marker.segment = skeleton.articulation(a.segment).name;
    marker.source = a.source;
    marker.weight = a.weight;
    marker.noisy = a.noisy;
    marker.fits = fitCount[m];
    marker.fitResidual = fitCount[m] ? std::sqrt(residualSum[m] / fitCount[m]) : 0.0;
    marker.deformation = deformation[m];
    markers.push_back(marker);
  }
  return markers;
}

// The root's pose in each frame, guessed by a rigid fit of the root segment's markers at their
// nominal positions; valid where the fit could be made.
struct RootGuess {
  std::vector<Eigen::Isometry3d> poses;
  std::vector<std::uint8_t> valid;
};

RootGuess rootPoseGuess(const MarkerTrial& trial, const MarkerSet& markerSet,
                        const MarkerMatch& match, LocalResult* result) {
  const int frames = trial.frameCount();
  RootGuess guess{std::vector<Eigen::Isometry3d>(frames, Eigen::Isometry3d::Identity()),
                  std::vector<std::uint8_t>(frames, 0)};
  std::vector<int> rootMarkers;
  std::vector<Eigen::Vector3d> nominal;
  for (int m = 0; m < trial.markerCount(); ++m) {
    const int entry =
        m < static_cast<int>(match.entryOfMarker.size()) ? match.entryOfMarker[m] : -1;
    if (entry < 0 || result->assignments[m].segment != 0) continue;
    const auto& position = markerSet.entries()[entry].localPosition;
    if (!position) continue;
    rootMarkers.push_back(m);
    nominal.push_back(*position);
  }
  if (rootMarkers.size() < 3) {
    result->warnings.push_back(
        "fewer than three root markers with nominal positions: the root pose starts at rest");
    return guess;
  }
  std::vector<Eigen::Vector3d> seen(rootMarkers.size());
  std::vector<double> weights(rootMarkers.size());
  for (int f = 0; f < frames; ++f) {
    for (size_t k = 0; k < rootMarkers.size(); ++k) {
      const bool missing = trial.isMissing(f, rootMarkers[k]);
      seen[k] = missing ? Eigen::Vector3d::Zero() : trial.position(f, rootMarkers[k]);
      weights[k] = missing ? 0.0 : 1.0;
    }
    guess.valid[f] = fitRigidTransform(nominal, seen, weights, &guess.poses[f]);
  }
  return guess;
}

// The adjustment's results in the bones' report, and its warnings: bones no estimated joint
// constrains, lengths clamped.
void reportAdjustment(const SkeletonTemplate& skeleton, const LocalSettings& settings,
                      LocalResult* result) {
  if (!result->adjustment.done) {
    result->warnings.push_back("the skeleton adjustment could not run (no joint estimates)");
    return;
  }
  const SkeletonTemplate& fitted = result->adjustment.skeleton;
  for (BoneEstimate& bone : result->bones) {
    bone.adjusted = fitted.articulation(bone.child).lengthScale *
                    fitted.articulation(bone.child).restTranslation.norm();
  }
  const auto boneName = [&](int a) {
    return skeleton.articulation(skeleton.articulation(a).parent).name + "-" +
           skeleton.articulation(a).name;
  };
  for (int a : result->adjustment.unconstrained) {
    result->warnings.push_back("local stage: bone " + boneName(a) +
                               ": no estimated joint constrains it; scaled by the median "
                               "coefficient");
  }
  for (int a : result->adjustment.clamped) {
    std::ostringstream text;
    text << "local stage: bone " << boneName(a)
         << ": its fitted length is implausible for the template and was clamped to the range "
         << settings.adjustment.minScale << " to " << settings.adjustment.maxScale
         << " times the template length";
    result->warnings.push_back(text.str());
  }
}

}  // namespace

LocalResult runLocalStage(const MarkerTrial& trial, const SkeletonTemplate& skeleton,
                          const MarkerSet& markerSet, const LocalSettings& settings,
                          const ProgressCallback& progress) {
  std::string why;
  if (!settings.isValid(&why)) throw InputError(ErrorKind::kInvalid, "", "local settings: " + why);
  if (trial.markerCount() == 0 || trial.frameCount() == 0) {
    throw InputError(ErrorKind::kInvalid, trial.sourceFile(), "the trial has no marker data");
  }
  LocalResult result;
  auto report = [&](const std::string& stage, double fraction) {
    return !progress || progress(stage, fraction);
  };
  auto cancelled = [&]() {
    result.warnings.push_back("cancelled");
    return result;
  };

  // Partition and association.
  auto start = Clock::now();
  result.spreads = computeSpreadMatrix(trial, settings.spread);
  result.timings.emplace_back("spread", secondsSince(start));
  start = Clock::now();
  result.partition = partitionFor(result.spreads, settings);
  result.assignments = assignMarkers(trial, markerSet, skeleton, result.partition,
                                     settings.overrides, &result.associations, settings.fitExtras);
  result.timings.emplace_back("partition", secondsSince(start));
  warnAboutAssociations(trial, skeleton, settings, &result);
  const MarkerMatch match = markerSet.match(trial.labels());
  warnAboutPointsOffTheMarkerSet(trial, markerSet, match, settings, &result);
  if (!report("partition", 1.0)) return cancelled();

  // Joints.
  start = Clock::now();
  JointEstimator estimator(trial, skeleton, result.assignments, settings);
  result.joints = estimator.run();
  jointWarnings(result.joints, settings, &result.warnings);
  result.markers = markerReports(trial, skeleton, result, estimator.markerDeformation());
  result.timings.emplace_back("joints", secondsSince(start));
  if (!report("joints", 1.0)) return cancelled();

  // Bones and the adjustment of Fig. 10.
  start = Clock::now();
  result.bones = estimateBones(skeleton, result.joints);
  result.timings.emplace_back("bones", secondsSince(start));
  if (settings.adjustment.enabled) {
    start = Clock::now();
    const RootGuess root = rootPoseGuess(trial, markerSet, match, &result);
    std::vector<Track> targets(skeleton.articulationCount());
    std::vector<double> targetWeights(skeleton.articulationCount(), 1.0);
    for (const JointEstimate& j : result.joints) {
      if (j.estimated()) targets[j.articulation] = j.positions;
    }
    auto adjustmentProgress = [&](double fraction) { return report("adjustment", fraction); };
    result.adjustment = adjustSkeleton(skeleton, targets, targetWeights, root.poses, root.valid,
                                       settings.adjustment, adjustmentProgress);
    reportAdjustment(skeleton, settings, &result);
    result.timings.emplace_back("adjustment", secondsSince(start));
  }
  return result;
}

}  // namespace skelfit
