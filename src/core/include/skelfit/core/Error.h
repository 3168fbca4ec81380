#pragma once
// Typed errors raised at I/O and user boundaries. Each carries the file (when there is one) and
// a short description of what is wrong, so that the CLI and the studio can tell the user
// "FILE: problem" without guessing.

#include <stdexcept>
#include <string>

namespace skelfit {

/// What kind of problem an InputError describes.
enum class ErrorKind {
  kIo,           ///< the file cannot be opened, read or written
  kTruncated,    ///< the file ends before the data it announces
  kCorrupt,      ///< the content contradicts itself or the format (bad offsets, absurd counts)
  kUnsupported,  ///< a valid file that uses a feature this reader does not handle
  kInvalid,      ///< a well-formed file whose content is not acceptable (NaN, duplicate names...)
  kVersion,      ///< a file written by a newer version of the format
};

/// An error about some input, with the file it came from and the problem.
class InputError : public std::runtime_error {
 public:
  InputError(ErrorKind kind, std::string file, std::string problem)
      : std::runtime_error(file.empty() ? problem : file + ": " + problem),
        kind_(kind),
        file_(std::move(file)),
        problem_(std::move(problem)) {}

  ErrorKind kind() const { return kind_; }
  /// The file the problem is in; may be empty for in-memory input.
  const std::string& file() const { return file_; }
  /// The problem, without the file name.
  const std::string& problem() const { return problem_; }

 private:
  ErrorKind kind_;
  std::string file_;
  std::string problem_;
};

}  // namespace skelfit
