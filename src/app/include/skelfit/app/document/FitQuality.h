#pragma once
// Quality at a glance in the studio: the judgement of skelfit/core/FitQuality.h (the one the
// CLI's reports give), with the texts and colours the Solver bar and the Trials dock show. No
// widgets here.

#include <QColor>
#include <QString>
#include <QStringList>
#include <string>

#include "skelfit/core/FitQuality.h"
#include "skelfit/core/Project.h"
#include "skelfit/core/SkeletonTemplate.h"

namespace skelfit::app {

using skelfit::Quality;
using skelfit::QualityThresholds;
using skelfit::qualityThresholdsFromJson;
using skelfit::qualityThresholdsToJson;

/// What the figures say (skelfit::QualityAssessment as Qt text).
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

/// Judges a fit's results (skelfit::judgeFit); `nominal` is the template it was fitted from
/// (bones are not compared without it).
QualityAssessment assessFit(const ProjectResults& results, const SkeletonTemplate* nominal,
                            const QualityThresholds& thresholds);

/// Judges a solved session trial (skelfit::judgeTrialSolve): its marker residual RMS (mm) and
/// the frames it did not pose.
QualityAssessment assessTrialSolve(double rmsMm, int flaggedFrames, int frames,
                                   const QualityThresholds& thresholds);

}  // namespace skelfit::app
