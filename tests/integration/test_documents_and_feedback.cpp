// The command line on hostile documents (one bounded line, exit 2), on trials a reader repairs
// (`skelfit info` warnings), and the feedback of fit and solve: the summary line on stdout and
// no progress on stderr when it is not a terminal (tests/integration/check_progress_pty.py
// covers the terminal).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>

#include "GymGenerator.h"
#include "TestSupport.h"
#include "skelfit/core/Resources.h"
#include "skelfit/core/TrialIO.h"

using namespace skelfit;
using namespace skelfit::test;
using Json = nlohmann::ordered_json;

namespace {

std::string demoGym() { return std::string(SKELFIT_SOURCE_DIR) + "/resources/demo/gym.c3d"; }

size_t lineCount(const std::string& text) {
  return static_cast<size_t>(std::count(text.begin(), text.end(), '\n'));
}

// A small generated gym in DIR/gym.c3d.
std::filesystem::path writeGym(const std::filesystem::path& directory) {
  GymOptions options;
  options.seed = 5;
  options.durationSeconds = 8.0;
  options.noiseMm = 0.2;
  const std::filesystem::path file = directory / "gym.c3d";
  writeC3d(generateGym(options).trial, file);
  return file;
}

// The worst (largest) known precision of a report's "joints" object and its joint, in order.
std::pair<double, std::string> worstPrecision(const Json& joints) {
  std::pair<double, std::string> worst{-1.0, ""};
  for (auto it = joints.begin(); it != joints.end(); ++it) {
    const Json& precision = it.value()["precision"];
    if (precision.is_number() && precision.get<double>() > worst.first) {
      worst = {precision.get<double>(), it.key()};
    }
  }
  return worst;
}

// The expected summary line up to its seconds, which are matched as a number.
void expectSummary(const std::string& output, const std::string& stages, int frames,
                   double residual, const std::pair<double, std::string>& worst,
                   const std::string& out) {
  char head[512];
  std::snprintf(head, sizeof head,
                "fit: stages %s, %d frames, marker residual RMS %.2f mm, worst joint precision "
                "%.2f mm (%s), ",
                stages.c_str(), frames, residual, worst.first, worst.second.c_str());
  ASSERT_EQ(lineCount(output), 1u) << output;
  ASSERT_EQ(output.rfind(head, 0), 0u) << output << "\nexpected: " << head;
  const std::string tail = output.substr(std::string(head).size());
  std::smatch match;
  ASSERT_TRUE(std::regex_match(tail, match, std::regex(R"(([0-9]+\.[0-9]{2}) s -> (.*)\n)")))
      << tail;
  EXPECT_GT(std::stod(match[1]), 0.0);
  EXPECT_EQ(match[2], out);
}

}  // namespace

TEST(HostileDocuments, FitRefusesADeeplyNestedTemplateOrMarkerSetInOneLine) {
  const auto directory = scratchDirectory("deep-documents");
  const std::string deep =
      "{\"format\": " + std::string(100000, '[') + std::string(100000, ']') + "}";
  const std::string file = (directory / "deep.json").string();
  writeFileBytes(file, deep);
  for (const std::string option : {"--template", "--markerset"}) {
    const CommandResult result =
        runSkelfit({"fit", demoGym(), option, file, "--out", (directory / "out").string()});
    EXPECT_EQ(result.exitCode, 2) << option;
    EXPECT_EQ(result.standardError,
              "skelfit: " + file + ": line 1, column 75: JSON nested deeper than 64 levels\n")
        << option;
    EXPECT_EQ(result.standardOutput, "");
  }
}

TEST(HostileDocuments, ErrorLinesStayUnder300Characters) {
  const auto directory = scratchDirectory("long-documents");
  const std::string file = (directory / "long.json").string();
  const std::string huge(50000, 'z');
  struct Case {
    std::string text;
    std::string problem;  // exact, or empty to check the bound only
  } cases[] = {
      {"{\"format\": \"" + huge + "\"}",
       "\"format\" is \"" + std::string(60, 'z') + "...\", expected \"skelfit-template\""},
      {"{\"format\": " + huge + "}", ""},
      {"{\"format\": \"skelfit-template\", \"version\": 1, \"" + huge + "\": 1}", ""},
      {"{\"format\": \"skelfit-template\", \"version\": 1, \"articulations\": [{\"name\": \"" +
           huge + "\", \"parent\": null}, {\"name\": \"" + huge + "\", \"parent\": null}]}",
       ""},
      {"{\"format\": \"skelfit-template\", \"version\": 1, \"a\\nb\\u0001\": 1}", ""},
  };
  for (const Case& c : cases) {
    writeFileBytes(file, c.text);
    const CommandResult result = runSkelfit(
        {"fit", demoGym(), "--template", file, "--out", (directory / "out").string()});
    EXPECT_EQ(result.exitCode, 2);
    EXPECT_EQ(lineCount(result.standardError), 1u) << result.standardError;
    EXPECT_LT(result.standardError.size(), 300u) << result.standardError;
    EXPECT_EQ(result.standardError.rfind("skelfit: " + file + ": ", 0), 0u)
        << result.standardError;
    if (!c.problem.empty()) {
      EXPECT_EQ(result.standardError, "skelfit: " + file + ": " + c.problem + "\n");
    }
  }
}

TEST(TolerantTrials, InfoReportsWhatTheReaderRepaired) {
  // Optotrak: the header announces 1149 frames, the data section holds 29 (as ezc3d reads).
  const std::string optotrak = testDataFile("c3d/ezc3d/Optotrak.c3d").string();
  CommandResult result = runSkelfit({"info", optotrak});
  ASSERT_EQ(result.exitCode, 0) << result.standardError;
  EXPECT_EQ(result.standardError, "");
  Json info = Json::parse(result.standardOutput);
  EXPECT_EQ(info["frames"], 29);
  EXPECT_EQ(info["warnings"],
            Json::array({"data section holds 29 whole frames of the 1149 announced; read 29 "
                         "frames"}));
  // Every existing key is still there, in order.
  std::vector<std::string> keys;
  for (auto it = info.begin(); it != info.end(); ++it) keys.push_back(it.key());
  EXPECT_EQ(keys, (std::vector<std::string>{"markers", "labels", "frames", "rate", "units",
                                            "first_frame", "missing_fraction", "warnings",
                                            "copies", "model_outputs"}));
  EXPECT_EQ(info["copies"], Json::array());

  // duplicate_labels: MTTETE twice (and 25 more repeats of 11 other labels): each repeat keeps
  // its data under the first free suffix, with one warning each.
  const std::string duplicates = testDataFile("c3d/kineticstoolkit/duplicate_labels.c3d").string();
  result = runSkelfit({"info", duplicates});
  ASSERT_EQ(result.exitCode, 0) << result.standardError;
  info = Json::parse(result.standardOutput);
  const std::vector<std::string> labels = info["labels"].get<std::vector<std::string>>();
  ASSERT_EQ(labels.size(), 48u);
  EXPECT_EQ(std::set<std::string>(labels.begin(), labels.end()).size(), 48u);
  EXPECT_EQ(labels[13], "MTTETE_2");
  EXPECT_EQ(labels[47], "T8_3");
  EXPECT_EQ(std::count(labels.begin(), labels.end(), "MTTETE"), 1);
  ASSERT_EQ(info["warnings"].size(), 26u);
  EXPECT_EQ(info["warnings"][0], "label 'MTTETE' repeats: marker 14 renamed 'MTTETE_2'");
  EXPECT_EQ(info["warnings"][25], "label 'T8' repeats: marker 48 renamed 'T8_3'");

  // HDM05's unlabelled *0, *1, *2 repeat three markers sample for sample: `copies` names them
  // (the fit leaves them out).
  result = runSkelfit({"info", testDataFile("real/hdm05/HDM_bd_05-01_cut.c3d").string()});
  ASSERT_EQ(result.exitCode, 0) << result.standardError;
  EXPECT_EQ(Json::parse(result.standardOutput)["copies"],
            Json::parse(R"([{"marker": "*0", "of": "Bastian:LFWT"},
                            {"marker": "*1", "of": "Bastian:CLAV"},
                            {"marker": "*2", "of": "Bastian:LFHD"}])"));

  // A trial that needs no repair has an empty list.
  result = runSkelfit({"info", testDataFile("c3d/ezc3d/FP_Type3.c3d").string()});
  ASSERT_EQ(result.exitCode, 0) << result.standardError;
  EXPECT_EQ(Json::parse(result.standardOutput)["warnings"], Json::array());
}

// A processed trial's angles and modelled points (C3D POINT:ANGLES, POINT:MODELED_MARKERS) are
// listed by their group; a TRC has no such groups.
TEST(TolerantTrials, InfoListsModelOutputsByTheirC3dGroup) {
  const auto directory = scratchDirectory("outputs-info");
  MarkerTrial trial({"LKNE", "LKneeAngles", "RKneeAngles", "CentreOfMass"}, 3, 100.0);
  trial.setPosition(0, 0, Eigen::Vector3d(1, 2, 3));
  trial.setPointGroup(1, "ANGLES");
  trial.setPointGroup(2, "ANGLES");
  trial.setPointGroup(3, "MODELED_MARKERS");
  writeC3d(trial, directory / "outputs.c3d");
  writeTrc(trial, directory / "outputs.trc");
  CommandResult result = runSkelfit({"info", (directory / "outputs.c3d").string()});
  ASSERT_EQ(result.exitCode, 0) << result.standardError;
  EXPECT_EQ(Json::parse(result.standardOutput)["model_outputs"],
            Json::parse(R"({"ANGLES": ["LKneeAngles", "RKneeAngles"],)"
                        R"( "MODELED_MARKERS": ["CentreOfMass"]})"));
  result = runSkelfit({"info", (directory / "outputs.trc").string()});
  ASSERT_EQ(result.exitCode, 0) << result.standardError;
  EXPECT_EQ(Json::parse(result.standardOutput)["model_outputs"], Json::object());
}

TEST(TolerantTrials, InfoReadsLatin1LabelsAsUtf8) {
  // Before: `skelfit info` exited 2 with the JSON library's "invalid UTF-8 byte".
  const auto directory = scratchDirectory("latin1-info");
  MarkerTrial trial({"\xC9paule", "LKNE"}, 3, 100.0);
  trial.setPosition(0, 0, Eigen::Vector3d(1, 2, 3));
  writeC3d(trial, directory / "latin1.c3d");
  writeTrc(trial, directory / "latin1.trc");
  for (const char* name : {"latin1.c3d", "latin1.trc"}) {
    const CommandResult result = runSkelfit({"info", (directory / name).string()});
    ASSERT_EQ(result.exitCode, 0) << name << ": " << result.standardError;
    const Json info = Json::parse(result.standardOutput);
    EXPECT_EQ(info["labels"], Json::array({"\xC3\x89paule", "LKNE"})) << name;
    EXPECT_EQ(info["warnings"],
              Json::array({"label 1 is not UTF-8: read as Latin-1 '\xC3\x89paule'"}))
        << name;
  }
}

TEST(Feedback, FitPrintsOneSummaryLineAndNoProgressWhenStderrIsNotATerminal) {
  const auto directory = scratchDirectory("fit-summary");
  const std::filesystem::path gym = writeGym(directory);
  const std::string out = (directory / "global").string();
  const std::string project = (directory / "actor.skelfit").string();
  CommandResult result = runSkelfit(
      {"fit", gym.string(), "--threads", "2", "--project", project, "--out", out});
  ASSERT_EQ(result.exitCode, 0) << result.standardError;
  EXPECT_EQ(result.standardError, "");  // stderr is a pipe here: no progress
  Json report = Json::parse(readFileBytes(std::filesystem::path(out) / "report.json"));
  expectSummary(result.standardOutput, "local+global", report["frames"].get<int>(),
                report["residuals"]["rms"].get<double>(), worstPrecision(report["joints"]), out);
  // The whole fit's precision, not the local stage's, in the report and in the project.
  EXPECT_NE(worstPrecision(report["joints"]), worstPrecision(report["local"]["joints"]));
  const Json saved = Json::parse(readFileBytes(project));
  for (auto it = report["joints"].begin(); it != report["joints"].end(); ++it) {
    EXPECT_EQ(saved["results"]["joints"][it.key()]["precision"], it.value()["precision"])
        << it.key();
  }

  // The local stage alone, quiet: the same line with its stages and residual.
  const std::string localOut = (directory / "local").string();
  result = runSkelfit(
      {"fit", gym.string(), "--stage", "local", "--quiet", "--threads", "2", "--out", localOut});
  ASSERT_EQ(result.exitCode, 0) << result.standardError;
  EXPECT_EQ(result.standardError, "");
  report = Json::parse(readFileBytes(std::filesystem::path(localOut) / "report.json"));
  expectSummary(result.standardOutput, "local", report["frames"].get<int>(),
                report["adjustment"]["rms_residual"].get<double>(),
                worstPrecision(report["joints"]), localOut);

  // solve --quiet: its one line per trial, unchanged, and nothing on stderr.
  const std::string solveOut = (directory / "solved").string();
  result = runSkelfit({"solve", "--project", project, "gym", "--quiet", "--threads", "2",
                       "--out", solveOut});
  ASSERT_EQ(result.exitCode, 0) << result.standardError;
  EXPECT_EQ(result.standardError, "");
  EXPECT_TRUE(std::regex_match(
      result.standardOutput,
      std::regex(R"(gym: solved [0-9]+ frames \([0-9]+ flagged\), residual RMS [0-9]+\.[0-9]{2} )"
                 R"(mm, [0-9]+\.[0-9]{2} s \([0-9]+ frames/s\) -> .*/solved/gym\n)")))
      << result.standardOutput;
}

// A trial labelled for another bundled marker set than the default: kineticstoolkit's tennis
// serve carries Plug-in Gait's 39 markers, 32 of which cmu41 also names. The fit goes on with
// cmu41, as asked, and says on stderr and in the report which set matches better; given a marker
// set, or on a trial the default fits (HDM05's cmu41 labels), it says nothing of the kind.
// A trial whose subject's Vicon subject file lies beside it is told to fit with that instead.
TEST(Feedback, FitSaysWhenAnotherBundledMarkerSetMatchesTheTrialBetter) {
  const auto directory = scratchDirectory("markerset-advice");
  const std::string serve =
      testDataFile("c3d/kineticstoolkit/kinematics_tennis_serve_nan.c3d").string();
  const std::string advice =
      serve + ": its labels match marker set 'plugin-gait' (39 of its 39 markers) better than the "
              "default 'cmu41' (32 of 41); give --markerset plugin-gait";
  CommandResult result = runSkelfit(
      {"fit", serve, "--stage", "local", "--quiet", "--out", (directory / "default").string()});
  ASSERT_EQ(result.exitCode, 0) << result.standardError;
  EXPECT_EQ(result.standardError, "skelfit: warning: " + advice + "\n");
  Json report = Json::parse(readFileBytes(directory / "default" / "report.json"));
  EXPECT_NE(std::find(report["warnings"].begin(), report["warnings"].end(), advice),
            report["warnings"].end());
  EXPECT_EQ(report["markerset"], "cmu41");

  for (const auto& [trial, arguments] :
       {std::pair<std::string, std::vector<std::string>>{serve, {"--markerset", "plugin-gait"}},
        {testDataFile("real/hdm05/HDM_bd_05-01_cut.c3d").string(), {}}}) {
    std::vector<std::string> command = {"fit", trial, "--stage", "local", "--quiet", "--out",
                                        (directory / "given").string()};
    command.insert(command.end(), arguments.begin(), arguments.end());
    result = runSkelfit(command);
    ASSERT_EQ(result.exitCode, 0) << result.standardError;
    EXPECT_EQ(result.standardError, "") << trial;
    report = Json::parse(readFileBytes(directory / "given" / "report.json"));
    for (const auto& warning : report["warnings"]) {
      EXPECT_EQ(warning.get<std::string>().find("better than the default"), std::string::npos)
          << warning;
    }
  }

  // A Vicon trial whose subject's VSK lies beside it (Vicon keeps Nick01.vsk with the trials of
  // subject Nick01): that is the advice, and no other; moved away from it, or given a marker set,
  // the trial gets none.
  const std::string nick = testDataFile("vicon/nick_freeform_001.c3d").string();
  const std::string vsk = testDataFile("vicon/Nick01.vsk").string();
  result = runSkelfit(
      {"fit", nick, "--stage", "local", "--quiet", "--out", (directory / "nick").string()});
  ASSERT_EQ(result.exitCode, 0) << result.standardError;
  const std::string vskAdvice = nick + ": its subject's Vicon calibration " + vsk +
                                " is beside it; give --markerset " + vsk +
                                " to fit with its markers";
  EXPECT_EQ(result.standardError, "skelfit: warning: " + vskAdvice + "\n");
  report = Json::parse(readFileBytes(directory / "nick" / "report.json"));
  EXPECT_NE(std::find(report["warnings"].begin(), report["warnings"].end(), vskAdvice),
            report["warnings"].end());
  const std::filesystem::path alone = directory / "nick_freeform_001.c3d";
  std::filesystem::copy_file(nick, alone, std::filesystem::copy_options::overwrite_existing);
  for (const auto& arguments : {std::vector<std::string>{alone.string()},
                                std::vector<std::string>{nick, "--markerset", vsk}}) {
    std::vector<std::string> command = {"fit", "--stage", "local", "--quiet", "--out",
                                        (directory / "nick2").string()};
    command.insert(command.begin() + 1, arguments.begin(), arguments.end());
    result = runSkelfit(command);
    ASSERT_EQ(result.exitCode, 0) << result.standardError;
    EXPECT_EQ(result.standardError.find("Vicon calibration"), std::string::npos)
        << result.standardError;
  }

  // A marker set that names none of the labels is refused, with the bundled set that does.
  const std::filesystem::path other = directory / "other.json";
  writeFileBytes(other, R"({"format": "skelfit-markerset", "version": 1, "name": "other",)"
                        R"( "template": "humanoid", "units": "mm", "markers": [{"label": "NOPE",)"
                        R"( "segment": "Head", "position": [0, 0, 0]}]})");
  const std::string hdm = testDataFile("real/hdm05/HDM_bd_05-01_cut.c3d").string();
  result = runSkelfit({"fit", hdm, "--markerset", other.string(), "--out",
                       (directory / "none").string()});
  EXPECT_EQ(result.exitCode, 2);
  EXPECT_EQ(result.standardError,
            "skelfit: " + hdm + ": no marker label matches marker set 'other'; marker set "
            "'cmu41' names 41 of them: give --markerset cmu41\n");
  // A bundled set that names too few of them to be the trial's is no advice: a wheelchair
  // trial's one "Sternum" among its probes, clusters and epicondyles (opensim-gait2354 has a
  // Sternum too).
  MarkerTrial wheelchair({"Probe1", "ScapulaL1", "Sternum", "ArmL1", "LateralEpicondyleL",
                          "ForearmL1", "GloveL1"},
                         3, 100.0);
  for (int f = 0; f < 3; ++f) {
    for (int m = 0; m < wheelchair.markerCount(); ++m) {
      wheelchair.setPosition(f, m, Eigen::Vector3d(100.0 * m, 50.0 * f, 1000.0));
    }
  }
  writeC3d(wheelchair, directory / "wheelchair.c3d");
  const std::string chair = (directory / "wheelchair.c3d").string();
  result = runSkelfit({"fit", chair, "--out", (directory / "chair").string()});
  EXPECT_EQ(result.exitCode, 2);
  EXPECT_EQ(result.standardError,
            "skelfit: " + chair + ": no marker label matches marker set 'cmu41'\n");
}

// --extras: the Plug-in Gait walk's cut keeps Nexus's joint centres (LFEO, LTIO, ...), which are
// rigid with their segments; by default they are fitted as markers and named in a warning, with
// `--extras none` they are left out.
TEST(Feedback, FitExtrasNoneLeavesOutThePointsOutsideTheMarkerSet) {
  const auto directory = scratchDirectory("extras");
  const std::string walk = testDataFile("real/plugin-gait/Movement_trial_cut.c3d").string();
  // The walk's 27 Nexus segment-axis points (PELO, LFEO, ...), and the plugin-gait set without
  // its list of them, so that they are points outside the set.
  Json withoutDerived = Json::parse(markerSetToJson(loadMarkerSet("plugin-gait")));
  ASSERT_EQ(withoutDerived["derivedPoints"].size(), 76u);
  withoutDerived.erase("derivedPoints");
  const std::string bare = (directory / "bare.json").string();
  writeFileBytes(bare, withoutDerived.dump());
  const auto warningsOf = [&](const std::string& markerSet, const std::vector<std::string>& extra) {
    std::vector<std::string> command = {"fit", walk, "--markerset", markerSet, "--stage",
                                        "local", "--quiet", "--out", (directory / "o").string()};
    command.insert(command.end(), extra.begin(), extra.end());
    const CommandResult result = runSkelfit(command);
    EXPECT_EQ(result.exitCode, 0) << result.standardError;
    const Json report = Json::parse(readFileBytes(directory / "o" / "report.json"));
    std::vector<std::string> warnings;
    for (const auto& warning : report["warnings"]) {
      const std::string text = warning.get<std::string>();
      if (text.find("outside the marker set") != std::string::npos ||
          text.find("derived points") != std::string::npos) {
        warnings.push_back(text);
      }
    }
    return std::make_pair(warnings, report["markers"]);
  };
  // The bundled set names them as derived points: left out, one line, whatever --extras says.
  for (const std::vector<std::string>& extra :
       {std::vector<std::string>{}, std::vector<std::string>{"--extras", "none"}}) {
    const auto [derived, derivedMarkers] = warningsOf("plugin-gait", extra);
    ASSERT_EQ(derived.size(), 1u);
    EXPECT_EQ(derived[0],
              "27 points that plugin-gait lists as its protocol's derived points (computed, not "
              "markers) are left out of the fit: PELO, LFEO, LFEL, LFEP, LTIO, LTIL, LTIP, LFOO "
              "and 19 more; a manual association puts one on a segment");
    EXPECT_TRUE(derivedMarkers["LFEO"]["segment"].is_null());
    EXPECT_EQ(derivedMarkers["LFEO"]["source"], "derived point");
    EXPECT_EQ(derivedMarkers["LKNE"]["source"], "label");
  }
  // Without the list they are points outside the set: fitted on their rigid sets' segments...
  const auto [fitted, fittedMarkers] = warningsOf(bare, {});
  ASSERT_EQ(fitted.size(), 1u);
  EXPECT_EQ(fitted[0].rfind("8 points outside the marker set are fitted as markers of the "
                            "segments of their rigid sets (LFEO, LTIO, RFEO, RTIO, LRAO, LHNO, "
                            "RRAO, RHNO); ",
                            0),
            0u)
      << fitted[0];
  EXPECT_EQ(fittedMarkers["LFEO"]["source"], "partition");
  // ... or left out with --extras none.
  const auto [leftOut, leftOutMarkers] = warningsOf(bare, {"--extras", "none"});
  ASSERT_EQ(leftOut.size(), 1u);
  EXPECT_EQ(leftOut[0],
            "27 points outside the marker set are left out of the fit (fitExtras false): PELO, "
            "LFEO, LFEL, LFEP, LTIO, LTIL, LTIP, LFOO and 19 more");
  EXPECT_TRUE(leftOutMarkers["LFEO"]["segment"].is_null());
  EXPECT_EQ(leftOutMarkers["LFEO"]["source"], "");

  const CommandResult bad =
      runSkelfit({"fit", walk, "--extras", "all", "--out", (directory / "bad").string()});
  EXPECT_EQ(bad.exitCode, 2);
  EXPECT_NE(bad.standardError.find("--extras must be rigid-sets or none"), std::string::npos)
      << bad.standardError;
}
