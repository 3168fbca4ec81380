#include "skelfit/solver/GlobalStage.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <thread>

#include "GlobalModel.h"
#include "MotionPass.h"
#include "skelfit/core/Error.h"
#include "skelfit/core/JsonDocument.h"
#include "skelfit/core/Statistics.h"
#include "skelfit/solver/PoseSolver.h"
#include "skelfit/solver/TrialSolve.h"

namespace skelfit {

namespace {

using Clock = std::chrono::steady_clock;

double secondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

class CeresProgress : public ceres::IterationCallback {
 public:
  /// `done`: iterations of earlier solves of the same calibration.
  CeresProgress(const GlobalProgress& progress, int maxIterations, bool* cancelled, int done = 0)
      : progress_(progress), maxIterations_(maxIterations), cancelled_(cancelled), done_(done) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& summary) override {
    if (!progress_) return ceres::SOLVER_CONTINUE;
    const double fraction = std::min(1.0, (done_ + summary.iteration + 1.0) / maxIterations_);
    if (!progress_("calibration", fraction, summary.cost)) {
      *cancelled_ = true;
      return ceres::SOLVER_ABORT;
    }
    return ceres::SOLVER_CONTINUE;
  }

 private:
  const GlobalProgress& progress_;
  int maxIterations_;
  bool* cancelled_;
  int done_;
};

// A sliding marker nearer its bone's axis than this stays fixed: its angle would be ill defined.
constexpr double kMinSlidingRadiusMm = 10.0;
/// Weight of a fitted hinge's plane condition (HingePlaneCost), per mm, per frame: strong, since
/// it fixes a gauge (the joint's place along its axis), not a guess.
constexpr double kHingePlaneWeight = 10.0;
/// A fitted hinge axis tilts at most this far from the template's, radians (about 20 degrees).
constexpr double kMaxAxisTilt = 0.35;
// The prior scale's floor and how often the calibration changes it (see
// GlobalSettings::priorNoiseMm): only when it falls below kPriorScaleStep times the last one.
constexpr double kMinPriorScale = 0.02;
constexpr int kMaxPriorRescales = 3;
constexpr double kPriorScaleStep = 0.7;
// A calibration whose priors the residual weakened to at most kCleanPriorScale (a residual under
// a tenth of GlobalSettings::priorNoiseMm: data nearly free of skin artefact) runs
// kCleanIterationFactor times the iterations: with the priors that weak the problem is less well
// conditioned and is not converged in the default 10 (on noise-only zoo actors a thigh 2.4 mm off
// at 10 iterations, 0.3 mm at 20). The shoulder girdle converges slower still, and where it ends
// depends on the priors' last scale: with twice the iterations and two rescales seed 9's
// sternoclavicular joints ended 4.2 and 7.6 mm from the truth; with four times and three
// rescales (the third brings the scale to the residual the calibration reaches), 1.3 and 2.7 mm.
// Over the noise-only zoo that took the worst of all 18 joints (mean over the actors) from 1.39
// to 1.14 mm on seeds 1-8 and from 2.36 to 1.54 mm on seeds 9-16, for 2.1 times the global
// stage's time on those fits (median over the 16). Fits with skin artefact (the zoo's) and the
// real actors are the same to the last digit: none of them rescales a third time.
constexpr double kCleanPriorScale = 0.1;
constexpr int kCleanIterationFactor = 4;

// Unit direction of the bone below a segment (in its frame) when it has exactly one child joint
// away from its origin; none otherwise (branching or end segments have no single bone axis).
std::optional<Eigen::Vector3d> boneAxis(const SkeletonTemplate& skeleton, int segment) {
  std::optional<Eigen::Vector3d> axis;
  for (int child : skeleton.children(segment)) {
    const Eigen::Vector3d t = skeleton.articulation(child).restTranslation;
    if (t.norm() < 1e-9) continue;
    if (axis) return std::nullopt;
    axis = t.normalized();
  }
  return axis;
}

// Soft-tissue artefact as a linear function of the adjacent joint angles: a fixed marker k on
// segment s is modelled at m_k + B_k (phi_k(f) - mean phi_k) in its segment frame, where phi_k(f)
// are the DOF values of the segment's own articulation (not the root's) and of its child
// articulations in frame f. B_k is estimated by ridge regression of the marker's observed
// position in its segment frame, less m_k, on the centred angles over the posed frames where it
// is seen, with the ridge term lambda_st^2 |B_k|^2 per frame (lambda_st in radians: the gain
// shrinks where the angles vary less than that); sliding markers are left out.
class SoftTissueModel {
 public:
  SoftTissueModel(const SkeletonTemplate& skeleton, const std::vector<GlobalMarker>& markers,
                  const std::vector<PointTarget>& models)
      : skeleton_(skeleton),
        markers_(markers),
        models_(models),
        dofs_(markers.size()),
        mean_(markers.size()),
        gain_(markers.size()) {
    for (size_t k = 0; k < markers.size(); ++k) {
      const int s = markers[k].segment;
      auto add = [&](int articulation) {
        const int offset = skeleton.dofOffset(articulation);
        for (size_t d = 0; d < skeleton.articulation(articulation).dofs.size(); ++d) {
          dofs_[k].push_back(offset + static_cast<int>(d));
        }
      };
      if (skeleton.articulation(s).parent >= 0) add(s);
      for (int child : skeleton.children(s)) add(child);
    }
  }

  void estimate(const MarkerTrial& trial, const std::vector<Pose>& poses,
                const std::vector<std::uint8_t>& posed, double ridge) {
    const int markerCount = static_cast<int>(markers_.size());
    std::vector<Eigen::MatrixXd> normal(markerCount), moments(markerCount);
    std::vector<Eigen::VectorXd> sumPhi(markerCount);
    std::vector<Eigen::Vector3d> sumY(markerCount, Eigen::Vector3d::Zero());
    std::vector<int> count(markerCount, 0);
    for (int k = 0; k < markerCount; ++k) {
      const int d = featureCount(k);
      normal[k] = Eigen::MatrixXd::Zero(d, d);
      moments[k] = Eigen::MatrixXd::Zero(d, 3);
      sumPhi[k] = Eigen::VectorXd::Zero(d);
    }
    std::vector<Eigen::Isometry3d> world;
    Eigen::VectorXd phi;
    for (size_t f = 0; f < poses.size(); ++f) {
      if (!posed[f]) continue;
      forwardKinematics(skeleton_, poses[f], &world);
      for (int k = 0; k < markerCount; ++k) {
        if (!active(k) || trial.isMissing(static_cast<int>(f), markers_[k].trialMarker)) continue;
        features(k, poses[f], &phi);
        const Eigen::Vector3d y = world[markers_[k].segment].inverse() *
                                      trial.position(static_cast<int>(f), markers_[k].trialMarker) -
                                  models_[k].local;
        normal[k].noalias() += phi * phi.transpose();
        moments[k].noalias() += phi * y.transpose();
        sumPhi[k] += phi;
        sumY[k] += y;
        ++count[k];
      }
    }
    for (int k = 0; k < markerCount; ++k) {
      const int d = featureCount(k);
      gain_[k] = Eigen::MatrixXd::Zero(3, d);
      mean_[k] = Eigen::VectorXd::Zero(d);
      if (count[k] < 2 || d == 0) continue;
      mean_[k] = sumPhi[k] / count[k];
      // Centred: sum (phi - mean)(phi - mean)^T and sum (phi - mean)(y - mean y)^T.
      const Eigen::MatrixXd centred = normal[k] - sumPhi[k] * sumPhi[k].transpose() / count[k];
      const Eigen::MatrixXd cross = moments[k] - sumPhi[k] * sumY[k].transpose() / count[k];
      const Eigen::MatrixXd regularised =
          centred + ridge * ridge * count[k] * Eigen::MatrixXd::Identity(d, d);
      gain_[k] = regularised.ldlt().solve(cross).transpose();
      if (!gain_[k].allFinite()) gain_[k].setZero();
    }
  }

  /// The trial with each fixed marker's modelled displacement (for the solved pose of its frame)
  /// taken away.
  MarkerTrial corrected(const MarkerTrial& trial, const std::vector<Pose>& poses,
                        const std::vector<std::uint8_t>& posed) const {
    MarkerTrial out = trial;
    std::vector<Eigen::Isometry3d> world;
    Eigen::VectorXd phi;
    for (size_t f = 0; f < poses.size(); ++f) {
      if (!posed[f]) continue;
      forwardKinematics(skeleton_, poses[f], &world);
      for (size_t k = 0; k < markers_.size(); ++k) {
        const int m = markers_[k].trialMarker;
        if (!active(k) || gain_[k].size() == 0 || trial.isMissing(static_cast<int>(f), m)) continue;
        features(k, poses[f], &phi);
        const Eigen::Vector3d shift =
            world[markers_[k].segment].linear() * (gain_[k] * (phi - mean_[k]));
        out.setPosition(static_cast<int>(f), m, trial.position(static_cast<int>(f), m) - shift);
      }
    }
    return out;
  }

 private:
  bool active(size_t k) const {
    return models_[k].model == TargetModel::kFixed && models_[k].weight > 0 &&
           models_[k].local.allFinite();
  }
  void features(size_t k, const Pose& pose, Eigen::VectorXd* phi) const {
    phi->resize(static_cast<int>(dofs_[k].size()));
    for (size_t d = 0; d < dofs_[k].size(); ++d) (*phi)[d] = pose.dofValues[dofs_[k][d]];
  }
  int featureCount(size_t k) const { return static_cast<int>(dofs_[k].size()); }

  const SkeletonTemplate& skeleton_;
  const std::vector<GlobalMarker>& markers_;
  const std::vector<PointTarget>& models_;
  std::vector<std::vector<int>> dofs_;
  std::vector<Eigen::VectorXd> mean_;
  std::vector<Eigen::MatrixXd> gain_;
};

}  // namespace

bool GlobalSettings::isValid(std::string* why) const {
  auto fail = [&](const std::string& message) {
    if (why) *why = message;
    return false;
  };
  if (!(huberMm >= 0.0)) return fail("huber_mm must be >= 0");
  if (!(smoothnessWeight >= 0.0)) return fail("smoothness must be >= 0");
  if (!(restWeight >= 0.0)) return fail("rest_weight must be >= 0");
  if (!(limitWeight >= 0.0)) return fail("limit_weight must be >= 0");
  if (!(lengthPriorWeight >= 0.0)) return fail("length_prior must be >= 0");
  if (!(weakPriorFactor >= 1.0)) return fail("weak_prior_factor must be >= 1");
  if (calibrationFrames < 2) return fail("calibration_frames must be at least 2");
  if (maxIterations < 0) return fail("max_iterations must be >= 0");
  if (poseIterations < 1) return fail("pose_iterations must be at least 1");
  if (polishIterations < 0) return fail("polish_iterations must be >= 0");
  if (threads < 0) return fail("threads must be >= 0");
  if (!(minSeenShare >= 0.0 && minSeenShare <= 1.0)) {
    return fail("min_seen_share must be in [0, 1]");
  }
  if (!(softTissueWeight >= 0.0)) return fail("soft_tissue_weight must be >= 0");
  if (!(markerPriorWeight >= 0.0)) return fail("marker_prior must be >= 0");
  if (!(landmarkToleranceMm >= 0.0)) return fail("landmark_tolerance_mm must be >= 0");
  if (!(offsetPriorWeight >= 0.0)) return fail("offset_prior must be >= 0");
  if (!(priorNoiseMm >= 0.0) || !std::isfinite(priorNoiseMm)) {
    return fail("prior_noise_mm must be >= 0");
  }
  if (!(artefactSdFactor >= 0.0) || !std::isfinite(artefactSdFactor)) {
    return fail("artefact_sd_factor must be >= 0");
  }
  return true;
}

std::string globalSettingsToJson(const GlobalSettings& s) {
  nlohmann::ordered_json j;
  j["huber_mm"] = s.huberMm;
  j["smoothness"] = s.smoothnessWeight;
  j["rest_weight"] = s.restWeight;
  j["joint_limits"] = s.jointLimits;
  j["limit_weight"] = s.limitWeight;
  j["length_prior"] = s.lengthPriorWeight;
  j["weak_prior_factor"] = s.weakPriorFactor;
  j["symmetric"] = s.symmetric;
  j["calibration_frames"] = s.calibrationFrames;
  j["max_iterations"] = s.maxIterations;
  j["pose_iterations"] = s.poseIterations;
  j["polish_iterations"] = s.polishIterations;
  j["threads"] = s.threads;
  j["min_seen_share"] = s.minSeenShare;
  j["sliding_markers"] = s.slidingMarkers == SlidingMarkers::kNoisy ? "noisy" : "none";
  j["soft_tissue_weight"] = s.softTissueWeight;
  j["marker_prior"] = s.markerPriorWeight;
  j["landmark_tolerance_mm"] = s.landmarkToleranceMm;
  j["free_offsets"] = s.freeOffsets;
  j["offset_prior"] = s.offsetPriorWeight;
  j["fit_axes"] = s.fitAxes;
  j["fit_twists"] = s.fitTwists;
  j["hinges_midway"] = s.hingesMidway;
  j["artefact_sd_factor"] = s.artefactSdFactor;
  j["prior_noise_mm"] = s.priorNoiseMm;
  return j.dump(2);
}

namespace {

nlohmann::ordered_json parseGlobalSettings(const std::string& json, const std::string& source) {
  nlohmann::ordered_json j;
  try {
    j = parseJsonDocument(json, source);
  } catch (const InputError& error) {
    throw InputError(error.kind(), source, "global settings: " + error.problem());
  }
  if (!j.is_object()) {
    throw InputError(ErrorKind::kInvalid, source, "global settings: not an object");
  }
  return j;
}

/// Missing keys keep `s`'s values.
GlobalSettings globalSettingsFromObject(const nlohmann::ordered_json& j, GlobalSettings s,
                                        const std::string& source) {
  try {
    s.huberMm = j.value("huber_mm", s.huberMm);
    s.smoothnessWeight = j.value("smoothness", s.smoothnessWeight);
    s.restWeight = j.value("rest_weight", s.restWeight);
    s.jointLimits = j.value("joint_limits", s.jointLimits);
    s.limitWeight = j.value("limit_weight", s.limitWeight);
    s.lengthPriorWeight = j.value("length_prior", s.lengthPriorWeight);
    s.weakPriorFactor = j.value("weak_prior_factor", s.weakPriorFactor);
    s.symmetric = j.value("symmetric", s.symmetric);
    s.calibrationFrames = j.value("calibration_frames", s.calibrationFrames);
    s.maxIterations = j.value("max_iterations", s.maxIterations);
    s.poseIterations = j.value("pose_iterations", s.poseIterations);
    s.polishIterations = j.value("polish_iterations", s.polishIterations);
    s.threads = j.value("threads", s.threads);
    s.minSeenShare = j.value("min_seen_share", s.minSeenShare);
    s.softTissueWeight = j.value("soft_tissue_weight", s.softTissueWeight);
    s.markerPriorWeight = j.value("marker_prior", s.markerPriorWeight);
    s.landmarkToleranceMm = j.value("landmark_tolerance_mm", s.landmarkToleranceMm);
    s.freeOffsets = j.value("free_offsets", s.freeOffsets);
    s.offsetPriorWeight = j.value("offset_prior", s.offsetPriorWeight);
    s.fitAxes = j.value("fit_axes", s.fitAxes);
    s.fitTwists = j.value("fit_twists", s.fitTwists);
    s.hingesMidway = j.value("hinges_midway", s.hingesMidway);
    s.artefactSdFactor = j.value("artefact_sd_factor", s.artefactSdFactor);
    s.priorNoiseMm = j.value("prior_noise_mm", s.priorNoiseMm);
    const std::string sliding = j.value("sliding_markers", std::string("none"));
    if (sliding == "noisy") {
      s.slidingMarkers = SlidingMarkers::kNoisy;
    } else if (sliding != "none") {
      throw InputError(ErrorKind::kInvalid, source,
                       "global settings: sliding_markers must be \"none\" or \"noisy\", not \"" +
                           sliding + "\"");
    }
  } catch (const nlohmann::json::exception& error) {
    throw InputError(ErrorKind::kInvalid, source, std::string("global settings: ") + error.what());
  }
  std::string why;
  if (!s.isValid(&why)) throw InputError(ErrorKind::kInvalid, source, "global settings: " + why);
  return s;
}

}  // namespace

GlobalSettings globalSettingsFromJson(const std::string& json, const std::string& source) {
  return globalSettingsFromObject(parseGlobalSettings(json, source), GlobalSettings{}, source);
}

GlobalSettings globalSettingsFromProject(const std::string& json, const std::string& source) {
  const nlohmann::ordered_json j = parseGlobalSettings(json, source);
  GlobalSettings defaults;
  if (!j.contains("prior_noise_mm")) defaults.priorNoiseMm = 0.0;
  if (!j.contains("hinges_midway")) defaults.hingesMidway = false;
  if (!j.contains("fit_twists")) defaults.fitTwists = false;
  return globalSettingsFromObject(j, defaults, source);
}

namespace {

// The global stage's state through its stages (runGlobalStage): the inputs, the shape parameters
// and their priors, the calibration's frames and pose blocks, and the result being built. Each
// stage is a method, run in order by run(); one that returns false was cancelled.
struct GlobalFit {
  GlobalFit(const MarkerTrial& trial, const SkeletonTemplate& initial,
            const std::vector<Pose>& initialPoses, const std::vector<GlobalMarker>& markers,
            const GlobalSettings& settings, const GlobalProgress& progress);
  GlobalFit(const GlobalFit&) = delete;
  GlobalFit& operator=(const GlobalFit&) = delete;

  GlobalResult run();

  // The stages.
  void setUpShape();
  void chooseCalibrationFrames();
  bool chooseStart();
  void makeLandmarkPriors();
  bool calibrate();
  void estimateCovariance();
  bool solvePosesAndPolish();
  void report();

  // The current shape parameters into the skeleton (the axes' tilts go in by AxisModel::apply).
  void applyScales() { offsets.apply(scales.data(), &skeleton); }
  // The priors' weights as the current prior scale has them (see the definitions).
  double cleanShare() const;
  double framePriorShare() const;
  double shapePriorWeight(int g) const;
  double landmarkPriorWeight() const;
  double axisPriorWeight(const global::AxisModel::Axis& axis) const;
  std::vector<Eigen::VectorXd> hingePlaneRows() const;

  // The calibration's parts (calibrate): its marker residual RMS at the current state, the
  // priors' rescale it asks for (true when it weakened them), and its Ceres problem.
  double calibrationRms() const;
  bool rescalePriors();
  void addCalibrationProblem(ceres::Problem* problem, global::PoseManifold* manifold,
                             ceres::ParameterBlockOrdering* ordering);
  // The covariance's parts (estimateCovariance): the reduced system's frames and priors, and a
  // joint centre's Jacobian in the shared unknowns.
  struct ReducedSystem;
  void addReducedFrame(size_t c, ReducedSystem* system) const;
  void addReducedPriors(ReducedSystem* system);
  Eigen::MatrixXd jointCentreJacobian(int i, const Eigen::Vector3d& t, int markerBase, int shared,
                                      const std::vector<std::uint8_t>& calibrated) const;

  // Stages 2 and 3 (solvePosesAndPolish): the markers' models on their segments, a round's
  // motion pass, and the polish's linear refinement of the shape, the markers and the axes.
  void makeMarkerModels();
  motion::MotionPassOptions motionPass(int round, int rounds,
                                       const std::vector<std::uint8_t>* polishActive) const;
  struct PolishSystem;
  PolishSystem polishSystem() const;
  void addPolishFrame(int f, const MarkerTrial& observations, PolishSystem* system) const;
  void addPolishPriors(PolishSystem* system) const;
  void applyPolish(const Eigen::VectorXd& solution, const PolishSystem& system);
  void polish(const MarkerTrial& observations, const std::vector<std::uint8_t>& polishActive);

  // A candidate start of the calibration (chooseStart): its skeleton and shape parameters, the
  // marker set's placements scaled to it, the poses tracked from them, each marker's mean
  // position in its segment's frame and the marker residual they leave.
  struct Start {
    std::string name;
    SkeletonTemplate skeleton;
    std::vector<double> theta;
    std::vector<std::optional<Eigen::Vector3d>> nominal;
    std::vector<Pose> poses;
    std::vector<std::uint8_t> posed;
    std::vector<Eigen::Vector3d> markerLocal;
    std::vector<std::string> warnings;
    double rms = kNaN;
  };
  // An anatomical landmark's prior (makeLandmarkPriors): its marker's position relative to one
  // joint, within the tolerance.
  struct LandmarkPrior {
    int marker = -1;                                     // the model marker k
    std::vector<global::OffsetModel::Term> jointTerms;  // empty: the segment's origin
    Eigen::Vector3d nominal;                             // relative to the joint
    int joint = -1;                                      // the articulation of that joint
  };
  // Landmark k's prior (weight lambda) at the shape `theta` and its position m: its residual and
  // Jacobians (3 x groupCount and 3 x 3), for the covariance's and the polish's rows.
  struct LandmarkLinearised {
    Eigen::Vector3d residual;
    Eigen::Matrix<double, 3, Eigen::Dynamic, Eigen::RowMajor> dTheta;
    Eigen::Matrix<double, 3, 3, Eigen::RowMajor> dLocal;
  };
  global::LandmarkPriorCost* landmarkCost(const LandmarkPrior& prior, double lambda) const;
  LandmarkLinearised linearisedLandmark(const LandmarkPrior& prior, double lambda,
                                        const double* theta, const double* m) const;

  // The inputs.
  const MarkerTrial& trial;
  const SkeletonTemplate& initial;
  const std::vector<Pose>& initialPoses;
  const std::vector<GlobalMarker>& markers;
  const GlobalSettings& settings;
  const GlobalProgress& progress;
  Clock::time_point startAll;
  int frames = 0;
  int threads = 1;
  int markerCount = 0;
  int n = 0;  // articulations
  GlobalResult result;
  SkeletonTemplate& skeleton = result.skeleton;

  // Shape parameters and their priors (setUpShape).
  global::AxisModel axes;
  std::vector<double> phi;
  global::OffsetModel offsets;
  int groupCount = 0;
  std::vector<double> scales;
  std::vector<double> groupLength;
  std::vector<double> priorWeight;
  double medianScale = 0.0;
  double priorScale = 1.0;

  // Frames (chooseCalibrationFrames), the start (chooseStart) and the landmarks' priors.
  std::vector<int> calibration;
  std::vector<std::uint8_t> active;
  std::vector<int> scaleOf;
  std::vector<double> startScales;
  std::vector<LandmarkPrior> landmarkPriors;

  // The calibration's pose blocks and marker positions (calibrate), the shape parameters'
  // prior shares and the joints' statistical variances (estimateCovariance).
  std::optional<global::PoseLayout> poseLayout;
  std::vector<double> blocks;
  std::vector<double> local;
  std::vector<double> priorShare;
  std::vector<double> jointVarianceStatistical;
};

GlobalFit::GlobalFit(const MarkerTrial& trial, const SkeletonTemplate& initial,
                     const std::vector<Pose>& initialPoses,
                     const std::vector<GlobalMarker>& markers, const GlobalSettings& settings,
                     const GlobalProgress& progress)
    : trial(trial),
      initial(initial),
      initialPoses(initialPoses),
      markers(markers),
      settings(settings),
      progress(progress) {
  std::string why;
  if (!settings.isValid(&why)) throw InputError(ErrorKind::kInvalid, "", "global settings: " + why);
  frames = trial.frameCount();
  if (static_cast<int>(initialPoses.size()) != frames) {
    throw InputError(ErrorKind::kInvalid, trial.sourceFile(),
                     "global stage: one starting pose per frame is needed");
  }
  if (markers.empty()) {
    throw InputError(ErrorKind::kInvalid, trial.sourceFile(), "global stage: no marker to fit");
  }
  startAll = Clock::now();
  threads = settings.threads > 0
                          ? settings.threads
                          : std::max(1u, std::thread::hardware_concurrency());
  result.skeleton = initial;
  result.poses = initialPoses;
  markerCount = static_cast<int>(markers.size());
  n = skeleton.articulationCount();
}

GlobalResult GlobalFit::run() {
  setUpShape();
  chooseCalibrationFrames();
  bool done = chooseStart();
  if (done) {
    makeLandmarkPriors();
    done = calibrate();
  }
  if (done) {
    estimateCovariance();
    done = solvePosesAndPolish();
  }
  if (done) {
    report();
  } else {
    result.cancelled = true;
  }
  return std::move(result);
}

void GlobalFit::setUpShape() {
  // Shape parameters (OffsetModel): length coefficients, and free 3-D offsets where the data
  // determine them (settings.freeOffsets).
  std::vector<int> markersOnSegment(n, 0);
  for (const auto& m : markers) ++markersOnSegment[m.segment];
  // Fitted hinge and twist axes (with free offsets): two tilt parameters per hinge, one per
  // twist, phi.
  axes =
      settings.freeOffsets && (settings.fitAxes || settings.fitTwists)
          ? global::axisModel(skeleton, markersOnSegment, settings.fitAxes, settings.fitTwists)
          : global::AxisModel{};
  phi.assign(std::max(axes.count, 1), 0.0);
  offsets = global::offsetModel(
      skeleton, settings.symmetric, settings.freeOffsets, markersOnSegment, &axes);
  groupCount = offsets.count;
  scales = offsets.parametersOf(skeleton);
  if (scales.empty()) scales.push_back(0.0);
  // Per parameter: the length (mm) that one unit of it moves a joint by.
  groupLength.assign(std::max(groupCount, 1), 0.0);
  for (int i = 0; i < n; ++i) {
    for (const auto& term : offsets.terms[i]) groupLength[term.parameter] = term.basis.norm();
  }
  // Weakly observable bones (a segment at either end carries fewer than two markers, as the
  // clavicle with its one acromion marker, or marker-free spine and neck segments) get a prior
  // weakPriorFactor times stronger, toward the median coefficient of the well observed bones:
  // the template's proportions scaled to the actor.
  priorWeight.assign(std::max(groupCount, 1), settings.lengthPriorWeight);
  std::vector<std::uint8_t> weak(std::max(groupCount, 1), 0);
  std::vector<std::uint8_t> weakJoint(n, 0);
  medianScale = 0.0;  // of the well observed bones
  {
    std::vector<double> strong;
    for (int i = 0; i < n; ++i) {
      const Articulation& a = skeleton.articulation(i);
      if (offsets.terms[i].empty() || a.parent < 0) continue;
      const bool parentWeak = markersOnSegment[a.parent] < 2;
      const bool childWeak = markersOnSegment[i] < 2 &&
                             (markersOnSegment[i] == 0 || !skeleton.children(i).empty());
      if (parentWeak || childWeak) {
        weakJoint[i] = 1;
        for (const auto& term : offsets.terms[i]) weak[term.parameter] = 1;
      }
    }
    // A free offset's parameters are held toward the template by offsetPriorWeight (mm of
    // residual per mm of offset, per frame), weakPriorFactor times more where a segment at
    // either end carries no marker (the lumbar and neck pivots).
    for (int i = 0; i < n; ++i) {
      const Articulation& a = skeleton.articulation(i);
      if (offsets.free[i] == global::kLengthOffset || a.parent < 0) continue;
      const bool unseen = markersOnSegment[i] == 0 || markersOnSegment[a.parent] == 0;
      for (const auto& term : offsets.terms[i]) {
        priorWeight[term.parameter] =
            settings.offsetPriorWeight * (unseen ? settings.weakPriorFactor : 1.0);
      }
    }
    for (int i = 0; i < n; ++i) {
      if (!offsets.terms[i].empty() && !weakJoint[i]) {
        strong.push_back(skeleton.articulation(i).lengthScale);
      }
    }
    if (!strong.empty()) {
      std::nth_element(strong.begin(), strong.begin() + strong.size() / 2, strong.end());
      const double median = strong[strong.size() / 2];
      medianScale = median;
      // A weak bone starts from the template's offset scaled by that median.
      SkeletonTemplate scaled = skeleton;
      for (int i = 0; i < n; ++i) {
        if (weakJoint[i]) scaled.articulation(i).lengthScale = median;
      }
      const std::vector<double> weakStart = offsets.parametersOf(scaled);
      for (int g = 0; g < groupCount; ++g) {
        if (!weak[g]) continue;
        if (priorWeight[g] == settings.lengthPriorWeight) {
          priorWeight[g] = settings.lengthPriorWeight * settings.weakPriorFactor;
        }
        scales[g] = weakStart[g];
      }
    }
  }
  applyScales();
}

// Every prior on the skeleton's shape, its axes and its landmarks has its weight multiplied by
// priorScale (1 until the calibration has measured the residual; GlobalSettings::priorNoiseMm).
// The per-frame priors on the poses, the rest prior (FramePriorCost) and the smoothness of the
// motion passes that feed the polish, keep settings.restWeight and settings.smoothnessWeight down
// to kCleanPriorScale, and below it weaken with the square of the scale's share of
// kCleanPriorScale (framePriorShare). Scaled with priorScale itself, the rest prior brought the
// zoo's noise-only actors' joints from 0.49 to 0.45 mm (their sternoclavicular joints 2.7 to
// 2.0 mm), but took those with skin artefact from 5.11 to 5.14 mm (the worst limb bone 8.81 to
// 8.87 mm) and Plug-in Gait's static trial, solved with its walk's skeleton, from 9.83 to
// 10.06 mm; weakened below kCleanPriorScale only, it leaves every fit whose residual is above a
// tenth of priorNoiseMm as it was.

// The scale's share of kCleanPriorScale (1 above it).
double GlobalFit::cleanShare() const { return std::min(1.0, priorScale / kCleanPriorScale); }

// The factor of the per-frame pose priors: on the zoo's noise-only actors 1 left the
// sternoclavicular joints 2.4 and 2.8 mm RMS from the truth (local stage 1.3 and 0.7 mm) and
// 13 of 144 joints beyond max(local + 0.5, 1.5) mm; with this and the landmark prior's fourth
// power below, 1.1 and 1.2 mm and 4 of 144 (seeds 9-16: 7 of 144, from 15).
double GlobalFit::framePriorShare() const { return cleanShare() * cleanShare(); }

// lambda_p or lambda_o of shape parameter g, as the current scale has it.
double GlobalFit::shapePriorWeight(int g) const { return priorScale * priorWeight[g]; }

// lambda_m as the current scale has it. The landmark prior holds joints against the drift that
// skin artefact causes; below kCleanPriorScale (a residual under a tenth of priorNoiseMm) there
// is little artefact to hold against and it weakens with the fourth power of the scale's share of
// kCleanPriorScale as well, so that markers placed off the marker set's nominal positions do not
// pull clean fits' joints (noise-only zoo actors' wrists 1.7 mm off with it at the plain scale,
// 1.1 mm without; with the square, a sternoclavicular joint 5.0 mm off, 1.6 mm with the fourth
// power).
double GlobalFit::landmarkPriorWeight() const {
  const double clean = cleanShare();
  return priorScale * clean * clean * clean * clean * settings.markerPriorWeight;
}

// The prior holding a fitted axis's tilts toward the template's, mm per radian per frame: the
// offsets' prior times the hinge's bone length.
double GlobalFit::axisPriorWeight(const global::AxisModel::Axis& axis) const {
  const Articulation& a = skeleton.articulation(axis.articulation);
  // A twist's tilt is observable only as far as the trial turns about it (a walk hardly
  // pronates the forearms): weakPriorFactor times the hinge's prior.
  const double factor = axis.hinge ? 1.0 : settings.weakPriorFactor;
  return factor * priorScale * settings.offsetPriorWeight * a.lengthScale *
         a.restTranslation.norm();
}

// Per hinge with a fitted axis, the row r of r . (theta, d phi): global::HingePlaneCost's
// Jacobian at the current shape and axes (with lambda 1). Its residual is linear in theta, so
// r . theta is the condition itself, linearised in the axes (a(phi + d phi) ~ a + da/dphi
// d phi); the skeleton holds the current axes (AxisModel::apply).
std::vector<Eigen::VectorXd> GlobalFit::hingePlaneRows() const {
  std::vector<Eigen::VectorXd> rows;
  for (size_t i = 0; i < axes.axes.size(); ++i) {
    if (!axes.axes[i].hinge) continue;
    const global::HingePlaneCost cost(skeleton, offsets, axes, static_cast<int>(i), 1.0,
                                      settings.hingesMidway);
    Eigen::VectorXd row(groupCount + axes.count);
    const double* parameters[2] = {scales.data(), phi.data()};
    double* jacobians[2] = {row.data(), row.data() + groupCount};
    double residual = 0.0;
    cost.Evaluate(parameters, &residual, jacobians);
    rows.push_back(row);
  }
  return rows;
}

void GlobalFit::chooseCalibrationFrames() {
  std::vector<int> candidates;
  for (int f = 0; f < frames; ++f) {
    int seen = 0;
    for (const auto& m : markers) seen += !trial.isMissing(f, m.trialMarker);
    if (seen >= settings.minSeenShare * markerCount) candidates.push_back(f);
  }
  calibration.clear();
  const int wanted = std::min<int>(settings.calibrationFrames, static_cast<int>(candidates.size()));
  for (int i = 0; i < wanted; ++i) {
    calibration.push_back(
        candidates[static_cast<size_t>((long long)i * candidates.size() / wanted)]);
  }
  result.calibrationFrameCount = static_cast<int>(calibration.size());
  if (calibration.size() < 2) {
    result.warnings.push_back("global stage: too few frames with enough markers to calibrate");
  }
  // Frames the first fit solves and the marker positions are averaged over: every
  // `averagingStride`-th frame and the calibration frames.
  const int averagingStride = std::max(1, frames / 2000);
  active.assign(frames, 0);
  for (int f = 0; f < frames; f += averagingStride) active[f] = 1;
  for (int f : calibration) active[f] = 1;
}

bool GlobalFit::chooseStart() {
  // Stage 0, from each candidate start: with the nominal placements, a first per-frame fit gives
  // poses that are consistent with the markers (orientations of leaf segments included); each
  // marker's starting position is then its mean observed position in its segment's frame, and
  // the start's residual is that of those positions over the frames of the fit. The candidates
  // are the local stage's skeleton and, when some of its bones are implausible (a coefficient
  // more than a quarter away from the median of the well observed ones), the same with those set
  // to that median and the template scaled by the median; the start with the smallest residual
  // is kept, so that a local stage broken by skin artefact (a knee 100 mm off) cannot set the
  // global stage's basin.
  // Nominal placements scale with the coefficient of their segment's bone, as globalMarkers()
  // scaled them for the local stage's skeleton.
  scaleOf.assign(n, -1);  // the articulation whose coefficient a segment's markers follow
  for (int s = 0; s < n; ++s) {
    scaleOf[s] = s;
    for (int child : skeleton.children(s)) {
      if (skeleton.articulation(child).restTranslation.norm() > 0) {
        scaleOf[s] = child;
        break;
      }
    }
  }
  bool anyNominal = false;
  for (const auto& m : markers) anyNominal = anyNominal || m.nominal.has_value();
  auto runStart = [&](Start* start) -> bool {
    SkeletonTemplate& shape = start->skeleton;
    offsets.apply(start->theta.data(), &shape);
    start->nominal.assign(markerCount, std::nullopt);
    for (int k = 0; k < markerCount; ++k) {
      if (!markers[k].nominal) continue;
      const int j = scaleOf[markers[k].segment];
      const double from = initial.articulation(j).lengthScale;
      const double to = shape.articulation(j).lengthScale;
      start->nominal[k] = *markers[k].nominal * (from > 0 ? to / from : 1.0);
    }
    start->poses = initialPoses;
    start->posed = result.posed;
    if (anyNominal) {
      std::vector<PointTarget> nominalTargets(markerCount);
      for (int k = 0; k < markerCount; ++k) {
        nominalTargets[k] = PointTarget{markers[k].segment,
                                        start->nominal[k].value_or(Eigen::Vector3d::Zero()),
                                        start->nominal[k] ? markers[k].weight : 0.0};
      }
      GlobalSettings initialSettings = settings;
      initialSettings.smoothnessWeight = 0.0;
      // Within the template's joint limits, whatever the fit's own setting: a frame tracked from a
      // rigid start can settle in a mirror configuration (Vicon's Nick01 trial: the right upper
      // arm turned half a turn about itself for its first 208 frames, RIEL 116 mm off), which the
      // start's marker positions and then the calibration would keep. Measured: Nick01's
      // residual 18.6 -> 10.4 mm, HDM05 bd's bones 29.5 -> 23.7 mm mean |diff|, the template
      // actors' and the zoo's bones within 0.2 mm of before, Plug-in Gait's knees and ankles
      // 51.3 -> 54.2 mm from Nexus's.
      initialSettings.jointLimits = true;
      motion::MotionPassOptions pass;
      pass.stageName = "initialisation";
      pass.active = &active;
      // Each chunk starts from a rigid fit, not from the local stage's pose of its first frame:
      // the local stage fits joints, not markers, and a chunk warm-started from its pose can keep
      // a wrong configuration over all its frames, calibration frames included (a shoulder girdle
      // with one acromion marker: an upper arm 30 mm long on two of eight generated gyms).
      // Without the grid restarts: on eight seeded 20 s gyms they bring the mean worst limb bone
      // from 6.2 to 5.7 mm, but they cost about a second per 20 s of trial, and on 60 s gyms they
      // do not help.
      pass.coldStart = true;
      pass.restartMisfits = false;
      if (!motion::solveMotion(shape, nominalTargets, trial, markers, initialSettings, threads,
                               &start->poses, &start->posed, progress, pass)) {
        return false;
      }
    }
    start->markerLocal.assign(markerCount, Eigen::Vector3d::Zero());
    std::vector<int> counts(markerCount, 0);
    std::vector<Eigen::Isometry3d> world;
    for (int f = 0; f < frames; ++f) {
      if (!active[f]) continue;
      forwardKinematics(shape, start->poses[f], &world);
      for (int k = 0; k < markerCount; ++k) {
        if (trial.isMissing(f, markers[k].trialMarker)) continue;
        start->markerLocal[k] +=
            world[markers[k].segment].inverse() * trial.position(f, markers[k].trialMarker);
        ++counts[k];
      }
    }
    for (int k = 0; k < markerCount; ++k) {
      if (counts[k] > 0) {
        start->markerLocal[k] /= counts[k];
      } else {
        start->markerLocal[k] = Eigen::Vector3d::Constant(kNaN);
        start->warnings.push_back("marker " + trial.labels()[markers[k].trialMarker] +
                                  " is never seen; it is left out of the global fit");
      }
    }
    double sum = 0.0;
    long count = 0;
    for (int f = 0; f < frames; ++f) {
      if (!active[f] || (f < static_cast<int>(start->posed.size()) && !start->posed[f])) continue;
      forwardKinematics(shape, start->poses[f], &world);
      for (int k = 0; k < markerCount; ++k) {
        if (trial.isMissing(f, markers[k].trialMarker) || !start->markerLocal[k].allFinite()) {
          continue;
        }
        sum += (trial.position(f, markers[k].trialMarker) -
                world[markers[k].segment] * start->markerLocal[k])
                   .squaredNorm();
        ++count;
      }
    }
    start->rms = count > 0 ? std::sqrt(sum / count) : kNaN;
    return true;
  };
  std::vector<Start> starts;
  auto addStart = [&](std::string name, const SkeletonTemplate& shape) {
    Start start;
    start.name = std::move(name);
    start.skeleton = shape;
    start.theta = offsets.parametersOf(shape);
    starts.push_back(std::move(start));
  };
  addStart("the local stage's skeleton", skeleton);
  if (medianScale > 0) {
    SkeletonTemplate repaired = skeleton, uniform = skeleton;
    bool anyRepaired = false;
    for (int i = 0; i < n; ++i) {
      if (offsets.terms[i].empty()) continue;
      uniform.articulation(i).lengthScale = medianScale;
      const double p = skeleton.articulation(i).lengthScale;
      if (std::abs(p / medianScale - 1.0) > 0.25) {
        repaired.articulation(i).lengthScale = medianScale;
        anyRepaired = true;
      }
    }
    // Only a local stage with implausible bones is put to the test: each candidate costs a pose
    // pass over the initialisation's frames.
    if (anyRepaired) {
      addStart("the local stage's skeleton with its implausible bones set to the median "
               "coefficient",
               repaired);
      addStart("the template scaled by the median coefficient", uniform);
    }
  }
  const auto startInitial = Clock::now();
  size_t best = 0;
  for (size_t c = 0; c < starts.size(); ++c) {
    if (!runStart(&starts[c])) return false;
    if (std::isfinite(starts[c].rms) && !(starts[c].rms >= starts[best].rms)) best = c;
  }
  if (anyNominal) result.timings.emplace_back("global_initialisation", secondsSince(startInitial));
  if (best != 0) {
    char text[300];
    std::snprintf(text, sizeof text,
                  "global stage: started from %s (start residual %.2f mm against %.2f mm from the "
                  "local stage's skeleton)",
                  starts[best].name.c_str(), starts[best].rms, starts[0].rms);
    result.warnings.push_back(text);
  }
  Start& chosen = starts[best];
  scales = chosen.theta;
  skeleton = chosen.skeleton;
  result.poses = std::move(chosen.poses);
  result.posed = std::move(chosen.posed);
  result.markerLocal = std::move(chosen.markerLocal);
  result.startRms = chosen.rms;
  for (std::string& warning : chosen.warnings) result.warnings.push_back(std::move(warning));
  startScales = scales;
  return true;
}

void GlobalFit::makeLandmarkPriors() {
  // Landmark priors: per anatomical landmark (a fixed marker with a nominal placement), its
  // position relative to its nearest joint (the segment's origin or one of its child joints) as
  // the marker set puts it on the template, within a tolerance. That vector is scaled by the
  // actor's one size, the median coefficient of the well observed bones, not by the start's
  // coefficient of the landmark's bone: a start's bone can be far off (HDM05 bd's local stage
  // made one femur 323 mm long and the other 497 mm, and 535 mm with a few hundred samples less),
  // and the prior would carry that into the objective itself, so that the fit's result depended
  // on its start through the prior and not only through the basin.
  // A landmark as near one of a mirrored pair of child joints as the other (within
  // kLandmarkTieMm on the template: a midline marker between the sternoclavicular joints, the
  // jugular notch's or the sternum's) is placed from both: from the first alone, the other
  // joint of the pair would be held by nothing but the weak offset prior (HDM05 bd's right
  // sternoclavicular joint settled 177 mm below the left one).
  constexpr double kLandmarkTieMm = 1.0;
  const double actorScale = medianScale > 0 ? medianScale : 1.0;
  landmarkPriors.clear();  // a marker's one or two in turn
  for (int k = 0; k < markerCount; ++k) {
    if (!markers[k].nominal || !markers[k].landmark) continue;
    const int s = markers[k].segment;
    // The marker set's placement on the template (globalMarkers scaled it by the local stage's
    // coefficient of the segment's bone).
    const double from = initial.articulation(scaleOf[s]).lengthScale;
    const Eigen::Vector3d placed = *markers[k].nominal / (from > 0 ? from : 1.0);
    LandmarkPrior prior{k, {}, actorScale * placed, s};
    double nearest = placed.norm();
    const auto childPrior = [&](int child) {
      const Eigen::Vector3d joint = initial.articulation(child).restTranslation;
      return LandmarkPrior{k, offsets.terms[child], actorScale * (placed - joint), child};
    };
    for (int child : skeleton.children(s)) {
      if (offsets.terms[child].empty()) continue;
      const Eigen::Vector3d joint = initial.articulation(child).restTranslation;
      if ((placed - joint).norm() < nearest) {
        nearest = (placed - joint).norm();
        prior = childPrior(child);
      }
    }
    landmarkPriors.push_back(prior);
    if (prior.joint == s) continue;
    const int mirror = skeleton.find(skeleton.articulation(prior.joint).symmetricWith);
    if (mirror >= 0 && mirror != prior.joint && skeleton.articulation(mirror).parent == s &&
        !offsets.terms[mirror].empty() &&
        (placed - initial.articulation(mirror).restTranslation).norm() <=
            nearest + kLandmarkTieMm) {
      landmarkPriors.push_back(childPrior(mirror));
    }
  }
}

global::LandmarkPriorCost* GlobalFit::landmarkCost(const LandmarkPrior& prior,
                                                   double lambda) const {
  return new global::LandmarkPriorCost(groupCount, prior.jointTerms, prior.nominal,
                                       settings.landmarkToleranceMm, lambda);
}

GlobalFit::LandmarkLinearised GlobalFit::linearisedLandmark(const LandmarkPrior& prior,
                                                            double lambda, const double* theta,
                                                            const double* m) const {
  LandmarkLinearised out;
  out.dTheta.resize(3, groupCount);
  std::unique_ptr<global::LandmarkPriorCost> cost(landmarkCost(prior, lambda));
  const double* parameters[2] = {theta, m};
  double* jacobians[2] = {out.dTheta.data(), out.dLocal.data()};
  cost->Evaluate(parameters, out.residual.data(), jacobians);
  return out;
}

double GlobalFit::calibrationRms() const {
  const global::PoseLayout& layout = *poseLayout;
  double sum = 0.0;
  long count = 0;
  global::MarkerKinematics k;
  for (size_t c = 0; c < calibration.size(); ++c) {
    const int f = calibration[c];
    for (int m = 0; m < markerCount; ++m) {
      if (trial.isMissing(f, markers[m].trialMarker) || !result.markerLocal[m].allFinite() ||
          markers[m].weight <= 0.0) {
        continue;
      }
      global::evaluatePoint(skeleton, layout, offsets, &blocks[c * layout.ambientSize],
                            scales.data(), markers[m].segment,
                            Eigen::Vector3d(local[m * 3], local[m * 3 + 1], local[m * 3 + 2]),
                            false, &k, axes.count > 0 ? &axes : nullptr, phi.data());
      sum += (trial.position(f, markers[m].trialMarker) - k.position).squaredNorm();
      ++count;
    }
  }
  return count > 0 ? std::sqrt(sum / count) : kNaN;
}

bool GlobalFit::rescalePriors() {
  const double rms = calibrationRms();
  if (!std::isfinite(result.calibrationRms)) result.calibrationRms = rms;
  const double next = std::clamp(rms / settings.priorNoiseMm, kMinPriorScale, 1.0);
  if (!(next < kPriorScaleStep * priorScale)) return false;
  priorScale = next;
  result.calibrationRms = rms;
  return true;
}

void GlobalFit::addCalibrationProblem(ceres::Problem* problem, global::PoseManifold* manifold,
                                      ceres::ParameterBlockOrdering* ordering) {
  const global::PoseLayout& layout = *poseLayout;
  for (size_t c = 0; c < calibration.size(); ++c) {
    double* x = &blocks[c * layout.ambientSize];
    problem->AddParameterBlock(x, layout.ambientSize, manifold);
    ordering->AddElementToGroup(x, 0);
    const int f = calibration[c];
    for (int k = 0; k < markerCount; ++k) {
      if (trial.isMissing(f, markers[k].trialMarker)) continue;
      auto* cost = new global::MarkerCost(skeleton, layout, offsets, markers[k].segment,
                                          trial.position(f, markers[k].trialMarker),
                                          markers[k].weight, &axes);
      ceres::LossFunction* loss =
          settings.huberMm > 0 ? new ceres::HuberLoss(settings.huberMm) : nullptr;
      if (axes.count > 0) {
        problem->AddResidualBlock(cost, loss, {x, scales.data(), &local[k * 3], phi.data()});
      } else {
        problem->AddResidualBlock(cost, loss, {x, scales.data(), &local[k * 3]});
      }
    }
    if (layout.tangentSize > 6) {
      problem->AddResidualBlock(
          new global::FramePriorCost(skeleton, layout, settings.restWeight * framePriorShare(),
                                     settings.jointLimits, settings.limitWeight),
          nullptr, x);
    }
  }
  const double frameCount = static_cast<double>(calibration.size());
  std::vector<double> lambda(groupCount);
  for (int g = 0; g < groupCount; ++g) {
    lambda[g] = shapePriorWeight(g) * std::sqrt(frameCount) * groupLength[g];
  }
  problem->AddResidualBlock(new global::ScalePriorCost(lambda, startScales), nullptr,
                            scales.data());
  if (axes.count > 0 && problem->HasParameterBlock(phi.data())) {
    // The axes' tilts held toward the template's (mm per radian: the bone's length), and each
    // hinge's joint where HingePlaneCost puts it along its fitted axis (midway between the
    // parent and child joints, or nearest the parent joint).
    std::vector<double> axisLambda(axes.count);
    for (const auto& axis : axes.axes) {
      const double l = axisPriorWeight(axis) * std::sqrt(frameCount);
      for (int c = 0; c < axis.parameters; ++c) axisLambda[axis.parameter + c] = l;
    }
    problem->AddResidualBlock(
        new global::ScalePriorCost(axisLambda, std::vector<double>(axes.count, 0.0)), nullptr,
        phi.data());
    for (size_t i = 0; i < axes.axes.size(); ++i) {
      if (!axes.axes[i].hinge) continue;
      problem->AddResidualBlock(
          new global::HingePlaneCost(skeleton, offsets, axes, static_cast<int>(i),
                                     kHingePlaneWeight * std::sqrt(frameCount),
                                     settings.hingesMidway),
          nullptr, {scales.data(), phi.data()});
    }
    for (int p = 0; p < axes.count; ++p) {
      problem->SetParameterLowerBound(phi.data(), p, -kMaxAxisTilt);
      problem->SetParameterUpperBound(phi.data(), p, kMaxAxisTilt);
    }
  }
  // The landmark priors, as in the polish (lambda_m^2 per frame).
  if (settings.markerPriorWeight > 0.0) {
    const double w = landmarkPriorWeight() * std::sqrt(frameCount);
    for (const LandmarkPrior& prior : landmarkPriors) {
      const int k = prior.marker;
      if (!problem->HasParameterBlock(&local[k * 3])) continue;
      problem->AddResidualBlock(landmarkCost(prior, w), nullptr, {scales.data(), &local[k * 3]});
    }
  }
  // The shared blocks each in a group of its own: Ceres orders the blocks of one group by
  // address, which would make the order of the reduced system (and its rounding) depend on
  // where the allocator put `scales` and `local`.
  ordering->AddElementToGroup(scales.data(), 1);
  for (int k = 0; k < markerCount; ++k) {
    if (problem->HasParameterBlock(&local[k * 3])) {
      ordering->AddElementToGroup(&local[k * 3], 2 + k);
    }
  }
  if (problem->HasParameterBlock(phi.data())) {
    ordering->AddElementToGroup(phi.data(), 2 + markerCount);
  }
  // Length coefficients within [0.5, 2]; a free offset's components within twice the bone.
  for (int i = 0; i < n; ++i) {
    for (const auto& term : offsets.terms[i]) {
      const bool free = offsets.free[i] != global::kLengthOffset;
      problem->SetParameterLowerBound(scales.data(), term.parameter, free ? -2.0 : 0.5);
      problem->SetParameterUpperBound(scales.data(), term.parameter, 2.0);
    }
  }
}

// Called by Ceres after each iteration (the parameter blocks hold the current state): ends the
// solve at iteration `at` when `rescale` weakens the priors.
class RescaleCheck : public ceres::IterationCallback {
 public:
  RescaleCheck(std::function<bool()> rescale, int at) : rescale_(std::move(rescale)), at_(at) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& summary) override {
    if (summary.iteration != at_ || !rescale_()) return ceres::SOLVER_CONTINUE;
    rescaled = true;
    return ceres::SOLVER_TERMINATE_SUCCESSFULLY;
  }
  bool rescaled = false;

 private:
  std::function<bool()> rescale_;
  int at_;
};

bool GlobalFit::calibrate() {
  // ---- Stage 1: calibration on evenly spaced frames (Ceres, Schur elimination of the poses).
  const auto startCalibration = Clock::now();
  poseLayout.emplace(skeleton);
  const global::PoseLayout& layout = *poseLayout;
  blocks.assign(calibration.size() * layout.ambientSize, 0.0);
  for (size_t c = 0; c < calibration.size(); ++c) {
    layout.encode(skeleton, result.poses[calibration[c]], &blocks[c * layout.ambientSize]);
  }
  local.assign(static_cast<size_t>(markerCount) * 3, 0.0);
  for (int k = 0; k < markerCount; ++k) {
    for (int c = 0; c < 3; ++c) {
      local[k * 3 + c] = result.markerLocal[k].allFinite() ? result.markerLocal[k][c] : 0.0;
    }
  }
  bool cancelled = false;
  if (calibration.size() >= 2 && settings.maxIterations > 0 && groupCount > 0) {
    result.iterations = 0;
    // With the prior scale, the residual is measured after about 40 % of the iterations (it is
    // then close to its final value); when the scale falls, that solve stops there and the
    // calibration goes on from where it is with the priors weakened, at most kMaxPriorRescales
    // times, each further solve of at least as many iterations. A calibration whose scale stays
    // is one uninterrupted solve of maxIterations, as without it; one that rescales twice takes
    // at most 20 % more iterations (three times, 60 %), unless its scale falls to
    // kCleanPriorScale (then kCleanIterationFactor times as many). The priors weigh against
    // the data as at a residual of priorNoiseMm; result.calibrationRms is the residual that set
    // the scale (the first one measured while it stays 1).
    const bool scaled = settings.priorNoiseMm > 0.0;
    const int checkAt = std::max(1, (2 * settings.maxIterations + 4) / 5);
    int used = 0;
    int rescales = 0;
    for (;;) {
      ceres::Problem::Options problemOptions;
      problemOptions.cost_function_ownership = ceres::TAKE_OWNERSHIP;
      problemOptions.loss_function_ownership = ceres::TAKE_OWNERSHIP;
      problemOptions.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
      ceres::Problem problem(problemOptions);
      global::PoseManifold manifold(layout);
      auto* ordering = new ceres::ParameterBlockOrdering;
      addCalibrationProblem(&problem, &manifold, ordering);
      ceres::Solver::Options options;
      options.linear_solver_type = ceres::DENSE_SCHUR;
      options.linear_solver_ordering.reset(ordering);
      const int total = priorScale <= kCleanPriorScale
                            ? kCleanIterationFactor * settings.maxIterations
                            : settings.maxIterations;
      const int budget = std::max(total - used, checkAt);
      options.max_num_iterations = budget;
      // One thread: Ceres 2.1 sums the cost, the gradient and the Schur complement in the order
      // its threads happen to take the residual blocks, so more threads change the result's last
      // bits from run to run.
      options.num_threads = 1;
      options.function_tolerance = 1e-7;
      CeresProgress callback(progress, total, &cancelled, used);
      options.callbacks.push_back(&callback);
      RescaleCheck check([this] { return rescalePriors(); }, checkAt);
      const bool mayRescale = scaled && rescales < kMaxPriorRescales;
      if (mayRescale) {
        options.callbacks.push_back(&check);
        // The callback reads the state from the parameter blocks.
        options.update_state_every_iteration = true;
      }
      ceres::Solver::Summary summary;
      ceres::Solve(options, &problem, &summary);
      if (result.iterations == 0) result.initialCost = summary.initial_cost;  // the first solve
      result.iterations += static_cast<int>(summary.iterations.size());
      result.finalCost = summary.final_cost;
      if (summary.termination_type == ceres::FAILURE) {
        result.warnings.push_back("global calibration failed: " + summary.message);
      }

      const int steps = static_cast<int>(summary.iterations.size()) - 1;
      used += steps;
      if (cancelled) break;
      // A solve that converged before the check: the residual is measured at its end.
      const bool rescaled = check.rescaled || (mayRescale && steps < checkAt && rescalePriors());
      if (!rescaled) break;
      ++rescales;
    }
  }
  result.priorScale = priorScale;
  applyScales();
  axes.apply(phi.data(), &skeleton);
  for (int k = 0; k < markerCount; ++k) {
    if (!result.markerLocal[k].allFinite()) continue;  // never seen
    result.markerLocal[k] = Eigen::Vector3d(local[k * 3], local[k * 3 + 1], local[k * 3 + 2]);
  }
  for (size_t c = 0; c < calibration.size(); ++c) {
    const int f = calibration[c];
    const Pose hint = result.poses[f];
    layout.decode(skeleton, &blocks[c * layout.ambientSize], &hint, &result.poses[f]);
  }
  result.timings.emplace_back("global_calibration", secondsSince(startCalibration));
  return !cancelled;
}

// The calibration's normal equations with every frame's pose eliminated (the Schur complement
// over the shared unknowns: theta, then phi, then the markers' positions, 3 each from
// markerBase), the robust sum of squared residuals, and per stretch of consecutive calibration
// frames the sum of the frames' reduced gradients (their spread is the sandwich estimator's meat).
struct GlobalFit::ReducedSystem {
  int markerBase = 0;
  int shared = 0;
  Eigen::MatrixXd reduced;
  double sumSquares = 0.0;
  int residualCount = 0;
  int stretches = 0;
  std::vector<Eigen::VectorXd> stretchGradient;
};

void GlobalFit::addReducedFrame(size_t c, ReducedSystem* system) const {
  const global::PoseLayout& layout = *poseLayout;
  const int axisCount = axes.count;
  const int shared = system->shared;
  const int markerBase = system->markerBase;
  const double rest = settings.restWeight * framePriorShare();  // the calibration's
  const int f = calibration[c];
  const double* x = &blocks[c * layout.ambientSize];
  global::MarkerKinematics k;
  Eigen::MatrixXd hff = Eigen::MatrixXd::Zero(layout.tangentSize, layout.tangentSize);
  Eigen::MatrixXd hfs = Eigen::MatrixXd::Zero(layout.tangentSize, shared);
  Eigen::VectorXd gradientShared = Eigen::VectorXd::Zero(shared);
  Eigen::VectorXd gradientPose = Eigen::VectorXd::Zero(layout.tangentSize);
  for (int i = 6; i < layout.tangentSize; ++i) hff(i, i) += rest * rest;
  for (int m = 0; m < markerCount; ++m) {
    if (trial.isMissing(f, markers[m].trialMarker) || !result.markerLocal[m].allFinite()) {
      continue;
    }
    global::evaluatePoint(skeleton, layout, offsets, x, scales.data(), markers[m].segment,
                          result.markerLocal[m], true, &k, axisCount > 0 ? &axes : nullptr,
                          phi.data());
    const Eigen::Vector3d r =
        markers[m].weight * (trial.position(f, markers[m].trialMarker) - k.position);
    const double distance = r.norm();
    const double robust = huberWeight(distance, settings.huberMm);
    system->sumSquares += robust * distance * distance;
    system->residualCount += 3;
    const double w2 = robust * markers[m].weight * markers[m].weight;
    Eigen::Matrix<double, 3, Eigen::Dynamic> js(3, shared);
    js.setZero();
    js.leftCols(groupCount) = k.dGroups;
    if (axisCount > 0) js.middleCols(groupCount, axisCount) = k.dAxes;
    js.block<3, 3>(0, markerBase + 3 * m) = k.dLocal;
    hff.noalias() += w2 * k.dTangent.transpose() * k.dTangent;
    hfs.noalias() += w2 * k.dTangent.transpose() * js;
    system->reduced.noalias() += w2 * js.transpose() * js;
    gradientShared.noalias() += robust * markers[m].weight * (js.transpose() * r);
    gradientPose.noalias() += robust * markers[m].weight * (k.dTangent.transpose() * r);
  }
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(hff +
                                          1e-9 * Eigen::MatrixXd::Identity(hff.rows(), hff.cols()));
  system->reduced.noalias() -= hfs.transpose() * ldlt.solve(hfs);
  system->stretchGradient[c * system->stretches / calibration.size()] +=
      gradientShared - hfs.transpose() * ldlt.solve(gradientPose);
}

void GlobalFit::addReducedPriors(ReducedSystem* system) {
  Eigen::MatrixXd& reduced = system->reduced;
  const double frameCount = static_cast<double>(calibration.size());
  for (int g = 0; g < groupCount; ++g) {
    const double l = shapePriorWeight(g) * std::sqrt(frameCount) * groupLength[g];
    reduced(g, g) += l * l;
    priorShare[g] = reduced(g, g) > 0 ? l * l / reduced(g, g) : 1.0;
  }
  // The axes' prior and the hinges' plane condition, as in the calibration.
  for (const auto& axis : axes.axes) {
    const double l = axisPriorWeight(axis) * std::sqrt(frameCount);
    for (int c = 0; c < axis.parameters; ++c) {
      reduced(groupCount + axis.parameter + c, groupCount + axis.parameter + c) += l * l;
    }
  }
  const int markerBase = system->markerBase;
  for (const auto& row : hingePlaneRows()) {
    const double l = kHingePlaneWeight * std::sqrt(frameCount);
    reduced.topLeftCorner(markerBase, markerBase).noalias() += l * l * row * row.transpose();
  }
  // The landmark priors' rows where they are active (the calibration's weights).
  if (settings.markerPriorWeight <= 0.0) return;
  const double w = landmarkPriorWeight() * std::sqrt(frameCount);
  for (const LandmarkPrior& prior : landmarkPriors) {
    const int k = prior.marker;
    if (!result.markerLocal[k].allFinite()) continue;
    const LandmarkLinearised l = linearisedLandmark(prior, w, scales.data(), &local[k * 3]);
    for (int r = 0; r < 3; ++r) {
      Eigen::VectorXd row = Eigen::VectorXd::Zero(system->shared);
      row.head(groupCount) = l.dTheta.row(r).transpose();
      row.segment<3>(markerBase + 3 * k) = l.dLocal.row(r).transpose();
      reduced.noalias() += row * row.transpose();
    }
  }
}

Eigen::MatrixXd GlobalFit::jointCentreJacobian(int i, const Eigen::Vector3d& t, int markerBase,
                                               int shared,
                                               const std::vector<std::uint8_t>& calibrated) const {
  // The joint's centre relative to its parent segment's markers, t_j(theta) - mean_k m_k in the
  // parent's frame (t_j alone when no marker of the parent was seen): a shift of the parent's
  // origin that moves its markers and its child offsets together leaves it alone.
  const int parent = skeleton.articulation(i).parent;
  std::vector<int> parentMarkers;
  for (int m = 0; m < markerCount; ++m) {
    if (markers[m].segment == parent && result.markerLocal[m].allFinite() && calibrated[m]) {
      parentMarkers.push_back(m);
    }
  }
  // A turn of the parent's frame that carries its markers and child offsets along does not
  // count either (the pelvis turning about the axis through its hips, which fixes only two of
  // its frame's three turns, holds the hips' centres and moves its markers): the markers' small
  // rigid motion, least squares, their mean shift v and turn w = A^+ sum_k p_k x dm_k (p_k a
  // marker from the markers' centroid c, A = sum_k |p_k|^2 I - p_k p_k^T, rank 2 for two
  // markers), is taken off the joint's change, d = dt - v - w x (t - c).
  Eigen::MatrixXd jacobian = Eigen::MatrixXd::Zero(3, shared);
  for (const auto& term : offsets.terms[i]) jacobian.col(term.parameter) += term.basis;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (int m : parentMarkers) centroid += result.markerLocal[m];
  if (!parentMarkers.empty()) centroid /= static_cast<double>(parentMarkers.size());
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();
  for (int m : parentMarkers) {
    const Eigen::Vector3d p = result.markerLocal[m] - centroid;
    inertia += p.squaredNorm() * Eigen::Matrix3d::Identity() - p * p.transpose();
  }
  Eigen::Matrix3d turnOf = Eigen::Matrix3d::Zero();  // A^+
  if (parentMarkers.size() >= 2) {
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(inertia);
    const double largest = eigen.eigenvalues().maxCoeff();
    for (int e = 0; e < 3; ++e) {
      const double value = eigen.eigenvalues()[e];
      if (value > 1e-6 * largest) {
        turnOf += eigen.eigenvectors().col(e) * eigen.eigenvectors().col(e).transpose() / value;
      }
    }
  }
  const Eigen::Matrix3d lever = global::skew(t - centroid);
  for (int m : parentMarkers) {
    jacobian.block<3, 3>(0, markerBase + 3 * m) +=
        -Eigen::Matrix3d::Identity() / static_cast<double>(parentMarkers.size()) +
        lever * turnOf * global::skew(result.markerLocal[m] - centroid);
  }
  return jacobian;
}

void GlobalFit::estimateCovariance() {
  const global::PoseLayout& layout = *poseLayout;
  // Bone-length uncertainty: Schur complement of J^T J over the calibration frames; per shape
  // parameter, the share of its information that comes from its prior.
  const auto startCovariance = Clock::now();
  priorShare.assign(std::max(groupCount, 1), 1.0);
  // Per articulation: the statistical variance of its centre in the parent's frame, mm^2 (the
  // trace of its 3x3 covariance; NaN without one).
  jointVarianceStatistical.assign(n, std::numeric_limits<double>::quiet_NaN());
  if (calibration.size() >= 2 && groupCount > 0) {
    ReducedSystem system;
    system.markerBase = groupCount + axes.count;
    system.shared = system.markerBase + 3 * markerCount;
    const int shared = system.shared, markerBase = system.markerBase;
    system.reduced = Eigen::MatrixXd::Zero(shared, shared);
    system.stretches = std::clamp(static_cast<int>(calibration.size()) / 5, 2, 10);
    system.stretchGradient.assign(system.stretches, Eigen::VectorXd::Zero(shared));
    for (size_t c = 0; c < calibration.size(); ++c) addReducedFrame(c, &system);
    addReducedPriors(&system);
    Eigen::MatrixXd& reduced = system.reduced;
    // Markers absent from the calibration frames carry no information: keep them out.
    std::vector<std::uint8_t> calibrated(markerCount, 0);
    for (int m = 0; m < markerCount; ++m) {
      calibrated[m] = reduced(markerBase + 3 * m, markerBase + 3 * m) > 0.0;
    }
    for (int i = groupCount; i < shared; ++i) {
      if (reduced(i, i) <= 0.0) reduced(i, i) = 1.0;
    }
    const int parameters = shared + static_cast<int>(calibration.size()) * layout.tangentSize;
    const double variance = system.residualCount > parameters
                                ? system.sumSquares / (system.residualCount - parameters)
                                : system.sumSquares / std::max(1, system.residualCount);
    // Two estimates of the shape parameters' covariance: from the residual noise, R^-1 sigma^2 (R
    // the reduced normal matrix), and the sandwich R^-1 S R^-1 with S the spread of the
    // stretches' gradients, B / (B - 1) sum_b (G_b - mean G)(G_b - mean G)^T. Skin artefact
    // errs alike over consecutive frames and differs from one stretch of the motion to the next,
    // which the noise estimate cannot see; the larger of the two is reported.
    const int stretches = system.stretches;
    const Eigen::MatrixXd inverse = reduced.ldlt().solve(Eigen::MatrixXd::Identity(shared, shared));
    Eigen::VectorXd meanGradient = Eigen::VectorXd::Zero(shared);
    for (const Eigen::VectorXd& g : system.stretchGradient) meanGradient += g / stretches;
    Eigen::MatrixXd meat = Eigen::MatrixXd::Zero(shared, shared);
    for (const Eigen::VectorXd& g : system.stretchGradient) {
      meat.noalias() += (g - meanGradient) * (g - meanGradient).transpose();
    }
    meat *= double(stretches) / (stretches - 1);
    const Eigen::MatrixXd covariance = inverse * variance;
    const Eigen::MatrixXd sandwich = inverse * meat * inverse;
    // A bone's length |t_j(theta)| changes by u^T B d theta (u its unit direction, B its bases).
    for (int i = 0; i < n; ++i) {
      const Articulation& a = skeleton.articulation(i);
      if (offsets.terms[i].empty() || a.parent < 0) continue;
      const Eigen::Vector3d t = offsets.offset(skeleton, i, scales.data());
      if (!(t.norm() > 1e-9)) continue;
      Eigen::VectorXd gradient = Eigen::VectorXd::Zero(groupCount);
      for (const auto& term : offsets.terms[i]) {
        gradient[term.parameter] += t.normalized().dot(term.basis);
      }
      const double noise =
          gradient.dot(covariance.topLeftCorner(groupCount, groupCount) * gradient);
      const double spread =
          gradient.dot(sandwich.topLeftCorner(groupCount, groupCount) * gradient);
      result.boneLengthSdStatistical[skeleton.articulation(a.parent).name + "-" + a.name] =
          std::sqrt(std::max({0.0, noise, spread}));
      // The joint's centre: d = J d(theta, m), its variance the trace of J C J^T.
      const Eigen::MatrixXd jacobian = jointCentreJacobian(i, t, markerBase, shared, calibrated);
      const auto variance3 = [&](const Eigen::MatrixXd& c) {
        return (jacobian * c * jacobian.transpose()).trace();
      };
      jointVarianceStatistical[i] = std::max({0.0, variance3(covariance), variance3(sandwich)});
    }
  }

  result.timings.emplace_back("global_covariance", secondsSince(startCovariance));
}

void GlobalFit::makeMarkerModels() {
  // How each marker sits on its segment. Sliding markers start on the circle through their
  // calibrated position; the polish then refines its centre and radius with every frame.
  std::vector<PointTarget>& models = result.markerModels;
  models.resize(markerCount);
  for (int k = 0; k < markerCount; ++k) {
    const bool seenEver = result.markerLocal[k].allFinite();
    models[k] = PointTarget{markers[k].segment,
                            seenEver ? result.markerLocal[k] : Eigen::Vector3d::Zero(),
                            seenEver ? markers[k].weight : 0.0};
    if (!seenEver || !markers[k].noisy || settings.slidingMarkers != SlidingMarkers::kNoisy) {
      continue;
    }
    const std::optional<Eigen::Vector3d> axis = boneAxis(skeleton, markers[k].segment);
    if (!axis) continue;
    const Eigen::Vector3d& m = result.markerLocal[k];
    const Eigen::Vector3d radial = m - *axis * axis->dot(m);
    if (radial.norm() < kMinSlidingRadiusMm) continue;
    models[k].model = TargetModel::kCircle;
    models[k].axis = *axis;
    models[k].local = *axis * axis->dot(m);
    models[k].radius = radial.norm();
    models[k].reference = radial.normalized();
  }
}

motion::MotionPassOptions GlobalFit::motionPass(
    int round, int rounds, const std::vector<std::uint8_t>* polishActive) const {
  motion::MotionPassOptions pass;
  pass.progressBase = double(round) / rounds;
  pass.progressSpan = 1.0 / rounds;
  pass.finalPass = round + 1 == rounds;
  if (!pass.finalPass) pass.active = polishActive;
  if (pass.finalPass) {
    // The motion the fit outputs is tracked as `skelfit solve` tracks a trial with the fitted
    // skeleton: each chunk from a rigid start, articulations left far off restarted from a
    // grid, frames fitted to their markers and then smoothed both ways. Warm-started from the
    // initialisation's poses instead, a pose lost there stays lost: CMU's 85_02 kept its pelvis
    // and thighs 100 to 250 mm off for 1.8 s of fast motion (frame residuals up to 73 mm,
    // 21.7 mm over the trial; 8.8 mm now, as its solve gives). The skeleton is the same; on the
    // 60 s benchmark gym the fit takes 4 % longer.
    pass.coldStart = true;
    pass.smoothFirstSweep = false;
    pass.smoothingSweeps = kTrialSmoothingSweeps;
  }
  return pass;
}

// The polish's linear least squares in (coefficients, axes' tilts, marker positions), each
// posed frame's root position eliminated: its columns and normal equations.
struct GlobalFit::PolishSystem {
  // Unknowns per marker: a fixed one's position (3), a circle's centre along the bone and
  // radius (2), with each frame's angle held at its observation's.
  std::vector<int> markerColumn;
  int shared = 0;
  std::vector<Eigen::Vector3d> referenceSum;  // a circle's radial directions over the frames
  Eigen::MatrixXd normal;
  Eigen::VectorXd rhs;
  int posedFrames = 0;
  // Per-frame scratch.
  std::vector<Eigen::Isometry3d> world;
  std::vector<int> columns;
  Eigen::Matrix<double, 3, Eigen::Dynamic> compact;
  Eigen::MatrixXd products;
  Eigen::Matrix<double, 3, Eigen::Dynamic> sumA;
};

GlobalFit::PolishSystem GlobalFit::polishSystem() const {
  PolishSystem system;
  const std::vector<PointTarget>& models = result.markerModels;
  system.markerColumn.resize(markerCount);
  system.shared = groupCount + axes.count;
  for (int k = 0; k < markerCount; ++k) {
    system.markerColumn[k] = system.shared;
    system.shared += models[k].model == TargetModel::kCircle ? 2 : 3;
  }
  system.referenceSum.assign(markerCount, Eigen::Vector3d::Zero());
  system.normal = Eigen::MatrixXd::Zero(system.shared, system.shared);
  system.rhs = Eigen::VectorXd::Zero(system.shared);
  system.compact.resize(3, system.shared);
  system.sumA.resize(3, system.shared);
  return system;
}

void GlobalFit::addPolishFrame(int f, const MarkerTrial& observations, PolishSystem* system) const {
  const std::vector<PointTarget>& models = result.markerModels;
  const int axisCount = axes.count;
  std::vector<Eigen::Isometry3d>& world = system->world;
  std::vector<int>& columns = system->columns;
  auto& compact = system->compact;
  auto& sumA = system->sumA;
  ++system->posedFrames;
  forwardKinematics(skeleton, result.poses[f], &world);
  double totalWeight = 0.0;
  Eigen::Vector3d weightedObservations = Eigen::Vector3d::Zero();
  sumA.setZero();
  for (int k = 0; k < markerCount; ++k) {
    if (observations.isMissing(f, markers[k].trialMarker) || models[k].weight <= 0 ||
        !result.markerLocal[k].allFinite()) {
      continue;
    }
    const Eigen::Vector3d o = observations.position(f, markers[k].trialMarker);
    const int s = markers[k].segment;
    // x = r + sum_j R_parent(j) t_j p_g(j) + R_s m_k: a few group columns and the marker's
    // own three, gathered compactly.
    columns.clear();
    int count = 0;
    for (int j = s; j >= 0; j = skeleton.articulation(j).parent) {
      if (offsets.terms[j].empty()) continue;
      const int parent = skeleton.articulation(j).parent;
      const Eigen::Matrix3d parentRotation =
          parent >= 0 ? world[parent].linear()
                      : Eigen::Matrix3d(result.poses[f].rootOrientation.normalized());
      for (const auto& term : offsets.terms[j]) {
        const Eigen::Vector3d column = parentRotation * term.basis;
        const auto existing = std::find(columns.begin(), columns.end(), term.parameter);
        if (existing != columns.end()) {
          compact.col(existing - columns.begin()) += column;
        } else {
          columns.push_back(term.parameter);
          compact.col(count++) = column;
        }
      }
    }
    const PointTarget& model = models[k];
    const Eigen::Vector3d observedLocal = world[s].inverse() * o;
    const Eigen::Vector3d predicted = world[s] * model.nearestPoint(observedLocal);
    if (axisCount > 0) {
      for (int j = s; j >= 0; j = skeleton.articulation(j).parent) {
        const int index = axes.of[j];
        if (index < 0) continue;
        const Articulation& a = skeleton.articulation(j);
        const global::AxisModel::Axis& fitted = axes.axes[index];
        // The rotation before the fitted DOF's angle (the DOFs before it included) and the
        // point behind it in the frame after it: the fitted DOF is the articulation's last
        // (AxisModel::Axis::dof), so that frame is the segment's own.
        Eigen::Matrix3d before = world[a.parent].linear() * a.restRotation.toRotationMatrix();
        const double* angles = &result.poses[f].dofValues[skeleton.dofOffset(j)];
        for (int d = 0; d < fitted.dof; ++d) {
          before = before * Eigen::AngleAxisd(angles[d], a.dofs[d].axis).toRotationMatrix();
        }
        const Eigen::Vector3d w =
            world[j].linear().transpose() * (predicted - world[j].translation());
        const Eigen::Matrix<double, 3, 2> block =
            axes.pointJacobian(index, phi.data(), before, angles[fitted.dof], w);
        for (int c = 0; c < fitted.parameters; ++c) {
          columns.push_back(groupCount + fitted.parameter + c);
          compact.col(count++) = block.col(c);
        }
      }
    }
    const int markerColumn = system->markerColumn[k];
    if (model.model == TargetModel::kCircle) {
      // x = ... + R_s (t a + r n_f), n_f the unit radial direction toward the observation.
      const Eigen::Vector3d radial = model.nearestPoint(observedLocal) - model.local;
      if (!(radial.norm() > 1e-9)) continue;
      const Eigen::Vector3d direction = radial.normalized();
      system->referenceSum[k] += direction;
      columns.push_back(markerColumn);
      compact.col(count++) = world[s].linear() * model.axis;
      columns.push_back(markerColumn + 1);
      compact.col(count++) = world[s].linear() * direction;
    } else {
      for (int c = 0; c < 3; ++c) {
        columns.push_back(markerColumn + c);
        compact.col(count++) = world[s].linear().col(c);
      }
    }
    const double distance = models[k].weight * (o - predicted).norm();
    const double robust = huberWeight(distance, settings.huberMm);
    const double c = robust * models[k].weight * models[k].weight;
    const auto block = compact.leftCols(count);
    system->products.noalias() = c * block.transpose() * block;
    const Eigen::VectorXd projected = c * (block.transpose() * o);
    for (int a = 0; a < count; ++a) {
      system->rhs[columns[a]] += projected[a];
      sumA.col(columns[a]) += c * block.col(a);
      for (int b = 0; b < count; ++b) {
        system->normal(columns[a], columns[b]) += system->products(a, b);
      }
    }
    weightedObservations += c * o;
    totalWeight += c;
  }
  if (totalWeight <= 0) return;
  // Eliminate the frame's root position r = (sum c o - sum c A s) / sum c.
  system->normal.noalias() -= sumA.transpose() * sumA / totalWeight;
  system->rhs.noalias() -= sumA.transpose() * weightedObservations / totalWeight;
}

void GlobalFit::addPolishPriors(PolishSystem* system) const {
  const std::vector<PointTarget>& models = result.markerModels;
  Eigen::MatrixXd& normal = system->normal;
  Eigen::VectorXd& rhs = system->rhs;
  const int posedFrames = system->posedFrames;
  for (int g = 0; g < groupCount; ++g) {
    const double l2 = std::pow(shapePriorWeight(g) * groupLength[g], 2) * posedFrames;
    normal(g, g) += l2;
    rhs[g] += l2 * startScales[g];
  }
  // Each hinge with a fitted axis keeps its joint where HingePlaneCost puts it along that axis,
  // and the axes' tilts are held toward the template's as in the calibration (the step d phi
  // toward -phi).
  const int hingeColumns = groupCount + axes.count;
  for (const auto& row : hingePlaneRows()) {
    normal.topLeftCorner(hingeColumns, hingeColumns).noalias() +=
        kHingePlaneWeight * kHingePlaneWeight * posedFrames * row * row.transpose();
  }
  for (const auto& axis : axes.axes) {
    const double l2 = std::pow(axisPriorWeight(axis), 2) * posedFrames;
    for (int c = 0; c < axis.parameters; ++c) {
      const int column = groupCount + axis.parameter + c;
      normal(column, column) += l2;
      rhs[column] -= l2 * phi[axis.parameter + c];
    }
  }
  // Landmark priors (lambda_m^2 F per frame), linearised where they are active: the residual
  // r(theta, m_k) ~ r0 + J (p - p0), LandmarkPriorCost's own Jacobian J (lambda 1) at the
  // current p0 = (theta, m_k), so its rows J and target J p0 - r0.
  if (settings.markerPriorWeight <= 0.0) return;
  const double w2 = std::pow(landmarkPriorWeight(), 2) * posedFrames;
  for (const LandmarkPrior& prior : landmarkPriors) {
    const int k = prior.marker;
    if (models[k].model != TargetModel::kFixed || !result.markerLocal[k].allFinite() ||
        models[k].weight <= 0) {
      continue;
    }
    const LandmarkLinearised l =
        linearisedLandmark(prior, 1.0, scales.data(), result.markerLocal[k].data());
    if (l.residual.isZero(0.0)) continue;  // inside its tolerance
    for (int r = 0; r < 3; ++r) {
      Eigen::VectorXd row = Eigen::VectorXd::Zero(system->shared);
      row.head(groupCount) = l.dTheta.row(r).transpose();
      row.segment<3>(system->markerColumn[k]) = l.dLocal.row(r).transpose();
      double target = -l.residual[r];
      for (int g = 0; g < groupCount; ++g) target += l.dTheta(r, g) * scales[g];
      for (int c = 0; c < 3; ++c) target += l.dLocal(r, c) * result.markerLocal[k][c];
      normal.noalias() += w2 * row * row.transpose();
      rhs.noalias() += w2 * target * row;
    }
  }
}

void GlobalFit::applyPolish(const Eigen::VectorXd& solution, const PolishSystem& system) {
  std::vector<PointTarget>& models = result.markerModels;
  for (int i = 0; i < n; ++i) {
    for (const auto& term : offsets.terms[i]) {
      scales[term.parameter] = std::clamp(
          solution[term.parameter], offsets.free[i] != global::kLengthOffset ? -2.0 : 0.5, 2.0);
    }
  }
  for (int k = 0; k < markerCount; ++k) {
    if (!result.markerLocal[k].allFinite()) continue;
    PointTarget& model = models[k];
    const int column = system.markerColumn[k];
    if (model.model == TargetModel::kCircle) {
      const double along = solution[column];
      const double radius = solution[column + 1];
      if (!(radius > 0.0)) continue;  // no frame saw it: keep the circle it had
      model.local = model.axis * along;
      model.radius = radius;
      const Eigen::Vector3d reference =
          system.referenceSum[k] - model.axis * model.axis.dot(system.referenceSum[k]);
      if (reference.norm() > 1e-9) model.reference = reference.normalized();
      result.markerLocal[k] = model.restPoint();
    } else {
      result.markerLocal[k] = solution.segment<3>(column);
      model.local = result.markerLocal[k];
    }
  }
  applyScales();
  for (int q = 0; q < axes.count; ++q) {
    phi[q] = std::clamp(phi[q] + solution[groupCount + q], -kMaxAxisTilt, kMaxAxisTilt);
  }
  axes.apply(phi.data(), &skeleton);
}

void GlobalFit::polish(const MarkerTrial& observations,
                       const std::vector<std::uint8_t>& polishActive) {
  // Linear least squares in (coefficients, marker positions, root positions) with the rotations
  // of every posed frame fixed; IRLS weights for the Huber loss. With fitted axes, a
  // Gauss-Newton step of their tilts (axes.count columns after theta), the marker's lab position
  // linearised in them at the current axes.
  PolishSystem system = polishSystem();
  for (int f = 0; f < frames; ++f) {
    if (result.posed[f] && polishActive[f]) addPolishFrame(f, observations, &system);
  }
  addPolishPriors(&system);
  for (int i = 0; i < system.shared; ++i) system.normal(i, i) += 1e-9;
  const Eigen::VectorXd solution = system.normal.ldlt().solve(system.rhs);
  if (solution.allFinite()) {
    applyPolish(solution, system);
  } else {
    result.warnings.push_back("global polish: the linear refinement was singular; skipped");
  }
}

bool GlobalFit::solvePosesAndPolish() {
  // ---- Stages 2 and 3: every frame's pose, then all-frame linear refinement of the skeleton.
  makeMarkerModels();
  const std::vector<PointTarget>& models = result.markerModels;
  // Soft tissue: the observations with each marker's modelled displacement taken away (the trial
  // itself until the first estimate).
  SoftTissueModel softTissue(skeleton, markers, models);
  MarkerTrial corrected;
  const MarkerTrial* observations = &trial;
  const auto startMotion = Clock::now();
  const int rounds = settings.polishIterations + 1;
  // The rounds before the last solve and refine on every `polishStride`-th frame (about 3000
  // frames whatever the trial's length; every frame with the soft-tissue model, whose estimate
  // needs each frame's current pose); the last pass solves every frame.
  const int polishStride = settings.softTissueWeight > 0.0 ? 1 : std::max(1, frames / 3000);
  std::vector<std::uint8_t> polishActive(frames, 0);
  for (int f = 0; f < frames; f += polishStride) polishActive[f] = 1;
  for (int round = 0; round < rounds; ++round) {
    const motion::MotionPassOptions pass =
        motionPass(round, rounds, polishStride > 1 ? &polishActive : nullptr);
    // The passes that feed the polish with the calibration's per-frame priors; the last one as
    // `skelfit solve` tracks the trial.
    GlobalSettings passSettings = settings;
    if (!pass.finalPass) {
      passSettings.restWeight *= framePriorShare();
      passSettings.smoothnessWeight *= framePriorShare();
    }
    if (!motion::solveMotion(skeleton, models, *observations, markers, passSettings, threads,
                             &result.poses, &result.posed, progress, pass)) {
      return false;
    }
    if (round + 1 == rounds) break;
    if (settings.softTissueWeight > 0.0) {
      softTissue.estimate(trial, result.poses, result.posed, settings.softTissueWeight);
      corrected = softTissue.corrected(trial, result.poses, result.posed);
      observations = &corrected;
    }
    polish(*observations, polishActive);
  }
  result.timings.emplace_back("global_motion", secondsSince(startMotion));

  // Residuals and the fitted skeleton's marker attachments.
  motion::motionResiduals(skeleton, *observations, markers, models, result.poses, result.posed,
                          &result.markerRms, &result.frameRms, &result.rms);
  return true;
}

void GlobalFit::report() {
  std::vector<PointTarget>& models = result.markerModels;
  // Bone uncertainty: the statistical part and the skin artefact's, kappa times the residual RMS
  // of the markers on the bone's segment, its parent and its child (the two joints' segments).
  const auto artefactSd = [&](int child) {
    if (child < 0 || !(settings.artefactSdFactor > 0.0)) return 0.0;
    const int segment = skeleton.articulation(child).parent;
    const int grand = segment >= 0 ? skeleton.articulation(segment).parent : -1;
    double sum = 0.0;
    int count = 0;
    for (int k = 0; k < markerCount; ++k) {
      const int s = markers[k].segment;
      if ((s == segment || s == child || (grand >= 0 && s == grand)) &&
          std::isfinite(result.markerRms[k])) {
        sum += result.markerRms[k] * result.markerRms[k];
        ++count;
      }
    }
    return count > 0 ? settings.artefactSdFactor * std::sqrt(sum / count) : 0.0;
  };
  for (const auto& [name, statistical] : result.boneLengthSdStatistical) {
    const int child = skeleton.find(name.substr(name.find('-') + 1));
    result.boneLengthSd[name] = std::hypot(statistical, artefactSd(child));
  }
  // Per joint: the fitted offset beside the template's.
  for (int i = 0; i < n; ++i) {
    const Articulation& a = skeleton.articulation(i);
    if (offsets.terms[i].empty() || a.parent < 0) continue;
    GlobalResult::JointOffset joint;
    joint.name = a.name;
    joint.model = offsets.free[i] == global::kFreeOffset    ? "free"
                  : offsets.free[i] == global::kPlaneOffset ? "plane"
                                                            : "length";
    joint.offset = offsets.offset(skeleton, i, scales.data());
    joint.templateOffset = initial.articulation(i).restTranslation;
    if (joint.templateOffset.norm() > 1e-9) {
      joint.movedMm =
          (joint.offset - joint.templateOffset.normalized() * joint.offset.norm()).norm();
    }
    if (axes.count > 0 && axes.of[i] >= 0) {
      const int dof = axes.axes[axes.of[i]].dof;
      const Eigen::Vector3d fitted = a.dofs[dof].axis.normalized();
      const Eigen::Vector3d original = initial.articulation(i).dofs[dof].axis.normalized();
      joint.axisTiltDegrees =
          std::acos(std::clamp(fitted.dot(original), -1.0, 1.0)) * 180.0 / M_PI;
    }
    for (const auto& term : offsets.terms[i]) joint.priorShare += priorShare[term.parameter];
    joint.priorShare /= static_cast<double>(offsets.terms[i].size());
    // Its precision, as the bone's SD: the statistical part and the skin artefact's (the same
    // markers as the bone's), unless the prior rather than the data places it.
    if (std::isfinite(jointVarianceStatistical[i]) && joint.priorShare < kDataPlacedShare) {
      const double artefact = artefactSd(i);
      joint.precisionStatistical = std::sqrt(jointVarianceStatistical[i]);
      joint.precision = std::sqrt(jointVarianceStatistical[i] + artefact * artefact);
    }
    result.jointOffsets.push_back(joint);
  }
  // Per landmark: how far from the marker set's nominal spot relative to its joint it ended
  // (placed from two joints: the farther).
  for (const LandmarkPrior& prior : landmarkPriors) {
    const int k = prior.marker;
    if (!result.markerLocal[k].allFinite()) continue;
    std::unique_ptr<global::LandmarkPriorCost> cost(landmarkCost(prior, 1.0));
    const double distance = cost->excess(scales.data(), result.markerLocal[k].data()).norm();
    const std::string& label = trial.labels()[markers[k].trialMarker];
    if (result.landmarks.empty() || result.landmarks.back().label != label) {
      result.landmarks.push_back({label, skeleton.articulation(prior.joint).name, distance, 0.0});
    } else if (distance > result.landmarks.back().distanceMm) {
      result.landmarks.back().distanceMm = distance;
      result.landmarks.back().joint = skeleton.articulation(prior.joint).name;
    }
    GlobalResult::Landmark& landmark = result.landmarks.back();
    landmark.beyondMm = std::max(0.0, landmark.distanceMm - settings.landmarkToleranceMm);
  }
  if (std::isfinite(result.startRms) && result.rms > result.startRms) {
    char text[200];
    std::snprintf(
        text, sizeof text,
        "global stage: the fit's marker residual (%.2f mm) is above its start's (%.2f mm)",
        result.rms, result.startRms);
    result.warnings.push_back(text);
  }
  for (int i = 0; i < n; ++i) skeleton.articulation(i).markers.clear();
  for (int k = 0; k < markerCount; ++k) {
    MarkerAttachment attachment;
    attachment.label = trial.labels()[markers[k].trialMarker];
    attachment.localPosition = result.markerLocal[k];
    attachment.weight = markers[k].weight;
    attachment.noisy = markers[k].noisy;
    attachment.circle = slidingCircle(models[k]);
    skeleton.articulation(markers[k].segment).markers.push_back(attachment);
  }
  result.timings.emplace_back("global", secondsSince(startAll));
}

}  // namespace

GlobalResult runGlobalStage(const MarkerTrial& trial, const SkeletonTemplate& initial,
                            const std::vector<Pose>& initialPoses,
                            const std::vector<GlobalMarker>& markers,
                            const GlobalSettings& settings, const GlobalProgress& progress) {
  GlobalFit fit(trial, initial, initialPoses, markers, settings, progress);
  return fit.run();
}

const GlobalResult::JointOffset* GlobalResult::jointOffset(const std::string& name) const {
  for (const JointOffset& joint : jointOffsets) {
    if (joint.name == name) return &joint;
  }
  return nullptr;
}

double GlobalResult::posedShare() const {
  if (posed.empty()) return 0.0;
  int count = 0;
  for (std::uint8_t p : posed) count += p != 0;
  return static_cast<double>(count) / static_cast<double>(posed.size());
}

MarkerTrial fittedTrial(const MarkerTrial& source, const GlobalResult& result,
                        const std::vector<GlobalMarker>& markers) {
  const SkeletonTemplate& skeleton = result.skeleton;
  std::vector<std::string> labels;
  for (const Articulation& a : skeleton.articulations()) labels.push_back(a.name);
  for (const GlobalMarker& m : markers) labels.push_back(source.labels().at(m.trialMarker));
  MarkerTrial out(labels, source.frameCount(), source.rate());
  out.setFirstFrame(source.firstFrame());
  out.setSourceUnits("mm");
  const int joints = skeleton.articulationCount();
  std::vector<Eigen::Isometry3d> world;
  for (int f = 0; f < source.frameCount(); ++f) {
    if (f >= static_cast<int>(result.posed.size()) || !result.posed[f]) continue;
    forwardKinematics(skeleton, result.poses[f], &world);
    for (int j = 0; j < joints; ++j) out.setPosition(f, j, world[j].translation());
    for (size_t k = 0; k < markers.size(); ++k) {
      if (!result.markerLocal[k].allFinite()) continue;
      const Eigen::Isometry3d& frame = world[markers[k].segment];
      Eigen::Vector3d local = result.markerLocal[k];
      if (k < result.markerModels.size() && !source.isMissing(f, markers[k].trialMarker)) {
        local = result.markerModels[k].nearestPoint(frame.inverse() *
                                                    source.position(f, markers[k].trialMarker));
      }
      out.setPosition(f, joints + static_cast<int>(k), frame * local);
    }
  }
  return out;
}

std::vector<GlobalMarker> globalMarkers(const MarkerTrial& trial, const LocalResult& local,
                                        const MarkerSet& markerSet) {
  const SkeletonTemplate& skeleton = local.adjustment.skeleton;
  std::vector<GlobalMarker> markers;
  for (int k = 0; k < trial.markerCount() && k < static_cast<int>(local.assignments.size()); ++k) {
    const MarkerAssignment& assignment = local.assignments[k];
    if (assignment.segment < 0 || assignment.weight <= 0.0 || trial.seenCount(k) == 0) continue;
    GlobalMarker marker{k, assignment.segment, assignment.weight, assignment.noisy, std::nullopt,
                        false};
    const int entry = markerSet.find(MarkerSet::stripSubject(trial.labels()[k]));
    if (entry >= 0 && markerSet.entries()[entry].localPosition &&
        assignment.segment < skeleton.articulationCount() &&
        skeleton.find(markerSet.entries()[entry].segment) == assignment.segment) {
      // A segment's markers scale with its bone: the first child's coefficient, else its own.
      double scale = skeleton.articulation(assignment.segment).lengthScale;
      for (int child : skeleton.children(assignment.segment)) {
        if (skeleton.articulation(child).restTranslation.norm() > 0) {
          scale = skeleton.articulation(child).lengthScale;
          break;
        }
      }
      marker.nominal = scale * *markerSet.entries()[entry].localPosition;
      // Landmarks: the marker set's markers that are not of the noisy class (wands, skin over
      // muscle).
      marker.landmark = !markerSet.entries()[entry].noisy;
    }
    markers.push_back(marker);
  }
  return markers;
}

void addRigidSetPointWarnings(const MarkerTrial& trial, const LocalResult& local,
                              const std::vector<GlobalMarker>& markers, GlobalResult* result) {
  const auto sourceOf = [&](const GlobalMarker& marker) -> const std::string& {
    static const std::string none;
    const int k = marker.trialMarker;
    return k >= 0 && k < static_cast<int>(local.assignments.size()) ? local.assignments[k].source
                                                                     : none;
  };
  std::vector<double> labelled;
  for (size_t i = 0; i < markers.size() && i < result->markerRms.size(); ++i) {
    if (sourceOf(markers[i]) == "label" && std::isfinite(result->markerRms[i])) {
      labelled.push_back(result->markerRms[i]);
    }
  }
  if (labelled.empty()) return;
  const double typical = median(labelled);
  const double limit = std::max(10.0, 3.0 * typical);
  for (size_t i = 0; i < markers.size() && i < result->markerRms.size(); ++i) {
    const double rms = result->markerRms[i];
    if (sourceOf(markers[i]) != "partition" || !std::isfinite(rms) || rms <= limit) continue;
    char figures[160];
    std::snprintf(figures, sizeof figures, "%.1f mm RMS from the fitted skeleton (%.1f mm",
                  rms, typical);
    result->warnings.push_back(
        "point " + trial.labels()[markers[i].trialMarker] + ", fitted on " +
        result->skeleton.articulation(markers[i].segment).name +
        " through its rigid sets, stays " + figures +
        " for the marker set's markers, median): it may not move with that segment; leave it "
        "out with a manual association");
  }
}

GlobalResult runGlobalStage(const MarkerTrial& trial, const LocalResult& local,
                            const MarkerSet& markerSet, const GlobalSettings& settings,
                            const GlobalProgress& progress) {
  if (!local.adjustment.done ||
      static_cast<int>(local.adjustment.poses.size()) != trial.frameCount()) {
    throw InputError(ErrorKind::kInvalid, trial.sourceFile(),
                     "the local stage produced no skeleton to refine (too few joints estimated)");
  }
  return runGlobalStage(trial, local.adjustment.skeleton, local.adjustment.poses,
                        globalMarkers(trial, local, markerSet), settings, progress);
}

}  // namespace skelfit
