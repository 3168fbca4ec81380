// C3D reader and writer: every encoding through the writer, round trips, long trials, labels
// over several groups, interleaved analog channels, units and first frame.
#include <gtest/gtest.h>

#include <cmath>
#include <tuple>

#include "TestSupport.h"
#include "TrialFixtures.h"
#include "skelfit/core/Error.h"
#include "skelfit/core/TrialIO.h"

using namespace skelfit;
using namespace skelfit::test;

namespace {

const char* processorName(C3dProcessor processor) {
  switch (processor) {
    case C3dProcessor::kIntel:
      return "intel";
    case C3dProcessor::kDec:
      return "dec";
    case C3dProcessor::kMips:
      return "mips";
  }
  return "?";
}

/// Compares two trials: labels, size, rate, first frame, missing mask exactly; positions within
/// tolerance (mm).
void expectSameTrial(const MarkerTrial& expected, const MarkerTrial& actual, double tolerance) {
  ASSERT_EQ(actual.labels(), expected.labels());
  ASSERT_EQ(actual.frameCount(), expected.frameCount());
  EXPECT_DOUBLE_EQ(actual.rate(), expected.rate());
  EXPECT_EQ(actual.firstFrame(), expected.firstFrame());
  int mismatches = 0;
  for (int f = 0; f < expected.frameCount(); ++f) {
    for (int m = 0; m < expected.markerCount(); ++m) {
      ASSERT_EQ(actual.isMissing(f, m), expected.isMissing(f, m))
          << "frame " << f << " marker " << m;
      if (expected.isMissing(f, m)) continue;
      const double error = (actual.position(f, m) - expected.position(f, m)).cwiseAbs().maxCoeff();
      if (tolerance == 0.0 ? error != 0.0 : error > tolerance) {
        if (++mismatches < 5) {
          ADD_FAILURE() << "frame " << f << " marker " << m << ": error " << error << " mm";
        }
      }
    }
  }
  EXPECT_EQ(mismatches, 0);
}

using Encoding = std::tuple<C3dProcessor, bool, std::string>;

class C3dEncodingTest : public ::testing::TestWithParam<Encoding> {};

TEST_P(C3dEncodingTest, RoundTripsThroughTheWriter) {
  const auto [processor, floatStorage, units] = GetParam();
  const auto directory = scratchDirectory("c3d-encoding");
  const MarkerTrial trial = syntheticTrial(7, 120, 120.0, 39);
  C3dWriteOptions options;
  options.processor = processor;
  options.floatStorage = floatStorage;
  options.units = units;
  const auto file = directory / "trial.c3d";
  writeC3d(trial, file, options);

  const MarkerTrial read = readC3d(file);
  EXPECT_EQ(read.sourceUnits(), units);
  EXPECT_EQ(read.sourceFile(), file.string());
  if (floatStorage) {
    // Float storage in mm keeps float-exact values exactly; cm and m add one float rounding.
    expectSameTrial(trial, read, units == "mm" ? 0.0 : 2e-4);
  } else {
    // Integer storage: within half a quantum (largest |coordinate| / 32000).
    double largest = 0;
    for (int f = 0; f < trial.frameCount(); ++f) {
      for (int m = 0; m < trial.markerCount(); ++m) {
        if (!trial.isMissing(f, m)) {
          largest = std::max(largest, trial.position(f, m).cwiseAbs().maxCoeff());
        }
      }
    }
    expectSameTrial(trial, read, 0.5 * largest / 32000.0 * 1.0001);
  }
}

INSTANTIATE_TEST_SUITE_P(AllEncodings, C3dEncodingTest,
                         ::testing::Combine(::testing::Values(C3dProcessor::kIntel,
                                                              C3dProcessor::kDec,
                                                              C3dProcessor::kMips),
                                            ::testing::Bool(), ::testing::Values("mm", "cm", "m")),
                         [](const ::testing::TestParamInfo<Encoding>& info) {
                           return std::string(processorName(std::get<0>(info.param))) +
                                  (std::get<1>(info.param) ? "_float_" : "_int_") +
                                  std::get<2>(info.param);
                         });

TEST(C3dWriter, EncodesTheProcessorTypes) {
  const auto directory = scratchDirectory("c3d-processors");
  MarkerTrial trial = syntheticTrial(2, 3, 120.0);
  for (C3dProcessor processor : {C3dProcessor::kIntel, C3dProcessor::kDec, C3dProcessor::kMips}) {
    C3dWriteOptions options;
    options.processor = processor;
    const auto file = directory / std::string(processorName(processor)).append(".c3d");
    writeC3d(trial, file, options);
    const std::string bytes = readFileBytes(file);
    EXPECT_EQ(static_cast<unsigned char>(bytes[512 + 3]), static_cast<int>(processor));
    const std::string rate = bytes.substr(20, 4);
    switch (processor) {
      case C3dProcessor::kIntel:  // IEEE 120.0f = 0x42F00000, little-endian
        EXPECT_EQ(rate, std::string("\x00\x00\xF0\x42", 4));
        EXPECT_EQ(bytes.substr(2, 2), std::string("\x02\x00", 2));
        break;
      case C3dProcessor::kMips:  // big-endian
        EXPECT_EQ(rate, std::string("\x42\xF0\x00\x00", 4));
        EXPECT_EQ(bytes.substr(2, 2), std::string("\x00\x02", 2));
        break;
      case C3dProcessor::kDec:  // VAX F: exponent bias 128, word-swapped: 0x43F0 0x0000
        EXPECT_EQ(rate, std::string("\xF0\x43\x00\x00", 4));
        EXPECT_EQ(bytes.substr(2, 2), std::string("\x02\x00", 2));
        break;
    }
  }
}

TEST(C3dReader, ReadsDecFloatsOfEveryMagnitude) {
  // Values written through the DEC encoder and read back exactly, tiny to huge.
  const auto directory = scratchDirectory("c3d-dec-range");
  MarkerTrial trial({"A"}, 6, 60.0);
  const double values[] = {1.0, -1.0, 0.15625, 1e-30, 3e30, -123456.75};
  for (int f = 0; f < 6; ++f) {
    trial.setPosition(f, 0, Eigen::Vector3d(values[f], -values[f], 0.0));
  }
  C3dWriteOptions options;
  options.processor = C3dProcessor::kDec;
  writeC3d(trial, directory / "dec.c3d", options);
  const MarkerTrial read = readC3d(directory / "dec.c3d");
  for (int f = 0; f < 6; ++f) {
    EXPECT_EQ(read.position(f, 0).x(), static_cast<double>(static_cast<float>(values[f])));
    EXPECT_EQ(read.position(f, 0).y(), -static_cast<double>(static_cast<float>(values[f])));
    EXPECT_EQ(read.position(f, 0).z(), 0.0);
  }
}

TEST(C3dReader, ReadsLabelsContinuedInLabels2) {
  const auto directory = scratchDirectory("c3d-labels2");
  const MarkerTrial trial = syntheticTrial(300, 4);
  writeC3d(trial, directory / "many.c3d");
  const std::string bytes = readFileBytes(directory / "many.c3d");
  const ParameterLocation labels = findParameter(bytes, "POINT", "LABELS");
  EXPECT_EQ(static_cast<unsigned char>(bytes[labels.dimensions + 2]), 255);  // 255 in LABELS
  const ParameterLocation labels2 = findParameter(bytes, "POINT", "LABELS2");
  EXPECT_EQ(static_cast<unsigned char>(bytes[labels2.dimensions + 2]), 45);
  const MarkerTrial read = readC3d(directory / "many.c3d");
  EXPECT_EQ(read.labels(), trial.labels());
  expectSameTrial(trial, read, 0.0);

  // Small groups: LABELS, LABELS2, LABELS3.
  C3dWriteOptions options;
  options.labelsPerGroup = 10;
  const MarkerTrial small = syntheticTrial(25, 3);
  writeC3d(small, directory / "groups.c3d", options);
  EXPECT_NO_THROW(findParameter(readFileBytes(directory / "groups.c3d"), "POINT", "LABELS3"));
  EXPECT_EQ(readC3d(directory / "groups.c3d").labels(), small.labels());
}

TEST(C3dReader, TrimsLabelPadding) {
  const auto directory = scratchDirectory("c3d-trim");
  MarkerTrial trial({"LongLabelName", "A"}, 2, 50.0);
  trial.setPosition(0, 0, Eigen::Vector3d(1, 2, 3));
  writeC3d(trial, directory / "t.c3d");
  std::string bytes = readFileBytes(directory / "t.c3d");
  const ParameterLocation labels = findParameter(bytes, "POINT", "LABELS");
  // The second label "A" is padded with spaces to the longest; some writers pad with NULs or
  // lead with a space.
  const std::size_t length = static_cast<unsigned char>(bytes[labels.dimensions + 1]);
  ASSERT_EQ(bytes.substr(labels.data + length, length), std::string("A").append(length - 1, ' '));
  bytes.replace(labels.data + length, 3, std::string(" A\0", 3));
  writeFileBytes(directory / "t.c3d", bytes);
  EXPECT_EQ(readC3d(directory / "t.c3d").labels(),
            (std::vector<std::string>{"LongLabelName", "A"}));
}

class C3dLongTrialTest : public ::testing::TestWithParam<bool> {};

TEST_P(C3dLongTrialTest, ReadsMoreThan65535Frames) {
  const bool trialFields = GetParam();
  const auto directory = scratchDirectory("c3d-long");
  const int frames = 70001;
  MarkerTrial trial({"A", "B"}, frames, 1000.0);
  trial.setFirstFrame(5);
  for (int f = 0; f < frames; ++f) {
    trial.setPosition(f, 0, Eigen::Vector3d(f % 1000, f / 1000, 1));
    if (f % 3) trial.setPosition(f, 1, Eigen::Vector3d(-1, -2, f % 4096));
  }
  C3dWriteOptions options;
  options.useTrialFieldsForLongTrials = trialFields;
  options.floatStorage = false;
  options.integerScale = 1.0;
  writeC3d(trial, directory / "long.c3d", options);
  const std::string bytes = readFileBytes(directory / "long.c3d");
  EXPECT_EQ(wordAt(bytes, 8), 65535);  // header's last frame saturates
  const MarkerTrial read = readC3d(directory / "long.c3d");
  EXPECT_EQ(read.frameCount(), frames);
  EXPECT_EQ(read.firstFrame(), 5);
  expectSameTrial(trial, read, 0.0);
  // Numbered from 0.
  trial.setFirstFrame(0);
  writeC3d(trial, directory / "zero.c3d", options);
  const MarkerTrial zero = readC3d(directory / "zero.c3d");
  EXPECT_EQ(zero.frameCount(), frames);
  EXPECT_EQ(zero.firstFrame(), 0);
}

INSTANTIATE_TEST_SUITE_P(TrialFieldsOrFloatFrames, C3dLongTrialTest, ::testing::Bool());

TEST(C3dReader, ReadsHeaderFrameNumbersAsUnsigned) {
  // 40000 frames (above 32767) fit the header's unsigned 16-bit words without TRIAL fields.
  const auto directory = scratchDirectory("c3d-unsigned");
  MarkerTrial trial({"A"}, 40000, 200.0);
  for (int f = 0; f < 40000; f += 2) trial.setPosition(f, 0, Eigen::Vector3d(f, 0, 0));
  writeC3d(trial, directory / "t.c3d");
  const std::string bytes = readFileBytes(directory / "t.c3d");
  EXPECT_EQ(wordAt(bytes, 8), 40000);
  EXPECT_THROW(findParameter(bytes, "TRIAL", "ACTUAL_END_FIELD"), std::runtime_error);
  const MarkerTrial read = readC3d(directory / "t.c3d");
  EXPECT_EQ(read.frameCount(), 40000);
  EXPECT_EQ(read.position(39998, 0).x(), 39998.0);
  EXPECT_TRUE(read.isMissing(39999, 0));
}

TEST(C3dReader, SkipsInterleavedAnalogSamples) {
  const auto directory = scratchDirectory("c3d-analog");
  const MarkerTrial trial = syntheticTrial(5, 50, 100.0);
  for (C3dProcessor processor : {C3dProcessor::kIntel, C3dProcessor::kDec, C3dProcessor::kMips}) {
    for (bool floatStorage : {true, false}) {
      C3dWriteOptions options;
      options.processor = processor;
      options.floatStorage = floatStorage;
      options.analogChannels = 6;
      options.analogSamplesPerFrame = 4;
      const auto file = directory / "analog.c3d";
      writeC3d(trial, file, options);
      const MarkerTrial read = readC3d(file);
      SCOPED_TRACE(std::string(processorName(processor)) + (floatStorage ? " float" : " int"));
      expectSameTrial(trial, read, floatStorage ? 0.0 : 0.02);
    }
  }
  // Without the analog channels the file is smaller by frames x 24 words.
  writeC3d(trial, directory / "plain.c3d");
  C3dWriteOptions analog;
  analog.analogChannels = 6;
  analog.analogSamplesPerFrame = 4;
  writeC3d(trial, directory / "analog.c3d", analog);
  EXPECT_GE(readFileBytes(directory / "analog.c3d").size(),
            readFileBytes(directory / "plain.c3d").size() + 50 * 24 * 4 - 512);
}

TEST(C3dReader, UsesAnalogParametersWhenTheHeaderCountIsWrong) {
  // 250 channels x 262 samples per frame = 65500 analog words per frame. When the header's
  // 16-bit count disagrees (it wraps above 65535), ANALOG:USED x ANALOG:RATE / POINT:RATE wins
  // if its layout fills the file.
  const auto directory = scratchDirectory("c3d-analog-wrap");
  const MarkerTrial trial = syntheticTrial(3, 4, 10.0);
  C3dWriteOptions options;
  options.analogChannels = 250;
  options.analogSamplesPerFrame = 262;  // 65500 words: still fits the writer's limit
  writeC3d(trial, directory / "a.c3d", options);
  expectSameTrial(trial, readC3d(directory / "a.c3d"), 0.0);
  // Corrupt the header count; the parameters still describe the layout.
  std::string bytes = readFileBytes(directory / "a.c3d");
  setWord(bytes, 4, 1234);
  writeFileBytes(directory / "b.c3d", bytes);
  expectSameTrial(trial, readC3d(directory / "b.c3d"), 0.0);
}

TEST(C3dReader, KeepsTheFirstFrameAndRate) {
  const auto directory = scratchDirectory("c3d-first");
  const MarkerTrial trial = syntheticTrial(3, 10, 69.9, 705);
  writeC3d(trial, directory / "t.c3d");
  const MarkerTrial read = readC3d(directory / "t.c3d");
  EXPECT_EQ(read.firstFrame(), 705);
  EXPECT_DOUBLE_EQ(read.rate(), static_cast<double>(static_cast<float>(69.9)));
  // A trial numbered from 0 (ezc3d's read_NOTworking2.c3d is one) keeps its numbering.
  const MarkerTrial fromZero = syntheticTrial(3, 10, 25.0, 0);
  writeC3d(fromZero, directory / "zero.c3d");
  const std::string bytes = readFileBytes(directory / "zero.c3d");
  EXPECT_EQ(wordAt(bytes, 6), 0);
  EXPECT_EQ(wordAt(bytes, 8), 9);
  const MarkerTrial readZero = readC3d(directory / "zero.c3d");
  EXPECT_EQ(readZero.firstFrame(), 0);
  expectSameTrial(fromZero, readZero, 0.0);
}

TEST(C3dWriter, FilledSamplesGetResidualZeroAndReadAsSeen) {
  const auto directory = scratchDirectory("c3d-filled");
  MarkerTrial trial({"A", "B"}, 3, 100.0);
  for (int f = 0; f < 3; ++f) {
    trial.setPosition(f, 0, Eigen::Vector3d(f, 1, 2));
    trial.setPosition(f, 1, Eigen::Vector3d(0, 0, 0));  // at the origin, filled
  }
  trial.setMissing(2, 0);
  C3dWriteOptions options;
  options.floatStorage = false;
  options.integerScale = 0.5;
  options.filledMask = {false, true, false, true, false, true};
  writeC3d(trial, directory / "t.c3d", options);
  const std::string bytes = readFileBytes(directory / "t.c3d");
  const std::size_t data = dataOffset(bytes);
  EXPECT_GT(static_cast<std::int16_t>(wordAt(bytes, data + 6)), 0);  // A, frame 0: measured
  EXPECT_EQ(wordAt(bytes, data + 14), 0);                            // B, frame 0: filled
  EXPECT_EQ(static_cast<std::int16_t>(wordAt(bytes, data + 16 + 6)), 0 + 1);
  EXPECT_LT(static_cast<std::int16_t>(wordAt(bytes, data + 32 + 6)), 0);  // A, frame 2: missing
  const MarkerTrial read = readC3d(directory / "t.c3d");
  EXPECT_FALSE(read.isMissing(0, 1));  // residual 0 at the origin is a seen sample
  EXPECT_EQ(read.position(0, 1), Eigen::Vector3d::Zero());
  EXPECT_TRUE(read.isMissing(2, 0));
  EXPECT_EQ(read.position(1, 0), Eigen::Vector3d(1, 1, 2));
}

TEST(C3dWriter, RefusesWhatC3dCannotHold) {
  const auto directory = scratchDirectory("c3d-refuse");
  expectInputError([](const auto& file) { writeC3d(MarkerTrial({"A"}, 0, 10.0), file); },
                   directory / "empty.c3d", ErrorKind::kInvalid, "no frames");
  MarkerTrial far({"A"}, 1, 10.0);
  far.setPosition(0, 0, Eigen::Vector3d(1e6, 0, 0));
  C3dWriteOptions options;
  options.floatStorage = false;
  options.integerScale = 1.0;
  expectInputError([&](const auto& file) { writeC3d(far, file, options); }, directory / "far.c3d",
                   ErrorKind::kUnsupported, "range of integer storage");
  C3dWriteOptions inches;
  inches.units = "in";
  expectInputError([&](const auto& file) { writeC3d(far, file, inches); }, directory / "in.c3d",
                   ErrorKind::kUnsupported, "units 'in'");
  EXPECT_FALSE(std::filesystem::exists(directory / "far.c3d"));
  MarkerTrial negative({"A"}, 2, 10.0);
  negative.setFirstFrame(-3);
  expectInputError([&](const auto& file) { writeC3d(negative, file); },
                   directory / "negative.c3d", ErrorKind::kUnsupported,
                   "first frame -3 is negative");
}

// Model outputs: Vicon Nexus lists a processed trial's angles, forces, moments, powers and
// modelled points in POINT:ANGLES, POINT:FORCES, ... and names those groups in POINT:TYPE_GROUPS
// (group, type pairs); ../shared/data/real/plugin-gait/Movement_trial.c3d has 82 such points
// among its 239.
TEST(C3dWriter, KeepsModelOutputsInTheirPointGroups) {
  const auto directory = scratchDirectory("c3d-outputs");
  MarkerTrial trial = syntheticTrial(4, 6, 100.0);
  trial.setLabel(1, "LKneeAngles");
  trial.setPointGroup(1, "ANGLES");
  trial.setLabel(3, "CentreOfMass");
  trial.setPointGroup(3, "MODELED_MARKERS");
  writeC3d(trial, directory / "t.c3d");
  const std::string bytes = readFileBytes(directory / "t.c3d");
  const ParameterLocation angles = findParameter(bytes, "POINT", "ANGLES");
  EXPECT_EQ(bytes.substr(angles.data, 11), "LKneeAngles");
  const ParameterLocation types = findParameter(bytes, "POINT", "TYPE_GROUPS");
  // Four strings of 15 characters (the longest, MODELED_MARKERS), in the order of the points.
  EXPECT_EQ(bytes.substr(types.data, 60),
            "ANGLES         ANGLE          MODELED_MARKERS"
            "MODELED_MARKER ");
  const MarkerTrial read = readC3d(directory / "t.c3d");
  expectSameTrial(trial, read, 0.0);
  EXPECT_EQ(read.pointGroup(0), "");
  EXPECT_EQ(read.pointGroup(1), "ANGLES");
  EXPECT_EQ(read.pointGroup(2), "");
  EXPECT_EQ(read.pointGroup(3), "MODELED_MARKERS");
  EXPECT_TRUE(read.isModelOutput(1));
  EXPECT_FALSE(read.isModelOutput(2));
  EXPECT_EQ(read.modelOutputCount(), 2);
  // A file whose TYPE_GROUPS names the point group's own LABELS does not make its markers model
  // outputs; the standard groups are read without TYPE_GROUPS.
  std::string hostile = bytes;
  hostile.replace(types.data, 6, "LABELS");
  hostile.replace(types.data + 30, 15, "SCALE          ");
  writeFileBytes(directory / "hostile.c3d", hostile);
  const MarkerTrial guarded = readC3d(directory / "hostile.c3d");
  EXPECT_EQ(guarded.modelOutputCount(), 2);
  EXPECT_EQ(guarded.pointGroup(1), "ANGLES");
  EXPECT_FALSE(guarded.isModelOutput(0));
  // A group name the writer cannot give (the point group's own parameter) is not written.
  MarkerTrial own = syntheticTrial(2, 3, 100.0);
  own.setPointGroup(0, "LABELS");
  writeC3d(own, directory / "own.c3d");
  EXPECT_EQ(readC3d(directory / "own.c3d").modelOutputCount(), 0);
  EXPECT_THROW(findParameter(readFileBytes(directory / "own.c3d"), "POINT", "TYPE_GROUPS"),
               std::runtime_error);
}

TEST(C3dReader, ReadsTrialsWithoutMarkers) {
  const auto directory = scratchDirectory("c3d-nomarkers");
  C3dWriteOptions options;
  options.analogChannels = 2;
  writeC3d(MarkerTrial({}, 12, 50.0), directory / "t.c3d", options);
  const MarkerTrial read = readC3d(directory / "t.c3d");
  EXPECT_EQ(read.markerCount(), 0);
  EXPECT_EQ(read.frameCount(), 12);
  EXPECT_EQ(read.missingFraction(), 0.0);
}

}  // namespace
