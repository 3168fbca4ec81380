#include "skelfit/core/FitQuality.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <nlohmann/json.hpp>
#include <utility>

#include "skelfit/core/Error.h"
#include "skelfit/core/Statistics.h"

namespace skelfit {

namespace {

using Json = nlohmann::ordered_json;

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
    {"shoulderPrecisionCheckMm", &QualityThresholds::shoulderPrecisionCheckMm},
    {"shoulderPrecisionBadMm", &QualityThresholds::shoulderPrecisionBadMm},
    {"coverageCheck", &QualityThresholds::coverageCheck},
    {"coverageBad", &QualityThresholds::coverageBad},
    {"boneCheckPercent", &QualityThresholds::boneCheckPercent},
    {"boneBadPercent", &QualityThresholds::boneBadPercent},
    {"asymmetryCheckPercent", &QualityThresholds::asymmetryCheckPercent},
    {"asymmetryBadPercent", &QualityThresholds::asymmetryBadPercent},
    {"flaggedCheckPercent", &QualityThresholds::flaggedCheckPercent},
    {"flaggedBadPercent", &QualityThresholds::flaggedBadPercent},
};

// A number with `decimals` digits after the point, whatever the process's locale.
std::string fixed(double value, int decimals) {
  char text[64];
  const auto result =
      std::to_chars(text, text + sizeof text, value, std::chars_format::fixed, decimals);
  return result.ec == std::errc() ? std::string(text, result.ptr) : std::string("?");
}

// Reasons collected with their severity; the worst first in reasons().
class Judge {
 public:
  // A figure that is bad above `bad` and worth a check above `check`: "marker RMS 41.4 mm (bad
  // above 10.0 mm)".
  void above(double value, double check, double bad, const std::string& what,
             const std::string& unit, int decimals) {
    if (!std::isfinite(value) || value <= check) return;
    const bool isBad = value > bad;
    add(isBad ? Quality::kBad : Quality::kCheck,
        what + " " + fixed(value, decimals) + " " + unit + " (" + (isBad ? "bad" : "check") +
            " above " + fixed(isBad ? bad : check, decimals) + " " + unit + ")");
  }
  // A figure that is bad below `bad` and worth a check below `check`.
  void below(double value, double check, double bad, const std::string& what,
             const std::string& unit, int decimals) {
    if (!std::isfinite(value) || value >= check) return;
    const bool isBad = value < bad;
    add(isBad ? Quality::kBad : Quality::kCheck,
        what + " " + fixed(value, decimals) + " " + unit + " (" + (isBad ? "bad" : "check") +
            " below " + fixed(isBad ? bad : check, decimals) + " " + unit + ")");
  }
  void add(Quality quality, std::string reason) {
    reasons_.emplace_back(quality, std::move(reason));
    worst_ = std::max(worst_, quality);
  }
  Quality worst() const { return worst_; }
  // Whether a bad reason contains `part`.
  bool hasBad(const std::string& part) const {
    for (const auto& reason : reasons_) {
      if (reason.first == Quality::kBad && reason.second.find(part) != std::string::npos) {
        return true;
      }
    }
    return false;
  }
  std::vector<std::string> reasons() const {
    std::vector<std::pair<Quality, std::string>> sorted = reasons_;
    std::stable_sort(sorted.begin(), sorted.end(),
                     [](const auto& a, const auto& b) { return a.first > b.first; });
    std::vector<std::string> lines;
    for (auto& reason : sorted) lines.push_back(std::move(reason.second));
    return lines;
  }

 private:
  std::vector<std::pair<Quality, std::string>> reasons_;
  Quality worst_ = Quality::kGood;
};

std::string joined(const std::vector<std::string>& parts, const std::string& separator) {
  std::string text;
  for (size_t i = 0; i < parts.size(); ++i) text += (i ? separator : std::string()) + parts[i];
  return text;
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
  if (shoulderPrecisionCheckMm > shoulderPrecisionBadMm) {
    return fail("shoulderPrecisionCheckMm is above shoulderPrecisionBadMm");
  }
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

bool isShoulderGirdleJoint(const std::string& name) {
  std::string lower;
  for (char c : name) lower += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  auto has = [&lower](const char* part) { return lower.find(part) != std::string::npos; };
  if (has("shoulder") || has("clavicle") || has("scapula") || has("humerus")) return true;
  return lower.size() >= 3 && lower.compare(lower.size() - 3, 3, "arm") == 0 && !has("fore") &&
         !has("lower");
}

bool QualityThresholds::operator==(const QualityThresholds& other) const {
  for (const Field& field : kFields) {
    if (this->*field.value != other.*field.value) return false;
  }
  return true;
}

std::string qualityThresholdsToJson(const QualityThresholds& thresholds) {
  Json object = Json::object();
  for (const Field& field : kFields) object[field.name] = thresholds.*field.value;
  return object.dump();
}

QualityThresholds qualityThresholdsFromJson(const std::string& json, const std::string& source) {
  Json object;
  try {
    object = Json::parse(json);
  } catch (const std::exception&) {
    throw InputError(ErrorKind::kInvalid, source, "solver.quality: not a JSON object");
  }
  if (!object.is_object()) {
    throw InputError(ErrorKind::kInvalid, source, "solver.quality: not a JSON object");
  }
  QualityThresholds thresholds;
  for (auto item = object.begin(); item != object.end(); ++item) {
    const Field* found = nullptr;
    for (const Field& field : kFields) {
      if (item.key() == field.name) found = &field;
    }
    if (!found) {
      throw InputError(ErrorKind::kInvalid, source,
                       "solver.quality: unknown field \"" + item.key().substr(0, 64) + "\"");
    }
    if (!item.value().is_number()) {
      throw InputError(ErrorKind::kInvalid, source,
                       std::string("solver.quality.") + found->name + ": must be a number");
    }
    thresholds.*found->value = item.value().get<double>();
  }
  std::string why;
  if (!thresholds.isValid(&why)) {
    throw InputError(ErrorKind::kInvalid, source, "solver.quality: " + why);
  }
  return thresholds;
}

std::string qualityName(Quality quality) {
  switch (quality) {
    case Quality::kGood:
      return "good";
    case Quality::kCheck:
      return "check";
    case Quality::kBad:
      return "bad";
  }
  return {};
}

QualityAssessment judgeFit(const ProjectResults& results, const SkeletonTemplate* nominal,
                            const QualityThresholds& thresholds) {
  Judge judge;
  QualityAssessment assessment;
  const bool global = results.stage == "global";
  const std::string residualName = global ? "marker RMS" : "joint RMS";
  assessment.headline = std::isfinite(results.residualRms)
                            ? residualName + " " + fixed(results.residualRms, 2) + " mm"
                            : std::string("no residual");
  judge.above(results.residualRms, thresholds.markerRmsCheckMm, thresholds.markerRmsBadMm,
              residualName, "mm", 1);

  // The worst joint precision (the shoulder girdle's apart) and the lowest coverage, over the
  // joints the fit estimated.
  double worstPrecision = -1.0, worstShoulderPrecision = -1.0;
  std::string worstPrecisionJoint, worstShoulderJoint;
  double lowestCoverage = 2.0;
  std::string lowestCoverageJoint;
  for (const auto& [name, joint] : results.joints) {
    const bool shoulder = isShoulderGirdleJoint(name);
    double& worst = shoulder ? worstShoulderPrecision : worstPrecision;
    if (std::isfinite(joint.precision) && joint.precision > worst) {
      worst = joint.precision;
      (shoulder ? worstShoulderJoint : worstPrecisionJoint) = name;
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
                "joint " + worstPrecisionJoint + " precision", "mm", 1);
  }
  if (worstShoulderPrecision >= 0) {
    judge.above(worstShoulderPrecision, thresholds.shoulderPrecisionCheckMm,
                thresholds.shoulderPrecisionBadMm, "joint " + worstShoulderJoint + " precision",
                "mm", 1);
  }
  if (lowestCoverage <= 1.0) {
    judge.below(100.0 * lowestCoverage, 100.0 * thresholds.coverageCheck,
                100.0 * thresholds.coverageBad, "joint " + lowestCoverageJoint + " coverage", "%",
                0);
  }

  // Bones against the template's proportions, and against their mirror.
  bool shoulderAsymmetry = false;  // the most asymmetric pair is of the shoulder girdle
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
                "bone " + worstBone + " off the template's proportions by", "%", 0);

    double worstAsymmetry = 0.0;
    std::string asymmetricBone, asymmetricJoint;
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
      if (!std::isfinite(l) || !std::isfinite(r) || 0.5 * (l + r) < kAsymmetryMinimumBoneMm) {
        continue;
      }
      const double asymmetry = 100.0 * std::abs(l - r) / (0.5 * (l + r));
      if (asymmetry > worstAsymmetry) {
        worstAsymmetry = asymmetry;
        asymmetricBone = a.name + "/" + nominal->articulation(mirror).name;
        asymmetricJoint = a.name;
      }
    }
    judge.above(worstAsymmetry, thresholds.asymmetryCheckPercent, thresholds.asymmetryBadPercent,
                "bones " + asymmetricBone + " asymmetric by", "%", 0);
    shoulderAsymmetry = !asymmetricJoint.empty() && isShoulderGirdleJoint(asymmetricJoint);
  }

  assessment.quality = judge.worst();
  assessment.reasons = judge.reasons();
  if (assessment.quality == Quality::kBad) {
    std::vector<std::string> steps;
    if (judge.hasBad(residualName + " ")) {
      steps.push_back(
          "check the marker set matches the trial's labels (markers on the wrong segment, or a "
          "marker set of another layout) and assign the unassigned markers");
    }
    if (judge.hasBad(" precision ") || judge.hasBad(" coverage ")) {
      steps.push_back(
          "the gym must move every joint through a wide range: re-capture or trim it, or mark "
          "the wobbling markers noisy");
    }
    const bool asymmetric = judge.hasBad(" asymmetric by ");
    if (asymmetric && shoulderAsymmetry) {
      // A shoulder girdle the gym hardly moves (a walk) leaves the split between clavicle and
      // upper arm to chance; the gleno-humeral joints themselves may well be symmetric.
      steps.push_back(
          "the shoulder girdle is placed by how far the gym moves the shoulders: re-capture it "
          "with shrugs and arm circles, or check the acromion markers");
    }
    if (judge.hasBad("off the template's proportions") || (asymmetric && !shoulderAsymmetry)) {
      steps.push_back(
          "check the template matches the actor and the partition's sets are associated with "
          "the right segments");
    }
    if (steps.empty()) steps.push_back("inspect the fit's per-joint and per-marker figures");
    assessment.advice = "What to do: " + joined(steps, "; ") + ".";
  }
  return assessment;
}

QualityAssessment judgeTrialSolve(double rmsMm, int flaggedFrames, int frames,
                                   const QualityThresholds& thresholds) {
  Judge judge;
  QualityAssessment assessment;
  assessment.headline =
      std::isfinite(rmsMm) ? "marker RMS " + fixed(rmsMm, 2) + " mm" : std::string("no residual");
  judge.above(rmsMm, thresholds.markerRmsCheckMm, thresholds.markerRmsBadMm, "marker RMS", "mm",
              1);
  if (frames > 0) {
    judge.above(100.0 * flaggedFrames / frames, thresholds.flaggedCheckPercent,
                thresholds.flaggedBadPercent, "frames not posed", "%", 1);
  }
  assessment.quality = judge.worst();
  assessment.reasons = judge.reasons();
  if (assessment.quality == Quality::kBad) {
    assessment.advice =
        "What to do: check the trial is of the same actor and marker layout as the gym (its "
        "labels against the fitted skeleton's markers), or re-fit the gym.";
  }
  return assessment;
}

std::string qualityReportJson(const QualityAssessment& assessment,
                              const QualityThresholds& thresholds) {
  Json entry = Json::object();
  entry["state"] = qualityName(assessment.quality);
  entry["headline"] = assessment.headline;
  entry["reasons"] = assessment.reasons;
  if (!assessment.advice.empty()) entry["advice"] = assessment.advice;
  entry["thresholds"] = Json::parse(qualityThresholdsToJson(thresholds));
  return entry.dump();
}

}  // namespace skelfit
