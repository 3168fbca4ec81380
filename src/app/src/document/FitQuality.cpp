#include "skelfit/app/document/FitQuality.h"

#include <QCoreApplication>

namespace skelfit::app {

namespace {

QString tr(const char* text) { return QCoreApplication::translate("FitQuality", text); }

QualityAssessment shown(const skelfit::QualityAssessment& judged) {
  QualityAssessment assessment;
  assessment.quality = judged.quality;
  for (const std::string& reason : judged.reasons) {
    assessment.reasons << QString::fromStdString(reason);
  }
  assessment.advice = QString::fromStdString(judged.advice);
  assessment.headline = QString::fromStdString(judged.headline);
  return assessment;
}

}  // namespace

QString qualityWord(Quality quality) {
  switch (quality) {
    case Quality::kGood:
      return tr("good");
    case Quality::kCheck:
      return tr("check");
    case Quality::kBad:
      return tr("bad");
  }
  return {};
}

QColor qualityColor(Quality quality) {
  switch (quality) {
    case Quality::kGood:
      return QColor(46, 160, 67);
    case Quality::kCheck:
      return QColor(230, 160, 20);
    case Quality::kBad:
      return QColor(210, 40, 40);
  }
  return {};
}

QString QualityAssessment::word() const { return qualityWord(quality); }

QString QualityAssessment::toolTip() const {
  if (reasons.isEmpty()) {
    return tr("Good: %1, every figure within its limits.").arg(headline);
  }
  QString text = (quality == Quality::kBad ? tr("Bad") : tr("Check")) + QStringLiteral(": ") +
                 reasons.join(QStringLiteral("; "));
  if (!advice.isEmpty()) text += QStringLiteral("\n") + advice;
  return text;
}

QualityAssessment assessFit(const ProjectResults& results, const SkeletonTemplate* nominal,
                            const QualityThresholds& thresholds) {
  return shown(skelfit::judgeFit(results, nominal, thresholds));
}

QualityAssessment assessTrialSolve(double rmsMm, int flaggedFrames, int frames,
                                   const QualityThresholds& thresholds) {
  return shown(skelfit::judgeTrialSolve(rmsMm, flaggedFrames, frames, thresholds));
}

}  // namespace skelfit::app
