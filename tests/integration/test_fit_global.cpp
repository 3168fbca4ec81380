// `skelfit fit` (default stage: local then global) on a generated realistic gym: the files it
// writes, their agreement with each other (BVH forward kinematics reproduces joints.csv) and the
// accuracy against the generator's truth.
#include <gtest/gtest.h>

#include <set>

#include <cmath>
#include <cstdio>
#include <map>
#include <nlohmann/json.hpp>

#include "GymGenerator.h"
#include "TestSupport.h"
#include "skelfit/core/Bvh.h"
#include "skelfit/core/Resources.h"
#include "skelfit/core/TrialIO.h"

using namespace skelfit;
using namespace skelfit::test;

namespace {

// Joints whose centre the targets speak of: hips, knees, ankles, gleno-humeral, elbows, wrists.
const char* kEvaluatedJoints[] = {"LeftUpLeg",  "RightUpLeg",  "LeftLeg",      "RightLeg",
                                  "LeftFoot",   "RightFoot",   "LeftArm",      "RightArm",
                                  "LeftForeArm", "RightForeArm", "LeftHand",   "RightHand"};

// Limb bone lengths against the truth on the realistic gyms, whose actors have the template's
// joint directions and the marker set's nominal placements. The default model, free joint
// offsets with landmarks held within 15 mm of their nominal spots, does not assume either (it is
// the better one on every actor this project did not generate: the zoo, HDM05 bd, Nick01,
// Plug-in Gait), so here it does worse than the length-only model with the landmarks held within
// 2 mm, which assumes both: seed 31's worst bone 6.0 mm (4.6 mm); skin artefact that follows the
// joint angles shifts a knee, elbow or gleno-humeral centre along the limb (one bone too long,
// the next too short) within the landmarks' tolerance: over seeds 4, 12, 77 and 8 the worst
// bones are 4.4, 8.7, 12.6 and 10.2 mm (length-only 3.1, 5.0, 4.2 and 4.5 mm). The knees held
// midway along their axes between hip and ankle (hinges_midway, which halves the knee-centre
// error of the zoo's actors) cost these actors about 1 mm on their worst bone (seed 31: 5.9;
// seeds 4, 12, 77 were 3.6, 8.6, 11.6 mm with the knees at the axis point nearest the hip).
constexpr double kBoneToleranceMm = 7.5;
constexpr double kFurtherSeedsBoneToleranceMm = 13.5;
constexpr double kFurtherSeedsMeanWorstBoneMm = 9.5;

struct GlobalRun {
  GymTrial gym;
  std::filesystem::path out;
  CommandResult result;
};

// `skelfit fit` on the realistic gym of a seed (20 s, 12 mm skin artefact, 0.5 mm noise, 3 % gaps).
GlobalRun fitRealisticGym(unsigned seed, const std::string& scratch,
                          const std::vector<std::string>& extraArguments) {
  GlobalRun r;
  r.gym = generateGym(realisticGymOptions(seed));
  const std::filesystem::path directory = scratchDirectory(scratch);
  writeC3d(r.gym.trial, directory / "gym.c3d");
  r.out = directory / "fit";
  std::vector<std::string> arguments = {"fit", (directory / "gym.c3d").string(), "--out",
                                        r.out.string()};
  arguments.insert(arguments.end(), extraArguments.begin(), extraArguments.end());
  r.result = runSkelfit(arguments);
  return r;
}

const GlobalRun& realisticRun() {
  static const GlobalRun run = [] {
    const std::filesystem::path out = scratchDirectory("fit-global") / "fit";
    return fitRealisticGym(31, "fit-global",
                           {"--bvh-units", "mm", "--envelope", (out / "actor.glb").string()});
  }();
  return run;
}

// The signed errors of the limb bones the targets speak of, printed, against the gym's truth.
std::map<std::string, double> boneErrors(const GlobalRun& run) {
  const auto report = nlohmann::json::parse(readFileBytes(run.out / "report.json"));
  std::map<std::string, double> errors;
  for (const std::string& bone : limbBoneNames()) {
    errors[bone] = report["bones"][bone].get<double>() - run.gym.truth.boneLengths.at(bone);
    std::printf("  bone %-24s %+6.2f mm (sd %.2f)\n", bone.c_str(), errors[bone],
                report["bone_details"][bone]["sd"].get<double>());
  }
  return errors;
}

}  // namespace

TEST(FitGlobal, RealisticGymMeetsTheJointAndResidualTargets) {
  const GlobalRun& run = realisticRun();
  ASSERT_EQ(run.result.exitCode, 0) << run.result.standardError;
  std::vector<std::string> names;
  const auto joints = readJointsCsv(run.out / "joints.csv", &names);
  ASSERT_EQ(static_cast<int>(joints.size()), run.gym.trial.frameCount());
  const SkeletonTemplate& truth = run.gym.truth.skeleton;
  const auto report = nlohmann::json::parse(readFileBytes(run.out / "report.json"));
  double sumGlobal = 0.0, worst = 0.0;
  std::string worstJoint;
  for (const char* name : kEvaluatedJoints) {
    const int j = truth.find(name);
    int frames = 0;
    const double rms = jointTrackRms(joints, j, run.gym.truth.joints, j, &frames);
    ASSERT_GT(frames, 0.95 * joints.size()) << name;
    std::printf("  %-13s global %6.2f mm\n", name, rms);
    sumGlobal += rms;
    if (rms > worst) {
      worst = rms;
      worstJoint = name;
    }
  }
  const double mean = sumGlobal / std::size(kEvaluatedJoints);
  std::printf("joint-centre RMS: mean %.2f mm, worst %.2f mm (%s)\n", mean, worst, worstJoint.c_str());
  EXPECT_LE(mean, 8.0);
  EXPECT_LE(worst, 15.0);
  const double residual = report["residuals"]["rms"].get<double>();
  std::printf("marker residual RMS %.2f mm\n", residual);
  EXPECT_LE(residual, 10.0);
  for (const auto& [bone, error] : boneErrors(run)) {
    EXPECT_LE(std::abs(error), kBoneToleranceMm) << bone;
  }
}

// Further seeds, among them 4 and 8, whose shoulder girdle a warm start from the local stage's
// poses once left in another basin (an upper arm 30 mm long): every limb bone within 13.5 mm, and
// the worst bone of a seed 9.5 mm on average.
TEST(FitGlobal, LimbBonesStayCloseOnFurtherSeeds) {
  double sumWorst = 0.0;
  const unsigned seeds[] = {4u, 12u, 77u, 8u};
  for (unsigned seed : seeds) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const GlobalRun run = fitRealisticGym(seed, "fit-global-seed-" + std::to_string(seed), {});
    ASSERT_EQ(run.result.exitCode, 0) << run.result.standardError;
    double worst = 0.0;
    for (const auto& [bone, error] : boneErrors(run)) {
      EXPECT_LE(std::abs(error), kFurtherSeedsBoneToleranceMm) << bone;
      worst = std::max(worst, std::abs(error));
    }
    std::printf("seed %u: worst limb bone %.2f mm\n", seed, worst);
    sumWorst += worst;
    const auto report = nlohmann::json::parse(readFileBytes(run.out / "report.json"));
    EXPECT_LE(report["residuals"]["rms"].get<double>(), 10.0);
  }
  EXPECT_LE(sumWorst / std::size(seeds), kFurtherSeedsMeanWorstBoneMm);
}

// --length-only: the template's directions, bone-length coefficients only. On the template's own
// actor, with the landmarks' 15 mm tolerance, every limb bone within 7.5 mm (measured 6.3 mm;
// 4.6 mm with the 2 mm tolerance that was the default with this model).
TEST(FitGlobal, LengthOnlyFlagFitsTheTemplatesDirections) {
  const GlobalRun run = fitRealisticGym(31, "fit-global-length-only", {"--length-only"});
  ASSERT_EQ(run.result.exitCode, 0) << run.result.standardError;
  for (const auto& [bone, error] : boneErrors(run)) {
    EXPECT_LE(std::abs(error), kBoneToleranceMm) << bone;
  }
  const auto report = nlohmann::json::parse(readFileBytes(run.out / "report.json"));
  EXPECT_EQ(report["joint_offsets"]["LeftLeg"]["model"], "length");
  EXPECT_EQ(report["global"]["settings"]["free_offsets"], false);
}

TEST(FitGlobal, BvhForwardKinematicsReproducesJointsCsv) {
  const GlobalRun& run = realisticRun();
  ASSERT_EQ(run.result.exitCode, 0) << run.result.standardError;
  std::vector<std::string> names;
  const auto joints = readJointsCsv(run.out / "joints.csv", &names);
  const BvhDocument bvh = readBvh(run.out / "skeleton.bvh");
  ASSERT_EQ(static_cast<int>(bvh.frames.size()), run.gym.trial.frameCount());
  // The generator's lab is Z up; the BVH is Y up, in mm here.
  const Eigen::Matrix3d labToBvh = labToBvhRotation(LabUpAxis::kZ);
  double worst = 0.0;
  for (size_t f = 0; f < joints.size(); f += 7) {
    const auto positions = bvhJointPositions(bvh, static_cast<int>(f));
    for (size_t j = 0; j < names.size(); ++j) {
      if (!joints[f][j].allFinite()) continue;
      const int b = bvh.find(names[j]);
      ASSERT_GE(b, 0) << names[j];
      worst = std::max(worst, (positions[b] - labToBvh * joints[f][j]).norm());
    }
  }
  EXPECT_LT(worst, 0.5);
}

// Per anatomical landmark, report.json's `landmarks` says how far the fit put it from where the
// marker set puts it relative to its nearest joint: exactly the marker set's landmarks, each
// from its joint, the part beyond the tolerance consistent; and for the knees', ankles' and
// elbows' landmarks close to the actor's own displacement (the generator's true placement
// relative to the true joint, against the nominal one relative to the template's joint scaled by
// the true bone), within what 12 mm of skin artefact leaves of the joints.
TEST(FitGlobal, ReportSaysHowFarEachLandmarkIsFromItsNominalSpot) {
  const GlobalRun& run = realisticRun();
  ASSERT_EQ(run.result.exitCode, 0) << run.result.standardError;
  const auto report = nlohmann::json::parse(readFileBytes(run.out / "report.json"));
  const MarkerSet nominal = loadMarkerSet("cmu41");
  std::set<std::string> expected, got;
  for (const MarkerSetEntry& entry : nominal.entries()) {
    if (entry.landmark) expected.insert(entry.label);
  }
  const double tolerance = report["global"]["settings"]["landmark_tolerance_mm"].get<double>();
  for (const auto& [label, landmark] : report["landmarks"].items()) {
    got.insert(label);
    const double distance = landmark["distance_mm"].get<double>();
    EXPECT_TRUE(std::isfinite(distance)) << label;
    EXPECT_NEAR(landmark["beyond_tolerance_mm"].get<double>(), std::max(0.0, distance - tolerance),
                1e-9)
        << label;
  }
  EXPECT_EQ(got, expected);
  const SkeletonTemplate humanoid = loadTemplate("humanoid");
  for (const auto& [label, joint] : std::vector<std::pair<std::string, std::string>>{
           {"LKNE", "LeftLeg"}, {"RKNE", "RightLeg"}, {"LANK", "LeftFoot"},
           {"RANK", "RightFoot"}, {"LELB", "LeftForeArm"}, {"RELB", "RightForeArm"}}) {
    EXPECT_EQ(report["landmarks"][label]["joint"], joint) << label;
    const MarkerSetEntry& nominalEntry = nominal.entries()[nominal.find(label)];
    const MarkerSetEntry& trueEntry =
        run.gym.truth.markerSet.entries()[run.gym.truth.markerSet.find(label)];
    const Articulation& trueJoint =
        run.gym.truth.skeleton.articulation(run.gym.truth.skeleton.find(joint));
    const double scale = trueJoint.lengthScale;  // the bone of the landmark's segment
    const Eigen::Vector3d truePlace =
        *trueEntry.localPosition - trueJoint.lengthScale * trueJoint.restTranslation;
    const Eigen::Vector3d nominalPlace =
        scale * (*nominalEntry.localPosition -
                 humanoid.articulation(humanoid.find(joint)).restTranslation);
    const double truth = (truePlace - nominalPlace).norm();
    const double fitted = report["landmarks"][label]["distance_mm"].get<double>();
    // Measured: true 3.3-4.8 mm, fitted 2.9-10.1 mm (RELB the furthest, 6.1 mm apart).
    EXPECT_NEAR(fitted, truth, 9.0) << label;
  }
}

TEST(FitGlobal, ReportCarriesLocalAndGlobalFiguresAndFittedC3dReadsBack) {
  const GlobalRun& run = realisticRun();
  ASSERT_EQ(run.result.exitCode, 0) << run.result.standardError;
  const auto report = nlohmann::json::parse(readFileBytes(run.out / "report.json"));
  EXPECT_EQ(report["stage"], "global");
  EXPECT_TRUE(report["local"]["bones"].contains("LeftUpLeg-LeftLeg"));
  EXPECT_TRUE(report["bone_details"]["LeftUpLeg-LeftLeg"]["sd"].is_number());
  // The statistical part of the SD, and the whole with the skin artefact's part, never less.
  ASSERT_TRUE(report["bone_details"]["LeftUpLeg-LeftLeg"]["sd_statistical"].is_number());
  EXPECT_GT(report["bone_details"]["LeftUpLeg-LeftLeg"]["sd"].get<double>(),
            report["bone_details"]["LeftUpLeg-LeftLeg"]["sd_statistical"].get<double>());
  EXPECT_EQ(static_cast<int>(report["residuals"]["frame_rms"].size()), run.gym.trial.frameCount());
  EXPECT_TRUE(report["markers"]["LTHI"]["residual_rms"].is_number());
  for (const char* stage : {"global_calibration", "global_motion", "global", "total"}) {
    EXPECT_TRUE(report["timings"].contains(stage)) << stage;
  }
  // The fit ends below its start's residual, and says nothing about it then.
  EXPECT_LT(report["residuals"]["rms"].get<double>(), report["residuals"]["start_rms"].get<double>());
  for (const auto& warning : report["warnings"]) {
    EXPECT_EQ(warning.get<std::string>().find("above its start"), std::string::npos) << warning;
  }
  // Per joint its offset model (free by default: the knee's free in 3-D and held on the plane
  // normal to its fitted axis; the hips length-only, their midpoint and axis being the pelvis
  // frame's gauge), fitted and template offsets.
  const auto& kneeOffset = report["joint_offsets"]["LeftLeg"];
  EXPECT_EQ(kneeOffset["model"], "free");
  EXPECT_EQ(report["joint_offsets"]["LeftUpLeg"]["model"], "length");
  EXPECT_EQ(kneeOffset["template"], nlohmann::json::parse("[0.0, -420.0, 0.0]"));
  const double kneeLength = std::hypot(kneeOffset["offset"][0].get<double>(),
                                       kneeOffset["offset"][1].get<double>(),
                                       kneeOffset["offset"][2].get<double>());
  EXPECT_NEAR(kneeLength, report["bones"]["LeftUpLeg-LeftLeg"].get<double>(), 1e-6);
  // The data decide where the knee sits (a thigh with markers): little of it rests on the prior;
  // the template's actor, so it stays near the template's direction.
  EXPECT_LT(kneeOffset["moved_mm"].get<double>(), 25.0);
  EXPECT_TRUE(kneeOffset["axis_tilt_deg"].is_number());
  EXPECT_GE(kneeOffset["prior_share"].get<double>(), 0.0);
  EXPECT_LT(kneeOffset["prior_share"].get<double>(), 0.1);
  const MarkerTrial fitted = readC3d(run.out / "fitted.c3d");
  EXPECT_EQ(fitted.frameCount(), run.gym.trial.frameCount());
  EXPECT_GE(fitted.markerIndex("LeftLeg"), 0);
  EXPECT_GE(fitted.markerIndex("LTHI"), 0);
  // The fitted knee centre in fitted.c3d is the one of joints.csv.
  std::vector<std::string> names;
  const auto joints = readJointsCsv(run.out / "joints.csv", &names);
  const int knee = fitted.markerIndex("LeftLeg");
  const int column = static_cast<int>(std::find(names.begin(), names.end(), "LeftLeg") - names.begin());
  const int frame = run.gym.trial.frameCount() / 3;
  EXPECT_LT((fitted.position(frame, knee) - joints[frame][column]).norm(), 0.01);
}

TEST(FitGlobal, EnvelopeOptionWritesTheRiggedActor) {
  const GlobalRun& run = realisticRun();
  ASSERT_EQ(run.result.exitCode, 0) << run.result.standardError;
  const std::string glb = readFileBytes(run.out / "actor.glb");
  ASSERT_GT(glb.size(), 12u);
  EXPECT_EQ(glb.substr(0, 4), "glTF");
  const auto report = nlohmann::json::parse(readFileBytes(run.out / "report.json"));
  EXPECT_GT(report["envelope"]["faces"].get<int>(), 1000);
  EXPECT_LE(report["envelope"]["faces"].get<int>(), 20000);
  EXPECT_TRUE(report["timings"].contains("envelope"));
}

TEST(FitGlobal, EnvelopeWithAnUnknownExtensionIsABadUsage) {
  const std::filesystem::path directory = scratchDirectory("fit-envelope-bad");
  const CommandResult result = runSkelfit({"fit", "trial.c3d", "--out", directory.string(),
                                           "--envelope", (directory / "skin.txt").string()});
  EXPECT_EQ(result.exitCode, 2);
  EXPECT_NE(result.standardError.find("--envelope must name a .obj, .ply, .stl or .glb file"),
            std::string::npos)
      << result.standardError;
}

TEST(FitGlobal, GlobalSettingFlagsRejectBadValues) {
  const std::filesystem::path directory = scratchDirectory("fit-global-flags");
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"--smoothness", "-1"}, "--smoothness needs a finite number >= 0, not '-1'"},
      {{"--huber", "nan"}, "--huber needs a finite number >= 0, not 'nan'"},
      {{"--huber", "5mm"}, "--huber needs a finite number >= 0, not '5mm'"},
      {{"--sliding-markers", "all"}, "--sliding-markers must be none or noisy"},
      {{"--threads", "0"}, "--threads must be a whole number from 1 to 256"},
      {{"--threads", "257"}, "--threads must be a whole number from 1 to 256"},
      {{"--threads", "2x"}, "--threads must be a whole number from 1 to 256"},
      {{"--smoothness"}, "--smoothness needs a value"},
      {{"--free-offsets", "--length-only"}, "--free-offsets and --length-only exclude each other"},
      {{"--length-only", "--free-offsets"}, "--free-offsets and --length-only exclude each other"}};
  for (const auto& [flags, message] : cases) {
    std::vector<std::string> arguments = {"fit", "trial.c3d", "--out", directory.string()};
    arguments.insert(arguments.end(), flags.begin(), flags.end());
    const CommandResult result = runSkelfit(arguments);
    EXPECT_EQ(result.exitCode, 2) << message;
    EXPECT_NE(result.standardError.find(message), std::string::npos) << result.standardError;
  }
}

TEST(FitGlobal, GlobalSettingFlagsReachTheSolverAndTheReport) {
  test::GymOptions options;
  options.seed = 5;
  options.durationSeconds = 4.0;
  options.noiseMm = 0.3;
  const test::GymTrial gym = test::generateGym(options);
  const std::filesystem::path directory = scratchDirectory("fit-global-settings");
  writeC3d(gym.trial, directory / "gym.c3d");
  const CommandResult result =
      runSkelfit({"fit", (directory / "gym.c3d").string(), "--out", (directory / "out").string(),
                  "--smoothness", "0.5", "--huber", "20", "--joint-limits", "--free-offsets",
                  "--sliding-markers", "noisy"});
  ASSERT_EQ(result.exitCode, 0) << result.standardError;
  const auto report = nlohmann::json::parse(readFileBytes(directory / "out" / "report.json"));
  const auto& settings = report["global"]["settings"];
  EXPECT_EQ(settings["smoothness"].get<double>(), 0.5);
  EXPECT_EQ(settings["huber_mm"].get<double>(), 20.0);
  EXPECT_TRUE(settings["joint_limits"].get<bool>());
  EXPECT_TRUE(settings["free_offsets"].get<bool>());
  EXPECT_EQ(settings["sliding_markers"].get<std::string>(), "noisy");
  // Free offsets: the knees' axes fitted, their tilts reported.
  EXPECT_EQ(report["joint_offsets"]["LeftLeg"]["model"].get<std::string>(), "free");
  EXPECT_TRUE(report["joint_offsets"]["LeftLeg"]["axis_tilt_deg"].is_number());
  // The thigh wand slides on a circle around the thigh; the knee marker stays fixed.
  EXPECT_EQ(report["markers"]["LTHI"]["model"].get<std::string>(), "circle");
  EXPECT_GT(report["markers"]["LTHI"]["circle"]["radius"].get<double>(), 10.0);
  EXPECT_EQ(report["markers"]["LKNE"]["model"].get<std::string>(), "fixed");
}

TEST(FitGlobal, OutputsAreByteIdenticalForAnyThreadCountAndOnRepeat) {
  // 15 s: the pose passes of both stages cross a chunk boundary (chunks of 10 s).
  const GymTrial gym = generateGym(realisticGymOptions(31, 15.0));
  const std::filesystem::path directory = scratchDirectory("fit-global-threads");
  writeC3d(gym.trial, directory / "gym.c3d");
  const std::vector<std::pair<std::string, std::string>> runs = {
      {"1", "one"}, {"2", "two"}, {"2", "two-again"}};
  for (const auto& [threads, name] : runs) {
    const CommandResult result = runSkelfit({"fit", (directory / "gym.c3d").string(), "--threads",
                                             threads, "--out", (directory / name).string()});
    ASSERT_EQ(result.exitCode, 0) << result.standardError;
    const auto report = nlohmann::json::parse(readFileBytes(directory / name / "report.json"));
    EXPECT_EQ(report["global"]["settings"]["threads"].get<int>(), std::stoi(threads));
  }
  for (const char* file : {"joints.csv", "skeleton.bvh", "fitted.c3d"}) {
    const std::string bytes = readFileBytes(directory / "one" / file);
    EXPECT_GT(bytes.size(), 100000u) << file;
    EXPECT_TRUE(bytes == readFileBytes(directory / "two" / file)) << file << ": 1 vs 2 threads";
    EXPECT_TRUE(bytes == readFileBytes(directory / "two-again" / file)) << file << ": repeat";
  }
}
