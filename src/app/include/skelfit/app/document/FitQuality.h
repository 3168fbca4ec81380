#pragma once
// Quality at a glance: a fit of the gym, or a session trial solved with the fitted skeleton, is
// good, worth a check, or bad, from its figures against thresholds the project stores beside the
// solver settings (Project::solver.quality). No widgets here.
//
// A fit is judged by
//   - the marker residual RMS (global stage; after the local stage only, the joint RMS),
//   - the worst joint precision (eq. 11) and the lowest joint coverage of the joints fitted (a
//     joint without a precision was not estimated: the template placed it),
//   - each bone's length against the template's: the ratio length / template length, relative
//     to the median ratio of all bones (the actor may be taller than the template, but one bone
//     twice as long as the others is wrong),
//   - the asymmetry of a bone and its mirror (|left - right| / mean).
// A solved trial is judged by its marker residual RMS and the share of frames it could not pose.
// The worst figure gives the state; each figure past its "check" limit gives a reason.

#include <QColor>
#include <QString>
#include <QStringList>
#include <string>

#include "skelfit/core/Project.h"
#include "skelfit/core/SkeletonTemplate.h"

namespace skelfit::app {

/// good / check / bad, in that order of severity.
enum class Quality { kGood = 0, kCheck = 1, kBad = 2 };

/// The limits, each a "check" and a "bad" one (check <= bad, or >= for coverage).
struct QualityThresholds {
  double markerRmsCheckMm = 3.0;  ///< marker (or joint) residual RMS, mm
  double markerRmsBadMm = 10.0;
  double precisionCheckMm = 25.0;  ///< worst joint precision, mm (shoulders reach 15-20 mm)
  double precisionBadMm = 60.0;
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

/// The thresholds as a JSON object text (every field, by the names above without units in their
/// order: "markerRmsCheckMm", ...).
std::string qualityThresholdsToJson(const QualityThresholds& thresholds);
/// Reads the text qualityThresholdsToJson writes; missing fields keep their defaults. Throws
/// InputError (kInvalid) naming `source` and the field for a wrong field or value.
QualityThresholds qualityThresholdsFromJson(const std::string& json, const std::string& source);

/// What the figures say.
struct QualityAssessment {
  Quality quality = Quality::kGood;
  /// One line per figure past its check limit, worst first ("marker RMS 41.4 mm (bad above
  /// 10.0 mm)").
  QStringList reasons;
  /// For a bad result, what to do about it; empty otherwise.
  QString advice;
  /// The headline figure ("marker RMS 1.62 mm").
  QString headline;

  /// "good", "check" or "bad".
  QString word() const;
  /// The reasons and the advice, for a tool tip ("Good: every figure within its limits." when
  /// there is nothing to say).
  QString toolTip() const;
};

/// The text of a state ("good", "check", "bad").
QString qualityWord(Quality quality);
/// The colour a state is drawn in (green, amber, red).
QColor qualityColor(Quality quality);

/// Judges a fit's results; `nominal` is the template it was fitted from (bones are not compared
/// without it).
QualityAssessment assessFit(const ProjectResults& results, const SkeletonTemplate* nominal,
                            const QualityThresholds& thresholds);

/// Judges a solved session trial: its marker residual RMS (mm) and the frames it did not pose.
QualityAssessment assessTrialSolve(double rmsMm, int flaggedFrames, int frames,
                                   const QualityThresholds& thresholds);

}  // namespace skelfit::app
