// The quality judgement the reports and the studio share (skelfit/core/FitQuality.h): its texts,
// the report entry and the thresholds' JSON.
#include <gtest/gtest.h>

#include <string>

#include "skelfit/core/Error.h"
#include "skelfit/core/FitQuality.h"
#include "skelfit/core/Resources.h"

using namespace skelfit;

TEST(FitQuality, ASolvedTrialsReportEntryIsExact) {
  const QualityThresholds limits;
  const QualityAssessment judged = judgeTrialSolve(51.3, 100, 1000, limits);
  EXPECT_EQ(judged.quality, Quality::kBad);
  EXPECT_EQ(qualityReportJson(judged, limits),
            R"j({"state":"bad","headline":"marker RMS 51.30 mm","reasons":["marker RMS 51.3 mm )j"
            R"j((bad above 10.0 mm)","frames not posed 10.0 % (check above 5.0 %)"],"advice":)j"
            R"j("What to do: check the trial is of the same actor and marker layout as the gym )j"
            R"j((its labels against the fitted skeleton's markers), or re-fit the gym.",)j"
            R"j("thresholds":{"markerRmsCheckMm":3.0,"markerRmsBadMm":10.0,)j"
            R"j("precisionCheckMm":25.0,"precisionBadMm":60.0,"shoulderPrecisionCheckMm":75.0,)j"
            R"j("shoulderPrecisionBadMm":150.0,"coverageCheck":0.5,"coverageBad":0.2,)j"
            R"j("boneCheckPercent":35.0,"boneBadPercent":70.0,"asymmetryCheckPercent":10.0,)j"
            R"j("asymmetryBadPercent":25.0,"flaggedCheckPercent":5.0,"flaggedBadPercent":25.0}})j");
  const QualityAssessment good = judgeTrialSolve(1.6, 0, 1000, limits);
  EXPECT_EQ(qualityReportJson(good, limits).substr(0, 65),
            R"j({"state":"good","headline":"marker RMS 1.60 mm","reasons":[],"thr)j");
}

TEST(FitQuality, ThresholdsReadBackAndWrongOnesAreRefusedNamingTheField) {
  QualityThresholds limits;
  limits.markerRmsCheckMm = 2.5;
  limits.shoulderPrecisionBadMm = 200.0;
  EXPECT_EQ(qualityThresholdsFromJson(qualityThresholdsToJson(limits), "p.skelfit"), limits);
  EXPECT_EQ(qualityThresholdsFromJson("{}", "p.skelfit"), QualityThresholds());
  auto refusal = [](const std::string& json) {
    try {
      qualityThresholdsFromJson(json, "p.skelfit");
    } catch (const InputError& error) {
      return std::string(error.what());
    }
    return std::string("accepted");
  };
  EXPECT_EQ(refusal(R"({"markerRmsBadMm": "high"})"),
            "p.skelfit: solver.quality.markerRmsBadMm: must be a number");
  EXPECT_EQ(refusal(R"({"markerRmsBad": 3})"),
            "p.skelfit: solver.quality: unknown field \"markerRmsBad\"");
  EXPECT_EQ(refusal(R"({"shoulderPrecisionCheckMm": 400})"),
            "p.skelfit: solver.quality: shoulderPrecisionCheckMm is above shoulderPrecisionBadMm");
  EXPECT_EQ(refusal(R"({"coverageBad": -1})"),
            "p.skelfit: solver.quality: coverageBad must be a finite number >= 0");
  EXPECT_EQ(refusal("[1]"), "p.skelfit: solver.quality: not a JSON object");
}

// The most asymmetric pair of a bad fit decides the advice: a shoulder girdle's pair (the split
// between clavicle and upper arm, which a gym that hardly moves the shoulders leaves to chance)
// asks for the shoulders to be exercised; a limb's asks for the template and the partition.
TEST(FitQuality, TheAdviceForAnAsymmetricPairFollowsItsPartOfTheBody) {
  const SkeletonTemplate nominal = loadTemplate("humanoid");
  ProjectResults results;
  results.stage = "global";
  results.residualRms = 1.5;
  for (const Articulation& a : nominal.articulations()) {
    if (a.parent < 0 || a.restTranslation.norm() < 1.0) continue;
    results.bones[nominal.articulation(a.parent).name + "-" + a.name].length =
        1.1 * a.restTranslation.norm();  // an actor 10 % taller than the template
  }
  const QualityThresholds limits;
  ASSERT_EQ(judgeFit(results, &nominal, limits).quality, Quality::kGood);
  for (const std::string& bone : {std::string("LeftShoulder-LeftArm"),
                                  std::string("LeftForeArm-LeftHand")}) {
    ProjectResults asymmetric = results;
    ASSERT_TRUE(asymmetric.bones.count(bone)) << bone;
    asymmetric.bones[bone].length *= 1.3;  // 26 % longer than its mirror, 30 % off proportions
    const QualityAssessment assessed = judgeFit(asymmetric, &nominal, limits);
    EXPECT_EQ(assessed.quality, Quality::kBad) << bone;
    ASSERT_EQ(assessed.reasons.size(), 1u) << bone;
    const bool shoulder = bone.rfind("LeftShoulder", 0) == 0;
    EXPECT_EQ(assessed.reasons[0],
              std::string("bones ") + (shoulder ? "LeftArm/RightArm" : "LeftHand/RightHand") +
                  " asymmetric by 26 % (bad above 25 %)");
    EXPECT_EQ(assessed.advice,
              shoulder ? "What to do: the shoulder girdle is placed by how far the gym moves the "
                         "shoulders: re-capture it with shrugs and arm circles, or check the "
                         "acromion markers."
                       : "What to do: check the template matches the actor and the partition's "
                         "sets are associated with the right segments.");
  }
}
