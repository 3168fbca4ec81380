// The local technique on generated gyms: joint centres and bone lengths against the truth.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <regex>
#include <cstdio>
#include <cstdlib>
#include <map>

#include "GymGenerator.h"
#include "skelfit/core/Resources.h"
#include "skelfit/solver/LocalStage.h"

using namespace skelfit;
using namespace skelfit::test;

namespace {

struct JointError {
  double rms = 0.0;
  double coverage = 0.0;
};

JointError jointError(const GymTrial& gym, const LocalResult& result, const std::string& name) {
  JointError error;
  const JointEstimate* joint = result.joint(name);
  const int a = gym.truth.skeleton.find(name);
  if (!joint || a < 0) return {1e9, 0.0};
  double sum = 0.0;
  int count = 0;
  for (int f = 0; f < gym.trial.frameCount(); ++f) {
    if (!isKnown(joint->positions[f])) continue;
    sum += (joint->positions[f] - gym.truth.joints[f][a]).squaredNorm();
    ++count;
  }
  error.rms = count ? std::sqrt(sum / count) : 1e9;
  error.coverage = joint->coverage;
  return error;
}

const BoneEstimate* bone(const LocalResult& result, const std::string& name) {
  for (const auto& b : result.bones) {
    if (b.name == name) return &b;
  }
  return nullptr;
}

void printReport(const char* title, const GymTrial& gym, const LocalResult& result) {
  std::printf("%s\n", title);
  for (const JointEstimate& j : result.joints) {
    if (!j.estimated()) continue;
    const JointError e = jointError(gym, result, j.name);
    std::printf(
        "  joint %-14s rms %7.2f mm  coverage %.3f  spread %6.2f  precision %7.2f  arc %6.1f%s\n",
        j.name.c_str(), e.rms, e.coverage, j.rmsSpread, j.precision, j.arcDegrees,
        j.hinge ? "  hinge" : "");
  }
  if (std::getenv("SKELFIT_TEST_VERBOSE")) {
    for (const JointEstimate& j : result.joints) {
      const int a = gym.truth.skeleton.find(j.name);
      for (const JointDirection& d : j.directions) {
        std::printf("   %s in %s: weight %.4f virtual %d axis %s\n", j.name.c_str(),
                    gym.truth.skeleton.articulation(d.referential).name.c_str(), d.weight,
                    d.usesVirtualMarkers, d.hingeAxis.squaredNorm() > 0 ? "yes" : "no");
        for (const CentreFit& fit : d.fits) {
          const int m = gym.trial.markerIndex(fit.label);
          double radius = 0.0;
          for (int f = 0; f < gym.trial.frameCount(); ++f) {
            radius += (gym.truth.cleanMarkers.position(f, m) - gym.truth.joints[f][a]).norm();
          }
          radius /= gym.trial.frameCount();
          std::printf(
              "     %-6s %s r %7.1f (true %7.1f) rms %6.2f planarity %.3f arc %6.1f w %.4f\n",
              fit.label.c_str(), fit.fit.circle ? "circle" : "sphere", fit.fit.radius, radius,
              fit.fit.rmsResidual, fit.fit.planarity, fit.fit.arcDegrees, fit.weight);
        }
      }
    }
  }
  for (const BoneEstimate& b : result.bones) {
    auto truth = gym.truth.boneLengths.find(b.name);
    if (truth == gym.truth.boneLengths.end()) continue;
    std::printf("  bone %-26s truth %7.1f  mean %7.1f (%+6.2f)  adjusted %7.1f (%+6.2f)\n",
                b.name.c_str(), truth->second, b.mean, b.mean - truth->second, b.adjusted,
                b.adjusted - truth->second);
  }
  for (const auto& w : result.warnings) std::printf("  warning: %s\n", w.c_str());
  for (const auto& [stage, seconds] : result.timings)
    std::printf("  time %s %.3f s\n", stage.c_str(), seconds);
  std::printf(
      "  adjustment: calibration poses %.3f s, coefficients %.3f s, poses %.3f s, rms %.2f mm\n",
      result.adjustment.calibrationPoseSeconds, result.adjustment.coefficientSeconds,
      result.adjustment.poseSeconds, result.adjustment.rmsResidual);
}

}  // namespace

// Joints the local technique must pin on a clean gym, and the bones between them.
const char* const kAssertedJoints[] = {"LeftUpLeg", "RightUpLeg", "LeftLeg",     "RightLeg",
                                       "LeftFoot",  "RightFoot",  "LeftForeArm", "RightForeArm",
                                       "LeftHand",  "RightHand"};
const char* const kAssertedBones[] = {
    "Hips-LeftUpLeg",   "Hips-RightUpLeg",    "LeftUpLeg-LeftLeg",    "RightUpLeg-RightLeg",
    "LeftLeg-LeftFoot", "RightLeg-RightFoot", "LeftForeArm-LeftHand", "RightForeArm-RightHand"};

LocalSettings testSettings() {
  LocalSettings settings;
  if (std::getenv("SKELFIT_TEST_SETTINGS")) {
    settings = localSettingsFromJson(std::getenv("SKELFIT_TEST_SETTINGS"), "environment");
  }
  return settings;
}

// The generator's gym of `seed` over `seconds` with 0.2 mm noise (skin artefact and gaps as
// the generator's defaults).
GymTrial lowNoiseGym(unsigned seed, double seconds) {
  GymOptions options;
  options.seed = seed;
  options.durationSeconds = seconds;
  options.noiseMm = 0.2;
  return generateGym(options);
}

TEST(LocalStage, NoiseOnlyGymRecoversJointCentresAndBones) {
  GymOptions options;
  options.seed = 11;
  options.durationSeconds = 20.0;
  options.noiseMm = 0.2;
  options.skinArtefactMm = 0.0;
  options.gapFraction = 0.0;
  const GymTrial gym = generateGym(options);
  const LocalResult result =
      runLocalStage(gym.trial, loadTemplate("humanoid"), loadMarkerSet("cmu41"), testSettings());
  printReport("noise-only gym (0.2 mm noise, no artefact)", gym, result);
  for (const char* name : kAssertedJoints) {
    const JointError error = jointError(gym, result, name);
    EXPECT_LE(error.rms, 1.5) << name;
    EXPECT_GE(error.coverage, 0.99) << name;
  }
  for (const char* name : kAssertedBones) {
    const BoneEstimate* b = bone(result, name);
    ASSERT_NE(b, nullptr) << name;
    const double truth = gym.truth.boneLengths.at(name);
    EXPECT_NEAR(b->mean, truth, 1.0) << name;
    EXPECT_NEAR(b->adjusted, truth, 1.0) << name;
  }
  ASSERT_TRUE(result.adjustment.done);
  EXPECT_EQ(result.adjustment.poses.size(), static_cast<size_t>(gym.trial.frameCount()));
}

TEST(LocalStage, RealisticGymStaysWithinSanityBounds) {
  const GymTrial gym = generateGym(realisticGymOptions(12));
  const LocalResult result =
      runLocalStage(gym.trial, loadTemplate("humanoid"), loadMarkerSet("cmu41"), testSettings());
  printReport("realistic gym (12 mm artefact, 0.5 mm noise, 3 % gaps)", gym, result);
  for (const char* name : kAssertedJoints) {
    const JointError error = jointError(gym, result, name);
    // Skin artefact tilts hinge axes: the knee moves along its axis by centimetres (a bias, not
    // noise); the bound only catches a broken pipeline.
    EXPECT_LE(error.rms, 50.0) << name;
    EXPECT_GE(error.coverage, 0.8) << name;
  }
  for (const char* name : kAssertedBones) {
    const BoneEstimate* b = bone(result, name);
    ASSERT_NE(b, nullptr) << name;
    EXPECT_NEAR(b->adjusted, gym.truth.boneLengths.at(name), 30.0) << name;
  }
}

// A processed file's virtual points: Nexus's PELA (rigid with the pelvis markers, since Plug-in
// Gait computes it from them) is fitted on the pelvis through its rigid sets, and the report
// says so in one line; a point the file lists as a model output is on no segment, unwarned.
TEST(LocalStage, PointsOutsideTheMarkerSetAreNamedAndModelOutputsLeftOut) {
  GymOptions options;
  options.seed = 13;
  options.durationSeconds = 12.0;
  options.noiseMm = 0.2;
  MarkerTrial trial = generateGym(options).trial;
  const int lfwt = trial.markerIndex("LFWT"), rfwt = trial.markerIndex("RFWT"),
            lbwt = trial.markerIndex("LBWT");
  const int pela = trial.addMarker("PELA");
  const int centre = trial.addMarker("CentreOfMass");
  trial.setPointGroup(centre, "MODELED_MARKERS");
  for (int f = 0; f < trial.frameCount(); ++f) {
    if (trial.isMissing(f, lfwt) || trial.isMissing(f, rfwt) || trial.isMissing(f, lbwt)) continue;
    const Eigen::Vector3d l = trial.position(f, lfwt), r = trial.position(f, rfwt),
                          b = trial.position(f, lbwt);
    // Affine combinations of one segment's markers keep their distances to them.
    trial.setPosition(f, pela, 0.5 * (l + r) + 0.4 * (l - b));
    trial.setPosition(f, centre, 0.5 * (l + r) + 0.2 * (l - b));
  }
  const SkeletonTemplate humanoid = loadTemplate("humanoid");
  const LocalResult result = runLocalStage(trial, humanoid, loadMarkerSet("cmu41"), testSettings());
  EXPECT_EQ(result.assignments[pela].source, "partition");
  EXPECT_EQ(result.assignments[pela].segment, humanoid.find("Hips"));
  EXPECT_EQ(result.assignments[centre].source, "model output");
  EXPECT_EQ(result.assignments[centre].segment, -1);
  int named = 0;
  for (const std::string& warning : result.warnings) {
    EXPECT_EQ(warning.find("CentreOfMass"), std::string::npos) << warning;
    if (warning.rfind("1 point outside the marker set is fitted as markers of the segments of "
                      "their rigid sets (PELA); ",
                      0) == 0) {
      ++named;
    }
  }
  EXPECT_EQ(named, 1);
  // With fitExtras false the points outside the marker set are left out, in one line.
  LocalSettings markersOnly = testSettings();
  markersOnly.fitExtras = false;
  const LocalResult without = runLocalStage(trial, humanoid, loadMarkerSet("cmu41"), markersOnly);
  EXPECT_EQ(without.assignments[pela].segment, -1);
  EXPECT_EQ(without.assignments[trial.markerIndex("LFWT")].segment, humanoid.find("Hips"));
  int leftOut = 0;
  for (const std::string& warning : without.warnings) {
    EXPECT_EQ(warning.find("rigid sets (PELA)"), std::string::npos) << warning;
    EXPECT_EQ(warning.find("marker PELA"), std::string::npos) << warning;
    leftOut += warning == "1 point outside the marker set is left out of the fit (fitExtras "
                          "false): PELA";
  }
  EXPECT_EQ(leftOut, 1);
  EXPECT_FALSE(localSettingsFromJson(localSettingsToJson(markersOnly), "test").fitExtras);
  EXPECT_TRUE(localSettingsFromJson("{}", "test").fitExtras);
}

// The local stage's warnings about its joints and bones say that they are its own (a global
// stage run after it refits both), with its limits written as given.
TEST(LocalStage, JointAndBoneWarningsNameTheLocalStageAndItsLimits) {
  const GymTrial gym = lowNoiseGym(11, 8.0);
  LocalSettings settings = testSettings();
  settings.maxPrecisionMm = 0.01;  // every fitted joint is worse than that
  settings.adjustment.minScale = 0.5;
  settings.adjustment.maxScale = 1.01;  // some of the actor's bones are longer than that
  const LocalResult result =
      runLocalStage(gym.trial, loadTemplate("humanoid"), loadMarkerSet("cmu41"), settings);
  ASSERT_TRUE(result.adjustment.done);
  ASSERT_FALSE(result.adjustment.clamped.empty());
  int precision = 0, clamped = 0;
  const std::regex precisionLine(
      R"(local stage: joint [A-Za-z]+: precision [0-9.]+ mm \(eq\. 11\) is worse than 0\.01 mm; )"
      R"(exercise it over a wider range)");
  const std::regex clampedLine(
      R"(local stage: bone [A-Za-z0-9]+-[A-Za-z0-9]+: its fitted length is implausible for the )"
      R"(template and was clamped to the range 0\.5 to 1\.01 times the template length)");
  for (const std::string& warning : result.warnings) {
    precision += std::regex_match(warning, precisionLine);
    clamped += std::regex_match(warning, clampedLine);
    if (warning.find("precision") != std::string::npos ||
        warning.find("clamped") != std::string::npos) {
      EXPECT_EQ(warning.rfind("local stage: ", 0), 0u) << warning;
    }
  }
  EXPECT_GE(precision, 10);
  EXPECT_EQ(clamped, static_cast<int>(result.adjustment.clamped.size()));
}

TEST(LocalStage, PartitionOfACleanGymRecoversSegmentGroups) {
  const GymTrial gym = lowNoiseGym(13, 12.0);
  const SpreadMatrix spreads = computeSpreadMatrix(gym.trial);
  const PartitionResult partition = partitionMarkers(spreads, 4.0);
  // Every segment's markers lie together in one maximal set (a marker on a joint axis, like the
  // knee epicondyle, may be rigid with the next segment too).
  std::map<std::string, std::vector<int>> groups;
  for (const MarkerSetEntry& e : gym.truth.markerSet.entries()) {
    groups[e.segment].push_back(gym.trial.markerIndex(e.label));
  }
  for (const auto& [segment, markers] : groups) {
    bool found = false;
    for (const auto& set : partition.sets) {
      bool all = true;
      for (int m : markers) all = all && std::find(set.begin(), set.end(), m) != set.end();
      found = found || all;
    }
    EXPECT_TRUE(found) << segment;
  }
  // No set mixes markers of two segments that are not adjacent.
  const SkeletonTemplate& skeleton = gym.truth.skeleton;
  for (const auto& set : partition.sets) {
    for (int a : set) {
      for (int b : set) {
        const int sa = skeleton.segmentOfMarker(gym.trial.labels()[a]);
        const int sb = skeleton.segmentOfMarker(gym.trial.labels()[b]);
        const bool adjacent = sa == sb || skeleton.articulation(sa).parent == sb ||
                              skeleton.articulation(sb).parent == sa;
        EXPECT_TRUE(adjacent) << gym.trial.labels()[a] << " with " << gym.trial.labels()[b];
      }
    }
  }
  // The threshold search finds a threshold giving the same number of sets.
  const PartitionResult searched =
      searchThreshold(spreads, static_cast<int>(partition.sets.size()));
  EXPECT_EQ(searched.sets.size(), partition.sets.size());
}
