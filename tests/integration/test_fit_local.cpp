// `skelfit fit --stage local` on a generated C3D gym: the files it writes and their content
// against the generator's truth.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "GymGenerator.h"
#include "TestSupport.h"
#include "skelfit/core/Bvh.h"
#include "skelfit/core/TrialIO.h"

using namespace skelfit;
using namespace skelfit::test;

namespace {

struct FitRun {
  GymTrial gym;
  std::filesystem::path out;
  CommandResult result;
};

FitRun runFitOnGym(const std::string& name, const std::vector<std::string>& extra) {
  FitRun run;
  GymOptions options;
  options.seed = 21;
  options.durationSeconds = 12.0;
  options.noiseMm = 0.2;
  run.gym = generateGym(options);
  run.gym.trial.setFirstFrame(5);
  const std::filesystem::path directory = scratchDirectory(name);
  const std::filesystem::path c3d = directory / "gym.c3d";
  writeC3d(run.gym.trial, c3d);
  run.out = directory / "fit";
  std::vector<std::string> arguments = {"fit", c3d.string(), "--out", run.out.string()};
  arguments.insert(arguments.end(), extra.begin(), extra.end());
  run.result = runSkelfit(arguments);
  return run;
}

}  // namespace

TEST(FitLocal, WritesJointsReportAndBvhMatchingTheTruth) {
  const FitRun run = runFitOnGym("fit-local", {"--stage", "local", "--bvh-units", "mm"});
  ASSERT_EQ(run.result.exitCode, 0) << run.result.standardError;
  const SkeletonTemplate& truth = run.gym.truth.skeleton;

  // joints.csv: exact header, one row per input frame, file frame numbers.
  const auto lines = splitLines(readFileBytes(run.out / "joints.csv"));
  std::string header = "frame,time";
  for (const Articulation& a : truth.articulations()) {
    header += "," + a.name + ".x," + a.name + ".y," + a.name + ".z";
  }
  ASSERT_FALSE(lines.empty());
  EXPECT_EQ(lines[0], header);
  ASSERT_EQ(static_cast<int>(lines.size()), run.gym.trial.frameCount() + 1);
  const auto firstRow = splitCells(lines[1]);
  ASSERT_EQ(firstRow.size(), 2 + 3 * truth.articulations().size());
  EXPECT_EQ(firstRow[0], "5");
  EXPECT_EQ(splitCells(lines.back())[0], std::to_string(4 + run.gym.trial.frameCount()));
  // The knee column is filled and near the truth; the lumbar joint (no markers) is empty.
  const int knee = truth.find("LeftLeg");
  const int spine = truth.find("Spine");
  const int row = run.gym.trial.frameCount() / 2;
  const auto cells = splitCells(lines[1 + row]);
  Eigen::Vector3d kneeCsv;
  for (int c = 0; c < 3; ++c) kneeCsv[c] = std::stod(cells[2 + 3 * knee + c]);
  EXPECT_LT((kneeCsv - run.gym.truth.joints[row][knee]).norm(), 5.0);
  EXPECT_EQ(cells[2 + 3 * spine], "");

  // report.json: fields and bone lengths.
  const auto report = nlohmann::json::parse(readFileBytes(run.out / "report.json"));
  for (const char* key : {"bones", "joints", "markers", "warnings", "timings"}) {
    EXPECT_TRUE(report.contains(key)) << key;
  }
  for (const char* bone : {"Hips-LeftUpLeg", "LeftUpLeg-LeftLeg", "LeftLeg-LeftFoot",
                           "RightUpLeg-RightLeg", "RightLeg-RightFoot", "LeftForeArm-LeftHand"}) {
    ASSERT_TRUE(report["bones"].contains(bone)) << bone;
    EXPECT_NEAR(report["bones"][bone].get<double>(), run.gym.truth.boneLengths.at(bone), 2.0)
        << bone;
  }
  const auto& kneeReport = report["joints"]["LeftLeg"];
  for (const char* key : {"rms_spread", "precision", "coverage"}) {
    EXPECT_TRUE(kneeReport.contains(key)) << key;
  }
  EXPECT_GT(kneeReport["coverage"].get<double>(), 0.99);
  const auto& marker = report["markers"]["LKNE"];
  EXPECT_EQ(marker["segment"], "LeftUpLeg");
  EXPECT_DOUBLE_EQ(marker["weight"].get<double>(), 0.5);
  EXPECT_TRUE(marker.contains("fit_residual"));
  EXPECT_TRUE(report["warnings"].is_array());
  EXPECT_TRUE(report["timings"].contains("joints"));

  // skeleton.bvh parses, has the template's joints, one frame per input frame and the fitted
  // thigh as an offset (mm).
  const BvhDocument bvh = readBvh(run.out / "skeleton.bvh");
  ASSERT_EQ(bvh.joints.size(), truth.articulations().size());
  for (const Articulation& a : truth.articulations()) EXPECT_GE(bvh.find(a.name), 0) << a.name;
  EXPECT_EQ(static_cast<int>(bvh.frames.size()), run.gym.trial.frameCount());
  EXPECT_NEAR(bvh.joints[bvh.find("LeftLeg")].offset.norm(),
              run.gym.truth.boneLengths.at("LeftUpLeg-LeftLeg"), 2.0);
}

TEST(FitLocal, SymmetricOptionGivesEqualLeftAndRightBones) {
  const FitRun run = runFitOnGym("fit-local-symmetric", {"--symmetric"});
  ASSERT_EQ(run.result.exitCode, 0) << run.result.standardError;
  const auto report = nlohmann::json::parse(readFileBytes(run.out / "report.json"));
  EXPECT_NEAR(report["bones"]["LeftUpLeg-LeftLeg"].get<double>(),
              report["bones"]["RightUpLeg-RightLeg"].get<double>(), 1e-6);
  EXPECT_TRUE(std::filesystem::exists(run.out / "skeleton.bvh"));
}

TEST(FitLocal, BadInputExitsTwoNamingTheFile) {
  const std::filesystem::path directory = scratchDirectory("fit-local-bad");
  const std::filesystem::path bad = directory / "broken.c3d";
  writeFileBytes(bad, "not a c3d file");
  const CommandResult result =
      runSkelfit({"fit", bad.string(), "--out", (directory / "o").string()});
  EXPECT_EQ(result.exitCode, 2);
  EXPECT_EQ(result.standardError.rfind("skelfit: " + bad.string() + ": ", 0), 0u)
      << result.standardError;
  const CommandResult stage =
      runSkelfit({"fit", bad.string(), "--stage", "global", "--out", (directory / "o").string()});
  EXPECT_EQ(stage.exitCode, 2);
  EXPECT_FALSE(std::filesystem::exists(directory / "o" / "report.json"));
}
