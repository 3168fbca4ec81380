#include "skelfit/app/document/FitQuality.h"

#include <QCoreApplication>
#include <QJsonDocument>
#include <QJsonObject>
#include <QJsonValue>
#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include "skelfit/core/Error.h"

namespace skelfit::app {

namespace {

QString tr(const char* text) { return QCoreApplication::translate("FitQuality", text); }

// The fields, by name, in the order they are written.
struct Field {
  const char* name;
  double QualityThresholds::*value;
};
constexpr Field kFields[] = {
    {"markerRmsCheckMm", &QualityThresholds::markerRmsCheckMm},
    {"markerRmsBadMm", &QualityThresholds::markerRmsBadMm},
    {"precisionCheckMm", &QualityThresholds::precisionCheckMm},
    {"precisionBadMm", &QualityThresholds::precisionBadMm},
    {"coverageCheck", &QualityThresholds::coverageCheck},
    {"coverageBad", &QualityThresholds::coverageBad},
    {"boneCheckPercent", &QualityThresholds::boneCheckPercent},
    {"boneBadPercent", &QualityThresholds::boneBadPercent},
    {"asymmetryCheckPercent", &QualityThresholds::asymmetryCheckPercent},
    {"asymmetryBadPercent", &QualityThresholds::asymmetryBadPercent},
    {"flaggedCheckPercent", &QualityThresholds::flaggedCheckPercent},
    {"flaggedBadPercent", &QualityThresholds::flaggedBadPercent},
};

// Reasons collected with their severity, worst first at the end.
class Judge {
 public:
  // A figure that is bad above `bad` and worth a check above `check`.
  void above(double value, double check, double bad, const QString& what, const QString& unit,
             int decimals = 1) {
    if (!std::isfinite(value) || value <= check) return;
    const bool isBad = value > bad;
    add(isBad ? Quality::kBad : Quality::kCheck,
        tr("%1 %2 %3 (%4 above %5 %3)")
            .arg(what)
            .arg(value, 0, 'f', decimals)
            .arg(unit, isBad ? tr("bad") : tr("check"))
            .arg(isBad ? bad : check, 0, 'f', decimals));
  }
  // A figure that is bad below `bad` and worth a check below `check`.
  void below(double value, double check, double bad, const QString& what, const QString& unit,
             int decimals = 0) {
    if (!std::isfinite(value) || value >= check) return;
    const bool isBad = value < bad;
    add(isBad ? Quality::kBad : Quality::kCheck,
        tr("%1 %2 %3 (%4 below %5 %3)")
            .arg(what)
            .arg(value, 0, 'f', decimals)
            .arg(unit, isBad ? tr("bad") : tr("check"))
            .arg(isBad ? bad : check, 0, 'f', decimals));
  }
  void add(Quality quality, QString reason) {
    reasons_.emplace_back(quality, std::move(reason));
    worst_ = std::max(worst_, quality);
  }
  Quality worst() const { return worst_; }
  bool has(const QString& start) const {
    for (const auto& reason : reasons_) {
      if (reason.first == Quality::kBad && reason.second.startsWith(start)) return true;
    }
    return false;
  }
  QStringList reasons() const {
    std::vector<std::pair<Quality, QString>> sorted = reasons_;
    std::stable_sort(sorted.begin(), sorted.end(),
                     [](const auto& a, const auto& b) { return a.first > b.first; });
    QStringList lines;
    for (const auto& reason : sorted) lines << reason.second;
    return lines;
  }

 private:
  std::vector<std::pair<Quality, QString>> reasons_;
  Quality worst_ = Quality::kGood;
};

double median(std::vector<double> values) {
  if (values.empty()) return std::nan("");
  std::sort(values.begin(), values.end());
  const size_t middle = values.size() / 2;
  return values.size() % 2 ? values[middle] : 0.5 * (values[middle - 1] + values[middle]);
}

}  // namespace

bool QualityThresholds::isValid(std::string* why) const {
  auto fail = [why](const std::string& problem) {
    if (why) *why = problem;
    return false;
  };
  for (const Field& field : kFields) {
    const double value = this->*field.value;
    if (!std::isfinite(value) || value < 0) {
      return fail(std::string(field.name) + " must be a finite number >= 0");
    }
  }
  if (coverageCheck > 1 || coverageBad > 1) return fail("coverages are shares of frames, 0 to 1");
  if (markerRmsCheckMm > markerRmsBadMm) return fail("markerRmsCheckMm is above markerRmsBadMm");
  if (precisionCheckMm > precisionBadMm) return fail("precisionCheckMm is above precisionBadMm");
  if (coverageCheck < coverageBad) return fail("coverageCheck is below coverageBad");
  if (boneCheckPercent > boneBadPercent) return fail("boneCheckPercent is above boneBadPercent");
  if (asymmetryCheckPercent > asymmetryBadPercent) {
    return fail("asymmetryCheckPercent is above asymmetryBadPercent");
  }
  if (flaggedCheckPercent > flaggedBadPercent) {
    return fail("flaggedCheckPercent is above flaggedBadPercent");
  }
  return true;
}

bool QualityThresholds::operator==(const QualityThresholds& other) const {
  for (const Field& field : kFields) {
    if (this->*field.value != other.*field.value) return false;
  }
  return true;
}

std::string qualityThresholdsToJson(const QualityThresholds& thresholds) {
  QJsonObject object;
  for (const Field& field : kFields) {
    object.insert(QLatin1String(field.name), thresholds.*field.value);
  }
  return QJsonDocument(object).toJson(QJsonDocument::Compact).toStdString();
}

QualityThresholds qualityThresholdsFromJson(const std::string& json, const std::string& source) {
  QJsonParseError error;
  const QJsonDocument document =
      QJsonDocument::fromJson(QByteArray::fromStdString(json), &error);
  if (error.error != QJsonParseError::NoError || !document.isObject()) {
    throw InputError(ErrorKind::kInvalid, source, "solver.quality: not a JSON object");
  }
  const QJsonObject object = document.object();
  QualityThresholds thresholds;
  for (auto item = object.begin(); item != object.end(); ++item) {
    const Field* found = nullptr;
    for (const Field& field : kFields) {
      if (item.key() == QLatin1String(field.name)) found = &field;
    }
    if (!found) {
      throw InputError(ErrorKind::kInvalid, source,
                       "solver.quality: unknown field \"" + item.key().left(64).toStdString() +
                           "\"");
    }
    if (!item.value().isDouble()) {
      throw InputError(ErrorKind::kInvalid, source,
                       std::string("solver.quality.") + found->name + ": must be a number");
    }
    thresholds.*found->value = item.value().toDouble();
  }
  std::string why;
  if (!thresholds.isValid(&why)) {
    throw InputError(ErrorKind::kInvalid, source, "solver.quality: " + why);
  }
  return thresholds;
}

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
  Judge judge;
  QualityAssessment assessment;
  const bool global = results.stage == "global";
  const QString residualName = global ? tr("marker RMS") : tr("joint RMS");
  if (std::isfinite(results.residualRms)) {
    assessment.headline = tr("%1 %2 mm").arg(residualName).arg(results.residualRms, 0, 'f', 2);
  } else {
    assessment.headline = tr("no residual");
  }
  judge.above(results.residualRms, thresholds.markerRmsCheckMm, thresholds.markerRmsBadMm,
              residualName, tr("mm"), 1);

  // The worst joint precision and the lowest coverage, over the joints the fit estimated.
  double worstPrecision = -1.0;
  std::string worstPrecisionJoint;
  double lowestCoverage = 2.0;
  std::string lowestCoverageJoint;
  for (const auto& [name, joint] : results.joints) {
    if (std::isfinite(joint.precision) && joint.precision > worstPrecision) {
      worstPrecision = joint.precision;
      worstPrecisionJoint = name;
    }
    // A joint the fit did not estimate (no precision) has no coverage to judge.
    if (std::isfinite(joint.precision) && std::isfinite(joint.coverage) &&
        joint.coverage < lowestCoverage) {
      lowestCoverage = joint.coverage;
      lowestCoverageJoint = name;
    }
  }
  if (worstPrecision >= 0) {
    judge.above(worstPrecision, thresholds.precisionCheckMm, thresholds.precisionBadMm,
                tr("joint %1 precision").arg(QString::fromStdString(worstPrecisionJoint)),
                tr("mm"), 1);
  }
  if (lowestCoverage <= 1.0) {
    judge.below(100.0 * lowestCoverage, 100.0 * thresholds.coverageCheck,
                100.0 * thresholds.coverageBad,
                tr("joint %1 coverage").arg(QString::fromStdString(lowestCoverageJoint)),
                tr("%"), 0);
  }

  // Bones against the template's proportions, and against their mirror.
  if (nominal) {
    struct Bone {
      std::string name;
      double ratio;
    };
    std::vector<Bone> bones;
    for (const Articulation& a : nominal->articulations()) {
      if (a.parent < 0) continue;
      const double rest = a.restTranslation.norm();
      const std::string name = nominal->articulation(a.parent).name + "-" + a.name;
      const auto found = results.bones.find(name);
      if (rest < 1.0 || found == results.bones.end() || !std::isfinite(found->second.length)) {
        continue;
      }
      bones.push_back({name, found->second.length / rest});
    }
    std::vector<double> ratios;
    for (const Bone& bone : bones) ratios.push_back(bone.ratio);
    const double typical = median(ratios);
    double worst = 0.0;
    std::string worstBone;
    for (const Bone& bone : bones) {
      const double departure = 100.0 * std::abs(bone.ratio / typical - 1.0);
      if (departure > worst) {
        worst = departure;
        worstBone = bone.name;
      }
    }
    judge.above(worst, thresholds.boneCheckPercent, thresholds.boneBadPercent,
                tr("bone %1 off the template's proportions by").arg(QString::fromStdString(worstBone)),
                tr("%"), 0);

    double worstAsymmetry = 0.0;
    std::string asymmetricBone;
    for (const Articulation& a : nominal->articulations()) {
      if (a.parent < 0 || a.symmetricWith.empty()) continue;
      const int mirror = nominal->find(a.symmetricWith);
      if (mirror < 0 || nominal->articulation(mirror).parent < 0) continue;
      const auto left = results.bones.find(nominal->articulation(a.parent).name + "-" + a.name);
      const auto right = results.bones.find(
          nominal->articulation(nominal->articulation(mirror).parent).name + "-" +
          nominal->articulation(mirror).name);
      if (left == results.bones.end() || right == results.bones.end()) continue;
      const double l = left->second.length, r = right->second.length;
      if (!std::isfinite(l) || !std::isfinite(r) || l + r < 2.0) continue;
      const double asymmetry = 100.0 * std::abs(l - r) / (0.5 * (l + r));
      if (asymmetry > worstAsymmetry) {
        worstAsymmetry = asymmetry;
        asymmetricBone = a.name + "/" + nominal->articulation(mirror).name;
      }
    }
    judge.above(worstAsymmetry, thresholds.asymmetryCheckPercent, thresholds.asymmetryBadPercent,
                tr("bones %1 asymmetric by").arg(QString::fromStdString(asymmetricBone)), tr("%"),
                0);
  }

  assessment.quality = judge.worst();
  assessment.reasons = judge.reasons();
  if (assessment.quality == Quality::kBad) {
    QStringList steps;
    if (judge.has(residualName)) {
      steps << tr("check the marker set matches the trial's labels (Markers dock: markers on the "
                  "wrong segment, or a marker set of another layout) and assign the unassigned "
                  "markers");
    }
    if (judge.has(tr("joint"))) {
      steps << tr("the gym must move every joint through a wide range: re-capture or trim it, or "
                  "mark the wobbling markers noisy in Marker Weights");
    }
    if (judge.has(tr("bone"))) {
      steps << tr("check the template matches the actor (Skeleton Template) and the partition's "
                  "sets are associated with the right segments");
    }
    if (steps.isEmpty()) steps << tr("inspect the figures in the Solver dock's tables");
    assessment.advice = tr("What to do: %1.").arg(steps.join(QStringLiteral("; ")));
  }
  return assessment;
}

QualityAssessment assessTrialSolve(double rmsMm, int flaggedFrames, int frames,
                                   const QualityThresholds& thresholds) {
  Judge judge;
  QualityAssessment assessment;
  assessment.headline = std::isfinite(rmsMm) ? tr("marker RMS %1 mm").arg(rmsMm, 0, 'f', 2)
                                             : tr("no residual");
  judge.above(rmsMm, thresholds.markerRmsCheckMm, thresholds.markerRmsBadMm, tr("marker RMS"),
              tr("mm"), 1);
  if (frames > 0) {
    judge.above(100.0 * flaggedFrames / frames, thresholds.flaggedCheckPercent,
                thresholds.flaggedBadPercent, tr("frames not posed"), tr("%"), 1);
  }
  assessment.quality = judge.worst();
  assessment.reasons = judge.reasons();
  if (assessment.quality == Quality::kBad) {
    assessment.advice =
        tr("What to do: check the trial is of the same actor and marker layout as the gym (its "
           "labels against the fitted skeleton's markers), or re-fit the gym.");
  }
  return assessment;
}

}  // namespace skelfit::app
