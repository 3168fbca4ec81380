// C3D point-data reader. See TrialIO.h for the decisions on missing samples, frame counts and
// analog interleaving; every check below raises an InputError naming the file and the problem.

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <unordered_set>
#include <vector>

#include "C3dFormat.h"
#include "TrialLabels.h"
#include "skelfit/core/Error.h"
#include "skelfit/core/TrialIO.h"

namespace skelfit {

namespace {

using detail::C3dCodec;
using detail::isPointOutputGroupName;
using detail::kC3dBlockSize;
using detail::repairLabels;

/// One parameter of the parameter section, pointing into the file bytes.
struct Parameter {
  int type = 0;                 // -1 char, 1 byte, 2 int16, 4 float
  std::vector<int> dimensions;  // empty for a scalar
  const unsigned char* data = nullptr;
  std::size_t elementCount = 0;
};

std::string upper(std::string text) {
  for (char& c : text) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return text;
}

std::string lower(std::string text) {
  for (char& c : text) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return text;
}

/// Removes padding (spaces and NULs) from both ends.
std::string trimPadding(const std::string& text) {
  const auto isPad = [](char c) { return c == ' ' || c == '\0' || c == '\t'; };
  std::size_t begin = 0;
  std::size_t end = text.size();
  while (begin < end && isPad(text[begin])) ++begin;
  while (end > begin && isPad(text[end - 1])) --end;
  return text.substr(begin, end - begin);
}

/// A name from the file made safe to print (non-printable bytes become '?').
std::string printable(const std::string& text) {
  std::string out = text;
  for (char& c : out) {
    if (!std::isprint(static_cast<unsigned char>(c))) c = '?';
  }
  return out;
}

std::string formatNumber(double value) {
  if (std::isfinite(value) && value == std::floor(value) && std::fabs(value) < 1e15) {
    return std::to_string(static_cast<long long>(value));
  }
  return std::to_string(value);
}

class C3dParser {
 public:
  C3dParser(const std::filesystem::path& file, std::string bytes)
      : fileName_(file.string()),
        bytes_(std::move(bytes)),
        data_(reinterpret_cast<const unsigned char*>(bytes_.data())),
        codec_(C3dProcessor::kIntel) {}

  MarkerTrial parse() {
    if (bytes_.size() < kC3dBlockSize) {
      fail(ErrorKind::kTruncated, "file is " + std::to_string(bytes_.size()) +
                                      " bytes, shorter than the 512-byte C3D header");
    }
    if (data_[1] != 0x50) fail(ErrorKind::kCorrupt, "not a C3D file (header key is not 0x50)");
    parseParameterSection();
    return readPoints();
  }

 private:
  [[noreturn]] void fail(ErrorKind kind, const std::string& problem) const {
    throw InputError(kind, fileName_, problem);
  }

  std::size_t fileSize() const { return bytes_.size(); }

  // ---- parameter section -------------------------------------------------------------------

  void parseParameterSection() {
    const unsigned firstBlock = data_[0];
    if (firstBlock < 2) {
      fail(ErrorKind::kCorrupt,
           "header points the parameter section at block " + std::to_string(firstBlock));
    }
    const std::size_t start = (firstBlock - 1) * kC3dBlockSize;
    if (start + 4 > fileSize()) {
      fail(ErrorKind::kTruncated, "parameter section (block " + std::to_string(firstBlock) +
                                      ") lies beyond the end of the file");
    }
    const int processorByte = data_[start + 3];
    if (processorByte < 84 || processorByte > 86) {
      fail(ErrorKind::kCorrupt, "unknown processor type " + std::to_string(processorByte) +
                                    " in the parameter section (expected 84, 85 or 86)");
    }
    codec_ = C3dCodec(static_cast<C3dProcessor>(processorByte));

    // Parsing stops at an end marker (empty name, zero id, zero offset) or when reaching the end
    // of the announced blocks, and never reads past the end of the file.
    const std::size_t limit = fileSize();
    const std::size_t announcedBlocks = data_[start + 2];
    const std::size_t announcedEnd =
        announcedBlocks > 0 ? start + announcedBlocks * kC3dBlockSize : limit;
    std::map<int, std::string> groupNames;
    struct Pending {
      int group;
      std::string name;
      Parameter parameter;
    };
    std::vector<Pending> pending;

    std::size_t p = start + 4;
    while (p < announcedEnd) {
      if (p + 2 > limit) {
        fail(ErrorKind::kTruncated, "parameter section runs past the end of the file");
      }
      const int nameLength = std::abs(static_cast<int>(static_cast<std::int8_t>(data_[p])));
      const int id = static_cast<std::int8_t>(data_[p + 1]);
      if (nameLength == 0 || id == 0) break;  // end of the parameter section
      const std::size_t offsetPosition = p + 2 + static_cast<std::size_t>(nameLength);
      if (offsetPosition + 2 > limit) {
        fail(ErrorKind::kTruncated, "parameter section runs past the end of the file");
      }
      const std::string name =
          printable(upper(std::string(reinterpret_cast<const char*>(data_ + p + 2), nameLength)));
      const int offset = codec_.i16(data_ + offsetPosition);
      const std::size_t body = offsetPosition + 2;
      std::size_t next = 0;
      if (offset < 0) {
        fail(ErrorKind::kCorrupt, "parameter entry '" + name + "' has a negative offset");
      }
      if (offset > 0) next = offsetPosition + static_cast<std::size_t>(offset);
      // Where the entry actually ends (after its description), to recover from offsets some
      // writers got wrong (the c3d.org SGI samples store one offset unswapped).
      std::size_t computedNext = 0;
      if (id < 0) {
        groupNames[-id] = name;
        if (body < limit) computedNext = body + 1 + data_[body];
      } else {
        Parameter parameter;
        if (body + 2 > limit) {
          fail(ErrorKind::kTruncated, "parameter section runs past the end of the file");
        }
        parameter.type = static_cast<std::int8_t>(data_[body]);
        const int dimensionCount = data_[body + 1];
        if (body + 2 + static_cast<std::size_t>(dimensionCount) > limit) {
          fail(ErrorKind::kTruncated, "parameter section runs past the end of the file");
        }
        std::size_t elements = 1;
        for (int d = 0; d < dimensionCount; ++d) {
          const int size = data_[body + 2 + d];
          parameter.dimensions.push_back(size);
          elements *= static_cast<std::size_t>(size);  // at most 255^255 would overflow...
          if (elements > limit) elements = limit + 1;  // ...so saturate: it cannot fit anyway
        }
        const std::size_t elementSize = static_cast<std::size_t>(std::abs(parameter.type));
        const std::size_t dataStart = body + 2 + static_cast<std::size_t>(dimensionCount);
        const bool knownType = parameter.type == -1 || parameter.type == 1 || parameter.type == 2 ||
                               parameter.type == 4;
        if (knownType) {
          if (elements > limit || dataStart + elements * elementSize > limit ||
              (next != 0 && dataStart + elements * elementSize > next)) {
            fail(ErrorKind::kCorrupt,
                 "parameter '" + name + "' announces more data than its entry holds");
          }
          parameter.data = data_ + dataStart;
          parameter.elementCount = elements;
          pending.push_back({id, name, parameter});
          const std::size_t descriptionAt = dataStart + elements * elementSize;
          if (descriptionAt < limit) computedNext = descriptionAt + 1 + data_[descriptionAt];
        }
        // Parameters of unknown type are skipped: nothing this reader needs uses them.
      }
      if (offset == 0) break;  // last entry
      if (next != computedNext && computedNext != 0 && !looksLikeEntry(next, limit) &&
          looksLikeEntry(computedNext, limit)) {
        next = computedNext;
      }
      if (next > limit) {
        fail(ErrorKind::kTruncated,
             "parameter entry '" + name + "' points past the end of the file");
      }
      p = next;
    }
    for (auto& entry : pending) {
      const auto group = groupNames.find(entry.group);
      const std::string groupName = group == groupNames.end()
                                        ? std::string("#").append(std::to_string(entry.group))
                                        : group->second;
      parameters_.emplace(groupName + ":" + entry.name, std::move(entry.parameter));
    }
  }

  /// Whether an entry (or the end marker) plausibly starts at q: a 1..127 character name of
  /// letters, digits and underscores, a non-zero id, within the file.
  bool looksLikeEntry(std::size_t q, std::size_t limit) const {
    if (q + 2 > limit) return false;
    const int length = std::abs(static_cast<int>(static_cast<std::int8_t>(data_[q])));
    if (length == 0) return true;
    if (data_[q + 1] == 0 || q + 4 + static_cast<std::size_t>(length) > limit) return false;
    for (int i = 0; i < length; ++i) {
      const unsigned char c = data_[q + 2 + i];
      if (!std::isalnum(c) && c != '_') return false;
    }
    return true;
  }

  const Parameter* find(const std::string& key) const {
    const auto it = parameters_.find(key);
    return it == parameters_.end() ? nullptr : &it->second;
  }

  /// First element of a numeric parameter as a double (int16 read signed unless asUnsigned).
  std::optional<double> number(const std::string& key, bool asUnsigned = false) const {
    const Parameter* parameter = find(key);
    if (parameter == nullptr || parameter->elementCount == 0) return std::nullopt;
    return element(*parameter, 0, asUnsigned);
  }

  double element(const Parameter& parameter, std::size_t i, bool asUnsigned) const {
    switch (parameter.type) {
      case 1:
        return asUnsigned ? parameter.data[i] : static_cast<std::int8_t>(parameter.data[i]);
      case 2:
        return asUnsigned ? codec_.u16(parameter.data + 2 * i) : codec_.i16(parameter.data + 2 * i);
      case 4:
        return codec_.f32(parameter.data + 4 * i);
      default:
        return std::nan("");
    }
  }

  /// Per point, the POINT group that lists its label as a model output (empty for markers): the
  /// groups POINT:TYPE_GROUPS names (pairs of group and type, as Vicon Nexus writes them) and the
  /// C3D manual's ANGLES, FORCES, MOMENTS, POWERS, SCALARS and REACTIONS, with MODELED_MARKERS.
  std::vector<std::string> pointGroups(const std::vector<std::string>& labels) const {
    std::vector<std::string> names = {"ANGLES",  "FORCES",    "MOMENTS",        "POWERS",
                                      "SCALARS", "REACTIONS", "MODELED_MARKERS"};
    const std::vector<std::string> typeGroups = strings("POINT:TYPE_GROUPS");
    for (std::size_t i = 0; i < typeGroups.size(); i += 2) {
      const std::string& name = typeGroups[i];
      if (isPointOutputGroupName(name) &&
          std::find(names.begin(), names.end(), name) == names.end()) {
        names.push_back(name);
      }
    }
    std::map<std::string, std::string> groupOf;
    for (const std::string& name : names) {
      for (const std::string& label : strings("POINT:" + name)) {
        if (!label.empty()) groupOf.emplace(label, name);
      }
    }
    std::vector<std::string> out(labels.size());
    for (std::size_t m = 0; m < labels.size(); ++m) {
      const auto it = groupOf.find(labels[m]);
      if (it != groupOf.end()) out[m] = it->second;
    }
    return out;
  }

  /// Strings of a character parameter (dimensions [length, count...]), padding trimmed.
  std::vector<std::string> strings(const std::string& key) const {
    const Parameter* parameter = find(key);
    std::vector<std::string> out;
    if (parameter == nullptr || parameter->type != -1 || parameter->elementCount == 0) return out;
    const char* chars = reinterpret_cast<const char*>(parameter->data);
    if (parameter->dimensions.size() <= 1) {
      out.push_back(trimPadding(std::string(chars, parameter->elementCount)));
      return out;
    }
    const std::size_t length = static_cast<std::size_t>(parameter->dimensions[0]);
    const std::size_t count = parameter->elementCount / length;
    for (std::size_t i = 0; i < count; ++i) {
      out.push_back(trimPadding(std::string(chars + i * length, length)));
    }
    return out;
  }

  // ---- header and point data ---------------------------------------------------------------

  struct FrameRange {
    std::uint64_t first = 1;
    std::uint64_t count = 0;
  };

  FrameRange frameRange() const {
    const unsigned headerFirst = codec_.u16(data_ + 6);
    const unsigned headerLast = codec_.u16(data_ + 8);

    // Long trials: TRIAL:ACTUAL_START_FIELD / ACTUAL_END_FIELD hold 32-bit frame numbers as two
    // unsigned 16-bit words, low word first.
    const Parameter* trialStart = find("TRIAL:ACTUAL_START_FIELD");
    const Parameter* trialEnd = find("TRIAL:ACTUAL_END_FIELD");
    if (trialStart != nullptr && trialEnd != nullptr && trialStart->type == 2 &&
        trialEnd->type == 2 && trialStart->elementCount >= 2 && trialEnd->elementCount >= 2) {
      const auto word32 = [&](const Parameter& parameter) {
        return static_cast<std::uint64_t>(element(parameter, 0, true)) |
               (static_cast<std::uint64_t>(element(parameter, 1, true)) << 16);
      };
      const std::uint64_t start = word32(*trialStart);
      const std::uint64_t end = word32(*trialEnd);
      // A trial numbered from 0 is read from them only when it needs them (its last frame past
      // the header's 65535): writers that do not use the fields leave them zero, which is not a
      // trial of one frame.
      if (end >= start && (start >= 1 || end >= 65535)) return {start, end - start + 1};
    }

    FrameRange range;
    range.first = headerFirst;
    const Parameter* frames = find("POINT:FRAMES");
    if (frames != nullptr && frames->elementCount > 0 && frames->type == 4) {
      // A float POINT:FRAMES is the convention for trials longer than 65535 frames.
      const double value = element(*frames, 0, false);
      if (!std::isfinite(value) || value < 0 || value > 4294967295.0) {
        fail(ErrorKind::kCorrupt, "POINT:FRAMES is " + formatNumber(value));
      }
      range.count = static_cast<std::uint64_t>(std::llround(value));
      return range;
    }
    std::optional<std::uint64_t> fromParameter;
    if (frames != nullptr && frames->elementCount > 0 && frames->type == 2) {
      fromParameter = static_cast<std::uint64_t>(element(*frames, 0, true));
    }
    if (headerLast < headerFirst) {
      if (fromParameter) {
        range.count = *fromParameter;
        return range;
      }
      if (headerLast + 1 == headerFirst) return range;  // last = first - 1: no frames
      fail(ErrorKind::kCorrupt, "header's last frame (" + std::to_string(headerLast) +
                                    ") is before its first frame (" + std::to_string(headerFirst) +
                                    ")");
    }
    range.count = headerLast - headerFirst + 1;
    if (fromParameter && *fromParameter != range.count) {
      // The header and POINT:FRAMES disagree (seen in Optotrak exports): take the one whose data
      // fits in the file, POINT:FRAMES when both do. readPoints reports a count that fits neither.
      if (fitsInFile(*fromParameter) || !fitsInFile(range.count)) range.count = *fromParameter;
    }
    return range;
  }

  /// Set by readPoints before frameRange is asked: bytes per frame and bytes available.
  std::uint64_t frameBytesEstimate_ = 0;
  std::uint64_t availableEstimate_ = 0;
  bool fitsInFile(std::uint64_t frames) const {
    return frameBytesEstimate_ == 0 || frames <= availableEstimate_ / frameBytesEstimate_;
  }

  /// Analog words interleaved after the points of each frame.
  std::uint64_t analogWordsPerFrame(double pointRate, std::uint64_t pointWordsPerFrame,
                                    std::uint64_t frames, std::size_t wordSize,
                                    std::uint64_t available) const {
    const std::uint64_t fromHeader = codec_.u16(data_ + 4);
    std::optional<std::uint64_t> fromParameters;
    const std::optional<double> used = number("ANALOG:USED", true);
    const std::optional<double> analogRate = number("ANALOG:RATE");
    if (used && analogRate && std::isfinite(*analogRate) && *analogRate > 0) {
      const double ratio = *analogRate / pointRate;
      const double rounded = std::round(ratio);
      if (rounded >= 1 && rounded < 65536 && std::fabs(ratio - rounded) < 1e-3) {
        fromParameters = static_cast<std::uint64_t>(*used) * static_cast<std::uint64_t>(rounded);
      }
    } else if (used && *used == 0) {
      fromParameters = 0;
    }
    if (!fromParameters || *fromParameters == fromHeader) return fromHeader;
    // The header's 16-bit count and the parameters disagree (a wrapped count, or an analog rate
    // that does not describe the layout). Take the one whose data fills the file most closely.
    const auto slack = [&](std::uint64_t analogWords) -> std::optional<std::uint64_t> {
      const std::uint64_t frameBytes = (pointWordsPerFrame + analogWords) * wordSize;
      if (frameBytes != 0 && frames > available / frameBytes) return std::nullopt;
      return available - frames * frameBytes;
    };
    const auto headerSlack = slack(fromHeader);
    const auto parameterSlack = slack(*fromParameters);
    if (parameterSlack && (!headerSlack || *parameterSlack < *headerSlack)) return *fromParameters;
    return fromHeader;
  }

  MarkerTrial readPoints() {
    // Point count.
    const unsigned headerPoints = codec_.u16(data_ + 2);
    const std::optional<double> usedValue = number("POINT:USED", true);
    const std::uint64_t points = usedValue ? static_cast<std::uint64_t>(*usedValue) : headerPoints;
    if (points != headerPoints) {
      fail(ErrorKind::kCorrupt, "POINT:USED (" + std::to_string(points) +
                                    ") contradicts the header's point count (" +
                                    std::to_string(headerPoints) + ")");
    }

    // Storage format.
    const double scale = number("POINT:SCALE").value_or(codec_.f32(data_ + 12));
    if (!std::isfinite(scale) || scale == 0.0) {
      fail(ErrorKind::kCorrupt, "POINT:SCALE is " + formatNumber(scale));
    }
    const bool floatStorage = scale < 0;
    const std::size_t wordSize = floatStorage ? 4 : 2;

    // Rate.
    const double rate = number("POINT:RATE").value_or(codec_.f32(data_ + 20));
    if (!std::isfinite(rate) || rate <= 0.0) {
      fail(ErrorKind::kInvalid, "point rate (POINT:RATE) is " + formatNumber(rate));
    }

    // Units.
    const std::vector<std::string> unitStrings = strings("POINT:UNITS");
    std::string units = unitStrings.empty() ? "" : lower(unitStrings.front());
    double toMillimetres = 1.0;
    if (units.empty() || units == "mm") {
      units = "mm";
    } else if (units == "cm") {
      toMillimetres = 10.0;
    } else if (units == "m") {
      toMillimetres = 1000.0;
    } else {
      fail(ErrorKind::kUnsupported, "POINT:UNITS '" + unitStrings.front() + "' is not mm, cm or m");
    }

    // Labels: POINT:LABELS, then LABELS2, LABELS3... for more than 255 points.
    std::vector<std::string> labels = strings("POINT:LABELS");
    for (int group = 2; labels.size() < points; ++group) {
      const std::string key = "POINT:LABELS" + std::to_string(group);
      if (find(key) == nullptr) break;
      const std::vector<std::string> more = strings(key);
      labels.insert(labels.end(), more.begin(), more.end());
    }
    labels.resize(points);  // drops unused extra labels; unlabelled points get an empty label
    const std::vector<std::string> groups = pointGroups(labels);
    std::vector<std::string> warnings;
    repairLabels(&labels, &warnings);

    // Data section: the header's pointer (word 9); POINT:DATA_START must agree when set (some
    // exporters leave it 0).
    const unsigned headerDataStart = codec_.u16(data_ + 16);
    const unsigned parameterDataStart =
        static_cast<unsigned>(number("POINT:DATA_START", true).value_or(0));
    const unsigned dataBlock = headerDataStart >= 2 ? headerDataStart : parameterDataStart;
    if (headerDataStart >= 2 && parameterDataStart >= 2 && parameterDataStart != headerDataStart) {
      fail(ErrorKind::kCorrupt, "header's data start (block " + std::to_string(headerDataStart) +
                                    ") contradicts POINT:DATA_START (block " +
                                    std::to_string(parameterDataStart) + ")");
    }
    if (dataBlock < 2) {
      fail(ErrorKind::kCorrupt, "data section start is invalid (header block " +
                                    std::to_string(headerDataStart) + ", POINT:DATA_START " +
                                    std::to_string(parameterDataStart) + ")");
    }
    const std::uint64_t dataOffset = static_cast<std::uint64_t>(dataBlock - 1) * kC3dBlockSize;
    if (dataOffset >= fileSize()) {
      fail(ErrorKind::kTruncated, "data section (block " + std::to_string(dataBlock) +
                                      ") starts beyond the end of the file (" +
                                      std::to_string(fileSize()) + " bytes)");
    }
    const std::uint64_t available = fileSize() - dataOffset;
    const std::uint64_t pointWords = points * 4;

    // Frames.
    availableEstimate_ = available;
    frameBytesEstimate_ = (pointWords + codec_.u16(data_ + 4)) * wordSize;
    const FrameRange range = frameRange();
    if (range.count == 0) fail(ErrorKind::kInvalid, "no frames");
    if (range.count > static_cast<std::uint64_t>(std::numeric_limits<int>::max()) ||
        range.first > static_cast<std::uint64_t>(std::numeric_limits<int>::max())) {
      fail(ErrorKind::kCorrupt, "absurd frame count " + std::to_string(range.count));
    }
    const std::uint64_t analogWords =
        analogWordsPerFrame(rate, pointWords, range.count, wordSize, available);
    const std::uint64_t frameBytes = (pointWords + analogWords) * wordSize;
    std::uint64_t frames = range.count;
    if (frameBytes != 0 && range.count > available / frameBytes) {
      // A data section shorter than announced (an export cut short): read the whole frames,
      // less trailing frames of zero bytes (the padding of the last 512-byte block).
      frames = available / frameBytes;
      const auto isZero = [&](std::uint64_t f) {
        const unsigned char* frame = data_ + dataOffset + f * frameBytes;
        return std::all_of(frame, frame + frameBytes, [](unsigned char c) { return c == 0; });
      };
      while (frames > 0 && isZero(frames - 1)) --frames;
      warnings.push_back("data section holds " + std::to_string(frames) + " whole frames of the " +
                         std::to_string(range.count) + " announced; read " +
                         std::to_string(frames) + " frames");
    }
    if (frames == 0) {
      fail(ErrorKind::kTruncated, "data section needs " + std::to_string(range.count) +
                                      " frames of " + std::to_string(frameBytes) + " bytes (" +
                                      std::to_string(points) + " points) but only " +
                                      std::to_string(available) +
                                      " bytes follow the data start in the file");
    }

    MarkerTrial trial(labels, static_cast<int>(frames), rate);
    trial.setFirstFrame(static_cast<int>(range.first));
    trial.setSourceFile(fileName_);
    trial.setSourceUnits(units);
    for (std::string& warning : warnings) trial.addWarning(std::move(warning));
    for (std::uint64_t m = 0; m < points; ++m) {
      if (!groups[m].empty()) trial.setPointGroup(static_cast<int>(m), groups[m]);
    }

    const double positionScale = (floatStorage ? 1.0 : scale) * toMillimetres;
    for (std::uint64_t f = 0; f < frames; ++f) {
      const unsigned char* frame = data_ + dataOffset + f * frameBytes;
      for (std::uint64_t m = 0; m < points; ++m) {
        const unsigned char* word = frame + m * 4 * wordSize;
        double x, y, z, residual;
        if (floatStorage) {
          x = codec_.f32(word);
          y = codec_.f32(word + 4);
          z = codec_.f32(word + 8);
          residual = codec_.f32(word + 12);
        } else {
          x = codec_.i16(word);
          y = codec_.i16(word + 2);
          z = codec_.i16(word + 4);
          residual = codec_.i16(word + 6);
        }
        // Negative residual: invalid point. Non-finite coordinates (files that store NaN for
        // gaps): missing too; setPosition marks them missing.
        if (residual < 0) continue;
        trial.setPosition(static_cast<int>(f), static_cast<int>(m),
                          Eigen::Vector3d(x, y, z) * positionScale);
      }
    }
    return trial;
  }

  std::string fileName_;
  std::string bytes_;
  const unsigned char* data_;
  C3dCodec codec_;
  std::map<std::string, Parameter> parameters_;
};

}  // namespace

MarkerTrial readC3d(const std::filesystem::path& file) {
  C3dParser parser(file, detail::readWholeFile(file));
  return parser.parse();
}

MarkerTrial parseC3d(std::string bytes, const std::string& source) {
  C3dParser parser(source, std::move(bytes));
  return parser.parse();
}

}  // namespace skelfit
