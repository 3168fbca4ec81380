// OpenSim TRC marker files: a tab-separated text format with a three-line header, a marker name
// row, an X1/Y1/Z1 row and one row per frame (Frame#, Time, then X Y Z per marker).

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <map>
#include <string>
#include <string_view>
#include <unordered_set>
#include <vector>

#include "C3dFormat.h"
#include "TrialLabels.h"
#include "skelfit/core/Error.h"
#include "skelfit/core/TrialIO.h"

namespace skelfit {

namespace {

std::vector<std::string_view> splitTabs(std::string_view line) {
  std::vector<std::string_view> fields;
  std::size_t begin = 0;
  while (true) {
    const std::size_t tab = line.find('\t', begin);
    if (tab == std::string_view::npos) {
      fields.push_back(line.substr(begin));
      return fields;
    }
    fields.push_back(line.substr(begin, tab - begin));
    begin = tab + 1;
  }
}

std::string_view trim(std::string_view text) {
  const auto isSpace = [](char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; };
  while (!text.empty() && isSpace(text.front())) text.remove_prefix(1);
  while (!text.empty() && isSpace(text.back())) text.remove_suffix(1);
  return text;
}

std::string lower(std::string_view text) {
  std::string out(text);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

/// Parses a whole field as a number (NaN/inf spelled out are accepted and returned as such).
bool parseNumber(std::string_view text, double* value) {
  text = trim(text);
  if (text.empty()) return false;
  if (text.front() == '+') text.remove_prefix(1);
  const auto result = std::from_chars(text.data(), text.data() + text.size(), *value);
  return result.ec == std::errc() && result.ptr == text.data() + text.size();
}

class TrcParser {
 public:
  TrcParser(const std::filesystem::path& file, std::string text)
      : fileName_(file.string()), text_(std::move(text)) {}

  MarkerTrial parse() {
    splitLines();
    if (lines_.size() < 5) {
      fail(ErrorKind::kTruncated,
           "ends inside the TRC header (" + std::to_string(lines_.size()) + " lines)");
    }
    if (!lines_[0].starts_with("PathFileType")) {
      fail(ErrorKind::kCorrupt, "not a TRC file (line 1 does not start with PathFileType)");
    }
    const std::vector<std::string_view> keys = splitTabs(lines_[1]);
    const std::vector<std::string_view> values = splitTabs(lines_[2]);
    std::map<std::string, std::string> header;
    for (std::size_t i = 0; i < keys.size() && i < values.size(); ++i) {
      header[std::string(trim(keys[i]))] = std::string(trim(values[i]));
    }

    const double rate = headerNumber(header, "DataRate");
    if (!std::isfinite(rate) || rate <= 0) {
      fail(ErrorKind::kInvalid, "DataRate is " + header["DataRate"]);
    }
    const double announcedFrames = headerNumber(header, "NumFrames");
    const double announcedMarkers = headerNumber(header, "NumMarkers");
    if (announcedMarkers < 0 || announcedMarkers != std::floor(announcedMarkers) ||
        announcedMarkers > static_cast<double>(text_.size())) {
      fail(ErrorKind::kCorrupt, "absurd NumMarkers " + header["NumMarkers"]);
    }
    if (announcedFrames < 0 || announcedFrames != std::floor(announcedFrames) ||
        announcedFrames > static_cast<double>(text_.size())) {
      fail(ErrorKind::kCorrupt, "absurd NumFrames " + header["NumFrames"]);
    }
    const int markerCount = static_cast<int>(announcedMarkers);
    const int frameCount = static_cast<int>(announcedFrames);

    std::string units = header.count("Units") ? lower(header["Units"]) : "mm";
    double toMillimetres = 1.0;
    if (units == "mm") {
    } else if (units == "cm") {
      toMillimetres = 10.0;
    } else if (units == "m") {
      toMillimetres = 1000.0;
    } else {
      fail(ErrorKind::kUnsupported, "Units '" + header["Units"] + "' are not mm, cm or m");
    }

    // Marker names: columns 2, 5, 8... of line 4.
    const std::vector<std::string_view> nameFields = splitTabs(lines_[3]);
    std::vector<std::string> labels;
    for (int m = 0; m < markerCount; ++m) {
      const std::size_t column = 2 + 3 * static_cast<std::size_t>(m);
      if (column >= nameFields.size()) {
        fail(ErrorKind::kCorrupt, "NumMarkers is " + std::to_string(markerCount) +
                                      " but the name row (line 4) names only " + std::to_string(m) +
                                      " markers");
      }
      labels.emplace_back(trim(nameFields[column]));
    }
    for (std::size_t column = 2 + 3 * static_cast<std::size_t>(markerCount);
         column < nameFields.size(); ++column) {
      if (!trim(nameFields[column]).empty()) {
        fail(ErrorKind::kCorrupt, "the name row (line 4) names more markers than NumMarkers (" +
                                      std::to_string(markerCount) + ")");
      }
    }
    std::vector<std::string> warnings;
    detail::repairLabels(&labels, &warnings);

    // Data rows: everything after the X1 Y1 Z1 row that is not blank.
    std::vector<std::size_t> rows;
    for (std::size_t i = 5; i < lines_.size(); ++i) {
      if (!trim(lines_[i]).empty()) rows.push_back(i);
    }
    if (frameCount == 0 || rows.empty()) fail(ErrorKind::kInvalid, "no frames");
    if (rows.size() < static_cast<std::size_t>(frameCount)) {
      fail(ErrorKind::kTruncated, "NumFrames is " + std::to_string(frameCount) +
                                      " but the file has " + std::to_string(rows.size()) +
                                      " data rows");
    }
    if (rows.size() > static_cast<std::size_t>(frameCount)) {
      fail(ErrorKind::kCorrupt, "NumFrames is " + std::to_string(frameCount) +
                                    " but the file has " + std::to_string(rows.size()) +
                                    " data rows");
    }
    // Memory bound: every sample takes at least one byte (its tab) in a complete file.
    if (static_cast<double>(frameCount) * markerCount > static_cast<double>(text_.size())) {
      fail(ErrorKind::kCorrupt, "announces more samples than the file can hold");
    }

    MarkerTrial trial(labels, frameCount, rate);
    trial.setSourceFile(fileName_);
    trial.setSourceUnits(units);
    for (std::string& warning : warnings) trial.addWarning(std::move(warning));
    for (int f = 0; f < frameCount; ++f) {
      const std::size_t lineIndex = rows[static_cast<std::size_t>(f)];
      const std::vector<std::string_view> fields = splitTabs(lines_[lineIndex]);
      const std::string where = "line " + std::to_string(lineIndex + 1);
      if (fields.size() > 2 + 3 * static_cast<std::size_t>(markerCount)) {
        for (std::size_t c = 2 + 3 * static_cast<std::size_t>(markerCount); c < fields.size();
             ++c) {
          if (!trim(fields[c]).empty()) {
            fail(ErrorKind::kCorrupt, where + " has more columns than NumMarkers announces");
          }
        }
      }
      double frameNumber = 0;
      if (!parseNumber(fields[0], &frameNumber) || !std::isfinite(frameNumber)) {
        fail(ErrorKind::kCorrupt,
             where + ": Frame# '" + std::string(fields[0]) + "' is not a number");
      }
      if (f == 0) {
        if (std::fabs(frameNumber) > 2e9) fail(ErrorKind::kCorrupt, where + ": absurd Frame#");
        trial.setFirstFrame(static_cast<int>(std::lround(frameNumber)));
      }
      for (int m = 0; m < markerCount; ++m) {
        Eigen::Vector3d position;
        bool complete = true;
        for (int k = 0; k < 3; ++k) {
          const std::size_t column = 2 + 3 * static_cast<std::size_t>(m) + k;
          const std::string_view field = column < fields.size() ? trim(fields[column]) : "";
          if (field.empty()) {
            complete = false;
            continue;
          }
          double value = 0;
          if (!parseNumber(field, &value)) {
            fail(ErrorKind::kCorrupt, where + ": '" + std::string(field) +
                                          "' is not a number (marker '" + labels[m] + "')");
          }
          position[k] = value * toMillimetres;
        }
        // Blank fields mean missing; NaN/inf values too (setPosition marks them missing).
        if (complete) trial.setPosition(f, m, position);
      }
    }
    return trial;
  }

 private:
  [[noreturn]] void fail(ErrorKind kind, const std::string& problem) const {
    throw InputError(kind, fileName_, problem);
  }

  void splitLines() {
    std::string_view text(text_);
    while (!text.empty()) {
      std::size_t end = text.find('\n');
      std::string_view line = text.substr(0, end);
      if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
      lines_.push_back(line);
      if (end == std::string_view::npos) break;
      text.remove_prefix(end + 1);
    }
  }

  double headerNumber(const std::map<std::string, std::string>& header, const std::string& key) {
    const auto it = header.find(key);
    if (it == header.end()) fail(ErrorKind::kCorrupt, "header has no " + key + " field");
    double value = 0;
    if (!parseNumber(it->second, &value)) {
      fail(ErrorKind::kCorrupt, key + " '" + it->second + "' is not a number");
    }
    return value;
  }

  std::string fileName_;
  std::string text_;
  std::vector<std::string_view> lines_;
};

void appendNumber(std::string& out, double value) {
  char buffer[64];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  out.append(buffer, result.ptr);
}

}  // namespace

MarkerTrial readTrc(const std::filesystem::path& file) {
  TrcParser parser(file, detail::readWholeFile(file));
  return parser.parse();
}

MarkerTrial parseTrc(std::string text, const std::string& source) {
  TrcParser parser(source, std::move(text));
  return parser.parse();
}

void writeTrc(const MarkerTrial& trial, const std::filesystem::path& file) {
  const std::string name = file.string();
  if (trial.frameCount() < 1) throw InputError(ErrorKind::kInvalid, name, "no frames to write");
  for (const std::string& label : trial.labels()) {
    if (label.find_first_of("\t\r\n") != std::string::npos) {
      throw InputError(ErrorKind::kUnsupported, name,
                       "label '" + label + "' contains a tab or line break");
    }
  }
  const int markers = trial.markerCount();
  const int frames = trial.frameCount();
  std::string out;
  out.reserve(static_cast<std::size_t>(frames) * (16 + static_cast<std::size_t>(markers) * 36));
  out.append("PathFileType\t4\t(X/Y/Z)\t").append(file.filename().string()).append("\n");
  out +=
      "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame"
      "\tOrigNumFrames\n";
  appendNumber(out, trial.rate());
  out += '\t';
  appendNumber(out, trial.rate());
  out.append("\t").append(std::to_string(frames)).append("\t").append(std::to_string(markers));
  out += "\tmm\t";
  appendNumber(out, trial.rate());
  out.append("\t").append(std::to_string(trial.firstFrame())).append("\t");
  out.append(std::to_string(frames)).append("\n");
  out += "Frame#\tTime";
  for (const std::string& label : trial.labels()) out.append("\t").append(label).append("\t\t");
  out += "\n\t";
  for (int m = 1; m <= markers; ++m) {
    const std::string n = std::to_string(m);
    out.append("\tX").append(n).append("\tY").append(n).append("\tZ").append(n);
  }
  out += "\n\n";
  for (int f = 0; f < frames; ++f) {
    out += std::to_string(trial.firstFrame() + f);
    out += '\t';
    appendNumber(out, trial.time(f));
    for (int m = 0; m < markers; ++m) {
      if (trial.isMissing(f, m)) {
        out += "\t\t\t";
        continue;
      }
      const Eigen::Vector3d& p = trial.position(f, m);
      for (int k = 0; k < 3; ++k) {
        out += '\t';
        appendNumber(out, p[k]);
      }
    }
    out += '\n';
  }
  writeFileAtomically(file, out);
}

}  // namespace skelfit
