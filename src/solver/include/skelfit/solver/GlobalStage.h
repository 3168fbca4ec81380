#pragma once
// The global technique (paper section 4): the whole articulated skeleton refined by least
// squares over the frames, initialised by the local stage.
//
// State P_body = [P_skel, P_motion] (section 4.1): P_skel holds the shape parameters theta,
// which give every articulation's offset t_j(theta) in its parent's frame (global::OffsetModel:
// a length coefficient p_g times the template's offset, or with freeOffsets a free 3-D offset, or
// a hinge's offset in the plane normal to its axis), and the position m_k of every marker in its
// segment's frame; P_motion holds per frame f the root position and orientation and every DOF
// (three-DOF articulations as a unit quaternion, others as angles). With W_s(P_f) the forward
// kinematics of eq. 12 (D = D_rot x D_ini per DOF), the model of marker k on segment s_k is
// x_k(f) = W_{s_k}(P_f) m_k and the global fit minimises
//
//   sum_f sum_k rho_H( (w_k |o_k(f) - x_k(f)|)^2 )                         (markers, eq. 13)
// + sum_f sum_j (lambda_rest |q_j(f) (-) q_j^rest|)^2                      (unobservable DOFs)
// + sum_f sum_j (lambda_limit excess(q_j(f), limits_j))^2                  (optional limits)
// + sum_i (lambda_i sqrt(F) |b_i| (theta_i - theta_i^0))^2                 (shape prior)
// + sum_f sum_j (lambda_s |q_j(f) (-) q_j(f-1)|)^2                         (smoothness)
// + sum_k (lambda_m sqrt(F) max(0, |m_k - J_k(theta) - d_k| - tol))^2      (landmark prior)
//
// where rho_H is Huber's loss (scale huberMm) so that a swapped or ghost marker in a few frames
// cannot pull the skeleton, missing samples have no residual, w_k is the attachment weight.
// The shape prior holds each parameter near its start: lambda_p (lengthPriorWeight) for length
// coefficients, weakPriorFactor times more for weakly observable bones (a segment at either end
// with fewer than two markers: their start is the template scaled by the median coefficient),
// and lambda_o (offsetPriorWeight) for the components of free offsets.
//
// Landmark prior: with free marker positions the distal joint of a limb segment can slide along
// the bone with all its markers, and skin artefact that follows the joint angles moves it there.
// Each anatomical landmark k (a marker of the marker set that is not of the noisy class: wands
// and skin over muscle have none) is held within tol (landmarkToleranceMm) of where the marker
// set puts it relative to its nearest joint J_k (the segment's origin or one of its child
// joints), d_k: a lateral epicondyle at the knee's level, an iliac spine a hand's breadth from
// the hip centre. It does not scale with the bone, so a marker placed a few centimetres off its
// nominal spot (as technicians place them) moves the joint by the misplacement at most, not by
// the bone's length: on HDM05 actor bd the earlier prior, "bone coefficient x nominal placement"
// along the bone, lengthened a femur by 130 mm on its own.
//
// The shape, axis and landmark priors' lambdas above are multiplied by the prior scale
// s = sigma / sigma_ref (at most 1, at least 0.02), sigma the calibration's marker residual RMS
// measured after 40 % of its iterations and sigma_ref GlobalSettings::priorNoiseMm: the priors
// are stated for the residual of a real actor's gym; a gym the model fits better carries more
// information per sample. Below s = 0.1 (data nearly free of skin artefact) the landmark prior
// is weakened by a further (s / 0.1)^4, and the per-frame priors of the calibration and of the
// motion passes before the last (lambda_rest, lambda_s) by (s / 0.1)^2; above it they keep
// their weights.
//
// Soft tissue (softTissueWeight > 0, applied in the polish): a fixed marker's position in its
// segment frame is m_k + B_k (phi_k(f) - mean phi_k), phi_k(f) the DOF values of the segment's
// own articulation and of its children in frame f (a linear soft-tissue-artefact model). B_k is
// estimated by ridge regression (lambda_st^2 |B_k|^2 per frame) of the marker's segment-frame
// residuals on the centred angles, and the modelled displacement is taken off the observations
// of the following pose pass and polish. The marker residuals are those of this model; fitted
// marker positions (fittedTrial) are the rigid m_k. Off by default: on the realistic gym (0.1)
// it lowers the marker residual by a third and the joint-centre errors slightly but leaves the
// bone lengths as they are to within a millimetre (the displacement it can tell from a pose
// change is the non-rigid part; the rigid part that biases the bones stays in the poses), and it
// does not help the noise-only or hard gyms.
//
// Solving, in stages that each lower the same objective, after an initialisation: from each
// candidate start (the local stage's skeleton; when it has implausible bones, a coefficient more
// than a quarter from the median, also the same with those set to the median and the template
// scaled by the median),
// with the marker set's nominal placements, every frame's pose is tracked, each chunk from a rigid
// start (the local stage's poses may hold a shoulder girdle that one marker determines in another
// basin), each marker's starting position is its mean observed position in its segment's frame,
// and the start with the smallest marker residual is kept (a warning names it when it is not the
// local stage's). The fit's final residual is held against that start's: a fit that ends above
// its start says so in a warning.
//  1. calibration: Ceres on evenly spaced calibration frames: the frame poses are the eliminated
//     blocks of a Schur-complement solver (as in bundle adjustment), the coefficients and marker
//     positions the shared ones; analytic Jacobians; on one thread (Ceres' threads sum in the
//     order they take the residual blocks);
//  2. motion: every frame's pose with the skeleton fixed (PoseSolver), forward then a symmetric
//     smoothing sweep, warm-started from the neighbouring frame, in parallel chunks of 10 s (the
//     same for any thread count; the first fit with the nominal placements starts each chunk from
//     a rigid fit of its best-seen segment);
//  3. polish: with every frame's rotations fixed the model is linear in (p, m, root positions),
//     so one exact linear least-squares step over all frames refines the skeleton with every
//     frame (iteratively reweighted for the Huber loss, with the landmark and shape priors),
//     followed by stage 2 again on the observations less the soft-tissue displacement estimated
//     before it.
// The bone-length uncertainty has two parts. The statistical part is the covariance of the
// shape parameters marginalised over the calibration poses (inverse of the Schur complement R of
// J^T J), taken as the larger of the residual-noise estimate R^-1 sigma^2 and the sandwich
// R^-1 S R^-1, S the spread of the reduced gradients summed over stretches of consecutive
// calibration frames: skin artefact errs alike within a stretch of the motion and differently
// from one to the next, which the noise estimate cannot see. The artefact part is the bias that
// skin artefact leaves alike in every stretch (a gym repeats its motions): artefactSdFactor times
// the final marker residual RMS of the markers on the bone's segment and its neighbours; the
// two add in quadrature.
// The result depends on the trial and the settings only: any thread count, and any run, gives the
// same bits.

#include <cstdint>
#include <functional>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "skelfit/core/MarkerTrial.h"
#include "skelfit/core/SkeletonTemplate.h"
#include "skelfit/solver/LocalStage.h"
#include "skelfit/solver/PoseSolver.h"

namespace skelfit {

/// Which markers the global stage models as sliding (paper section 4.1).
enum class SlidingMarkers {
  kNone,   ///< every marker fixed on its segment
  /// Markers flagged noisy (wands and skin over twisting bones) on a segment with one bone below
  /// it slide on a circle around that bone: centre on the bone axis and radius global, the
  /// per-frame angle free.
  kNoisy,
};

/// Settings of the global stage (lengths in mm). Stored by the project file.
struct GlobalSettings {
  double huberMm = 10.0;           ///< Huber loss scale on a marker's distance
  double smoothnessWeight = 2.0;   ///< lambda_s, mm per radian between consecutive frames
  double restWeight = 1.0;         ///< lambda_rest, mm per radian
  bool jointLimits = false;        ///< penalise DOFs outside the template's limits
  double limitWeight = 200.0;      ///< lambda_limit, mm per radian
  double lengthPriorWeight = 0.02; ///< lambda_p
  /// lambda_p multiplier for weakly observable bones (a segment at either end with fewer than two
  /// markers), whose prior pulls toward the template's proportions scaled to the actor.
  double weakPriorFactor = 10.0;
  bool symmetric = false;          ///< left/right coefficients shared
  int calibrationFrames = 100;     ///< frames of stage 1 (evenly spaced)
  /// Of stage 1 (the polish refines further with every frame); twice that when the residual
  /// weakens the priors to a tenth or less (see priorNoiseMm).
  int maxIterations = 10;
  int poseIterations = 10;         ///< per frame in stage 2
  int polishIterations = 3;        ///< rounds of stage 3 (0: none)
  int threads = 0;                 ///< 0: all hardware threads (the result is the same)
  double minSeenShare = 0.5;       ///< calibration frames need this share of markers seen
  SlidingMarkers slidingMarkers = SlidingMarkers::kNone;
  /// lambda_st, radians: ridge weight of the soft-tissue model of fixed markers (0, the default:
  /// rigid). 0.1 is a sensible value.
  double softTissueWeight = 0.0;
  /// lambda_m: weight of the landmark prior, which keeps an anatomical landmark's distance along
  /// its segment's bone from its nearest joint within landmarkToleranceMm of the marker set's
  /// (0: none).
  double markerPriorWeight = 0.5;
  /// 15 mm: technicians place landmarks 10 to 25 mm off the marker set's nominal spots (the zoo
  /// up to 20 mm); at 2 mm the prior held the free offsets of the zoo's noise-only actors at
  /// 11 mm mean from the truth, at 15 mm 3.7 mm.
  double landmarkToleranceMm = 15.0;
  /// Free joint offsets where the data determine them (see global::freeOffsetJoints: 3-D, or in
  /// the plane normal to a hinge's axis), the default; false: bone-length coefficients only, the
  /// template's directions, right only for actors shaped like the template. Measured against
  /// length-only (README): better on every actor this project did not generate (the zoo, HDM05
  /// bd, Vicon's Nick01, Plug-in Gait), worse on the template's own actors. On noise-only gyms
  /// (with fitAxes, no landmark prior and offsetPriorWeight 0.001) they meet the noise-only
  /// targets.
  bool freeOffsets = true;
  /// lambda_o: the prior holding a free offset toward the template's, mm of residual per mm of
  /// offset (per frame): the gauge and what the gym leaves unobserved rest on it.
  double offsetPriorWeight = 0.01;
  /// With freeOffsets: the hinges' axes (the knees') are fitted too, two tilt angles each in the
  /// hinge's frame (global::AxisModel), held toward the template's by offsetPriorWeight (mm per
  /// radian of tilt, times the bone's length); each hinge's joint is held where hingesMidway
  /// says along its fitted axis.
  bool fitAxes = true;
  /// With freeOffsets: the twist axes of two-DOF articulations whose second DOF turns about the
  /// segment's bone (the forearm's pronation after the elbow's flexion, the foot's inversion
  /// after the ankle's dorsiflexion) are fitted too, one tilt each toward the first DOF's axis
  /// (global::AxisModel; a tilt about that axis would only shift the first angle's zero), held
  /// toward the template's by weakPriorFactor times a hinge's prior (a walk hardly turns a
  /// forearm about its twist). A real elbow's pronation axis leaves the humerus's line by its
  /// carrying angle; the template's cannot, and the arm's chain bent to make up for it (on the
  /// zoo's noise-only actors, whose carrying angles are 5-15 deg, limb joints 0.36 -> 0.29 mm
  /// RMS, the elbow markers' residual 0.67 / 0.99 -> 0.36 / 0.38 mm on seed 9; on OpenSim's
  /// subject01 walk the elbow markers' 6.5 / 8.3 -> 1.8 / 2.2 mm). Projects written before the
  /// setting existed keep false (globalSettingsFromProject).
  bool fitTwists = true;
  /// With fitAxes: each hinge's joint is held midway along its fitted axis between its parent
  /// joint and its one child joint (the knee between the hip and the ankle; global::
  /// HingePlaneCost), where the axis meets the line from hip to ankle of the extended leg, so an
  /// error of the axis's direction hardly moves it. false: the axis's point nearest the parent
  /// joint, which moves by that error times the thigh's length (on the zoo's 12 mm artefact
  /// gyms, knees 12.4 / 11.3 mm RMS from the truth against 6.3 / 5.9 mm midway). Projects
  /// written before the setting existed keep false (globalSettingsFromProject).
  bool hingesMidway = true;
  /// kappa: the part of a bone's standard deviation that the skin artefact's bias adds, kappa
  /// times the marker residual RMS (after the fit) of the markers on the bone's segment and its
  /// two neighbours (0: the statistical part alone). The artefact moves the joint centres alike
  /// in every stretch of the motion, so neither the residual-noise covariance nor the sandwich
  /// sees it; what the rigid model cannot explain shows in the residual, and the bias grows with
  /// it.
  double artefactSdFactor = 2.5;
  /// sigma_ref, mm: the marker residual RMS at which the priors (shape, axes, landmarks) weigh
  /// as given. The marker term is in mm, so a prior of fixed weight stands for a fixed noise
  /// level; a gym whose residual is smaller carries more information per sample than that. After
  /// 40 % of the calibration's iterations its residual RMS sigma is measured, and when
  /// sigma / sigma_ref (at least 0.02) is below 0.7 times the current scale, the shape, axis
  /// and landmark priors are weakened to it and the calibration goes on from where it is (at
  /// most twice); the covariance and the polish use the last scale. Below a scale of 0.1 the
  /// landmark prior is weakened by a further (scale / 0.1)^4, the rest and smoothness priors of
  /// the calibration and of the motion passes that feed the polish by (scale / 0.1)^2, and the
  /// calibration runs twice maxIterations. Empirical Bayes: the
  /// noise level estimated from the fit itself. 0: fixed priors. 10 mm leaves real actors' fits
  /// as they were (their calibrations measure 7.7 to 8.7 mm) and frees generated ones (0.4 to
  /// 2 mm).
  double priorNoiseMm = 10.0;

  bool isValid(std::string* why) const;
};

std::string globalSettingsToJson(const GlobalSettings& settings);
/// Missing keys keep their defaults; InputError (kInvalid) on bad values.
GlobalSettings globalSettingsFromJson(const std::string& json, const std::string& source);
/// The global settings a project file stores: as globalSettingsFromJson, except that a project
/// written before a setting existed keeps the behaviour it was fitted with (no prior_noise_mm:
/// fixed priors, 0), so that reopening and refitting it gives the same skeleton.
GlobalSettings globalSettingsFromProject(const std::string& json, const std::string& source);

/// One marker of the model.
struct GlobalMarker {
  int trialMarker = -1;  ///< index into the trial
  int segment = -1;      ///< articulation
  double weight = 1.0;   ///< attachment weight
  bool noisy = false;
  /// Nominal position in the segment frame (the marker set's, scaled to the actor), when known:
  /// used for a first per-frame fit before the positions are estimated from the data.
  std::optional<Eigen::Vector3d> nominal;
  /// An anatomical landmark (a bony point the technician places by palpation), whose nominal
  /// distance from its joint the landmark prior holds; wands and skin-cluster markers are not.
  bool landmark = false;
};

/// Progress of the global stage: stage name ("calibration", "motion", "polish"), fraction 0..1,
/// and the current cost. Return false to cancel.
using GlobalProgress = std::function<bool(const std::string& stage, double fraction, double cost)>;

/// A joint whose offset draws at least this share of its information from the prior toward the
/// template is placed by the prior, not by the data: it has no precision.
inline constexpr double kDataPlacedShare = 0.5;

/// Everything the global stage produces.
struct GlobalResult {
  bool cancelled = false;
  /// The fitted skeleton: length coefficients set, markers attached at their fitted positions
  /// (a sliding marker's attachment also carries its circle, MarkerAttachment::circle).
  SkeletonTemplate skeleton;
  std::vector<Pose> poses;               ///< every frame
  std::vector<std::uint8_t> posed;       ///< per frame: enough markers were seen to solve it
  /// Per model marker, in its segment frame: its fixed position, or for a sliding marker its
  /// mean placement on its circle (PointTarget::restPoint()).
  std::vector<Eigen::Vector3d> markerLocal;
  /// Per model marker, how it sits on its segment (fixed at markerLocal, or sliding on a circle).
  std::vector<PointTarget> markerModels;
  std::vector<double> markerRms;         ///< per model marker, mm, over frames where seen
  std::vector<double> frameRms;          ///< per frame, mm (NaN when not posed)
  double rms = 0.0;                      ///< over all seen samples of posed frames, mm
  /// "<Parent>-<Child>" -> standard deviation of the bone length, mm: the statistical part and
  /// the skin artefact's, sqrt(statistical^2 + artefact^2).
  std::map<std::string, double> boneLengthSd;
  /// The statistical part alone: the larger of the residual-noise covariance and the sandwich.
  std::map<std::string, double> boneLengthSdStatistical;
  /// Per articulation with a bone: how the fitted offset relates to the template's.
  struct JointOffset {
    std::string name;
    std::string model = "length";      ///< "free" (3-D), "plane" (a hinge's) or "length"
    Eigen::Vector3d offset = Eigen::Vector3d::Zero();          ///< fitted, parent frame, mm
    Eigen::Vector3d templateOffset = Eigen::Vector3d::Zero();  ///< the template's, mm
    /// Distance of the fitted joint from the template's direction scaled to the fitted length.
    double movedMm = 0.0;
    /// Share of the information on the offset's parameters that comes from the prior toward the
    /// template (0: the data alone, 1: the prior alone).
    double priorShare = 0.0;
    /// A hinge with a fitted axis: the angle between its fitted axis and the template's, degrees
    /// (NaN when the axis is the template's).
    double axisTiltDegrees = std::numeric_limits<double>::quiet_NaN();
    /// How precisely the fit places the joint's centre in its parent's frame, mm, relative to
    /// the parent's markers (their small rigid motion, shift and turn, taken off): the RMS over
    /// the three axes together, sqrt(trace of its covariance + artefact^2), from the larger of
    /// the residual-noise covariance and the sandwich and the skin artefact's part as the bone's
    /// (boneLengthSd). NaN when the prior rather than the data places it (priorShare at least
    /// kDataPlacedShare).
    double precision = std::numeric_limits<double>::quiet_NaN();
    double precisionStatistical = std::numeric_limits<double>::quiet_NaN();  ///< without artefact
  };
  std::vector<JointOffset> jointOffsets;
  /// Per anatomical landmark (a marker the landmark prior holds): how far the fit put it from
  /// where the marker set puts it relative to its nearest joint.
  struct Landmark {
    std::string label;
    std::string joint;          ///< the articulation it is placed from (its segment's, or a child's)
    double distanceMm = 0.0;    ///< |fitted - nominal|, relative to that joint
    double beyondMm = 0.0;      ///< beyond the tolerance (0 within it)
  };
  std::vector<Landmark> landmarks;
  /// Marker residual RMS of the start (the local stage's skeleton, the initial poses and each
  /// marker's mean position in its segment frame), over the frames of the initialisation, mm.
  double startRms = 0.0;
  /// The factor every prior's weight was multiplied by (GlobalSettings::priorNoiseMm), and the
  /// calibration frames' marker residual RMS that set it (the first one measured when the scale
  /// stayed 1; NaN with fixed priors).
  double priorScale = 1.0;
  double calibrationRms = std::numeric_limits<double>::quiet_NaN();
  int calibrationFrameCount = 0;
  int iterations = 0;                    ///< of stage 1
  double initialCost = 0.0, finalCost = 0.0;  ///< of stage 1
  std::vector<std::string> warnings;
  std::vector<std::pair<std::string, double>> timings;

  /// The JointOffset of the articulation `name`, or null (the root, a joint without a bone).
  const JointOffset* jointOffset(const std::string& name) const;
  /// The share of the trial's frames the fit posed (0 for none).
  double posedShare() const;
};

/// Runs the global stage. `initial` carries the starting coefficients (lengthScale), `poses`
/// the starting pose of every frame (from the local stage), `markers` the model markers (their
/// starting positions are the mean over frames of the observations in the segment frame).
GlobalResult runGlobalStage(const MarkerTrial& trial, const SkeletonTemplate& initial,
                            const std::vector<Pose>& poses, const std::vector<GlobalMarker>& markers,
                            const GlobalSettings& settings, const GlobalProgress& progress = {});

/// The model markers of a local-stage result: every assigned marker that is seen at least once,
/// with its segment, attachment weight, noisy flag and nominal position from the marker set
/// (scaled by the adjusted skeleton's length coefficient of the segment).
std::vector<GlobalMarker> globalMarkers(const MarkerTrial& trial, const LocalResult& local,
                                        const MarkerSet& markerSet);

/// Appends to `result`'s warnings one per point outside the marker set that the fit put on a
/// segment through its rigid sets (assignment source "partition") and that stays far from the
/// fitted skeleton: its marker RMS above the larger of 10 mm and three times the median of the
/// marker set's markers' (a hindfoot marker of a multi-segment foot on the one-segment foot).
void addRigidSetPointWarnings(const MarkerTrial& trial, const LocalResult& local,
                              const std::vector<GlobalMarker>& markers, GlobalResult* result);

/// The global stage initialised by the local stage: its adjusted skeleton (Fig. 10 coefficients)
/// and per-frame poses, refined by a first marker fit with the nominal placements. Throws
/// InputError (kInvalid) when the local stage produced no skeleton.
GlobalResult runGlobalStage(const MarkerTrial& trial, const LocalResult& local,
                            const MarkerSet& markerSet, const GlobalSettings& settings,
                            const GlobalProgress& progress = {});

/// The fitted model as a trial: the joint centres (labelled by joint name) then the fitted marker
/// positions (labelled by marker label) of every posed frame; unposed frames are missing. A
/// sliding marker is at the point of its circle nearest its observation, or at its mean placement
/// where it is not seen. Rate,
/// first frame and units follow the source trial.
MarkerTrial fittedTrial(const MarkerTrial& source, const GlobalResult& result,
                        const std::vector<GlobalMarker>& markers);

}  // namespace skelfit
