// Whole-file reading, atomic writing and format dispatch for marker trial files.

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <string>

#include "C3dFormat.h"
#include "skelfit/core/Error.h"
#include "skelfit/core/TrialIO.h"

namespace skelfit {

namespace detail {

std::string readWholeFile(const std::filesystem::path& file) {
  std::error_code error;
  if (std::filesystem::is_directory(file, error)) {
    throw InputError(ErrorKind::kIo, file.string(), "is a directory, not a file");
  }
  std::ifstream in(file, std::ios::binary);
  if (!in) {
    throw InputError(ErrorKind::kIo, file.string(),
                     std::string("cannot open for reading: ") + std::strerror(errno));
  }
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  if (size < 0) throw InputError(ErrorKind::kIo, file.string(), "cannot determine the file size");
  in.seekg(0, std::ios::beg);
  std::string bytes(static_cast<std::size_t>(size), '\0');
  if (size > 0 && !in.read(bytes.data(), size)) {
    throw InputError(ErrorKind::kIo, file.string(), "read error");
  }
  return bytes;
}

}  // namespace detail

namespace {

std::string lowerExtension(const std::filesystem::path& file) {
  std::string extension = file.extension().string();
  for (char& c : extension) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return extension;
}

/// Writes all bytes to a descriptor; false on error (errno set).
bool writeAll(int fd, const std::string& bytes) {
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    done += static_cast<std::size_t>(n);
  }
  return true;
}

}  // namespace

MarkerTrial readTrial(const std::filesystem::path& file) {
  const std::string extension = lowerExtension(file);
  if (extension == ".c3d") return readC3d(file);
  if (extension == ".trc") return readTrc(file);
  // Unknown extension: look at the content.
  std::ifstream in(file, std::ios::binary);
  if (!in) {
    throw InputError(ErrorKind::kIo, file.string(),
                     std::string("cannot open for reading: ") + std::strerror(errno));
  }
  char head[16] = {};
  in.read(head, sizeof head);
  const std::streamsize got = in.gcount();
  if (got >= 12 && std::string(head, 12) == "PathFileType") return readTrc(file);
  if (got >= 2 && static_cast<unsigned char>(head[1]) == 0x50) return readC3d(file);
  throw InputError(ErrorKind::kUnsupported, file.string(),
                   "unrecognised file format (expected a C3D or TRC marker file)");
}

void writeFileAtomically(const std::filesystem::path& file, const std::string& bytes) {
  const std::string name = file.string();
  const std::filesystem::path directory =
      file.has_parent_path() ? file.parent_path() : std::filesystem::path(".");
  std::string temporary =
      (directory / std::string(".").append(file.filename().string()).append(".tmp-XXXXXX"))
          .string();
  const int fd = ::mkstemp(temporary.data());
  if (fd < 0) {
    throw InputError(
        ErrorKind::kIo, name,
        std::string("cannot create a temporary file beside it: ") + std::strerror(errno));
  }
  const auto failWith = [&](const std::string& what) {
    const int savedErrno = errno;
    ::close(fd);
    ::unlink(temporary.c_str());
    throw InputError(ErrorKind::kIo, name, what + ": " + std::strerror(savedErrno));
  };
  // Keep the permissions of the file being replaced; new files get rw-r--r--.
  struct stat existing {};
  const mode_t mode = ::stat(name.c_str(), &existing) == 0 ? (existing.st_mode & 07777) : 0644;
  if (::fchmod(fd, mode) != 0) failWith("cannot set permissions");
  if (!writeAll(fd, bytes)) failWith("write failed");
  if (::fsync(fd) != 0) failWith("cannot flush to disk");
  if (::close(fd) != 0) {
    const int savedErrno = errno;
    ::unlink(temporary.c_str());
    throw InputError(ErrorKind::kIo, name,
                     std::string("write failed: ") + std::strerror(savedErrno));
  }
  if (::rename(temporary.c_str(), name.c_str()) != 0) {
    const int savedErrno = errno;
    ::unlink(temporary.c_str());
    throw InputError(ErrorKind::kIo, name,
                     std::string("cannot replace the file: ") + std::strerror(savedErrno));
  }
  // Make the rename itself durable.
  const int directoryFd = ::open(directory.c_str(), O_RDONLY | O_DIRECTORY);
  if (directoryFd >= 0) {
    ::fsync(directoryFd);
    ::close(directoryFd);
  }
}

}  // namespace skelfit
