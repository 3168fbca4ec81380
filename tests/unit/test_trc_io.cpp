// TRC reader and writer, readTrial dispatch and atomic file writing.
#include <gtest/gtest.h>

#include "TestSupport.h"
#include "TrialFixtures.h"
#include "skelfit/core/Error.h"
#include "skelfit/core/TrialIO.h"

using namespace skelfit;
using namespace skelfit::test;

namespace {

std::string trcText(const std::string& units, const std::string& rows, int frames = 2,
                    int markers = 2) {
  std::string text(
      "PathFileType\t4\t(X/Y/Z)\tt.trc\n"
      "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame"
      "\tOrigNumFrames\n"
      "60.00\t60.00\t");
  text.append(std::to_string(frames)).append("\t").append(std::to_string(markers));
  text.append("\t").append(units).append("\t60.00\t1\t").append(std::to_string(frames));
  text.append("\nFrame#\tTime\tA\t\t\tB\t\t\n\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n\n").append(rows);
  return text;
}

TEST(TrcIO, RoundTripsExactly) {
  const auto directory = scratchDirectory("trc-roundtrip");
  MarkerTrial trial = syntheticTrial(9, 50, 120.0, 39);
  trial.setPosition(3, 2, Eigen::Vector3d(0.1, -1e-7, 123456.789012345));  // not float-exact
  writeTrc(trial, directory / "t.trc");
  const MarkerTrial read = readTrc(directory / "t.trc");
  EXPECT_EQ(read.labels(), trial.labels());
  EXPECT_EQ(read.frameCount(), 50);
  EXPECT_EQ(read.firstFrame(), 39);
  EXPECT_DOUBLE_EQ(read.rate(), 120.0);
  EXPECT_EQ(read.sourceUnits(), "mm");
  for (int f = 0; f < 50; ++f) {
    for (int m = 0; m < 9; ++m) {
      ASSERT_EQ(read.isMissing(f, m), trial.isMissing(f, m));
      if (!trial.isMissing(f, m)) {
        ASSERT_EQ(read.position(f, m), trial.position(f, m));
      }
    }
  }
  // The layout OpenSim expects: header lines, names every third column, blank line.
  const std::string text = readFileBytes(directory / "t.trc");
  EXPECT_EQ(text.rfind("PathFileType\t4\t(X/Y/Z)\tt.trc\n", 0), 0u);
  EXPECT_NE(text.find("\nFrame#\tTime\tM1\t\t\tM2\t\t\tM3"), std::string::npos);
  EXPECT_NE(text.find("\n\t\tX1\tY1\tZ1\tX2\tY2\tZ2"), std::string::npos);
  EXPECT_NE(text.find("\n120\t120\t50\t9\tmm\t120\t39\t50\n"), std::string::npos);
}

TEST(TrcIO, ReadsUnitsAndMissingFields) {
  const auto directory = scratchDirectory("trc-units");
  const std::string rows =
      "1\t0\t1.5\t2\t3\t\t\t\n"
      "2\t0.0167\tNaN\tNaN\tNaN\t0.25\t-0.5\t1\n";
  for (const auto& [units, factor] :
       std::vector<std::pair<std::string, double>>{{"mm", 1.0}, {"cm", 10.0}, {"m", 1000.0}}) {
    writeFileBytes(directory / "t.trc", trcText(units, rows));
    const MarkerTrial trial = readTrc(directory / "t.trc");
    EXPECT_EQ(trial.sourceUnits(), units);
    EXPECT_EQ(trial.labels(), (std::vector<std::string>{"A", "B"}));
    EXPECT_EQ(trial.position(0, 0), Eigen::Vector3d(1.5, 2, 3) * factor);
    EXPECT_TRUE(trial.isMissing(0, 1));  // blank fields
    EXPECT_TRUE(trial.isMissing(1, 0));  // NaN
    EXPECT_EQ(trial.position(1, 1), Eigen::Vector3d(0.25, -0.5, 1) * factor);
  }
  // Trailing fields left out entirely and Windows line ends.
  std::string crlf = trcText("mm", "1\t0\t1\t2\t3\n2\t0.1\t4\t5\t6\t7\t8\t9\n");
  std::string withCr;
  for (char c : crlf) {
    if (c == '\n') withCr += '\r';
    withCr += c;
  }
  writeFileBytes(directory / "crlf.trc", withCr);
  const MarkerTrial trial = readTrc(directory / "crlf.trc");
  EXPECT_TRUE(trial.isMissing(0, 1));
  EXPECT_EQ(trial.position(1, 1), Eigen::Vector3d(7, 8, 9));
}

TEST(TrcIO, RejectsBrokenFiles) {
  const auto directory = scratchDirectory("trc-broken");
  const auto check = [&](const std::string& name, const std::string& text, ErrorKind kind,
                         const std::string& problem) {
    SCOPED_TRACE(name);
    writeFileBytes(directory / name, text);
    expectInputError([](const auto& file) { readTrc(file); }, directory / name, kind, problem);
  };
  const std::string good = "1\t0\t1\t2\t3\t4\t5\t6\n2\t0.1\t1\t2\t3\t4\t5\t6\n";
  check("empty.trc", "", ErrorKind::kTruncated, "ends inside the TRC header");
  check("not.trc", "hello\n1\n2\n3\n4\n5\n", ErrorKind::kCorrupt, "PathFileType");
  check("fewer-rows.trc", trcText("mm", good, 3), ErrorKind::kTruncated,
        "NumFrames is 3 but the file has 2 data rows");
  check("more-rows.trc", trcText("mm", good, 1), ErrorKind::kCorrupt,
        "NumFrames is 1 but the file has 2 data rows");
  check("markers.trc", trcText("mm", good, 2, 5), ErrorKind::kCorrupt,
        "NumMarkers is 5 but the name row (line 4) names only 2 markers");
  check("text.trc", trcText("mm", "1\t0\t1\t2\t3\t4\tfive\t6\n2\t0.1\t1\t2\t3\t4\t5\t6\n"),
        ErrorKind::kCorrupt, "line 7: 'five' is not a number (marker 'B')");
  check("columns.trc", trcText("mm", "1\t0\t1\t2\t3\t4\t5\t6\t7\n2\t0.1\t1\t2\t3\t4\t5\t6\n"),
        ErrorKind::kCorrupt, "line 7 has more columns");
  check("frame.trc", trcText("mm", "x\t0\t1\t2\t3\t4\t5\t6\n2\t0.1\t1\t2\t3\t4\t5\t6\n"),
        ErrorKind::kCorrupt, "Frame# 'x' is not a number");
  check("no-frames.trc", trcText("mm", "", 0), ErrorKind::kInvalid, "no frames");
  check("units.trc", trcText("in", good), ErrorKind::kUnsupported, "Units 'in'");
  std::string zeroRate = trcText("mm", good);
  zeroRate.replace(zeroRate.find("60.00"), 5, "0.000");
  check("rate.trc", zeroRate, ErrorKind::kInvalid, "DataRate is 0.000");
  check("huge.trc", trcText("mm", good, 2000000000), ErrorKind::kCorrupt, "absurd NumFrames");
  expectInputError([](const auto& file) { readTrc(file); }, directory / "absent.trc",
                   ErrorKind::kIo, "cannot open");
}

TEST(TrcIO, RepeatedLabelsAreKeptAndMadeUniqueWithAWarning) {
  const auto directory = scratchDirectory("trc-duplicates");
  const std::string good = "1\t0\t1\t2\t3\t4\t5\t6\n2\t0.1\t1\t2\t3\t4\t5\t6\n";
  std::string text = trcText("mm", good);
  text.replace(text.find("\tB\t"), 3, "\tA\t");
  writeFileBytes(directory / "duplicate.trc", text);
  const MarkerTrial trial = readTrc(directory / "duplicate.trc");
  EXPECT_EQ(trial.labels(), (std::vector<std::string>{"A", "A_2"}));
  EXPECT_EQ(trial.warnings(),
            (std::vector<std::string>{"label 'A' repeats: marker 2 renamed 'A_2'"}));
  EXPECT_EQ(trial.position(1, 1), Eigen::Vector3d(4, 5, 6));
}

TEST(TrcIO, LabelsThatAreNotUtf8AreReadAsLatin1) {
  const auto directory = scratchDirectory("trc-latin1");
  const std::string good = "1\t0\t1\t2\t3\t4\t5\t6\n2\t0.1\t1\t2\t3\t4\t5\t6\n";
  std::string text = trcText("mm", good);
  text.replace(text.find("\tB\t"), 3, "\t\xC9paule\t");  // "Épaule" in Latin-1
  writeFileBytes(directory / "latin1.trc", text);
  const MarkerTrial trial = readTrc(directory / "latin1.trc");
  EXPECT_EQ(trial.labels(), (std::vector<std::string>{"A", "\xC3\x89paule"}));
  EXPECT_EQ(trial.warnings(),
            (std::vector<std::string>{"label 2 is not UTF-8: read as Latin-1 '\xC3\x89paule'"}));
  // Labels already in UTF-8 are kept as they are, without a warning.
  std::string utf8Text = trcText("mm", good);
  utf8Text.replace(utf8Text.find("\tB\t"), 3, "\t\xC3\x89t\t");
  writeFileBytes(directory / "utf8.trc", utf8Text);
  const MarkerTrial utf8 = readTrc(directory / "utf8.trc");
  EXPECT_EQ(utf8.labels(), (std::vector<std::string>{"A", "\xC3\x89t"}));
  EXPECT_TRUE(utf8.warnings().empty());
}

TEST(TrcIO, ReadsTheWritersOutputForAnEmptyTrial) {
  const auto directory = scratchDirectory("trc-nomarkers");
  writeTrc(MarkerTrial({}, 3, 30.0), directory / "t.trc");
  const MarkerTrial read = readTrc(directory / "t.trc");
  EXPECT_EQ(read.markerCount(), 0);
  EXPECT_EQ(read.frameCount(), 3);
  expectInputError([](const auto& file) { writeTrc(MarkerTrial({"A"}, 0, 30.0), file); },
                   directory / "none.trc", ErrorKind::kInvalid, "no frames");
  expectInputError([](const auto& file) { writeTrc(MarkerTrial({"A\tB"}, 1, 30.0), file); },
                   directory / "tab.trc", ErrorKind::kUnsupported, "contains a tab");
}

TEST(ReadTrial, DispatchesByExtensionThenContent) {
  const auto directory = scratchDirectory("read-trial");
  const MarkerTrial trial = syntheticTrial(3, 5);
  writeC3d(trial, directory / "a.C3D");
  writeTrc(trial, directory / "b.TRC");
  EXPECT_EQ(readTrial(directory / "a.C3D").labels(), trial.labels());
  EXPECT_EQ(readTrial(directory / "b.TRC").labels(), trial.labels());
  std::filesystem::copy_file(directory / "a.C3D", directory / "a.dat");
  std::filesystem::copy_file(directory / "b.TRC", directory / "b.txt");
  EXPECT_EQ(readTrial(directory / "a.dat").frameCount(), 5);
  EXPECT_EQ(readTrial(directory / "b.txt").frameCount(), 5);
  writeFileBytes(directory / "c.txt", "just some text\n");
  expectInputError([](const auto& file) { readTrial(file); }, directory / "c.txt",
                   ErrorKind::kUnsupported, "unrecognised file format");
  expectInputError([](const auto& file) { readTrial(file); }, directory / "d.bin", ErrorKind::kIo,
                   "cannot open");
  // A TRC named .c3d is read as C3D and rejected as such.
  std::filesystem::copy_file(directory / "b.TRC", directory / "wrong.c3d");
  expectInputError([](const auto& file) { readTrial(file); }, directory / "wrong.c3d",
                   ErrorKind::kCorrupt, "not a C3D file");
}

TEST(WriteFileAtomically, ReplacesTheFileAndLeavesNoTemporary) {
  const auto directory = scratchDirectory("atomic");
  const auto file = directory / "out.bin";
  writeFileAtomically(file, "first");
  writeFileAtomically(file, std::string("second\0with nul", 15));
  EXPECT_EQ(readFileBytes(file), std::string("second\0with nul", 15));
  int entries = 0;
  for (const auto& entry : std::filesystem::directory_iterator(directory)) {
    (void)entry;
    ++entries;
  }
  EXPECT_EQ(entries, 1);
}

TEST(WriteFileAtomically, FailureKeepsTheOldFileAndNamesTheFile) {
  const auto directory = scratchDirectory("atomic-fail");
  // The target is a non-empty directory: the rename fails after the data has been written.
  const auto target = directory / "target";
  std::filesystem::create_directories(target);
  writeFileBytes(target / "keep", "old");
  expectInputError([](const auto& file) { writeFileAtomically(file, "new"); }, target,
                   ErrorKind::kIo, "cannot replace the file");
  EXPECT_EQ(readFileBytes(target / "keep"), "old");
  int entries = 0;
  for (const auto& entry : std::filesystem::directory_iterator(directory)) {
    EXPECT_EQ(entry.path().filename(), "target");
    ++entries;
  }
  EXPECT_EQ(entries, 1);
  // A directory that does not exist.
  expectInputError([](const auto& file) { writeFileAtomically(file, "x"); },
                   directory / "missing" / "f.bin", ErrorKind::kIo, "temporary file");
  // Writers report through the same path.
  expectInputError([](const auto& file) { writeC3d(syntheticTrial(2, 2), file); },
                   directory / "missing" / "f.c3d", ErrorKind::kIo, "temporary file");
}

}  // namespace
