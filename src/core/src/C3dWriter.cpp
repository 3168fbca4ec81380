// C3D writer: header, parameter section (POINT, ANALOG and, for long trials, TRIAL groups) and
// point data with optional interleaved zero analog channels, in any processor format.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "C3dFormat.h"
#include "skelfit/core/Error.h"
#include "skelfit/core/TrialIO.h"

namespace skelfit {

namespace {

using detail::C3dCodec;
using detail::isPointOutputGroupName;
using detail::kC3dBlockSize;

/// Builds the parameter section entries.
class ParameterWriter {
 public:
  ParameterWriter(const C3dCodec& codec, std::string file)
      : codec_(codec), file_(std::move(file)) {}

  void group(int id, const std::string& name, const std::string& description) {
    std::string body;
    body.push_back(static_cast<char>(description.size()));
    body += description;
    entry(-id, name, body);
  }

  void int16s(int group, const std::string& name, const std::vector<std::int16_t>& values,
              bool scalar = false) {
    std::string data;
    for (std::int16_t v : values) codec_.putI16(data, v);
    parameter(group, name, 2, scalar ? std::vector<int>{} : std::vector<int>{int(values.size())},
              data);
  }

  void floats(int group, const std::string& name, const std::vector<float>& values,
              bool scalar = false) {
    std::string data;
    for (float v : values) codec_.putF32(data, v);
    parameter(group, name, 4, scalar ? std::vector<int>{} : std::vector<int>{int(values.size())},
              data);
  }

  /// A character parameter: one string (dimension [length]) or an array [length, count].
  void strings(int group, const std::string& name, const std::vector<std::string>& values,
               bool single = false) {
    std::size_t length = 1;
    for (const std::string& v : values) length = std::max(length, v.size());
    std::string data;
    for (const std::string& v : values) data += v + std::string(length - v.size(), ' ');
    std::vector<int> dimensions{static_cast<int>(length)};
    if (!single) dimensions.push_back(static_cast<int>(values.size()));
    parameter(group, name, -1, dimensions, data);
  }

  /// The finished section, padded to whole blocks, with its 4-byte header.
  std::string finish(int* blockCount) {
    // The last entry's offset is 0.
    if (lastOffsetPosition_ != std::string::npos) {
      section_[lastOffsetPosition_] = 0;
      section_[lastOffsetPosition_ + 1] = 0;
    }
    std::string out;
    out.push_back(1);
    out.push_back(0x50);
    out.push_back(0);  // block count, set below
    out.push_back(static_cast<char>(static_cast<int>(codec_.processor())));
    out += section_;
    out.append(2, '\0');  // an empty name ends the section even for readers ignoring offsets
    const std::size_t blocks = (out.size() + kC3dBlockSize - 1) / kC3dBlockSize;
    out.resize(blocks * kC3dBlockSize, '\0');
    out[2] = static_cast<char>(blocks);
    *blockCount = static_cast<int>(blocks);
    return out;
  }

 private:
  void parameter(int group, const std::string& name, int type, const std::vector<int>& dimensions,
                 const std::string& data) {
    std::string body;
    body.push_back(static_cast<char>(type));
    body.push_back(static_cast<char>(dimensions.size()));
    for (int d : dimensions) body.push_back(static_cast<char>(d));
    body += data;
    body.push_back(0);  // no description
    entry(group, name, body);
  }

  void entry(int id, const std::string& name, const std::string& body) {
    if (body.size() + 2 > 32767) {
      throw InputError(ErrorKind::kUnsupported, file_,
                       "parameter " + name + " exceeds the 32767-byte entry limit");
    }
    section_.push_back(static_cast<char>(name.size()));
    section_.push_back(static_cast<char>(static_cast<std::int8_t>(id)));
    section_ += name;
    lastOffsetPosition_ = section_.size();
    codec_.putU16(section_, static_cast<std::uint16_t>(body.size() + 2));
    section_ += body;
  }

  const C3dCodec& codec_;
  std::string file_;
  std::string section_;
  std::size_t lastOffsetPosition_ = std::string::npos;
};

double unitsPerMillimetre(const std::string& units, const std::string& file) {
  if (units == "mm") return 1.0;
  if (units == "cm") return 0.1;
  if (units == "m") return 0.001;
  throw InputError(ErrorKind::kUnsupported, file, "units '" + units + "' are not mm, cm or m");
}

}  // namespace

void writeC3d(const MarkerTrial& trial, const std::filesystem::path& file,
              const C3dWriteOptions& options) {
  const std::string name = file.string();
  const auto refuse = [&](const std::string& problem) {
    throw InputError(ErrorKind::kUnsupported, name, problem);
  };
  const int points = trial.markerCount();
  const int frames = trial.frameCount();
  if (frames < 1) throw InputError(ErrorKind::kInvalid, name, "no frames to write");
  if (points > 65535) refuse("more than 65535 markers");
  if (!(trial.rate() > 0.0) || !std::isfinite(trial.rate())) {
    throw InputError(ErrorKind::kInvalid, name, "rate is not positive");
  }
  if (options.labelsPerGroup < 1 || options.labelsPerGroup > 255) {
    refuse("labelsPerGroup must be 1..255");
  }
  if (options.analogChannels < 0 || options.analogChannels > 255 ||
      options.analogSamplesPerFrame < 1 ||
      options.analogChannels * options.analogSamplesPerFrame > 65535) {
    refuse("analog channels must be 0..255 with 1 or more samples per frame");
  }
  if (!options.filledMask.empty() &&
      options.filledMask.size() != static_cast<std::size_t>(frames) * points) {
    throw InputError(ErrorKind::kInvalid, name, "filledMask size is not frames x markers");
  }
  for (const std::string& label : trial.labels()) {
    if (label.size() > 255) refuse("label '" + label.substr(0, 32) + "...' exceeds 255 chars");
  }
  // Frame numbers start at 1 by the format's convention, but trials numbered from 0 exist (ezc3d's
  // read_NOTworking2.c3d) and the header's unsigned word holds 0 as well: a fit of such a trial
  // keeps its numbering. Negative numbers have no representation.
  if (trial.firstFrame() < 0) {
    refuse("first frame " + std::to_string(trial.firstFrame()) + " is negative");
  }

  const C3dCodec codec(options.processor);
  const double toUnits = unitsPerMillimetre(options.units, name);

  // Integer scale (file units per integer step).
  double scale = -1.0;
  if (!options.floatStorage) {
    if (options.integerScale > 0) {
      scale = options.integerScale * toUnits;
    } else {
      double largest = 0.0;
      for (int f = 0; f < frames; ++f) {
        for (int m = 0; m < points; ++m) {
          if (!trial.isMissing(f, m)) {
            largest = std::max(largest, trial.position(f, m).cwiseAbs().maxCoeff() * toUnits);
          }
        }
      }
      // Not finer than 1e-6 mm, so that the float scale never underflows.
      scale = std::max(largest / 32000.0, 1e-6 * toUnits);
    }
    // The scale is stored as a float: quantise with the value readers will see.
    scale = static_cast<float>(scale);
  }
  const bool floatStorage = options.floatStorage;

  // Frame numbering: long trials (last frame above 65535) use TRIAL fields or a float
  // POINT:FRAMES; the header keeps what fits in 16 bits.
  const std::uint64_t first = static_cast<std::uint64_t>(trial.firstFrame());
  const std::uint64_t last = first + static_cast<std::uint64_t>(frames) - 1;
  const bool longTrial = last > 65535;
  if (first > 65535 && !options.useTrialFieldsForLongTrials) {
    refuse("first frame above 65535 needs TRIAL fields");
  }

  const int analogWords = options.analogChannels * options.analogSamplesPerFrame;
  const float rate = static_cast<float>(trial.rate());

  // Parameter section; DATA_START depends on its size, so it is built twice when needed.
  std::string parameters;
  int parameterBlocks = 0;
  int dataStart = 0;
  for (int attempt = 0; attempt < 3; ++attempt) {
    ParameterWriter writer(codec, name);
    writer.group(1, "POINT", "3-D point parameters");
    writer.int16s(1, "USED", {static_cast<std::int16_t>(static_cast<std::uint16_t>(points))}, true);
    writer.floats(1, "SCALE", {static_cast<float>(scale)}, true);
    writer.floats(1, "RATE", {rate}, true);
    writer.int16s(1, "DATA_START", {static_cast<std::int16_t>(dataStart)}, true);
    if (longTrial && !options.useTrialFieldsForLongTrials) {
      writer.floats(1, "FRAMES", {static_cast<float>(frames)}, true);
    } else {
      const std::uint16_t framesWord = static_cast<std::uint16_t>(std::min(frames, 65535));
      writer.int16s(1, "FRAMES", {static_cast<std::int16_t>(framesWord)}, true);
    }
    writer.strings(1, "UNITS", {options.units}, true);
    const std::vector<std::string>& labels = trial.labels();
    const std::size_t perGroup = static_cast<std::size_t>(options.labelsPerGroup);
    for (std::size_t begin = 0, group = 1; begin < labels.size() || group == 1;
         begin += perGroup, ++group) {
      const std::size_t end = std::min(labels.size(), begin + perGroup);
      std::vector<std::string> slice(labels.begin() + static_cast<std::ptrdiff_t>(begin),
                                     labels.begin() + static_cast<std::ptrdiff_t>(end));
      writer.strings(1, group == 1 ? "LABELS" : "LABELS" + std::to_string(group), slice);
      if (labels.empty()) break;
    }
    // Model outputs stay listed in their groups (POINT:ANGLES, POINT:MODELED_MARKERS, ...), which
    // POINT:TYPE_GROUPS names with their types as Vicon Nexus does ("ANGLES", "ANGLE"), so that
    // a converted trial's angles and forces are not read back as markers.
    std::vector<std::string> groupOrder;
    std::map<std::string, std::vector<std::string>> listed;
    for (int m = 0; m < points; ++m) {
      const std::string& group = trial.pointGroup(m);
      if (!isPointOutputGroupName(group)) continue;
      if (listed.find(group) == listed.end()) groupOrder.push_back(group);
      // A parameter's dimension is one byte: at most 255 labels per group.
      if (listed[group].size() < 255) listed[group].push_back(labels[m]);
    }
    std::vector<std::string> typeGroups;
    for (const std::string& group : groupOrder) {
      writer.strings(1, group, listed[group]);
      typeGroups.push_back(group);
      const bool plural = group.size() > 1 && group.back() == 'S';
      typeGroups.push_back(plural ? group.substr(0, group.size() - 1) : group);
    }
    if (!typeGroups.empty()) writer.strings(1, "TYPE_GROUPS", typeGroups);

    writer.group(2, "ANALOG", "analog data parameters");
    writer.int16s(2, "USED", {static_cast<std::int16_t>(options.analogChannels)}, true);
    writer.floats(2, "RATE", {rate * static_cast<float>(options.analogSamplesPerFrame)}, true);
    writer.floats(2, "GEN_SCALE", {1.0f}, true);
    if (options.analogChannels > 0) {
      std::vector<std::string> analogLabels;
      for (int c = 0; c < options.analogChannels; ++c) {
        analogLabels.push_back(std::string("A").append(std::to_string(c + 1)));
      }
      writer.strings(2, "LABELS", analogLabels);
      writer.floats(2, "SCALE", std::vector<float>(options.analogChannels, 1.0f));
      writer.int16s(2, "OFFSET", std::vector<std::int16_t>(options.analogChannels, 0));
      writer.strings(2, "UNITS", std::vector<std::string>(options.analogChannels, "V"));
    }

    if (longTrial && options.useTrialFieldsForLongTrials) {
      const auto words = [](std::uint64_t value) {
        return std::vector<std::int16_t>{static_cast<std::int16_t>(value & 0xFFFF),
                                         static_cast<std::int16_t>((value >> 16) & 0xFFFF)};
      };
      writer.group(3, "TRIAL", "trial parameters");
      writer.int16s(3, "ACTUAL_START_FIELD", words(first));
      writer.int16s(3, "ACTUAL_END_FIELD", words(last));
    }
    parameters = writer.finish(&parameterBlocks);
    if (parameterBlocks > 255) refuse("parameter section exceeds 255 blocks");
    const int wanted = 2 + parameterBlocks;
    if (wanted == dataStart) break;
    dataStart = wanted;
  }

  // Header (block 1).
  std::string header;
  header.push_back(2);  // parameter section at block 2
  header.push_back(0x50);
  codec.putU16(header, static_cast<std::uint16_t>(points));
  codec.putU16(header, static_cast<std::uint16_t>(analogWords));
  const std::uint16_t headerFirst =
      static_cast<std::uint16_t>(std::min<std::uint64_t>(first, 65535));
  const std::uint16_t headerLast = static_cast<std::uint16_t>(std::min<std::uint64_t>(last, 65535));
  codec.putU16(header, headerFirst);
  codec.putU16(header, headerLast);
  codec.putU16(header, 0);  // maximum interpolation gap
  codec.putF32(header, static_cast<float>(scale));
  codec.putU16(header, static_cast<std::uint16_t>(dataStart));
  codec.putU16(header, static_cast<std::uint16_t>(options.analogSamplesPerFrame));
  codec.putF32(header, rate);
  header.resize(kC3dBlockSize, '\0');

  // Data.
  std::string data;
  const std::size_t wordSize = floatStorage ? 4 : 2;
  data.reserve(static_cast<std::size_t>(frames) * (points * 4 + analogWords) * wordSize);
  for (int f = 0; f < frames; ++f) {
    for (int m = 0; m < points; ++m) {
      const bool missing = trial.isMissing(f, m);
      const bool filled = !options.filledMask.empty() &&
                          options.filledMask[static_cast<std::size_t>(f) * points + m];
      const Eigen::Vector3d p = missing ? Eigen::Vector3d::Zero() : trial.position(f, m);
      const int residual = missing ? -1 : (filled ? 0 : 1);
      if (floatStorage) {
        for (int k = 0; k < 3; ++k) codec.putF32(data, static_cast<float>(p[k] * toUnits));
        codec.putF32(data, static_cast<float>(residual));
      } else {
        for (int k = 0; k < 3; ++k) {
          const double steps = std::round(p[k] * toUnits / scale);
          if (std::fabs(steps) > 32767) {
            refuse("marker '" + trial.labels()[m] + "' at frame " + std::to_string(f) +
                   " exceeds the range of integer storage at this scale");
          }
          codec.putI16(data, static_cast<std::int16_t>(steps));
        }
        codec.putI16(data, static_cast<std::int16_t>(residual));
      }
    }
    for (int a = 0; a < analogWords; ++a) {
      if (floatStorage) {
        codec.putF32(data, 0.0f);
      } else {
        codec.putI16(data, 0);
      }
    }
  }
  const std::size_t padded = (data.size() + kC3dBlockSize - 1) / kC3dBlockSize * kC3dBlockSize;
  data.resize(padded, '\0');

  writeFileAtomically(file, header + parameters + data);
}

}  // namespace skelfit
