#pragma once
// Fixtures for the trial file tests: synthetic trials and byte-level access to written C3D files
// (an independent walker of the parameter section, for Intel-format files).

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <map>
#include <stdexcept>
#include <string>

#include "skelfit/core/Error.h"
#include "skelfit/core/MarkerTrial.h"

namespace skelfit::test {

/// A trial with smooth trajectories (values exact in float: multiples of 1/64 mm) and a
/// deterministic pattern of missing samples.
inline MarkerTrial syntheticTrial(int markers, int frames, double rate = 100.0,
                                  int firstFrame = 1) {
  std::vector<std::string> labels;
  for (int m = 0; m < markers; ++m)
    labels.push_back(std::string("M").append(std::to_string(m + 1)));
  MarkerTrial trial(labels, frames, rate);
  trial.setFirstFrame(firstFrame);
  for (int f = 0; f < frames; ++f) {
    for (int m = 0; m < markers; ++m) {
      if ((f * 7 + m * 3) % 23 == 0) continue;  // missing
      const auto q = [](double v) { return std::round(v * 64.0) / 64.0; };
      trial.setPosition(f, m,
                        Eigen::Vector3d(q(200.0 * std::sin(0.01 * f + m) + 10.0 * m),
                                        q(-150.0 * std::cos(0.013 * f + 0.5 * m) - 300.0),
                                        q(900.0 + 40.0 * std::sin(0.02 * f * (m % 5 + 1)))));
    }
  }
  return trial;
}

/// Little-endian 16-bit word at a byte offset.
inline std::uint16_t wordAt(const std::string& bytes, std::size_t offset) {
  return static_cast<std::uint16_t>(static_cast<unsigned char>(bytes.at(offset)) |
                                    (static_cast<unsigned char>(bytes.at(offset + 1)) << 8));
}

inline void setWord(std::string& bytes, std::size_t offset, std::uint16_t value) {
  bytes.at(offset) = static_cast<char>(value & 0xFF);
  bytes.at(offset + 1) = static_cast<char>(value >> 8);
}

inline void setFloat(std::string& bytes, std::size_t offset, float value) {
  std::uint32_t bits;
  std::memcpy(&bits, &value, 4);
  setWord(bytes, offset, static_cast<std::uint16_t>(bits & 0xFFFF));
  setWord(bytes, offset + 2, static_cast<std::uint16_t>(bits >> 16));
}

/// Where a parameter's entry lies in an Intel C3D file.
struct ParameterLocation {
  std::size_t entry = 0;   ///< first byte of the entry (name length)
  std::size_t offset = 0;  ///< the entry's offset word
  std::size_t dimensions = 0;
  std::size_t data = 0;
};

/// Finds GROUP:NAME in an Intel C3D file's parameter section; throws when absent.
inline ParameterLocation findParameter(const std::string& bytes, const std::string& group,
                                       const std::string& name) {
  const std::size_t start = (static_cast<unsigned char>(bytes.at(0)) - 1) * 512;
  std::map<int, std::string> groups;
  std::map<std::string, ParameterLocation> found;
  std::size_t p = start + 4;
  while (p + 2 < bytes.size()) {
    const int length = std::abs(static_cast<int>(static_cast<std::int8_t>(bytes[p])));
    const int id = static_cast<std::int8_t>(bytes[p + 1]);
    if (length == 0 || id == 0) break;
    const std::string entryName = bytes.substr(p + 2, length);
    const std::size_t offsetAt = p + 2 + length;
    const int offset = static_cast<std::int16_t>(wordAt(bytes, offsetAt));
    if (id < 0) {
      groups[-id] = entryName;
    } else {
      ParameterLocation location;
      location.entry = p;
      location.offset = offsetAt;
      location.dimensions = offsetAt + 3;
      location.data = offsetAt + 4 + static_cast<unsigned char>(bytes[offsetAt + 3]);
      found[std::to_string(id) + ":" + entryName] = location;
    }
    if (offset == 0) break;
    p = offsetAt + offset;
  }
  for (const auto& [id, groupName] : groups) {
    const auto it = found.find(std::to_string(id) + ":" + name);
    if (groupName == group && it != found.end()) return it->second;
  }
  throw std::runtime_error("no parameter " + group + ":" + name);
}

/// Byte offset of the data section (header word 9).
inline std::size_t dataOffset(const std::string& bytes) {
  return (static_cast<std::size_t>(wordAt(bytes, 16)) - 1) * 512;
}

/// Runs a reader and checks it raises an InputError of this kind whose message names the file
/// and contains the problem text.
template <typename Read>
void expectInputError(Read read, const std::filesystem::path& file, ErrorKind kind,
                      const std::string& problem) {
  try {
    read(file);
    ADD_FAILURE() << file << ": expected an InputError containing '" << problem << "'";
  } catch (const InputError& error) {
    EXPECT_EQ(error.kind(), kind) << error.what();
    EXPECT_EQ(error.file(), file.string()) << error.what();
    EXPECT_NE(std::string(error.what()).find(file.string()), std::string::npos) << error.what();
    EXPECT_NE(error.problem().find(problem), std::string::npos)
        << "problem '" << error.problem() << "' lacks '" << problem << "'";
  }
}

}  // namespace skelfit::test
