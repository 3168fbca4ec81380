#pragma once
// Quality at a glance: a fit of the gym, or a session trial solved with the fitted skeleton, is
// good, worth a check, or bad, from its figures against thresholds the project stores beside the
// solver settings (Project::solver.quality). One judgement for the CLI's report.json (`skelfit
// fit`, `skelfit solve`) and the studio's Solver bar and Trials dock, so they always agree.
//
// A fit is judged by
//   - the marker residual RMS (global stage; after the local stage only, the joint RMS),
//   - the worst joint precision (the whole fit's after the global stage, eq. 11 after the local
//     stage alone) and the lowest joint coverage of the joints fitted (a joint without a
//     precision was not estimated: the template or the prior placed it); the joints of the
//     shoulder girdle (isShoulderGirdleJoint) have limits of their own: on realistic generated
//     gyms (0.5 mm noise, 12 mm skin artefact) their eq. 11 precision is 30-56 mm in fits whose
//     marker RMS is 2 mm, while the other joints stay below 25 mm,
//   - each bone's length against the template's: the ratio length / template length, relative
//     to the median ratio of all bones (the actor may be taller than the template, but one bone
//     twice as long as the others is wrong),
//   - the asymmetry of a bone and its mirror (|left - right| / mean), for bones of at least
//     kAsymmetryMinimumBoneMm (the hip's offset from the pelvis, 80 mm, is 13 % asymmetric when
//     its centres are 10 mm off, in fits that are otherwise good).
// A solved trial is judged by its marker residual RMS and the share of frames it could not pose.
// The worst figure gives the state; each figure past its "check" limit gives a reason.

#include <string>
#include <vector>

#include "skelfit/core/Project.h"
#include "skelfit/core/SkeletonTemplate.h"

namespace skelfit {

/// good / check / bad, in that order of severity.
enum class Quality { kGood = 0, kCheck = 1, kBad = 2 };

/// The limits, each a "check" and a "bad" one (check <= bad, or >= for coverage).
struct QualityThresholds {
  double markerRmsCheckMm = 3.0;  ///< marker (or joint) residual RMS, mm
  double markerRmsBadMm = 10.0;
  double precisionCheckMm = 25.0;  ///< worst joint precision, mm, but the shoulder girdle's
  double precisionBadMm = 60.0;
  double shoulderPrecisionCheckMm = 75.0;  ///< worst precision of the shoulder girdle's joints
  double shoulderPrecisionBadMm = 150.0;
  double coverageCheck = 0.5;  ///< lowest joint coverage (share of frames)
  double coverageBad = 0.2;
  double boneCheckPercent = 35.0;  ///< a bone's departure from the template's proportions, %
  double boneBadPercent = 70.0;
  double asymmetryCheckPercent = 10.0;  ///< left/right difference of a bone, %
  double asymmetryBadPercent = 25.0;
  double flaggedCheckPercent = 5.0;  ///< frames of a solved trial not posed, %
  double flaggedBadPercent = 25.0;

  /// Finite, >= 0, check limits not past the bad ones, coverages within 0..1. Says which.
  bool isValid(std::string* why) const;
  bool operator==(const QualityThresholds& other) const;
  bool operator!=(const QualityThresholds& other) const { return !(*this == other); }
};

/// Bone pairs shorter than this on average (mm) are not judged for asymmetry.
inline constexpr double kAsymmetryMinimumBoneMm = 150.0;

/// Whether a joint is of the shoulder girdle, judged by the shoulder precision limits: its name
/// (case aside) contains "shoulder", "clavicle", "scapula" or "humerus", or ends in "arm"
/// without "fore" or "lower" in it (the humanoid's LeftShoulder, LeftArm; a Vicon subject's
/// L_Clavicle, L_Humerus).
bool isShoulderGirdleJoint(const std::string& name);

/// The thresholds as a compact JSON object text (every field, in the order above:
/// {"markerRmsCheckMm":3.0,...}).
std::string qualityThresholdsToJson(const QualityThresholds& thresholds);
/// Reads the text qualityThresholdsToJson writes; missing fields keep their defaults. Throws
/// InputError (kInvalid) naming `source` and the field for a wrong field or value
/// ("solver.quality.markerRmsBadMm: must be a number").
QualityThresholds qualityThresholdsFromJson(const std::string& json, const std::string& source);

/// What the figures say.
struct QualityAssessment {
  Quality quality = Quality::kGood;
  /// One line per figure past its check limit, worst first ("marker RMS 41.4 mm (bad above
  /// 10.0 mm)").
  std::vector<std::string> reasons;
  /// For a bad result, what to do about it ("What to do: ..."); empty otherwise.
  std::string advice;
  /// The headline figure ("marker RMS 1.62 mm").
  std::string headline;
};

/// "good", "check" or "bad".
std::string qualityName(Quality quality);

/// Judges a fit's results; `nominal` is the template it was fitted from (bones are not compared
/// without it).
QualityAssessment judgeFit(const ProjectResults& results, const SkeletonTemplate* nominal,
                            const QualityThresholds& thresholds);

/// Judges a solved session trial: its marker residual RMS (mm) and the frames it did not pose.
QualityAssessment judgeTrialSolve(double rmsMm, int flaggedFrames, int frames,
                                   const QualityThresholds& thresholds);

/// The report's "quality" entry, a JSON object text: {"state": "good"|"check"|"bad",
/// "headline": ..., "reasons": [...], "advice": ... (bad only), "thresholds": {...}}.
std::string qualityReportJson(const QualityAssessment& assessment,
                              const QualityThresholds& thresholds);

}  // namespace skelfit
