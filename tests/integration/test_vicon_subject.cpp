// Vicon subjects on the command line: `skelfit markerset` prints what SkelFit read, bad subject
// files are refused with one line, and `skelfit fit` of the Nick01 free-form trial with its VSK as
// the marker set uses all 53 markers and writes the calibrated subject (--vsk).
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "TestSupport.h"
#include "skelfit/core/Bvh.h"
#include "skelfit/core/Vicon.h"

using namespace skelfit;
using namespace skelfit::test;
using Json = nlohmann::ordered_json;

TEST(ViconCli, MarkersetPrintsTheVskAsMarkerSetJson) {
  const std::string vsk = testDataFile("vicon/Nick01.vsk").string();
  const CommandResult result = runSkelfit({"markerset", vsk});
  ASSERT_EQ(result.exitCode, 0) << result.standardError;
  const Json document = Json::parse(result.standardOutput);
  EXPECT_EQ(document["format"], "skelfit-markerset");
  EXPECT_EQ(document["name"], "Nick01");
  EXPECT_EQ(document["template"], "humanoid");
  ASSERT_EQ(document["markers"].size(), 53u);
  EXPECT_EQ(document["markers"][0]["label"], "ARIEL");
  EXPECT_EQ(document["markers"][0]["segment"], "Head");
  // On the subject's own template, the positions are the file's.
  const CommandResult own = runSkelfit({"markerset", vsk, "--template", vsk});
  ASSERT_EQ(own.exitCode, 0) << own.standardError;
  const Json ownDocument = Json::parse(own.standardOutput);
  for (const Json& marker : ownDocument["markers"]) {
    if (marker["label"] != "LKNE") continue;
    EXPECT_EQ(marker["position"], Json::parse("[58.0227, -420.533, 41.5222]"));
    EXPECT_EQ(marker["segment"], "LeftUpLeg");
    EXPECT_EQ(marker["weight"], 0.5);
  }
  // A bundled set prints as its JSON.
  const CommandResult bundled = runSkelfit({"markerset", "plugin-gait"});
  ASSERT_EQ(bundled.exitCode, 0);
  EXPECT_EQ(Json::parse(bundled.standardOutput)["markers"].size(), 39u);
}

TEST(ViconCli, BadSubjectFilesExitTwoWithOneLineNamingTheFileAndLine) {
  const std::filesystem::path directory = scratchDirectory("vicon-bad");
  const std::filesystem::path bad = directory / "bad.vsk";
  writeFileBytes(bad,
                 "<?xml version=\"1.0\"?>\n<KinematicModel>\n<Parameters/>\n<Skeleton>\n"
                 "<Segment NAME=\"Hips\" POSITION=\"0 0 Nowhere\"><JointFree/></Segment>\n"
                 "</Skeleton>\n</KinematicModel>\n");
  for (const std::vector<std::string>& arguments :
       {std::vector<std::string>{"markerset", bad.string()},
        std::vector<std::string>{"fit", testDataFile("vicon/nick_freeform_001.c3d").string(),
                                 "--markerset", bad.string(), "--out",
                                 (directory / "out").string()}}) {
    const CommandResult result = runSkelfit(arguments);
    EXPECT_EQ(result.exitCode, 2);
    EXPECT_EQ(result.standardError, "skelfit: " + bad.string() +
                                        ": line 5: Segment \"Hips\" POSITION: undefined "
                                        "parameter \"Nowhere\"\n");
  }
  writeFileBytes(bad, "<KinematicModel><Skeleton>\n");
  const CommandResult truncated = runSkelfit({"markerset", bad.string()});
  EXPECT_EQ(truncated.exitCode, 2);
  EXPECT_EQ(splitLines(truncated.standardError).size(), 1u);
  EXPECT_EQ(truncated.standardError,
            "skelfit: " + bad.string() +
                ": line 1: not well-formed XML (Start-end tags mismatch)\n");
  const CommandResult missing = runSkelfit({"markerset", (directory / "none.vsk").string()});
  EXPECT_EQ(missing.exitCode, 2);
  EXPECT_EQ(splitLines(missing.standardError).size(), 1u);
}

// The Nick01 trial with its VSK as the marker set on the humanoid template. No accuracy bound
// here: the fit runs, every marker is used and the outputs (with the calibrated subject) are
// written; the written subject holds the fitted skeleton.
TEST(ViconCli, FitNick01WithItsVskUsesAll53MarkersAndWritesTheCalibratedSubject) {
  const std::filesystem::path directory = scratchDirectory("vicon-nick01");
  const std::filesystem::path out = directory / "fit";
  const std::filesystem::path vsk = directory / "Nick01-calibrated.vsk";
  const CommandResult result =
      runSkelfit({"fit", testDataFile("vicon/nick_freeform_001.c3d").string(), "--template",
                  "humanoid", "--markerset", testDataFile("vicon/Nick01.vsk").string(),
                  "--bvh-units", "mm", "--vsk", vsk.string(), "--out", out.string()});
  ASSERT_EQ(result.exitCode, 0) << result.standardError;
  for (const char* file : {"joints.csv", "skeleton.bvh", "report.json", "fitted.c3d"}) {
    EXPECT_TRUE(std::filesystem::is_regular_file(out / file)) << file;
  }
  const Json report = Json::parse(readFileBytes(out / "report.json"));
  // Every marker of the subject is on a segment, and every one the trial sees is in the global
  // stage (its residual): all but CLAV, which the trial never sees (0 of 1101 frames).
  int onSegment = 0, inGlobal = 0;
  for (const auto& [label, marker] : report["markers"].items()) {
    if (marker["segment"].is_string()) ++onSegment;
    if (marker["residual_rms"].is_number()) {
      ++inGlobal;
    } else {
      EXPECT_EQ(label, "Nick01:CLAV");
    }
  }
  EXPECT_EQ(onSegment, 53);
  EXPECT_EQ(inGlobal, 52);
  EXPECT_TRUE(report["residuals"]["rms"].is_number());

  // The calibrated subject: Nick01's structure, the fitted bones.
  const ViconSubject subject = readViconSubject(vsk);
  EXPECT_EQ(subject.segments.size(), 30u);
  EXPECT_EQ(subject.markers.size(), 53u);
  EXPECT_EQ(subject.sticks.size(), 73u);
  const SkeletonTemplate back = viconTemplate(subject);
  const double thigh =
      back.articulation(back.find("LeftLeg")).restTranslation.norm();
  EXPECT_NEAR(thigh, report["bones"]["LeftUpLeg-LeftLeg"].get<double>(), 0.01);
  const double forearm = back.articulation(back.find("RightHand")).restTranslation.norm();
  EXPECT_NEAR(forearm, report["bones"]["RightForeArm-RightHand"].get<double>(), 0.01);
  EXPECT_NEAR(subject.parameters.value("UpperLegLength", ""),
              report["bones"]["LeftUpLeg-LeftLeg"].get<double>(), 0.01);
}

// A subject as the template: its own segments (renamed where the table knows them), and its
// marker set on it.
TEST(ViconCli, FitNick01WithItsVskAsTemplateAndMarkerSet) {
  const std::filesystem::path out = scratchDirectory("vicon-own") / "fit";
  const std::string vsk = testDataFile("vicon/Nick01.vsk").string();
  const CommandResult result =
      runSkelfit({"fit", testDataFile("vicon/nick_freeform_001.c3d").string(), "--template", vsk,
                  "--markerset", vsk, "--out", out.string()});
  ASSERT_EQ(result.exitCode, 0) << result.standardError;
  const std::vector<std::string> lines = splitLines(readFileBytes(out / "joints.csv"));
  ASSERT_FALSE(lines.empty());
  EXPECT_NE(lines[0].find(",LeftToeBase.x,"), std::string::npos) << lines[0];
  EXPECT_NE(lines[0].find(",L_Toe_End.x,"), std::string::npos) << lines[0];
  const Json report = Json::parse(readFileBytes(out / "report.json"));
  EXPECT_EQ(report["template"], "Nick01");
  EXPECT_TRUE(report["bones"].contains("LeftToeBase-L_Toe_End"));
}
