#pragma once
// Small helpers shared by the tests: scratch directories and running the CLI as a process.

#include <Eigen/Core>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace skelfit::test {

/// A fresh, empty directory under the build tree's scratch area (removed and recreated).
std::filesystem::path scratchDirectory(const std::string& name);

/// Path of a file in tests/data.
std::filesystem::path testDataFile(const std::string& relative);

struct CommandResult {
  int exitCode = -1;
  std::string standardOutput;
  std::string standardError;
};

/// Runs a program with arguments (no shell), capturing stdout and stderr.
CommandResult runProgram(const std::string& program, const std::vector<std::string>& arguments);
/// Runs the skelfit CLI built with the tests.
CommandResult runSkelfit(const std::vector<std::string>& arguments);

/// Lines of a text (without their line ends).
std::vector<std::string> splitLines(const std::string& text);
/// Comma-separated cells of one line; a trailing comma gives a trailing empty cell.
std::vector<std::string> splitCells(const std::string& line);

/// joints.csv (of `skelfit fit` or `skelfit solve`) as [frame][joint], NaN for empty cells;
/// `names` receives the header's joint names.
std::vector<std::vector<Eigen::Vector3d>> readJointsCsv(const std::filesystem::path& file,
                                                        std::vector<std::string>* names);
/// RMS distance (mm) of joint `column` of per-frame joints ([frame][joint], as readJointsCsv gives
/// them) from joint `truthJoint` of a truth's per-frame joints, over the frames where the former
/// is known (none: 0); `frames` (may be null) receives how many those were.
double jointTrackRms(const std::vector<std::vector<Eigen::Vector3d>>& joints, int column,
                     const std::vector<std::vector<Eigen::Vector3d>>& truth, int truthJoint,
                     int* frames = nullptr);

/// The eight limb bones as report.json names them (parent-child), and the evaluated joints: hips,
/// knees, ankles, gleno-humeral joints, elbows and wrists (the humanoid template's names).
const std::vector<std::string>& limbBoneNames();
const std::vector<std::string>& evaluatedJointNames();
/// The joints of the trunk and the shoulder girdle whose placement the zoo varies or which
/// follow from it: the lumbar pivot (Spine), the thoracic joint (Spine1), the neck, the head's
/// joint and the sternoclavicular joints (LeftShoulder, RightShoulder). Fewer markers place
/// them than the limbs' joints; the accuracy tool reports them beside the evaluated joints.
const std::vector<std::string>& trunkJointNames();

/// How far one `skelfit fit` output directory lies from another of the same trial (a faulted
/// trial's fit against the intact one's).
struct FitDifference {
  /// Per limb bone in both report.json files: other - reference, mm.
  std::vector<std::pair<std::string, double>> bones;
  /// Per evaluated joint in both joints.csv files and placed by both in some frame: the mean
  /// distance over those frames, mm.
  std::vector<std::pair<std::string, double>> joints;
  /// Whether the two joints.csv files have the same columns.
  bool sameJointColumns = false;
  /// The largest |bone difference| and the bone (0 and "" when none).
  double worstBone = 0.0;
  std::string worstBoneName;
  /// The mean over `joints` (NaN when none), the largest and its joint.
  double jointsMean = 0.0;
  double worstJoint = 0.0;
  std::string worstJointName;
};
FitDifference compareFitOutputs(const std::filesystem::path& reference,
                                const std::filesystem::path& other);

/// Reads a whole file as bytes.
std::string readFileBytes(const std::filesystem::path& file);
/// Writes bytes to a file (plain write, for test fixtures).
void writeFileBytes(const std::filesystem::path& file, const std::string& bytes);

/// A test tool's numeric option value: the whole text must be a number, else
/// std::invalid_argument("OPTION: not a number: 'TEXT'").
double parseNumberOption(const std::string& option, const std::string& text);
/// `text` read whole as a number (std::stod), or none when it is not one or has a tail.
std::optional<double> parseWholeNumber(const std::string& text);

/// A test tool's comma-separated list of numbers ("1,2,2,4"), each parsed as parseNumberOption;
/// std::invalid_argument("OPTION: no value given") when empty.
std::vector<double> parseNumberListOption(const std::string& option, const std::string& text);

}  // namespace skelfit::test
