#include "RealActors.h"

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>

#include "TestSupport.h"
#include "skelfit/core/Error.h"

namespace skelfit::test {
namespace {

/// A positive finite number, or an InputError naming the file and what was expected.
double positiveNumber(const std::string& text, const std::string& file, const std::string& what) {
  const std::optional<double> number = parseWholeNumber(text);
  const double value = number.value_or(0.0);
  if (!number || !std::isfinite(value) || !(value > 0.0)) {
    throw InputError(ErrorKind::kInvalid, file,
                     what + " is not a positive number: '" + text + "'");
  }
  return value;
}

}  // namespace

std::map<std::string, double> readAsfBoneLengths(const std::filesystem::path& path) {
  const std::string file = path.string();
  std::ifstream in(path);
  if (!in) throw InputError(ErrorKind::kIo, file, "cannot be read");
  enum class Section { kOther, kUnits, kBones };
  Section section = Section::kOther;
  bool sawBones = false, inBlock = false;
  double unit = 1.0;
  std::string name, length;
  int blockLine = 0, lineNumber = 0;
  std::map<std::string, double> raw;
  for (std::string line; std::getline(in, line);) {
    ++lineNumber;
    std::istringstream words(line);
    std::string key;
    if (!(words >> key) || key[0] == '#') continue;
    if (key[0] == ':') {
      if (inBlock) {
        throw InputError(ErrorKind::kInvalid, file,
                         "bone block of line " + std::to_string(blockLine) + " has no 'end'");
      }
      section = key == ":units" ? Section::kUnits : key == ":bonedata" ? Section::kBones
                                                                        : Section::kOther;
      sawBones = sawBones || section == Section::kBones;
      continue;
    }
    if (section == Section::kUnits && key == "length") {
      std::string value;
      words >> value;
      unit = positiveNumber(value, file, ":units length");
    } else if (section == Section::kBones) {
      if (key == "begin") {
        inBlock = true;
        blockLine = lineNumber;
        name.clear();
        length.clear();
      } else if (key == "end") {
        if (!inBlock) {
          throw InputError(ErrorKind::kInvalid, file,
                           "line " + std::to_string(lineNumber) + ": 'end' without 'begin'");
        }
        inBlock = false;
        const std::string where = "bone block of line " + std::to_string(blockLine);
        if (name.empty()) throw InputError(ErrorKind::kInvalid, file, where + " has no name");
        if (length.empty()) {
          throw InputError(ErrorKind::kInvalid, file, "bone " + name + " has no length");
        }
        if (raw.count(name)) throw InputError(ErrorKind::kInvalid, file, "bone " + name + " is named twice");
        raw[name] = positiveNumber(length, file, "the length of bone " + name);
      } else if (inBlock && key == "name") {
        words >> name;
      } else if (inBlock && key == "length") {
        words >> length;
      }
    }
  }
  if (inBlock) {
    throw InputError(ErrorKind::kInvalid, file,
                     "bone block of line " + std::to_string(blockLine) + " has no 'end'");
  }
  if (!sawBones) throw InputError(ErrorKind::kInvalid, file, "no :bonedata section");
  std::map<std::string, double> lengths;
  for (const auto& [bone, value] : raw) lengths[bone] = value * 25.4 / unit;
  return lengths;
}

MarkerTrial cutTrial(const MarkerTrial& trial, int begin, int end, int step,
                     const std::vector<std::string>& labels) {
  if (step < 1) throw std::invalid_argument("cut: the step must be at least 1");
  if (begin < 0 || end > trial.frameCount() || begin >= end) {
    throw std::invalid_argument("cut: frames " + std::to_string(begin) + " to " +
                                std::to_string(end) + " are not inside the trial's " +
                                std::to_string(trial.frameCount()));
  }
  std::vector<int> kept;
  if (labels.empty()) {
    for (int m = 0; m < trial.markerCount(); ++m) kept.push_back(m);
  } else {
    const std::set<std::string> wanted(labels.begin(), labels.end());
    for (const std::string& label : labels) {
      if (trial.markerIndex(label) < 0) throw std::invalid_argument("cut: no marker " + label);
    }
    for (int m = 0; m < trial.markerCount(); ++m) {
      if (wanted.count(trial.labels()[m])) kept.push_back(m);
    }
  }
  std::vector<std::string> keptLabels;
  for (int m : kept) keptLabels.push_back(trial.labels()[m]);
  const int frames = (end - begin + step - 1) / step;
  MarkerTrial out(keptLabels, frames, trial.rate() / step);
  out.setFirstFrame(trial.firstFrame() + begin);
  out.setSourceUnits(trial.sourceUnits());
  for (int f = 0; f < frames; ++f) {
    const int source = begin + f * step;
    for (size_t k = 0; k < kept.size(); ++k) {
      if (!trial.isMissing(source, kept[k])) {
        out.setPosition(f, static_cast<int>(k), trial.position(source, kept[k]));
      }
    }
  }
  return out;
}

MarkerTrial markerSetMarkersOnly(const MarkerTrial& trial, const MarkerSet& markerSet) {
  const MarkerMatch match = markerSet.match(trial.labels());
  std::vector<std::string> labels;
  for (int m = 0; m < trial.markerCount(); ++m) {
    if (match.entryOfMarker[m] >= 0) labels.push_back(trial.labels()[m]);
  }
  if (labels.empty()) {
    throw std::invalid_argument("no marker of the trial is in the marker set " + markerSet.name());
  }
  return cutTrial(trial, 0, trial.frameCount(), 1, labels);
}

const std::vector<NexusJointCentre>& nexusJointCentres() {
  static const std::vector<NexusJointCentre> centres = {
      {"LFEO", "LeftLeg"},      {"RFEO", "RightLeg"},      {"LTIO", "LeftFoot"},
      {"RTIO", "RightFoot"},    {"LHUO", "LeftForeArm"},   {"RHUO", "RightForeArm"},
      {"LRAO", "LeftHand"},     {"RRAO", "RightHand"}};
  return centres;
}

const std::vector<std::string>& nexusSegmentOrigins() {
  static const std::vector<std::string> origins = {
      "PELO", "LFEO", "LTIO", "LFOO", "LTOO", "RFEO", "RTIO", "RFOO", "RTOO", "HEDO", "LCLO",
      "RCLO", "TRXO", "LHUO", "LRAO", "LHNO", "RHUO", "RRAO", "RHNO"};
  return origins;
}

}  // namespace skelfit::test
