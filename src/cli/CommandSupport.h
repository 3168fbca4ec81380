#pragma once
// Pieces shared by the commands: option values, error messages, the BVH options and JSON numbers
// (joints.csv and the other output files of a solved trial: skelfit/solver/TrialOutputs.h).

#include <chrono>
#include <exception>
#include <functional>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "Commands.h"
#include "skelfit/core/Bvh.h"
#include "skelfit/core/MarkerTrial.h"
#include "skelfit/core/SkeletonTemplate.h"
#include "skelfit/solver/GlobalStage.h"
#include "skelfit/solver/TrialOutputs.h"

namespace skelfit::cli {

/// The value of the option at arguments[*i], advancing *i to it; false and `why` ("--out needs a
/// value") when the option is the last argument.
bool optionValue(const Arguments& arguments, size_t* i, std::string* value, std::string* why);

/// The one line for an error caught at the command-line boundary: an InputError's own text
/// ("FILE: problem"), or "context: what" when it names no file.
std::string errorMessage(const std::exception& error, const std::string& context);

/// A name usable as a directory: letters, digits, '-' and '_' kept, other characters '-'; "trial"
/// when nothing is left.
std::string safeName(const std::string& text);

/// A path's extension in lower case (".glb").
std::string lowerExtension(const std::string& path);

/// A JSON number, or null when not finite.
nlohmann::ordered_json finite(double value);

/// Parses a --bvh-units value (mm, cm, m); false when it is none of them.
bool parseBvhUnits(const std::string& text, BvhUnits* units);

/// A finite number >= 0 from `option`'s value `text`; false and a message ("--huber needs a
/// finite number >= 0, not 'x'") otherwise.
bool parseNonNegative(const std::string& option, const std::string& text, double* value,
                      std::string* why);

/// A --threads value: a whole number from 1 to 256; false and a message otherwise.
bool parseThreads(const std::string& text, int* threads, std::string* why);

/// A --faults value: "detect" (true) or "ignore" (false); false and a message otherwise.
bool parseFaultsMode(const std::string& text, bool* detect, std::string* why);

/// Progress of a long command on stderr: one line rewritten in place ("skelfit fit: global
/// motion 42%, about 12 s left"), shown only when stderr is a terminal and --quiet was not
/// given, and erased when the object goes (or clear() is called) so that what follows starts on
/// a clean line. Safe to call from several threads.
class ProgressLine {
 public:
  /// `command` names the job in the line ("fit", "solve").
  ProgressLine(std::string command, bool quiet);
  ~ProgressLine();
  ProgressLine(const ProgressLine&) = delete;
  ProgressLine& operator=(const ProgressLine&) = delete;

  /// Whether anything is shown (stderr is a terminal and not quiet).
  bool enabled() const { return enabled_; }
  /// `stage` is `fraction` (0..1) done; the time left is the stage's, extrapolated from its
  /// elapsed time. Returns true (never cancels), to serve as a solver progress callback.
  bool update(const std::string& stage, double fraction);
  /// Erases the line.
  void clear();

 private:
  using Clock = std::chrono::steady_clock;
  std::string command_;
  bool enabled_ = false;
  std::mutex mutex_;
  std::string stage_;
  Clock::time_point stageStart_;
  Clock::time_point lastShown_;
  bool shown_ = false;
};

/// Whether standard error is a terminal.
bool standardErrorIsTerminal();

}  // namespace skelfit::cli
