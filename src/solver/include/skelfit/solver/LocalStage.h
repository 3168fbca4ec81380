#pragma once
// The local technique (paper section 3): partition, segment referentials, centres of rotation,
// per-frame joint estimates, precision, bone lengths and the skeleton adjustment of Fig. 10.
//
// Joint estimation. For the joint J between a parent segment P and a child segment C:
//   direction A: every marker of C is expressed in P's referential; its trajectory is fitted by a
//     sphere, or by a circle in its best plane when the trajectory is nearly planar or the
//     template gives J a single DOF (a hinge);
//   direction B: the same for the markers of P in C's referential, when C has one.
// A sphere gives a centre c_k, a circle a line (c_k, n_k) through the circle's centre along its
// normal. The joint in the referential is the weighted mean of eq. 9 generalised to matrices,
//
//   x = argmin sum_k (x - c_k)^T W_k (x - c_k),
//
// with, by CentreWeighting, either the paper's eq. 8, W_k = (a_k / r_k) P_k (a_k the attachment
// weight, r_k the radius, P_k = I for a sphere and I - n_k n_k^T for a circle), or the centre's
// information matrix from the fit, W_k = a_k I_k (see SphereFit.h), which down-weights markers
// whose trajectory pins the centre poorly (a marker close to the joint barely moves; eq. 8 would
// give it the largest weight). Noisy-class markers have a_k multiplied by noisyWeight. For a
// template hinge, circles whose axis strays more than maxAxisDeviation from the weighted mean
// axis are dropped, and centres farther than centreOutlierMm from the combination are dropped one
// at a time (a small arc can lead the fit to a wrong minimum). Directions of sum_k W_k with no
// information (the common axis of parallel lines: a hinge) take the component of a reference point
// instead: the parent joint's centre expressed in the same referential. Convention: ball joints and
// joints whose DOF axes meet (hip, ankle, elbow flex + twist, wrist, gleno-humeral) are their
// centre of rotation; a hinge (knee) is the point of its axis nearest the parent joint's centre
// (the hip), which fixes the gauge freedom along the axis, and once every joint is estimated
// (LocalSettings::hingesMidway) the point of its axis midway between the parent joint and its one
// child joint (the hip and the ankle), which an error of the axis's direction hardly moves. Each direction gives a point fixed in
// its referential, mapped to the lab in every frame where the referential can be had; the per-frame
// joint is the mean of the directions available in that frame weighted by their matrices sum_k W_k
// rotated into the lab.
//
// Segments with fewer than three markers use already estimated joint centres of the segment as
// virtual markers (the hip centre for the thigh, the knee for the shank, the gleno-humeral centre
// for the upper arm...). Joints are visited parents first; a second pass re-estimates the joints
// the first could not pin (precision worse than refinePrecisionMm) with every virtual marker of
// the first pass available (the gleno-humeral centre is then also fitted from the acromion marker
// in a referential of the upper-arm markers and the elbow). A referential that needs
// virtual markers counts virtualReferentialWeight times less, and less again when its virtual
// markers are imprecise (see virtualPrecisionMm). When the parent segment carries
// markers but cannot have a referential (one acromion marker on the clavicle), the referential of
// its parent is used instead (the gleno-humeral centre is then fitted in the thorax). The root
// joint (Hips) is the midpoint of its symmetric children (the hip centres).
//
// Precision (eq. 10-11) is per marker fit; a joint's precision combines its fits as
// 1 / sqrt(sum 1 / x_k^2), and a joint whose largest arc is below minArcDegrees or whose precision
// is above maxPrecisionMm is reported in the warnings.

#include <functional>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "skelfit/core/MarkerSet.h"
#include "skelfit/core/MarkerTrial.h"
#include "skelfit/core/SkeletonTemplate.h"
#include "skelfit/solver/Partition.h"
#include "skelfit/solver/Referential.h"
#include "skelfit/solver/SkeletonAdjustment.h"
#include "skelfit/solver/SphereFit.h"

namespace skelfit {

/// How the centres of a joint's markers are weighted (see the header comment).
enum class CentreWeighting {
  kInformation,  ///< the fit's information matrix times the attachment weight
  kRadius,       ///< eq. 8: attachment weight / radius
};

/// Settings of the local stage. All lengths in mm, angles in degrees. Serialised by
/// localSettingsToJson / localSettingsFromJson (the project file stores them).
struct LocalSettings {
  // Partition (section 3.1).
  SpreadSettings spread;
  /// theta of eq. 4, mm.
  double threshold = 15.0;
  /// When positive, theta is searched for this number of rigid sets instead.
  int expectedSetCount = 0;
  /// Compare robust (percentile) spreads rather than max - min.
  bool robustSpread = true;
  /// Sets smaller than this are not reported.
  int minSetSize = 1;
  /// Manual marker/segment associations, weights and noisy flags.
  std::vector<MarkerOverride> overrides;
  /// Points outside the marker set (unlabelled `*N`, labels it lacks) go on the segment of their
  /// rigid sets when those agree (assignMarkers); false leaves them out of the fit: a processed
  /// file's virtual points are rigid with their segments too (`skelfit fit --extras none`).
  bool fitExtras = true;

  // Centres of rotation (sections 3.3, 3.4, 3.6).
  CentreWeighting centreWeighting = CentreWeighting::kInformation;
  /// Within one referential, centres farther than this from the combined joint are dropped (the
  /// farthest first, one at a time), mm.
  double centreOutlierMm = 25.0;
  /// Hinge circles whose axis deviates more than this from the mean axis are dropped, degrees.
  double maxAxisDeviation = 20.0;
  /// Extra factor on the weight of noisy-class (sliding) markers, 0..1.
  double noisyWeight = 0.25;
  /// Cells per axis of the inverse-density grid (0: no density weights).
  int densityCells = 5;
  /// Trajectories with planarity sqrt(l_min / l_mid) below this are fitted as circles.
  double planarityThreshold = 0.08;
  /// Joints with a single DOF in the template are fitted as hinges whatever their planarity.
  bool templateHinges = true;
  /// A hinge's joint (the knee) is put midway along its axis between its parent joint and its
  /// one child joint (the hip and the ankle): where the axis meets the line from hip to ankle of
  /// the extended leg. false: the axis's point nearest the parent joint, whose place moves with
  /// the fitted axis's direction error times the thigh's length (projects written before the
  /// setting existed keep it; localSettingsFromProject).
  bool hingesMidway = true;
  /// Relative weight of directions whose referential uses virtual markers, 0..1.
  double virtualReferentialWeight = 0.5;
  /// A referential is trusted as much as its virtual markers: its directions are further
  /// multiplied by min(1, (virtualPrecisionMm / precision)^2) of its least precise virtual marker.
  double virtualPrecisionMm = 2.0;
  /// Estimation passes over the tree. Passes after the first re-estimate, with every virtual
  /// marker of the previous pass available, only the joints whose precision is worse than
  /// refinePrecisionMm (the gleno-humeral centre, then fitted around the acromion marker in the
  /// upper arm's referential); re-estimating well pinned joints did not help on simulated gyms.
  int passes = 2;
  double refinePrecisionMm = 5.0;
  /// Fewest frames a marker trajectory needs to be fitted.
  int minFitFrames = 30;
  /// A trajectory is fitted on at most this many frames (evenly spaced); 0: all.
  int maxFitFrames = 3000;
  /// Warn when the widest arc of a joint's fits is below this.
  double minArcDegrees = 20.0;
  /// Warn when a joint's precision (eq. 11) is worse than this.
  double maxPrecisionMm = 15.0;

  // Skeleton (section 3.5, Fig. 10).
  AdjustmentSettings adjustment;

  bool isValid(std::string* why) const;
};

std::string localSettingsToJson(const LocalSettings& settings);
/// Parses settings; missing keys keep their defaults. Throws InputError (kInvalid) on bad JSON.
LocalSettings localSettingsFromJson(const std::string& json, const std::string& source);
/// The local settings a project file stores: as localSettingsFromJson, except that a project
/// written before a setting existed keeps the behaviour it was fitted with (no hingesMidway:
/// false), so that reopening and refitting it gives the same skeleton.
LocalSettings localSettingsFromProject(const std::string& json, const std::string& source);

/// One marker trajectory fitted around a joint.
struct CentreFit {
  int marker = -1;       ///< trial marker, or -1 for a virtual marker
  std::string label;     ///< marker label
  int referential = -1;  ///< segment (articulation) whose referential the fit is made in
  RotationFit fit;       ///< in that referential
  /// Scalar weight: a_k / r_k (kRadius) or a_k trace(I_k) / 3 (kInformation); 0 when rejected.
  double weight = 0.0;
  int frames = 0;         ///< frames used
  bool rejected = false;  ///< dropped as an outlier of its joint
};

/// The estimate of one joint from one referential.
struct JointDirection {
  int referential = -1;  ///< segment whose referential is used
  bool usesVirtualMarkers = false;
  Eigen::Vector3d local = Eigen::Vector3d::Zero();  ///< joint in that referential
  double weight = 0.0;                              ///< trace of information / 3
  /// sum_k W_k in the referential (times virtualReferentialWeight), with a small floor along a
  /// gauge-fixed axis.
  Eigen::Matrix3d information = Eigen::Matrix3d::Zero();
  /// Gauge-fixed direction (a hinge axis) in the referential; zero when the point is determined.
  Eigen::Vector3d hingeAxis = Eigen::Vector3d::Zero();
  std::vector<CentreFit> fits;
};

/// Estimate of one template joint over the trial.
struct JointEstimate {
  int articulation = -1;
  std::string name;
  /// Per frame, lab mm; NaN where unknown.
  Track positions;
  double coverage = 0.0;    ///< share of frames with an estimate
  double rmsSpread = 0.0;   ///< weighted RMS distance of the markers' centres/axes to the joint
  double precision = 0.0;   ///< eq. 11 combined, mm (infinity when unknown)
  double arcDegrees = 0.0;  ///< widest arc among the joint's fits
  bool hinge = false;       ///< the joint was found to be a hinge (an axis)
  std::string method;       ///< "fit", "midpoint" or "" (not estimated)
  std::vector<JointDirection> directions;
  bool estimated() const { return coverage > 0.0; }
};

/// A bone between two estimated joints.
struct BoneEstimate {
  std::string name;  ///< "<Parent>-<Child>"
  int parent = -1;   ///< articulation of the parent joint
  int child = -1;
  int frames = 0;          ///< frames where both joints are estimated
  double mean = 0.0;       ///< mean distance; also the least-squares length of the distances
  double median = 0.0;     ///< robust length
  double deviation = 0.0;  ///< standard deviation of the distance
  double adjusted = 0.0;   ///< length of the adjusted template (Fig. 10), 0 when not adjusted
};

/// What the local stage found about one trial marker.
struct MarkerReport {
  std::string label;
  std::string segment;  ///< empty when unassigned
  std::string source;   ///< see MarkerAssignment
  double weight = 1.0;
  bool noisy = false;
  double fitResidual = 0.0;  ///< RMS of its sphere/circle fit residuals, mm (0 if never fitted)
  double deformation = 0.0;  ///< RMS motion within its own segment's referential, mm
  int fits = 0;              ///< number of centre fits it took part in
};

/// Everything the local stage produces; shared by the CLI and the studio.
struct LocalResult {
  SpreadMatrix spreads;
  PartitionResult partition;
  std::vector<SetAssociation> associations;
  std::vector<MarkerAssignment> assignments;
  std::vector<MarkerReport> markers;
  std::vector<JointEstimate> joints;  ///< one per template articulation, template order
  std::vector<BoneEstimate> bones;    ///< one per articulation with a parent, template order
  AdjustmentResult adjustment;        ///< fitted skeleton and per-frame poses (Fig. 10)
  std::vector<std::string> warnings;
  std::vector<std::pair<std::string, double>> timings;  ///< stage name, seconds

  /// Joint estimate by articulation name, or nullptr.
  const JointEstimate* joint(const std::string& name) const;
};

/// Called with a stage name and a progress fraction; return false to cancel.
using ProgressCallback = std::function<bool(const std::string& stage, double fraction)>;

/// Runs the local technique on a trial. The template's markers are ignored; markers are
/// associated through the marker set (and the settings' overrides). Throws InputError (kInvalid)
/// when the settings are invalid or the trial has no usable marker.
LocalResult runLocalStage(const MarkerTrial& trial, const SkeletonTemplate& skeleton,
                          const MarkerSet& markerSet, const LocalSettings& settings,
                          const ProgressCallback& progress = {});

/// The trial markers on each segment that capture-fault detection (detectFaults) checks before a
/// fit with these settings: the marker set's groups (markerSetGroups) when every other point is
/// a model output, a derived point or is left out (fitExtras false) and there is no override;
/// otherwise the segments runLocalStage's partition and assignment put the markers on, so that
/// a point fitted through its rigid sets or a manual association is checked too.
std::vector<std::vector<int>> faultGroupsForFit(const MarkerTrial& trial,
                                                const SkeletonTemplate& skeleton,
                                                const MarkerSet& markerSet,
                                                const LocalSettings& settings);

/// The joint-estimation part only (no adjustment), for a given marker assignment.
std::vector<JointEstimate> estimateJoints(const MarkerTrial& trial,
                                          const SkeletonTemplate& skeleton,
                                          const std::vector<MarkerAssignment>& assignments,
                                          const LocalSettings& settings,
                                          std::vector<std::string>* warnings);

/// Bone statistics from joint estimates.
std::vector<BoneEstimate> estimateBones(const SkeletonTemplate& skeleton,
                                        const std::vector<JointEstimate>& joints);

}  // namespace skelfit
