// The global stage on generated gyms, started from a perturbed truth: it must recover the
// skeleton (bone lengths, joint centres) and keep marker residuals at the noise/artefact level.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "GymGenerator.h"
#include "TestSupport.h"
#include "skelfit/core/Error.h"
#include "skelfit/core/Resources.h"
#include "skelfit/solver/GlobalStage.h"
#include "skelfit/solver/LocalStage.h"

using namespace skelfit;

namespace {

struct Errors {
  double meanJointRms = 0.0;
  double worstJointRms = 0.0;
  std::string worstJoint;
  double worstBone = 0.0;
  std::string worstBoneName;
};

// Joint-centre RMS over frames per articulation (skipping the root and joints without a marker
// below them), and bone-length errors against the truth.
Errors compare(const test::GymTrial& gym, const GlobalResult& result) {
  const SkeletonTemplate& truth = gym.truth.skeleton;
  Errors errors;
  int counted = 0;
  std::vector<double> sum(truth.articulationCount(), 0.0);
  std::vector<int> samples(truth.articulationCount(), 0);
  for (size_t f = 0; f < result.poses.size(); ++f) {
    if (!result.posed[f]) continue;
    const auto joints = jointPositions(result.skeleton, result.poses[f]);
    for (int i = 0; i < truth.articulationCount(); ++i) {
      sum[i] += (joints[i] - gym.truth.joints[f][i]).squaredNorm();
      ++samples[i];
    }
  }
  for (int i = 1; i < truth.articulationCount(); ++i) {
    const std::string& name = truth.articulation(i).name;
    // Toes and the spine joints inside marker-free segments are not observable from cmu41.
    if (name.find("ToeBase") != std::string::npos || name == "Spine" || name == "Neck") continue;
    const double rms = std::sqrt(sum[i] / samples[i]);
    std::printf("    joint %-14s %6.2f mm\n", name.c_str(), rms);
    // The sternoclavicular joints ride on a girdle seen through one acromion marker: reported,
    // not evaluated.
    if (name.find("Shoulder") != std::string::npos) continue;
    errors.meanJointRms += rms;
    ++counted;
    if (rms > errors.worstJointRms) {
      errors.worstJointRms = rms;
      errors.worstJoint = name;
    }
    const Articulation& a = result.skeleton.articulation(i);
    const std::string bone = truth.articulation(a.parent).name + "-" + name;
    // Bone lengths are asserted on the limbs and the pelvis; the spine, neck and shoulder girdle
    // are weakly observable from cmu41 (one acromion marker) and only reported.
    const bool limb = name.find("UpLeg") != std::string::npos || name.find("Leg") != std::string::npos ||
                      name.find("Foot") != std::string::npos || name.find("ForeArm") != std::string::npos ||
                      name.find("Hand") != std::string::npos;
    if (!limb) continue;
    const double fitted = a.lengthScale * a.restTranslation.norm();
    const double error = std::abs(fitted - gym.truth.boneLengths.at(bone));
    std::printf("    bone %-24s %+6.2f mm\n", bone.c_str(), fitted - gym.truth.boneLengths.at(bone));
    if (error > errors.worstBone) {
      errors.worstBone = error;
      errors.worstBoneName = bone;
    }
  }
  errors.meanJointRms /= counted;
  return errors;
}

// A start like the local stage's: lengths a few percent off, poses with angle errors.
void perturbedStart(const test::GymTrial& gym, unsigned seed, SkeletonTemplate* skeleton,
                    std::vector<Pose>* poses, std::vector<GlobalMarker>* markers) {
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> scale(0.95, 1.05), angle(-0.08, 0.08);
  *skeleton = gym.truth.skeleton;
  for (int i = 0; i < skeleton->articulationCount(); ++i) {
    skeleton->articulation(i).lengthScale *= scale(random);
    skeleton->articulation(i).markers.clear();
  }
  *poses = gym.truth.poses;
  for (Pose& pose : *poses) {
    for (double& q : pose.dofValues) q += angle(random);
  }
  markers->clear();
  for (int k = 0; k < gym.trial.markerCount(); ++k) {
    const int segment = gym.truth.skeleton.segmentOfMarker(gym.trial.labels()[k]);
    if (segment < 0) continue;
    const auto& attachments = gym.truth.skeleton.articulation(segment).markers;
    GlobalMarker marker;
    marker.trialMarker = k;
    marker.segment = segment;
    for (const auto& attachment : attachments) {
      if (attachment.label == gym.trial.labels()[k]) {
        marker.weight = attachment.weight;
        marker.noisy = attachment.noisy;
      }
    }
    markers->push_back(marker);
  }
}

// Runs the global stage on a gym from a perturbed truth and prints the errors under `name`.
struct GlobalRun {
  test::GymTrial gym;
  std::vector<GlobalMarker> markers;
  GlobalResult result;
  Errors errors;
};

// These runs have no marker set, so no landmark prior: they test the length-only model (the
// template's directions, here the truth's), which holds without one. The free offsets, the
// default, need the landmark prior under skin artefact (without it the realistic gym's left knee
// follows the artefact to 20.7 mm from the truth); the zoo's and the CLI's tests run them.
GlobalSettings lengthOnly() {
  GlobalSettings settings;
  settings.freeOffsets = false;
  return settings;
}

GlobalRun runFromPerturbedTruth(const char* name, const test::GymOptions& options, unsigned seed,
                                const GlobalSettings& settings = lengthOnly()) {
  GlobalRun run;
  run.gym = test::generateGym(options);
  SkeletonTemplate start;
  std::vector<Pose> poses;
  perturbedStart(run.gym, seed, &start, &poses, &run.markers);
  run.result = runGlobalStage(run.gym.trial, start, poses, run.markers, settings);
  run.errors = compare(run.gym, run.result);
  std::printf("%s: joint RMS mean %.2f mm, worst %.2f mm (%s); worst bone %.2f mm (%s); "
              "marker RMS %.2f mm\n",
              name, run.errors.meanJointRms, run.errors.worstJointRms,
              run.errors.worstJoint.c_str(), run.errors.worstBone,
              run.errors.worstBoneName.c_str(), run.result.rms);
  for (const auto& [stage, seconds] : run.result.timings) {
    std::printf("  %s %.3f s\n", stage.c_str(), seconds);
  }
  return run;
}

}  // namespace

TEST(GlobalStage, NoiseOnlyGymRecoversTheSkeleton) {
  test::GymOptions options;
  options.durationSeconds = 20;
  options.noiseMm = 0.2;
  const GlobalRun run = runFromPerturbedTruth("noise-only", options, 3);
  EXPECT_LT(run.errors.meanJointRms, 2.0);
  EXPECT_LT(run.errors.worstJointRms, 5.0);
  EXPECT_LT(run.errors.worstBone, 2.0);
  EXPECT_LT(run.result.rms, 1.0);
  EXPECT_FALSE(run.result.boneLengthSd.empty());
}

TEST(GlobalStage, RealisticGymWithGapsAndArtefact) {
  const test::GymOptions options = test::realisticGymOptions(1);
  const GlobalRun run = runFromPerturbedTruth("realistic", options, 4);
  std::printf("  calibration: %d frames, %d iterations, cost %.1f -> %.1f\n",
              run.result.calibrationFrameCount, run.result.iterations, run.result.initialCost,
              run.result.finalCost);
  EXPECT_LT(run.errors.meanJointRms, 8.0);
  EXPECT_LT(run.errors.worstJointRms, 15.0);
  EXPECT_LT(run.result.rms, 10.0);
}

TEST(GlobalStage, SoftTissueModelExplainsPartOfTheArtefact) {
  test::GymOptions options;
  options.durationSeconds = 10;
  options.noiseMm = 0.5;
  options.skinArtefactMm = 12.0;
  const GlobalRun rigid = runFromPerturbedTruth("rigid markers", options, 6);
  GlobalSettings settings = lengthOnly();
  settings.softTissueWeight = 0.1;
  const GlobalRun soft = runFromPerturbedTruth("soft tissue", options, 6, settings);
  // The displacement that follows the joint angles is modelled: a clearly lower residual, with
  // joint centres as good as with rigid markers and bones within a millimetre of theirs (here
  // 7.28 mm against 6.69 mm for the worst bone).
  EXPECT_LT(soft.result.rms, 0.8 * rigid.result.rms);
  EXPECT_LT(soft.errors.meanJointRms, rigid.errors.meanJointRms + 0.2);
  EXPECT_LT(soft.errors.worstBone, rigid.errors.worstBone + 1.0);
}

TEST(GlobalStage, ProgressReportsStagesAndCancelStops) {
  test::GymOptions options;
  options.durationSeconds = 6;
  options.noiseMm = 0.5;
  const test::GymTrial gym = test::generateGym(options);
  SkeletonTemplate start;
  std::vector<Pose> poses;
  std::vector<GlobalMarker> markers;
  perturbedStart(gym, 5, &start, &poses, &markers);
  std::vector<std::string> stages;
  const GlobalResult result = runGlobalStage(
      gym.trial, start, poses, markers, GlobalSettings{},
      [&](const std::string& stage, double fraction, double) {
        EXPECT_GE(fraction, 0.0);
        EXPECT_LE(fraction, 1.0);
        if (stages.empty() || stages.back() != stage) stages.push_back(stage);
        return stage != "motion";  // cancel once the motion stage starts
      });
  EXPECT_TRUE(result.cancelled);
  ASSERT_FALSE(stages.empty());
  EXPECT_EQ(stages.front(), "calibration");
  EXPECT_EQ(stages.back(), "motion");
}

TEST(GlobalStage, HardGymConvergesAndCoversEveryFrameWithEnoughMarkers) {
  test::GymOptions options;
  options.seed = 9;
  options.durationSeconds = 15;
  options.noiseMm = 0.5;
  options.skinArtefactMm = 25.0;
  options.gapFraction = 0.08;
  options.rangeOfMotion = 0.7;
  const GlobalRun run = runFromPerturbedTruth("hard", options, 6);
  ASSERT_FALSE(run.result.cancelled);
  // Every frame where at least a quarter of the markers are seen is solved.
  for (int f = 0; f < run.gym.trial.frameCount(); ++f) {
    int seen = 0;
    for (const auto& m : run.markers) seen += !run.gym.trial.isMissing(f, m.trialMarker);
    if (seen >= static_cast<int>(run.markers.size()) / 4) {
      ASSERT_TRUE(run.result.posed[f]) << "frame " << f;
    }
  }
  EXPECT_LT(run.errors.meanJointRms, 15.0);
  EXPECT_LT(run.result.rms, 15.0);
}

TEST(GlobalStage, SlidingMarkersOnTheirCirclesFitBetterThanFixedOnes) {
  // The limb wands and skin markers (flagged noisy) slide up to 10 degrees around their bones.
  // Measured (seed 12): circles 0.68 mm marker RMS, 4.9 mm mean joint RMS, worst bone 12 mm;
  // held fixed 2.6 mm, 6.3 mm and 17 mm. The calibration stage still treats every marker as
  // fixed, so the circles correct the skeleton only through the all-frame polish rounds.
  test::GymOptions options;
  options.seed = 12;
  options.durationSeconds = 15;
  options.noiseMm = 0.3;
  options.slideDegrees = 10.0;
  GlobalSettings sliding = lengthOnly();
  sliding.slidingMarkers = SlidingMarkers::kNoisy;
  sliding.polishIterations = 2;
  GlobalSettings fixed = sliding;
  fixed.slidingMarkers = SlidingMarkers::kNone;
  const GlobalRun withCircles = runFromPerturbedTruth("sliding on circles", options, 7, sliding);
  const GlobalRun withFixed = runFromPerturbedTruth("sliding held fixed", options, 7, fixed);
  int circles = 0;
  for (const PointTarget& model : withCircles.result.markerModels) {
    circles += model.model == TargetModel::kCircle;
  }
  EXPECT_EQ(circles, 8);  // upper arms, forearms, thighs, shanks
  EXPECT_LT(withCircles.result.rms, 0.5 * withFixed.result.rms);
  EXPECT_LT(withCircles.errors.meanJointRms, withFixed.errors.meanJointRms);
  EXPECT_LT(withCircles.errors.worstBone, withFixed.errors.worstBone);
  EXPECT_LT(withCircles.errors.meanJointRms, 5.5);
}

TEST(GlobalStage, SettingsJsonCarriesTheSlidingModelAndRejectsUnknownOnes) {
  GlobalSettings settings;
  settings.slidingMarkers = SlidingMarkers::kNoisy;
  EXPECT_EQ(globalSettingsFromJson(globalSettingsToJson(settings), "p.skelfit").slidingMarkers,
            SlidingMarkers::kNoisy);
  EXPECT_EQ(globalSettingsFromJson("{}", "p.skelfit").slidingMarkers, SlidingMarkers::kNone);
  settings.softTissueWeight = 0.25;
  settings.markerPriorWeight = 0.5;
  const GlobalSettings back = globalSettingsFromJson(globalSettingsToJson(settings), "p.skelfit");
  EXPECT_EQ(back.softTissueWeight, 0.25);
  EXPECT_EQ(back.markerPriorWeight, 0.5);
  EXPECT_EQ(globalSettingsFromJson("{}", "p.skelfit").markerPriorWeight, 0.5);
  EXPECT_EQ(globalSettingsFromJson("{}", "p.skelfit").landmarkToleranceMm, 15.0);
  settings.freeOffsets = false;
  settings.landmarkToleranceMm = 12.5;
  settings.offsetPriorWeight = 0.2;
  const GlobalSettings model = globalSettingsFromJson(globalSettingsToJson(settings), "p.skelfit");
  EXPECT_FALSE(model.freeOffsets);
  EXPECT_EQ(model.landmarkToleranceMm, 12.5);
  EXPECT_EQ(model.offsetPriorWeight, 0.2);
  EXPECT_TRUE(globalSettingsFromJson("{}", "p.skelfit").freeOffsets);
  // A project written before the free offsets were the default keeps its length-only model.
  EXPECT_FALSE(globalSettingsFromJson(R"({"free_offsets": false})", "p.skelfit").freeOffsets);
  EXPECT_EQ(globalSettingsFromJson("{}", "p.skelfit").artefactSdFactor, 2.5);
  settings.artefactSdFactor = 0.0;
  EXPECT_EQ(globalSettingsFromJson(globalSettingsToJson(settings), "p.skelfit").artefactSdFactor,
            0.0);
  // The prior scale: 10 mm by default; a project written before it existed keeps fixed priors
  // (0), one written since keeps what it stored.
  EXPECT_EQ(globalSettingsFromJson("{}", "p.skelfit").priorNoiseMm, 10.0);
  EXPECT_EQ(globalSettingsFromProject(R"({"free_offsets": true})", "p.skelfit").priorNoiseMm, 0.0);
  EXPECT_EQ(globalSettingsFromProject(globalSettingsToJson(GlobalSettings{}), "p.skelfit")
                .priorNoiseMm,
            10.0);
  settings.priorNoiseMm = 6.5;
  EXPECT_EQ(globalSettingsFromProject(globalSettingsToJson(settings), "p.skelfit").priorNoiseMm,
            6.5);
  // The hinges midway along their axes and the twist axes fitted: the defaults; a project
  // written before either setting keeps the earlier model (the point nearest the parent joint,
  // the template's twist axes), one written since what it stored.
  for (bool GlobalSettings::*member : {&GlobalSettings::hingesMidway, &GlobalSettings::fitTwists}) {
    EXPECT_TRUE(globalSettingsFromJson("{}", "p.skelfit").*member);
    EXPECT_FALSE(globalSettingsFromProject(R"({"free_offsets": true})", "p.skelfit").*member);
    EXPECT_TRUE(globalSettingsFromProject(globalSettingsToJson(GlobalSettings{}), "p.skelfit")
                    .*member);
    GlobalSettings off = settings;
    off.*member = false;
    EXPECT_FALSE(globalSettingsFromJson(globalSettingsToJson(off), "p.skelfit").*member);
    EXPECT_FALSE(globalSettingsFromProject(globalSettingsToJson(off), "p.skelfit").*member);
  }
  for (const char* bad : {R"({"soft_tissue_weight": -1})", R"({"marker_prior": -0.5})",
                          R"({"landmark_tolerance_mm": -1})", R"({"offset_prior": -1})",
                          R"({"artefact_sd_factor": -1})", R"({"prior_noise_mm": -1})"}) {
    EXPECT_THROW(globalSettingsFromJson(bad, "p.skelfit"), InputError) << bad;
  }
  try {
    globalSettingsFromJson(R"({"sliding_markers": "all"})", "p.skelfit");
    FAIL() << "accepted an unknown sliding model";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("p.skelfit"), std::string::npos) << error.what();
    EXPECT_NE(std::string(error.what()).find("sliding_markers must be"), std::string::npos)
        << error.what();
  }
}

namespace {

// Every pose bit for bit the same.
void expectSamePoses(const std::vector<Pose>& a, const std::vector<Pose>& b, const char* what) {
  ASSERT_EQ(a.size(), b.size()) << what;
  for (size_t f = 0; f < a.size(); ++f) {
    ASSERT_EQ(a[f].rootPosition, b[f].rootPosition) << what << " frame " << f;
    ASSERT_EQ(a[f].rootOrientation.coeffs(), b[f].rootOrientation.coeffs())
        << what << " frame " << f;
    ASSERT_EQ(a[f].dofValues, b[f].dofValues) << what << " frame " << f;
  }
}

void expectSameScales(const SkeletonTemplate& a, const SkeletonTemplate& b, const char* what) {
  ASSERT_EQ(a.articulationCount(), b.articulationCount());
  for (int i = 0; i < a.articulationCount(); ++i) {
    EXPECT_EQ(a.articulation(i).lengthScale, b.articulation(i).lengthScale)
        << what << " " << a.articulation(i).name;
  }
}

}  // namespace

TEST(GlobalStage, WholeFitIsBitIdenticalForAnyThreadCountAndOnRepeat) {
  // 15 s: the pose passes of both stages cross a chunk boundary (chunks of 10 s).
  const test::GymOptions options = test::realisticGymOptions(31, 15.0);
  const test::GymTrial gym = test::generateGym(options);
  const SkeletonTemplate humanoid = loadTemplate("humanoid");
  const MarkerSet markerSet = loadMarkerSet(options.markerSet);
  struct Fit {
    LocalResult local;
    GlobalResult global;
  };
  auto fit = [&](int threads) {
    Fit f;
    LocalSettings local;
    local.adjustment.threads = threads;
    f.local = runLocalStage(gym.trial, humanoid, markerSet, local);
    GlobalSettings global;
    global.threads = threads;
    f.global = runGlobalStage(gym.trial, f.local, markerSet, global);
    return f;
  };
  const Fit one = fit(1), two = fit(2), again = fit(2);
  for (const Fit* other : {&two, &again}) {
    const char* what = other == &two ? "1 vs 2 threads" : "repeat with 2 threads";
    expectSameScales(one.local.adjustment.skeleton, other->local.adjustment.skeleton, what);
    expectSamePoses(one.local.adjustment.poses, other->local.adjustment.poses, what);
    expectSameScales(one.global.skeleton, other->global.skeleton, what);
    expectSamePoses(one.global.poses, other->global.poses, what);
    EXPECT_EQ(one.global.posed, other->global.posed) << what;
    ASSERT_EQ(one.global.markerLocal.size(), other->global.markerLocal.size()) << what;
    for (size_t k = 0; k < one.global.markerLocal.size(); ++k) {
      EXPECT_EQ(one.global.markerLocal[k], other->global.markerLocal[k]) << what << " " << k;
    }
    EXPECT_EQ(one.global.rms, other->global.rms) << what;
    EXPECT_EQ(one.global.boneLengthSd, other->global.boneLengthSd) << what;
  }
  // And a fit worth repeating: limb bones within 8 mm of the truth.
  const SkeletonTemplate& fitted = one.global.skeleton;
  for (const std::string& bone : test::limbBoneNames()) {
    const Articulation& a = fitted.articulation(fitted.find(bone.substr(bone.find('-') + 1)));
    const double error = a.lengthScale * a.restTranslation.norm() - gym.truth.boneLengths.at(bone);
    std::printf("  bone %-24s %+6.2f mm\n", bone.c_str(), error);
    EXPECT_LT(std::abs(error), 8.0) << bone;
  }
}

// A point outside the marker set, fitted on a segment through its rigid sets, that stays far from
// the fitted skeleton is named: above the larger of 10 mm and three times the median marker RMS
// of the marker set's markers. A marker of the set as far off, or such a point within the limit,
// is not.
TEST(GlobalStage, RigidSetPointsFarFromTheSkeletonAreNamed) {
  const MarkerTrial trial({"LKNE", "LTHI", "LANK", "*3", "*4", "EXTRA"}, 1, 100.0);
  LocalResult local;
  local.assignments.resize(6);
  const std::vector<std::string> sources = {"label", "label", "label", "partition", "partition",
                                            "partition"};
  for (int m = 0; m < 6; ++m) local.assignments[m].source = sources[m];
  GlobalResult result;
  result.skeleton = loadTemplate("humanoid");
  const int thigh = result.skeleton.find("LeftUpLeg");
  std::vector<GlobalMarker> markers;
  for (int m = 0; m < 6; ++m) {
    GlobalMarker marker;
    marker.trialMarker = m;
    marker.segment = thigh;
    markers.push_back(marker);
  }
  // Median 4 mm over LKNE, LTHI, LANK: the limit is 12 mm.
  result.markerRms = {3.0, 4.0, 30.0, 12.5, 11.9, 40.0};
  addRigidSetPointWarnings(trial, local, markers, &result);
  ASSERT_EQ(result.warnings.size(), 2u);
  EXPECT_EQ(result.warnings[0],
            "point *3, fitted on LeftUpLeg through its rigid sets, stays 12.5 mm RMS from the "
            "fitted skeleton (4.0 mm for the marker set's markers, median): it may not move with "
            "that segment; leave it out with a manual association");
  EXPECT_EQ(result.warnings[1].rfind("point EXTRA, fitted on LeftUpLeg ", 0), 0u);
  // With well-fitted markers the limit is 10 mm.
  result.warnings.clear();
  result.markerRms = {1.0, 1.0, 1.0, 9.9, 10.5, 2.0};
  addRigidSetPointWarnings(trial, local, markers, &result);
  ASSERT_EQ(result.warnings.size(), 1u);
  EXPECT_EQ(result.warnings[0].rfind("point *4, ", 0), 0u);
}
