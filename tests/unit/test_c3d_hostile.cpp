// Hostile C3D files, made by corrupting written files byte-wise: each must raise an InputError
// of the right kind that names the file and the problem, without crashing or hanging.
#include <gtest/gtest.h>

#include <limits>
#include <random>

#include "TestSupport.h"
#include "TrialFixtures.h"
#include "skelfit/core/Error.h"
#include "skelfit/core/TrialIO.h"

using namespace skelfit;
using namespace skelfit::test;

namespace {

class C3dHostileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    directory_ = scratchDirectory("c3d-hostile");
    C3dWriteOptions options;
    options.analogChannels = 2;
    writeC3d(syntheticTrial(6, 40), directory_ / "good.c3d", options);
    good_ = readFileBytes(directory_ / "good.c3d");
    C3dWriteOptions integer;
    integer.floatStorage = false;
    writeC3d(syntheticTrial(6, 40), directory_ / "good-int.c3d", integer);
    goodInt_ = readFileBytes(directory_ / "good-int.c3d");
  }

  std::filesystem::path write(const std::string& name, const std::string& bytes) {
    const auto file = directory_ / name;
    writeFileBytes(file, bytes);
    return file;
  }

  void expectError(const std::string& name, const std::string& bytes, ErrorKind kind,
                   const std::string& problem) {
    SCOPED_TRACE(name);
    expectInputError([](const auto& file) { readC3d(file); }, write(name, bytes), kind, problem);
  }

  std::filesystem::path directory_;
  std::string good_;
  std::string goodInt_;
};

TEST_F(C3dHostileTest, TheUncorruptedFilesRead) {
  EXPECT_EQ(readC3d(write("a.c3d", good_)).frameCount(), 40);
  EXPECT_EQ(readC3d(write("b.c3d", goodInt_)).frameCount(), 40);
}

TEST_F(C3dHostileTest, Truncated) {
  expectError("empty.c3d", "", ErrorKind::kTruncated, "shorter than the 512-byte C3D header");
  expectError("short.c3d", good_.substr(0, 300), ErrorKind::kTruncated, "512-byte C3D header");
  expectError("header-only.c3d", good_.substr(0, 512), ErrorKind::kTruncated, "parameter section");
  expectError("inside-parameters.c3d", good_.substr(0, 600), ErrorKind::kTruncated,
              "parameter section runs past the end of the file");
  const std::size_t data = dataOffset(good_);
  expectError("no-data.c3d", good_.substr(0, data), ErrorKind::kTruncated,
              "starts beyond the end of the file");
  // Less than one frame of data (6 points and 2 analog channels: 26 floats, 104 bytes).
  expectError("inside-first-frame.c3d", good_.substr(0, data + 100), ErrorKind::kTruncated,
              "data section needs 40 frames of 104 bytes (6 points) but only 100 bytes follow");
}

TEST_F(C3dHostileTest, ADataSectionCutShortIsReadUpToItsLastWholeFrame) {
  const std::size_t data = dataOffset(good_);
  const MarkerTrial whole = readC3d(write("whole.c3d", good_));
  EXPECT_TRUE(whole.warnings().empty());
  const MarkerTrial cut = readC3d(write("inside-data.c3d", good_.substr(0, data + 1000)));
  ASSERT_EQ(cut.frameCount(), 9);  // 1000 bytes hold 9 frames of 104 bytes
  EXPECT_EQ(cut.warnings(), (std::vector<std::string>{
                                "data section holds 9 whole frames of the 40 announced; read 9 "
                                "frames"}));
  EXPECT_EQ(cut.labels(), whole.labels());
  for (int f = 0; f < 9; ++f) {
    for (int m = 0; m < whole.markerCount(); ++m) {
      ASSERT_EQ(cut.isMissing(f, m), whole.isMissing(f, m));
      if (!cut.isMissing(f, m)) {
        EXPECT_EQ(cut.position(f, m), whole.position(f, m));
      }
    }
  }
}

TEST_F(C3dHostileTest, EveryTruncationIsAnInputError) {
  for (std::size_t size = 0; size < good_.size(); size += 37) {
    const auto file = write("cut.c3d", good_.substr(0, size));
    try {
      const MarkerTrial trial = readC3d(file);
      // A cut in the data section reads its whole frames, with a warning when frames are lost.
      const std::size_t frames = (size - dataOffset(good_)) / 104;
      EXPECT_EQ(trial.frameCount(), static_cast<int>(std::min<std::size_t>(frames, 40)))
          << "cut at " << size;
      EXPECT_EQ(trial.warnings().size(), frames < 40 ? 1u : 0u) << "cut at " << size;
    } catch (const InputError& error) {
      EXPECT_EQ(error.file(), file.string());
      EXPECT_FALSE(error.problem().empty());
    }
  }
}

TEST_F(C3dHostileTest, BadParameterPointerAndProcessor) {
  std::string bytes = good_;
  bytes[0] = static_cast<char>(200);
  expectError("far-parameters.c3d", bytes, ErrorKind::kTruncated, "block 200");
  bytes = good_;
  bytes[0] = 0;
  expectError("zero-parameters.c3d", bytes, ErrorKind::kCorrupt, "parameter section at block 0");
  bytes = good_;
  bytes[512 + 3] = 90;
  expectError("processor.c3d", bytes, ErrorKind::kCorrupt, "unknown processor type 90");
  bytes = good_;
  bytes[1] = 0x12;
  expectError("key.c3d", bytes, ErrorKind::kCorrupt, "not a C3D file");
}

TEST_F(C3dHostileTest, BadDataStart) {
  std::string bytes = good_;
  setWord(bytes, 16, 60000);
  setWord(bytes, findParameter(bytes, "POINT", "DATA_START").data, 60000);
  expectError("far-data.c3d", bytes, ErrorKind::kTruncated,
              "data section (block 60000) starts beyond the end of the file");
  bytes = good_;
  setWord(bytes, 16, 1);
  setWord(bytes, findParameter(bytes, "POINT", "DATA_START").data, 0);
  expectError("data-block-1.c3d", bytes, ErrorKind::kCorrupt,
              "data section start is invalid (header block 1");
  bytes = good_;
  setWord(bytes, 16, static_cast<std::uint16_t>(wordAt(bytes, 16) + 1));
  expectError("data-contradiction.c3d", bytes, ErrorKind::kCorrupt, "contradicts POINT:DATA_START");
}

TEST_F(C3dHostileTest, AbsurdPointCount) {
  std::string bytes = good_;
  setWord(bytes, 2, 60000);
  setWord(bytes, findParameter(bytes, "POINT", "USED").data, 60000);
  expectError("points.c3d", bytes, ErrorKind::kTruncated, "(60000 points)");
  bytes = good_;
  setWord(bytes, findParameter(bytes, "POINT", "USED").data, 7);
  expectError("points-contradiction.c3d", bytes, ErrorKind::kCorrupt,
              "POINT:USED (7) contradicts the header's point count (6)");
}

TEST_F(C3dHostileTest, AbsurdFrameCounts) {
  std::string bytes = good_;
  setWord(bytes, 8, 65000);
  setWord(bytes, findParameter(bytes, "POINT", "FRAMES").data, 65000);
  // The 40 frames are read, not the zero padding of the last block after them.
  const MarkerTrial read = readC3d(write("frames.c3d", bytes));
  EXPECT_EQ(read.frameCount(), 40);
  EXPECT_EQ(read.warnings(), (std::vector<std::string>{
                                 "data section holds 40 whole frames of the 65000 announced; "
                                 "read 40 frames"}));
  bytes = good_;
  setWord(bytes, 6, 30);  // first frame after the last (40)
  setWord(bytes, 8, 20);
  ParameterLocation frames = findParameter(bytes, "POINT", "FRAMES");
  bytes[frames.entry + 1] = 9;  // move POINT:FRAMES to a group that does not exist
  expectError("backwards.c3d", bytes, ErrorKind::kCorrupt,
              "header's last frame (20) is before its first frame (30)");
  // TRIAL fields announcing a billion frames.
  MarkerTrial longTrial({"A"}, 65600, 100.0);
  writeC3d(longTrial, directory_ / "long.c3d");
  bytes = readFileBytes(directory_ / "long.c3d");
  setWord(bytes, findParameter(bytes, "TRIAL", "ACTUAL_END_FIELD").data + 2, 0x4000);
  const MarkerTrial longRead = readC3d(write("trial-fields.c3d", bytes));
  EXPECT_EQ(longRead.frameCount(), 65600);
  EXPECT_EQ(longRead.warnings(), (std::vector<std::string>{
                                     "data section holds 65600 whole frames of the 1073741888 "
                                     "announced; read 65600 frames"}));
  // A float POINT:FRAMES that is not finite.
  C3dWriteOptions floatFrames;
  floatFrames.useTrialFieldsForLongTrials = false;
  writeC3d(longTrial, directory_ / "long-float.c3d", floatFrames);
  bytes = readFileBytes(directory_ / "long-float.c3d");
  setFloat(bytes, findParameter(bytes, "POINT", "FRAMES").data,
           std::numeric_limits<float>::infinity());
  expectError("float-frames.c3d", bytes, ErrorKind::kCorrupt, "POINT:FRAMES is");
}

TEST_F(C3dHostileTest, ZeroFrames) {
  std::string bytes = good_;
  setWord(bytes, 8, 0);  // last frame 0 before first frame 1
  setWord(bytes, findParameter(bytes, "POINT", "FRAMES").data, 0);
  expectError("zero-frames.c3d", bytes, ErrorKind::kInvalid, "no frames");
  // The header alone saying last = first - 1.
  bytes = good_;
  setWord(bytes, 6, 10);
  setWord(bytes, 8, 9);
  bytes[findParameter(bytes, "POINT", "FRAMES").entry + 1] = 9;  // hide POINT:FRAMES
  expectError("zero-frames-header.c3d", bytes, ErrorKind::kInvalid, "no frames");
}

TEST_F(C3dHostileTest, DuplicateLabelsAreKeptAndMadeUnique) {
  MarkerTrial trial({"LASI", "RASI", "LASI", "", "LASI_2", "LASI"}, 3, 100.0);
  trial.setPosition(0, 2, Eigen::Vector3d(1, 2, 3));
  writeC3d(trial, directory_ / "dup.c3d");
  const MarkerTrial read = readC3d(directory_ / "dup.c3d");
  // The first free suffix: LASI_2 is taken by marker 5, so marker 3 becomes LASI_3.
  EXPECT_EQ(read.labels(),
            (std::vector<std::string>{"LASI", "RASI", "LASI_3", "", "LASI_2", "LASI_4"}));
  EXPECT_EQ(read.warnings(), (std::vector<std::string>{
                                 "label 'LASI' repeats: marker 3 renamed 'LASI_3'",
                                 "label 'LASI' repeats: marker 6 renamed 'LASI_4'"}));
  EXPECT_EQ(read.position(0, 2), Eigen::Vector3d(1, 2, 3));
  // The same by corrupting a written file: marker M2's label becomes M1.
  std::string bytes = good_;
  const ParameterLocation labels = findParameter(bytes, "POINT", "LABELS");
  const std::size_t length = static_cast<unsigned char>(bytes[labels.dimensions + 1]);
  ASSERT_EQ(bytes.substr(labels.data + length, 2), "M2");
  bytes[labels.data + length + 1] = '1';
  EXPECT_EQ(readC3d(write("dup-bytes.c3d", bytes)).warnings(),
            (std::vector<std::string>{"label 'M1' repeats: marker 2 renamed 'M1_2'"}));
}

TEST_F(C3dHostileTest, LabelsThatAreNotUtf8AreReadAsLatin1) {
  // "Épaule" and "Genou Gauche" with a Latin-1 byte, and a label already in UTF-8.
  MarkerTrial trial({"\xC9paule", "G\xE9nou", "\xC3\x89t"}, 2, 100.0);
  trial.setPosition(0, 0, Eigen::Vector3d(1, 2, 3));
  writeC3d(trial, directory_ / "latin1.c3d");
  const MarkerTrial read = readC3d(directory_ / "latin1.c3d");
  EXPECT_EQ(read.labels(),
            (std::vector<std::string>{"\xC3\x89paule", "G\xC3\xA9nou", "\xC3\x89t"}));
  EXPECT_EQ(read.warnings(), (std::vector<std::string>{
                                 "label 1 is not UTF-8: read as Latin-1 '\xC3\x89paule'",
                                 "label 2 is not UTF-8: read as Latin-1 'G\xC3\xA9nou'"}));
  // Empty labels may repeat.
  MarkerTrial unnamed({"", "", "A"}, 2, 100.0);
  writeC3d(unnamed, directory_ / "unnamed.c3d");
  EXPECT_EQ(readC3d(directory_ / "unnamed.c3d").markerCount(), 3);
}

TEST_F(C3dHostileTest, NonFiniteCoordinatesAreMissingSamples) {
  std::string bytes = good_;
  const std::size_t data = dataOffset(bytes);
  const MarkerTrial original = readC3d(write("orig.c3d", good_));
  ASSERT_FALSE(original.isMissing(0, 1));
  ASSERT_FALSE(original.isMissing(0, 2));
  // Frame 0: marker 1 x = NaN, marker 2 z = +inf (float storage: 16 bytes per point).
  setFloat(bytes, data + 16 * 1, std::numeric_limits<float>::quiet_NaN());
  setFloat(bytes, data + 16 * 2 + 8, std::numeric_limits<float>::infinity());
  const MarkerTrial read = readC3d(write("nan.c3d", bytes));
  EXPECT_TRUE(read.isMissing(0, 1));
  EXPECT_TRUE(read.isMissing(0, 2));
  EXPECT_TRUE(read.position(0, 1).array().isNaN().all());
  for (int m = 3; m < 6; ++m) {
    EXPECT_EQ(read.isMissing(0, m), original.isMissing(0, m));
    if (!read.isMissing(0, m)) {
      EXPECT_EQ(read.position(0, m), original.position(0, m));
    }
  }
  EXPECT_GT(read.missingFraction(), original.missingFraction());
}

TEST_F(C3dHostileTest, NonFiniteOrZeroScaleAndRate) {
  std::string bytes = good_;
  setFloat(bytes, findParameter(bytes, "POINT", "RATE").data,
           std::numeric_limits<float>::quiet_NaN());
  expectError("nan-rate.c3d", bytes, ErrorKind::kInvalid, "POINT:RATE");
  bytes = good_;
  setFloat(bytes, findParameter(bytes, "POINT", "RATE").data, -50.0f);
  expectError("negative-rate.c3d", bytes, ErrorKind::kInvalid, "POINT:RATE");
  bytes = goodInt_;
  setFloat(bytes, findParameter(bytes, "POINT", "SCALE").data, 0.0f);
  expectError("zero-scale.c3d", bytes, ErrorKind::kCorrupt, "POINT:SCALE is 0");
  bytes = goodInt_;
  setFloat(bytes, findParameter(bytes, "POINT", "SCALE").data,
           std::numeric_limits<float>::infinity());
  expectError("inf-scale.c3d", bytes, ErrorKind::kCorrupt, "POINT:SCALE");
}

TEST_F(C3dHostileTest, BrokenParameterEntries) {
  std::string bytes = good_;
  ParameterLocation labels = findParameter(bytes, "POINT", "LABELS");
  bytes[labels.dimensions + 1] = static_cast<char>(255);  // 255 x n characters: more than held
  bytes[labels.dimensions + 2] = static_cast<char>(255);
  expectError("labels-size.c3d", bytes, ErrorKind::kCorrupt,
              "parameter 'LABELS' announces more data than its entry holds");
  bytes = good_;
  ParameterLocation used = findParameter(bytes, "POINT", "USED");
  setWord(bytes, used.offset, static_cast<std::uint16_t>(-20));
  expectError("backwards-offset.c3d", bytes, ErrorKind::kCorrupt, "negative offset");
  bytes = good_;
  setWord(bytes, used.offset, 32000);
  // The offset points past the end of the file, but the entry's own size leads to a valid
  // entry: the reader recovers (as it must for the c3d.org SGI samples).
  EXPECT_EQ(readC3d(write("recovered-offset.c3d", bytes)).frameCount(), 40);
  // When the entry after it is garbage too, the offset is an error.
  const std::size_t following = used.offset + wordAt(good_, used.offset);
  bytes[following + 2] = '!';
  expectError("offset-past-end.c3d", bytes, ErrorKind::kTruncated,
              "parameter entry 'USED' points past the end of the file");
}

TEST_F(C3dHostileTest, UnsupportedUnits) {
  std::string bytes = good_;
  ParameterLocation units = findParameter(bytes, "POINT", "UNITS");
  bytes[units.data] = 'i';
  bytes[units.data + 1] = 'n';
  expectError("inches.c3d", bytes, ErrorKind::kUnsupported, "POINT:UNITS 'in'");
}

TEST_F(C3dHostileTest, RandomCorruptionNeverCrashes) {
  // Overwrites random bytes of the header and parameter section (and a few in the data): every
  // result is a trial or an InputError, never another exception, a crash or a hang.
  std::mt19937 random(12345);
  const std::size_t data = dataOffset(good_);
  int errors = 0;
  for (int round = 0; round < 1500; ++round) {
    std::string bytes = round % 2 ? good_ : goodInt_;
    const int changes = 1 + static_cast<int>(random() % 4);
    for (int c = 0; c < changes; ++c) {
      const std::size_t at = random() % (c == 3 ? bytes.size() : data);
      bytes[at] = static_cast<char>(random() & 0xFF);
    }
    if (round % 7 == 0) bytes.resize(random() % bytes.size());
    const auto file = write("fuzz.c3d", bytes);
    try {
      const MarkerTrial trial = readC3d(file);
      EXPECT_GT(trial.frameCount(), 0);
    } catch (const InputError& error) {
      ++errors;
      EXPECT_EQ(error.file(), file.string());
    }
  }
  EXPECT_GT(errors, 100);
}

TEST(C3dReaderErrors, MissingFile) {
  const auto directory = scratchDirectory("c3d-missing");
  expectInputError([](const auto& file) { readC3d(file); }, directory / "absent.c3d",
                   ErrorKind::kIo, "cannot open");
  expectInputError([](const auto& file) { readC3d(file); }, directory, ErrorKind::kIo, "directory");
}

}  // namespace
