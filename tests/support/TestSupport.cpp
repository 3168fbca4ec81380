#include "TestSupport.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

extern char** environ;

namespace skelfit::test {

std::filesystem::path scratchDirectory(const std::string& name) {
  const std::filesystem::path directory =
      std::filesystem::temp_directory_path() /
      ("skelfit-test-" + std::to_string(::getpid()) + "-" + name);
  std::filesystem::remove_all(directory);
  std::filesystem::create_directories(directory);
  return directory;
}

std::filesystem::path testDataFile(const std::string& relative) {
  return std::filesystem::path(SKELFIT_TEST_DATA_DIR) / relative;
}

std::vector<std::string> splitLines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

std::vector<std::string> splitCells(const std::string& line) {
  std::vector<std::string> cells;
  std::string cell;
  std::istringstream in(line);
  while (std::getline(in, cell, ',')) cells.push_back(cell);
  if (!line.empty() && line.back() == ',') cells.push_back("");
  return cells;
}

std::string readFileBytes(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + file.string());
  std::ostringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

void writeFileBytes(const std::filesystem::path& file, const std::string& bytes) {
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  if (!out) throw std::runtime_error("cannot write " + file.string());
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

CommandResult runProgram(const std::string& program, const std::vector<std::string>& arguments) {
  const std::filesystem::path directory = scratchDirectory("run-" + std::to_string(rand()));
  const std::string outPath = (directory / "stdout").string();
  const std::string errPath = (directory / "stderr").string();

  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, outPath.c_str(), O_WRONLY | O_CREAT | O_TRUNC,
                                   0644);
  posix_spawn_file_actions_addopen(&actions, 2, errPath.c_str(), O_WRONLY | O_CREAT | O_TRUNC,
                                   0644);
  std::vector<std::string> storage;
  storage.push_back(program);
  storage.insert(storage.end(), arguments.begin(), arguments.end());
  std::vector<char*> argv;
  for (auto& s : storage) argv.push_back(s.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  const int spawned = posix_spawn(&pid, program.c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (spawned != 0) throw std::runtime_error("cannot start " + program);
  int status = 0;
  waitpid(pid, &status, 0);
  CommandResult result;
  result.exitCode = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  result.standardOutput = readFileBytes(outPath);
  result.standardError = readFileBytes(errPath);
  std::filesystem::remove_all(directory);
  return result;
}

CommandResult runSkelfit(const std::vector<std::string>& arguments) {
  return runProgram(SKELFIT_CLI_PATH, arguments);
}

std::vector<std::vector<Eigen::Vector3d>> readJointsCsv(const std::filesystem::path& file,
                                                        std::vector<std::string>* names) {
  const auto lines = splitLines(readFileBytes(file));
  const auto header = splitCells(lines.at(0));
  for (size_t c = 2; c < header.size(); c += 3) names->push_back(header[c].substr(0, header[c].size() - 2));
  std::vector<std::vector<Eigen::Vector3d>> joints;
  for (size_t l = 1; l < lines.size(); ++l) {
    const auto cells = splitCells(lines[l]);
    std::vector<Eigen::Vector3d> row(names->size(), Eigen::Vector3d::Constant(NAN));
    for (size_t j = 0; j < names->size(); ++j) {
      if (cells.at(2 + 3 * j).empty()) continue;
      for (int c = 0; c < 3; ++c) row[j][c] = std::stod(cells.at(2 + 3 * j + c));
    }
    joints.push_back(row);
  }
  return joints;
}

const std::vector<std::string>& limbBoneNames() {
  static const std::vector<std::string> names = {
      "LeftUpLeg-LeftLeg",   "RightUpLeg-RightLeg",   "LeftLeg-LeftFoot",
      "RightLeg-RightFoot",  "LeftArm-LeftForeArm",   "RightArm-RightForeArm",
      "LeftForeArm-LeftHand", "RightForeArm-RightHand"};
  return names;
}

const std::vector<std::string>& trunkJointNames() {
  static const std::vector<std::string> names = {"Spine", "Spine1",       "Neck",
                                                 "Head",  "LeftShoulder", "RightShoulder"};
  return names;
}

const std::vector<std::string>& evaluatedJointNames() {
  static const std::vector<std::string> names = {
      "LeftUpLeg", "RightUpLeg", "LeftLeg",      "RightLeg",     "LeftFoot", "RightFoot",
      "LeftArm",   "RightArm",   "LeftForeArm", "RightForeArm", "LeftHand", "RightHand"};
  return names;
}

FitDifference compareFitOutputs(const std::filesystem::path& reference,
                                const std::filesystem::path& other) {
  FitDifference out;
  const auto reportA = nlohmann::json::parse(readFileBytes(reference / "report.json"));
  const auto reportB = nlohmann::json::parse(readFileBytes(other / "report.json"));
  for (const std::string& bone : limbBoneNames()) {
    if (!reportA["bones"].contains(bone) || !reportB["bones"].contains(bone)) continue;
    const double d = reportB["bones"][bone].get<double>() - reportA["bones"][bone].get<double>();
    out.bones.emplace_back(bone, d);
    if (std::abs(d) > out.worstBone) {
      out.worstBone = std::abs(d);
      out.worstBoneName = bone;
    }
  }
  std::vector<std::string> namesA, namesB;
  const auto jointsA = readJointsCsv(reference / "joints.csv", &namesA);
  const auto jointsB = readJointsCsv(other / "joints.csv", &namesB);
  out.sameJointColumns = namesA == namesB;
  double sum = 0.0;
  for (const std::string& joint : evaluatedJointNames()) {
    const auto ia = std::find(namesA.begin(), namesA.end(), joint) - namesA.begin();
    const auto ib = std::find(namesB.begin(), namesB.end(), joint) - namesB.begin();
    if (ia == static_cast<long>(namesA.size()) || ib == static_cast<long>(namesB.size())) continue;
    double total = 0.0;
    int frames = 0;
    for (size_t f = 0; f < jointsA.size() && f < jointsB.size(); ++f) {
      const Eigen::Vector3d& pa = jointsA[f][ia];
      const Eigen::Vector3d& pb = jointsB[f][ib];
      if (!pa.allFinite() || !pb.allFinite()) continue;
      total += (pa - pb).norm();
      ++frames;
    }
    if (frames == 0) continue;
    const double mean = total / frames;
    out.joints.emplace_back(joint, mean);
    sum += mean;
    if (mean > out.worstJoint) {
      out.worstJoint = mean;
      out.worstJointName = joint;
    }
  }
  out.jointsMean = out.joints.empty() ? NAN : sum / out.joints.size();
  return out;
}

double jointTrackRms(const std::vector<std::vector<Eigen::Vector3d>>& joints, int column,
                     const std::vector<std::vector<Eigen::Vector3d>>& truth, int truthJoint,
                     int* frames) {
  double squares = 0.0;
  int known = 0;
  for (size_t f = 0; f < joints.size(); ++f) {
    if (!joints[f][column].allFinite()) continue;
    squares += (joints[f][column] - truth[f][truthJoint]).squaredNorm();
    ++known;
  }
  if (frames) *frames = known;
  return std::sqrt(squares / std::max(known, 1));
}

std::optional<double> parseWholeNumber(const std::string& text) {
  size_t used = 0;
  double value = 0.0;
  try {
    value = std::stod(text, &used);
  } catch (const std::exception&) {
    return std::nullopt;
  }
  if (used != text.size()) return std::nullopt;
  return value;
}

double parseNumberOption(const std::string& option, const std::string& text) {
  const std::optional<double> value = parseWholeNumber(text);
  if (!value) throw std::invalid_argument(option + ": not a number: '" + text + "'");
  return *value;
}

std::vector<double> parseNumberListOption(const std::string& option, const std::string& text) {
  std::vector<double> values;
  std::stringstream list(text);
  std::string item;
  while (std::getline(list, item, ',')) values.push_back(parseNumberOption(option, item));
  if (values.empty()) throw std::invalid_argument(option + ": no value given");
  return values;
}

}  // namespace skelfit::test
