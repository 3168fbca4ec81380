// `skelfit fit ... --project FILE` records the session in a project file; `skelfit fit --project
// FILE --out DIR` runs it again from the project alone.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "GymGenerator.h"
#include "TestSupport.h"
#include "skelfit/core/Project.h"
#include "skelfit/core/Sha256.h"
#include "skelfit/core/TrialIO.h"

using namespace skelfit;
using namespace skelfit::test;

TEST(FitProject, RecordsTheSessionAndRunsAgainFromTheProjectAlone) {
  const std::filesystem::path directory = scratchDirectory("fit-project");
  std::filesystem::create_directories(directory / "data");
  GymOptions options;
  options.seed = 41;
  options.durationSeconds = 8.0;
  options.noiseMm = 0.5;
  const GymTrial gym = generateGym(options);
  writeC3d(gym.trial, directory / "data" / "gym.c3d");
  const std::string project = (directory / "actor.skelfit").string();

  const CommandResult first = runSkelfit({"fit", (directory / "data" / "gym.c3d").string(),
                                          "--symmetric", "--project", project, "--out",
                                          (directory / "first").string()});
  ASSERT_EQ(first.exitCode, 0) << first.standardError;
  const Project saved = loadProject(project);
  ASSERT_TRUE(saved.gym.has_value());
  EXPECT_EQ(saved.gym->path, std::filesystem::weakly_canonical(directory / "data" / "gym.c3d"));
  EXPECT_EQ(saved.gym->sha256, sha256OfFile(directory / "data" / "gym.c3d"));
  ASSERT_TRUE(saved.results.has_value());
  EXPECT_EQ(saved.results->stage, "global");
  EXPECT_TRUE(saved.results->skeleton.has_value());
  EXPECT_NEAR(saved.results->bones.at("LeftUpLeg-LeftLeg").length,
              saved.results->bones.at("RightUpLeg-RightLeg").length, 1e-9);  // --symmetric
  EXPECT_FALSE(saved.solver.local.empty());
  EXPECT_FALSE(saved.solver.global.empty());
  // The relative path is what the file stores.
  const auto json = nlohmann::json::parse(readFileBytes(project));
  EXPECT_EQ(json["gym"]["path"], "data/gym.c3d");

  // From the project alone: the same trial, settings (symmetric included) and results.
  const CommandResult again =
      runSkelfit({"fit", "--project", project, "--out", (directory / "again").string()});
  ASSERT_EQ(again.exitCode, 0) << again.standardError;
  EXPECT_EQ(readFileBytes(directory / "first" / "joints.csv"),
            readFileBytes(directory / "again" / "joints.csv"));

  // A trial that moved away is reported, naming the project.
  std::filesystem::rename(directory / "data", directory / "elsewhere");
  const CommandResult missing =
      runSkelfit({"fit", "--project", project, "--out", (directory / "missing").string()});
  EXPECT_EQ(missing.exitCode, 2);
  EXPECT_EQ(missing.standardError.rfind("skelfit: " + project + ": ", 0), 0u)
      << missing.standardError;
}

TEST(FitProject, ANewProjectNeedsATrial) {
  const std::filesystem::path directory = scratchDirectory("fit-project-new");
  const std::string project = (directory / "none.skelfit").string();
  const CommandResult result =
      runSkelfit({"fit", "--project", project, "--out", (directory / "o").string()});
  EXPECT_EQ(result.exitCode, 2);
  EXPECT_NE(result.standardError.find("no such project; give a trial to start it"),
            std::string::npos)
      << result.standardError;
}

// The priors' weighing against the residual (prior_noise_mm) came after projects were first
// written: a project without it is fitted again with fixed priors, as it was; a new one keeps
// its setting, and report.json gives the residual that set the scale.
namespace {

// Writes `gym` to DIR/gym.c3d and fits it into the project DIR/actor.skelfit, outputs in DIR/OUT.
CommandResult fitIntoProject(const GymTrial& gym, const std::filesystem::path& directory,
                             const std::string& out) {
  writeC3d(gym.trial, directory / "gym.c3d");
  return runSkelfit({"fit", (directory / "gym.c3d").string(), "--project",
                     (directory / "actor.skelfit").string(), "--out", (directory / out).string()});
}

// DIR/actor.skelfit as written before some settings existed (each {stage, key} taken out of its
// solver settings), saved as DIR/old.skelfit and fitted again from it alone, outputs in DIR/OUT.
CommandResult refitAsWrittenBefore(const std::filesystem::path& directory,
                                   const std::vector<std::pair<const char*, const char*>>& keys,
                                   const std::string& out) {
  auto document = nlohmann::json::parse(readFileBytes(directory / "actor.skelfit"));
  for (const auto& [stage, key] : keys) document["solver"][stage].erase(key);
  writeFileBytes(directory / "old.skelfit", document.dump(2));
  return runSkelfit({"fit", "--project", (directory / "old.skelfit").string(), "--out",
                     (directory / out).string()});
}

}  // namespace

TEST(FitProject, AProjectWrittenBeforeThePriorScaleKeepsFixedPriors) {
  const std::filesystem::path directory = scratchDirectory("fit-project-prior-scale");
  GymOptions options;
  options.seed = 41;
  options.durationSeconds = 6.0;
  options.noiseMm = 0.3;
  const GymTrial gym = generateGym(options);
  const std::string project = (directory / "actor.skelfit").string();
  const CommandResult first = fitIntoProject(gym, directory, "first");
  ASSERT_EQ(first.exitCode, 0) << first.standardError;
  const auto report = nlohmann::json::parse(readFileBytes(directory / "first" / "report.json"));
  const auto& global = report["global"];
  EXPECT_EQ(global["settings"]["prior_noise_mm"].get<double>(), 10.0);
  const double rms = global["calibration_rms"].get<double>();
  const double scale = global["prior_scale"].get<double>();
  // A template actor without skin artefact: the model fits it to about a millimetre.
  EXPECT_GT(rms, 0.0);
  EXPECT_LT(rms, 3.0);
  EXPECT_NEAR(scale, std::max(rms / 10.0, 0.02), 1e-12);
  EXPECT_EQ(nlohmann::json::parse(readFileBytes(project))["solver"]["global"]["prior_noise_mm"],
            10.0);

  // The same project as written before the setting existed.
  const CommandResult old = refitAsWrittenBefore(directory, {{"global", "prior_noise_mm"}}, "old");
  ASSERT_EQ(old.exitCode, 0) << old.standardError;
  const auto oldReport = nlohmann::json::parse(readFileBytes(directory / "old" / "report.json"));
  EXPECT_EQ(oldReport["global"]["settings"]["prior_noise_mm"].get<double>(), 0.0);
  EXPECT_EQ(oldReport["global"]["prior_scale"].get<double>(), 1.0);
  EXPECT_TRUE(oldReport["global"]["calibration_rms"].is_null());
  // Fixed priors hold this actor's bones nearer the template's proportions: another skeleton.
  EXPECT_NE(readFileBytes(directory / "first" / "joints.csv"),
            readFileBytes(directory / "old" / "joints.csv"));
}

// A project written before the knees were held midway along their axes (no hinges_midway in its
// global settings, no hingesMidway in its local ones) keeps them at the axis' point nearest the
// hip; one written since holds them midway. On a zoo actor, whose knee axes are tilted 1-5
// degrees, midway is where the truth puts them (noise only: 0.6 mm RMS).
TEST(FitProject, AProjectWrittenBeforeTheMidwayKneesKeepsTheKneeNearestTheHip) {
  const std::filesystem::path directory = scratchDirectory("fit-project-midway");
  GymOptions options = zooGymOptions(2, 10.0);
  makeNoiseOnly(&options);
  const GymTrial gym = generateGym(options);
  const CommandResult first = fitIntoProject(gym, directory, "midway");
  ASSERT_EQ(first.exitCode, 0) << first.standardError;
  const auto document = nlohmann::json::parse(readFileBytes(directory / "actor.skelfit"));
  EXPECT_EQ(document["solver"]["global"]["hinges_midway"], true);
  EXPECT_EQ(document["solver"]["local"]["hingesMidway"], true);
  const CommandResult old = refitAsWrittenBefore(
      directory, {{"global", "hinges_midway"}, {"local", "hingesMidway"}}, "nearest");
  ASSERT_EQ(old.exitCode, 0) << old.standardError;
  const auto report = nlohmann::json::parse(readFileBytes(directory / "nearest" / "report.json"));
  EXPECT_EQ(report["global"]["settings"]["hinges_midway"], false);
  // Each knee's RMS distance from the truth's over the trial.
  auto kneeRms = [&](const std::string& run, const char* knee) {
    std::vector<std::string> names;
    const auto joints = readJointsCsv(directory / run / "joints.csv", &names);
    const int j = gym.truth.skeleton.find(knee);
    int frames = 0;
    const double rms = jointTrackRms(joints, j, gym.truth.joints, j, &frames);
    EXPECT_GT(frames, 0) << run;
    return rms;
  };
  for (const char* knee : {"LeftLeg", "RightLeg"}) {
    const double midway = kneeRms("midway", knee), nearest = kneeRms("nearest", knee);
    std::printf("%s: %.2f mm midway, %.2f mm at the point nearest the hip\n", knee, midway,
                nearest);
    EXPECT_LT(midway, 2.0) << knee;
    // This actor's left knee axis is tilted so that its point nearest the hip is 21 mm from the
    // midway one (the right one's tilt, about the limb, moves it 1 mm).
    if (std::string(knee) == "LeftLeg") {
      EXPECT_GT(nearest, 15.0) << knee;
    }
  }
}
