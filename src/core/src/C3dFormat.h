#pragma once
// Internal helpers shared by the C3D reader and writer: word encodings of the three processor
// types (Intel little-endian IEEE, DEC little-endian VAX F-floating, MIPS big-endian IEEE) and
// whole-file reading for the parsers.

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string>

#include "skelfit/core/TrialIO.h"

namespace skelfit::detail {

/// Size of a C3D block in bytes.
constexpr std::size_t kC3dBlockSize = 512;

/// Whether a POINT parameter name can be a group of model-output labels (POINT:ANGLES, or a name
/// POINT:TYPE_GROUPS gives): not one of the point group's own parameters, whatever a file says.
inline bool isPointOutputGroupName(const std::string& name) {
  if (name.empty() || name.size() > 64) return false;
  for (const char* own : {"USED", "SCALE", "RATE", "DATA_START", "FRAMES", "UNITS", "TYPE_GROUPS",
                          "LONG_FRAMES", "X_SCREEN", "Y_SCREEN"}) {
    if (name == own) return false;
  }
  return name.rfind("LABELS", 0) != 0 && name.rfind("DESCRIPTIONS", 0) != 0 &&
         name.find("UNITS") == std::string::npos;
}

/// Reads a whole file into memory; InputError (kIo) naming the file when it cannot.
std::string readWholeFile(const std::filesystem::path& file);

/// Converts a VAX F-floating bit pattern (sign, 8-bit exponent biased by 128, 0.1f mantissa;
/// 32 bits with the sign in bit 31) to a double. Exponent 0 is zero (or the reserved operand,
/// which is returned as NaN).
inline double vaxBitsToDouble(std::uint32_t bits) {
  const int exponent = static_cast<int>((bits >> 23) & 0xFF);
  const bool negative = (bits >> 31) != 0;
  if (exponent == 0) return negative ? std::nan("") : 0.0;
  const double mantissa = 1.0 + static_cast<double>(bits & 0x7FFFFF) / 8388608.0;  // 1.f
  // VAX value 0.1f * 2^(e-128) == 1.f * 2^(e-129).
  const double value = std::ldexp(mantissa, exponent - 129);
  return negative ? -value : value;
}

/// Converts a float to a VAX F-floating bit pattern; values too small become zero, values too
/// large (or not finite) saturate to the largest VAX magnitude.
inline std::uint32_t floatToVaxBits(float value) {
  if (value == 0.0f) return 0;
  const bool negative = std::signbit(value);
  std::uint32_t sign = negative ? 0x80000000u : 0u;
  if (!std::isfinite(value)) return sign | 0x7FFFFFFFu;
  int exponent2 = 0;
  const double fraction = std::frexp(std::fabs(static_cast<double>(value)), &exponent2);  // [.5,1)
  const int exponent = exponent2 + 128;
  if (exponent <= 0) return 0;
  if (exponent > 255) return sign | 0x7FFFFFFFu;
  const auto mantissa = static_cast<std::uint32_t>(std::lround((fraction * 2.0 - 1.0) * 8388608.0));
  if (mantissa >= 0x800000u) {  // rounding carried into the exponent
    if (exponent + 1 > 255) return sign | 0x7FFFFFFFu;
    return sign | (static_cast<std::uint32_t>(exponent + 1) << 23);
  }
  return sign | (static_cast<std::uint32_t>(exponent) << 23) | mantissa;
}

/// Decodes and encodes the 16-bit words and 32-bit floats of one processor type.
class C3dCodec {
 public:
  explicit C3dCodec(C3dProcessor processor) : processor_(processor) {}

  C3dProcessor processor() const { return processor_; }

  std::uint16_t u16(const unsigned char* p) const {
    if (processor_ == C3dProcessor::kMips) return static_cast<std::uint16_t>((p[0] << 8) | p[1]);
    return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
  }
  std::int16_t i16(const unsigned char* p) const { return static_cast<std::int16_t>(u16(p)); }

  /// A 32-bit float as a double (DEC floats converted exactly).
  double f32(const unsigned char* p) const {
    switch (processor_) {
      case C3dProcessor::kIntel: {
        const std::uint32_t bits =
            static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
            (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
        return std::bit_cast<float>(bits);
      }
      case C3dProcessor::kMips: {
        const std::uint32_t bits =
            (static_cast<std::uint32_t>(p[0]) << 24) | (static_cast<std::uint32_t>(p[1]) << 16) |
            (static_cast<std::uint32_t>(p[2]) << 8) | static_cast<std::uint32_t>(p[3]);
        return std::bit_cast<float>(bits);
      }
      case C3dProcessor::kDec: {
        // Two little-endian 16-bit words, the one holding sign and exponent first.
        const std::uint32_t high = static_cast<std::uint32_t>(p[0] | (p[1] << 8));
        const std::uint32_t low = static_cast<std::uint32_t>(p[2] | (p[3] << 8));
        return vaxBitsToDouble((high << 16) | low);
      }
    }
    return 0.0;
  }

  void putU16(std::string& out, std::uint16_t value) const {
    const char a = static_cast<char>(value & 0xFF);
    const char b = static_cast<char>(value >> 8);
    if (processor_ == C3dProcessor::kMips) {
      out.push_back(b);
      out.push_back(a);
    } else {
      out.push_back(a);
      out.push_back(b);
    }
  }
  void putI16(std::string& out, std::int16_t value) const {
    putU16(out, static_cast<std::uint16_t>(value));
  }

  void putF32(std::string& out, float value) const {
    if (processor_ == C3dProcessor::kDec) {
      const std::uint32_t bits = floatToVaxBits(value);
      putU16(out, static_cast<std::uint16_t>(bits >> 16));
      putU16(out, static_cast<std::uint16_t>(bits & 0xFFFF));
      return;
    }
    const auto bits = std::bit_cast<std::uint32_t>(value);
    if (processor_ == C3dProcessor::kMips) {
      putU16(out, static_cast<std::uint16_t>(bits >> 16));
      putU16(out, static_cast<std::uint16_t>(bits & 0xFFFF));
    } else {
      putU16(out, static_cast<std::uint16_t>(bits & 0xFFFF));
      putU16(out, static_cast<std::uint16_t>(bits >> 16));
    }
  }

 private:
  C3dProcessor processor_;
};

}  // namespace skelfit::detail
