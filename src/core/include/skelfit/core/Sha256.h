#pragma once
// SHA-256 (FIPS 180-4) of byte strings and files, for identifying a session's trial files.

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

namespace skelfit {

/// Incremental SHA-256.
class Sha256 {
 public:
  Sha256();
  void update(const void* data, size_t size);
  void update(std::string_view bytes) { update(bytes.data(), bytes.size()); }
  /// Lower-case hexadecimal digest (64 characters). The object must not be updated afterwards.
  std::string hexDigest();

 private:
  void compress(const std::uint8_t* block);

  std::uint32_t state_[8];
  std::uint8_t buffer_[64];
  size_t bufferSize_ = 0;
  std::uint64_t totalBytes_ = 0;
};

/// SHA-256 of a byte string, hexadecimal.
std::string sha256Hex(std::string_view bytes);
/// SHA-256 of a file's content, hexadecimal; InputError (kIo) naming the file when unreadable.
std::string sha256OfFile(const std::filesystem::path& file);

}  // namespace skelfit
