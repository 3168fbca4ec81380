// Vicon subjects on the command line: `skelfit markerset` prints what SkelFit read, bad subject
// files are refused with one line, and `skelfit fit` of the Nick01 free-form trial with its VSK as
// the marker set uses all 53 markers and writes the calibrated subject (--vsk).
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <string>
#include <vector>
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

// Each kind of bad subject the issue lists (malformed XML, an unknown joint type, an expression
// that does not parse, an absurd value, a duplicate name), as marker set or template: exit 2 and
// one line naming the file and the line.
TEST(ViconCli, EachKindOfBadSubjectIsExitTwoWithOneLine) {
  const std::filesystem::path directory = scratchDirectory("vicon-bad-kinds");
  const std::string head = "<?xml version=\"1.0\"?>\n<KinematicModel>\n<Parameters>\n"
                           "<Parameter NAME=\"HipWidth\" VALUE=\"90\"/>\n</Parameters>\n"
                           "<Skeleton>\n";
  const std::string tail = "</Skeleton>\n</KinematicModel>\n";
  const std::string hips = "<Segment NAME=\"Hips\"><JointFree/>";
  struct Case {
    std::string name, text, problem;
  };
  const std::vector<Case> cases = {
      {"malformed", head + hips + "\n" + tail,
       "line 8: not well-formed XML (Start-end tags mismatch)"},
      {"joint", head + "<Segment NAME=\"Hips\"><JointSpiral/></Segment>\n" + tail,
       "line 7: Segment \"Hips\": unknown joint type <JointSpiral> (JointFree, JointBall, "
       "JointHinge, JointUniversal, JointHardySpicer, JointDummy are read)"},
      {"expression",
       head + hips + "<Segment NAME=\"L\" POSITION=\"HipWidth * ) 0 0\"><JointBall/></Segment>"
                     "</Segment>\n" + tail,
       "line 7: Segment \"L\" POSITION: unexpected ')' in \"HipWidth * ) 0 0\""},
      {"absurd",
       head + hips + "<Segment NAME=\"L\" POSITION=\"HipWidth*1e9 0 0\"><JointBall/></Segment>"
                     "</Segment>\n" + tail,
       "line 7: Segment \"L\" POSITION: absurd value 90000000000.000000 in \"HipWidth*1e9 0 0\""},
      {"duplicate",
       head + hips + "<Segment NAME=\"L\"><JointBall/></Segment>\n<Segment NAME=\"L\">"
                     "<JointBall/></Segment></Segment>\n" + tail,
       "line 8: Segment \"L\" is defined twice (also line 7)"},
  };
  for (const Case& c : cases) {
    const std::filesystem::path file = directory / (c.name + ".vsk");
    writeFileBytes(file, c.text);
    for (const std::vector<std::string>& arguments :
         {std::vector<std::string>{"markerset", file.string()},
          std::vector<std::string>{"fit", testDataFile("vicon/nick_freeform_001.c3d").string(),
                                   "--template", file.string(), "--out",
                                   (directory / "out").string()}}) {
      const CommandResult result = runSkelfit(arguments);
      EXPECT_EQ(result.exitCode, 2) << c.name << " " << arguments[0];
      EXPECT_EQ(result.standardError, "skelfit: " + file.string() + ": " + c.problem + "\n")
          << c.name << " " << arguments[0];
    }
  }
  EXPECT_FALSE(std::filesystem::exists(directory / "out"));
}

// The Nick01 trial with its VSK as the marker set on the humanoid template: the fit runs, every
// marker is used and the outputs (with the calibrated subject) are written; the written subject
// holds the fitted skeleton. Accuracy against the VSK's own calibration (which the fit does not
// start from): the limbs and the shoulder markers, bounds with margin over today's figures (see
// the README's Vicon subjects).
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

  // Thigh, shank, upper arm and forearm against Nick01.vsk's calibrated lengths (UpperLegLength
  // 429.072, LowerLegLength 388.764, UpperArmLength 265.116, LowerArmLength 247.536 mm): today
  // 7.9 mm mean, 12.6 mm worst, with the swapped labels' samples given to their markers (7.0 and
  // 10.4 mm while they were left out: the 126 samples RIWR gets back fit as its others do, 3.49
  // against 3.45 mm RMS, and still move the legs by up to 2 mm; earlier, with the free joint
  // offsets, 6.0 and 12.8 mm; 9.2 and 14.2 mm length-only; 7.8 and
  // 14.0 mm before the initial tracking kept to the joint limits, which untwisted the right upper
  // arm and took the residual from 18.6 to 10.4 mm; 13.7 and 71.8 mm when the shoulder markers
  // were landmarks and the head and toe markers were scaled along their end sites).
  const std::map<std::string, double> vskLength = {
      {"LeftUpLeg-LeftLeg", 429.072},      {"RightUpLeg-RightLeg", 429.072},
      {"LeftLeg-LeftFoot", 388.764},       {"RightLeg-RightFoot", 388.764},
      {"LeftArm-LeftForeArm", 265.116},    {"RightArm-RightForeArm", 265.116},
      {"LeftForeArm-LeftHand", 247.536},   {"RightForeArm-RightHand", 247.536}};
  double sum = 0.0;
  for (const auto& [bone, length] : vskLength) {
    ASSERT_TRUE(report["bones"][bone].is_number()) << bone;
    const double difference = report["bones"][bone].get<double>() - length;
    EXPECT_LT(std::abs(difference), 15.0) << bone;
    sum += std::abs(difference);
  }
  EXPECT_LT(sum / vskLength.size(), 9.0);
  // The front and back shoulder markers follow the shoulders: 10.3 to 16.3 mm today (10.5 to
  // 24.2 mm length-only, 97 to 127 mm for three of them as landmarks on the clavicles).
  for (const char* label : {"Nick01:LFSH", "Nick01:LBSH", "Nick01:RFSH", "Nick01:RBSH"}) {
    EXPECT_LT(report["markers"][label]["residual_rms"].get<double>(), 25.0) << label;
  }
  // RTOE is another marker in the last 126 frames (975-1100: the trial's labels give RIWR's
  // trajectory to RTOE while RIWR and the right foot's other markers are unseen; 306 mm RMS when
  // fitted): the capture-fault detection finds RTOE's label carrying RIWR's marker there and
  // gives those samples to RIWR (found as detached, without the partner, before labels exchanged
  // over a whole stretch of visibility were looked for). The trial also starts with LIWR's and
  // LOHAND's labels exchanged until both are hidden in frame 198 (LIWR 20.9 mm RMS while that
  // went unseen, 3.8 mm now), their samples exchanged back. The right upper arm settled twisted
  // by half a turn in the first 208 frames (RIEL 116 mm) until the initial tracking kept to the
  // joint limits (RIEL 6.7 mm). The residual over the markers other than RTOE and RIEL: 6.7 mm
  // today (6.8 mm while the swapped labels' samples were left out, 7.7 mm with LIWR's first
  // frames fitted under the wrong label, 10.6 mm length-only, 31.5 mm before the shoulder
  // markers stopped being landmarks); the whole residual 6.7 mm, within the target of 10 mm
  // (6.8; 7.6; 10.4 mm length-only; 18.6 mm with the twisted arm, 44.1 mm with RTOE's stretch
  // fitted as well, 52.6 mm before).
  std::map<std::string, std::string> swaps;
  for (const auto& fault : report["faults"]) {
    if (fault["kind"] != "swap") continue;
    const auto& frames = fault["frames"];
    ASSERT_EQ(frames.size(), 1u) << fault.dump();
    swaps[fault["marker"].get<std::string>()] =
        fault["partner"].get<std::string>() + " " + std::to_string(frames[0][0].get<int>()) +
        "-" + std::to_string(frames[0][1].get<int>());
  }
  EXPECT_EQ(swaps, (std::map<std::string, std::string>{
                       {"Nick01:LIWR", "Nick01:LOHAND 1-198"},
                       {"Nick01:LOHAND", "Nick01:LIWR 1-198"},
                       {"Nick01:RTOE", "Nick01:RIWR 976-1101"}}))
      << report["faults"].dump();
  double squares = 0.0;
  int others = 0;
  for (const auto& [label, marker] : report["markers"].items()) {
    if (!marker["residual_rms"].is_number() || label == "Nick01:RTOE" || label == "Nick01:RIEL") {
      continue;
    }
    squares += std::pow(marker["residual_rms"].get<double>(), 2);
    ++others;
  }
  EXPECT_LT(std::sqrt(squares / others), 9.5);
  EXPECT_LT(report["residuals"]["rms"].get<double>(), 9.5);
  EXPECT_LT(report["markers"]["Nick01:RIEL"]["residual_rms"].get<double>(), 15.0);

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
  // The knee's free offset keeps the subject's form: UpperLegLength takes its component along
  // the thigh, a new parameter the one along the knee's axis ("LeftLeg_X -UpperLegLength 0");
  // the one across both is the thigh frame's gauge, 0, and stays the file's literal.
  const auto& knee = report["joint_offsets"]["LeftLeg"]["offset"];
  EXPECT_NEAR(subject.parameters.value("UpperLegLength", ""), -knee[1].get<double>(), 0.01);
  EXPECT_NEAR(subject.parameters.value("LeftLeg_X", ""), knee[0].get<double>(), 0.01);
  EXPECT_EQ(knee[2].get<double>(), 0.0);
  EXPECT_EQ(subject.parameters.find("LeftLeg_Z"), nullptr);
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
