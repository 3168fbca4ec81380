// Real marker files (tests/data/c3d, tests/data/trc) through the readers and the CLI:
// `skelfit info` and `skelfit convert`.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "TestSupport.h"
#include "skelfit/core/Error.h"
#include "skelfit/core/TrialIO.h"

using namespace skelfit;
using namespace skelfit::test;

namespace {

struct ExpectedInfo {
  std::string file;
  int markers;
  int frames;
  double rate;
  std::string units;
  int firstFrame;
  std::string lastLabel;
  double missingFraction;  // < 0: not checked
};

nlohmann::ordered_json info(const std::filesystem::path& file) {
  const CommandResult result = runSkelfit({"info", file.string()});
  EXPECT_EQ(result.exitCode, 0) << result.standardError;
  EXPECT_EQ(result.standardError, "");
  return nlohmann::ordered_json::parse(result.standardOutput);
}

class RealFileInfoTest : public ::testing::TestWithParam<ExpectedInfo> {};

TEST_P(RealFileInfoTest, InfoDescribesTheFile) {
  const ExpectedInfo& expected = GetParam();
  const nlohmann::ordered_json out = info(testDataFile(expected.file));
  EXPECT_EQ(out["markers"], expected.markers);
  EXPECT_EQ(out["labels"].size(), static_cast<std::size_t>(expected.markers));
  EXPECT_EQ(out["frames"], expected.frames);
  EXPECT_NEAR(out["rate"].get<double>(), expected.rate, 1e-5);
  EXPECT_EQ(out["units"], expected.units);
  EXPECT_EQ(out["first_frame"], expected.firstFrame);
  if (!expected.lastLabel.empty()) {
    EXPECT_EQ(out["labels"].back(), expected.lastLabel);
  }
  if (expected.missingFraction >= 0) {
    EXPECT_NEAR(out["missing_fraction"].get<double>(), expected.missingFraction, 1e-4);
  }
  // The keys of the output contract, in order; the reader's warnings, the exact copies of
  // markers and the model outputs (none in these files) come last.
  std::vector<std::string> keys;
  for (const auto& item : out.items()) keys.push_back(item.key());
  EXPECT_EQ(keys, (std::vector<std::string>{"markers", "labels", "frames", "rate", "units",
                                            "first_frame", "missing_fraction", "warnings",
                                            "copies", "model_outputs"}));
  EXPECT_TRUE(out["warnings"].is_array());
  EXPECT_TRUE(out["copies"].is_array());
  EXPECT_EQ(out["model_outputs"], nlohmann::ordered_json::object());
}

// Frame counts, rates, first frames and missing shares agree with ezc3d (see
// check_c3d_crosscheck.py; ezc3d numbers frames from 0).
INSTANTIATE_TEST_SUITE_P(
    Samples, RealFileInfoTest,
    ::testing::Values(
        ExpectedInfo{"c3d/c3d-suite/Sample01/Eb015pi.c3d", 26, 450, 50, "mm", 1, "", 0.019316},
        ExpectedInfo{"c3d/c3d-suite/Sample01/Eb015vr.c3d", 26, 450, 50, "mm", 1, "", 0.019316},
        ExpectedInfo{"c3d/c3d-suite/Sample02/sgi_int.c3d", 36, 89, 50, "mm", 1, "LFA3", 0.071161},
        ExpectedInfo{"c3d/c3d-suite/Sample02/dec_real.c3d", 36, 89, 50, "mm", 1, "LFA3", 0.071161},
        ExpectedInfo{"c3d/c3d-suite/Sample08/TESTDPI.c3d", 26, 450, 50, "mm", 1, "", 0.019316},
        ExpectedInfo{"c3d/ezc3d/BTS.c3d", 22, 675, 100, "mm", 1, "", 0.515892},
        ExpectedInfo{"c3d/ezc3d/Qualisys.c3d", 55, 340, 200, "mm", 705, "", 0.0},
        ExpectedInfo{"c3d/ezc3d/FP_Type3.c3d", 34, 2, 250, "mm", 1166, "", 0.0},
        ExpectedInfo{"c3d/ezc3d/Vicon.c3d", 51, 580, 100, "mm", 1, "", 0.010311},
        ExpectedInfo{"c3d/kineticstoolkit/kinematics_tennis_serve_nan.c3d", 39, 1092, 50, "m", 1,
                     "", 0.003405},
        ExpectedInfo{"c3d/kineticstoolkit/kinematics_racing_static.c3d", 41, 700, 69.9, "m", 1, "",
                     0.204983},
        ExpectedInfo{"c3d/cmu/01_01.c3d", 42, 2751, 120, "mm", 40, "RBAC-1", 0.024},
        ExpectedInfo{"c3d/cmu/cmu_dribble_shoot_basketball.c3d", 41, 494, 120, "mm", 187, "", 0.0},
        ExpectedInfo{"trc/opensim-gait2354/subject01_walk1.trc", 41, 151, 60, "mm", 1, "Top.Head",
                     0.0},
        ExpectedInfo{"trc/opensim-gait2354/subject01_static.trc", 49, 300, 60, "mm", 1, "", 0.0}));

/// Largest coordinate difference between two trials with the same samples (mm).
double largestDifference(const MarkerTrial& a, const MarkerTrial& b) {
  EXPECT_EQ(a.labels(), b.labels());
  EXPECT_EQ(a.frameCount(), b.frameCount());
  double largest = 0;
  for (int f = 0; f < a.frameCount(); ++f) {
    for (int m = 0; m < a.markerCount(); ++m) {
      EXPECT_EQ(a.isMissing(f, m), b.isMissing(f, m)) << "frame " << f << " marker " << m;
      if (a.isMissing(f, m) || b.isMissing(f, m)) continue;
      largest = std::max(largest, (a.position(f, m) - b.position(f, m)).cwiseAbs().maxCoeff());
    }
  }
  return largest;
}

TEST(RealFiles, TheSixSample02EncodingsHoldTheSameData) {
  const auto read = [](const std::string& name) {
    return readC3d(testDataFile("c3d/c3d-suite/Sample02/" + name));
  };
  const MarkerTrial pcInt = read("pc_int.c3d");
  const MarkerTrial pcReal = read("pc_real.c3d");
  // The DEC integer file was rounded differently by its writer: within one quantum (0.2812 mm).
  EXPECT_LE(largestDifference(pcInt, read("dec_int.c3d")), 0.2812);
  EXPECT_EQ(largestDifference(pcInt, read("sgi_int.c3d")), 0.0);
  EXPECT_EQ(largestDifference(pcReal, read("dec_real.c3d")), 0.0);
  EXPECT_EQ(largestDifference(pcReal, read("sgi_real.c3d")), 0.0);
  // Integer and float files agree within the integer quantum (POINT:SCALE 0.28 mm).
  EXPECT_LE(largestDifference(pcInt, pcReal), 0.2812);
  EXPECT_EQ(pcInt.seenCount(3), 89);              // RSK1 is seen throughout (ezc3d agrees)...
  EXPECT_GT(pcInt.position(0, 3).norm(), 100.0);  // ...at lab coordinates of some 100 mm
}

TEST(RealFiles, TheSample01AndSample08VariantsHoldTheSameData) {
  const auto read = [](const std::string& name) {
    return readC3d(testDataFile("c3d/c3d-suite/" + name));
  };
  const MarkerTrial intel = read("Sample01/Eb015pi.c3d");
  EXPECT_EQ(largestDifference(intel, read("Sample01/Eb015vi.c3d")), 0.0);
  EXPECT_EQ(largestDifference(read("Sample01/Eb015pr.c3d"), read("Sample01/Eb015vr.c3d")), 0.0);
  EXPECT_LE(largestDifference(intel, read("Sample01/Eb015pr.c3d")), 0.0834);
  for (const char* moved :
       {"Sample08/TESTBPI.c3d", "Sample08/TESTCPI.c3d", "Sample08/TESTDPI.c3d"}) {
    EXPECT_EQ(largestDifference(intel, read(moved)), 0.0) << moved;
  }
}

TEST(RealFiles, NanGapsAreMissingAndMetresBecomeMillimetres) {
  const MarkerTrial trial =
      readC3d(testDataFile("c3d/kineticstoolkit/kinematics_tennis_serve_nan.c3d"));
  EXPECT_EQ(trial.sourceUnits(), "m");
  int seen = 0;
  for (int f = 0; f < trial.frameCount(); ++f) {
    for (int m = 0; m < trial.markerCount(); ++m) {
      if (trial.isMissing(f, m)) {
        EXPECT_TRUE(trial.position(f, m).array().isNaN().all());
      } else {
        ++seen;
        ASSERT_TRUE(trial.position(f, m).allFinite());
        // A person in a lab: coordinates of metres, stored here in mm.
        EXPECT_LT(trial.position(f, m).norm(), 20000.0);
      }
    }
  }
  EXPECT_GT(seen, 40000);
  double height = 0;
  for (int m = 0; m < trial.markerCount(); ++m) {
    if (!trial.isMissing(0, m)) height = std::max(height, std::abs(trial.position(0, m).z()));
  }
  EXPECT_GT(height, 1000.0);  // some marker above 1 m
}

TEST(RealFiles, InfoRejectsBadFilesWithOneLine) {
  const struct {
    std::string file;
    std::string problem;
  } cases[] = {
      {"c3d/does_not_exist.c3d", "cannot open for reading"},
      {"c3d/ezc3d/LICENSE", "unrecognised file format"},
  };
  for (const auto& c : cases) {
    const std::string path = testDataFile(c.file).string();
    const CommandResult result = runSkelfit({"info", path});
    EXPECT_EQ(result.exitCode, 2) << c.file;
    EXPECT_EQ(result.standardOutput, "");
    EXPECT_EQ(result.standardError.rfind("skelfit: " + path + ": ", 0), 0u) << result.standardError;
    EXPECT_NE(result.standardError.find(c.problem), std::string::npos) << result.standardError;
    EXPECT_EQ(std::count(result.standardError.begin(), result.standardError.end(), '\n'), 1);
  }
}

TEST(ConvertCommand, RewritesInEveryEncodingAndBack) {
  const auto directory = scratchDirectory("convert");
  const std::string input = testDataFile("c3d/cmu/01_01.c3d").string();
  const MarkerTrial original = readC3d(input);
  const nlohmann::ordered_json originalInfo = info(input);
  for (const std::string processor : {"intel", "dec", "mips"}) {
    for (const std::string storage : {"float", "int"}) {
      for (const std::string units : {"mm", "m"}) {
        const std::string output =
            (directory / (processor + "-" + storage + "-" + units + ".c3d")).string();
        const CommandResult result = runSkelfit({"convert", input, output, "--processor", processor,
                                                 "--storage", storage, "--units", units});
        ASSERT_EQ(result.exitCode, 0) << result.standardError;
        nlohmann::ordered_json converted = info(output);
        EXPECT_EQ(converted["units"], units);
        converted["units"] = originalInfo["units"];
        EXPECT_EQ(converted, originalInfo) << output;
        const MarkerTrial read = readC3d(output);
        // Float: one float rounding (units m: value / 1000); int: half the automatic quantum.
        const double tolerance = storage == "float" ? (units == "mm" ? 0.0 : 1e-3) : 0.1;
        EXPECT_LE(largestDifference(original, read), tolerance) << output;
      }
    }
  }
  // TRC and back.
  const std::string trc = (directory / "t.trc").string();
  ASSERT_EQ(runSkelfit({"convert", input, trc}).exitCode, 0);
  EXPECT_EQ(info(trc), originalInfo);
  EXPECT_EQ(largestDifference(original, readTrc(trc)), 0.0);
  const std::string back = (directory / "back.c3d").string();
  ASSERT_EQ(runSkelfit({"convert", trc, back}).exitCode, 0);
  EXPECT_EQ(largestDifference(original, readC3d(back)), 0.0);
  // A TRC from OpenSim to C3D.
  const std::string walk = testDataFile("trc/opensim-gait2354/subject01_walk1.trc").string();
  const std::string walkC3d = (directory / "walk.c3d").string();
  ASSERT_EQ(runSkelfit({"convert", walk, walkC3d}).exitCode, 0);
  EXPECT_LE(largestDifference(readTrc(walk), readC3d(walkC3d)), 1e-4);
}

TEST(ConvertCommand, ReportsBadUsageAndBadFiles) {
  const auto directory = scratchDirectory("convert-errors");
  const std::string input = testDataFile("c3d/ezc3d/FP_Type3.c3d").string();
  const struct {
    std::vector<std::string> arguments;
    int exitCode;
    std::string message;
  } cases[] = {
      {{"convert", input}, 2, "usage: skelfit convert"},
      {{"convert", input, (directory / "o.c3d").string(), "--processor", "vax"},
       2,
       "--processor must be intel, dec or mips"},
      {{"convert", input, (directory / "o.c3d").string(), "--storage"}, 2, "needs a value"},
      {{"convert", input, (directory / "o.c3d").string(), "--units", "in"},
       2,
       "--units must be mm, cm or m"},
      {{"convert", input, (directory / "o.c3d").string(), "--fast"}, 2, "unknown option"},
      {{"convert", input, (directory / "o.bvh").string()}, 2, "must end in .c3d or .trc"},
      {{"convert", input, (directory / "o.trc").string(), "--units", "m"}, 2, "C3D output only"},
      {{"convert", input, (directory / "missing" / "o.trc").string()}, 1, "missing/o.trc: "},
  };
  for (const auto& c : cases) {
    const CommandResult result = runSkelfit(c.arguments);
    EXPECT_EQ(result.exitCode, c.exitCode) << c.message << ": " << result.standardError;
    EXPECT_EQ(result.standardError.rfind("skelfit: ", 0), 0u) << result.standardError;
    EXPECT_NE(result.standardError.find(c.message), std::string::npos) << result.standardError;
    EXPECT_EQ(std::count(result.standardError.begin(), result.standardError.end(), '\n'), 1);
  }
  EXPECT_FALSE(std::filesystem::exists(directory / "o.c3d"));
  EXPECT_FALSE(std::filesystem::exists(directory / "o.trc"));
}

TEST(ConvertCommand, IsListedInTheHelp) {
  const CommandResult result = runSkelfit({"--help"});
  EXPECT_EQ(result.exitCode, 0);
  EXPECT_NE(result.standardOutput.find("convert IN OUT"), std::string::npos);
  EXPECT_NE(result.standardOutput.find("--processor intel|dec|mips"), std::string::npos);
}

}  // namespace
