// skelfit convert IN OUT [C3D options]: rewrites a marker trial as C3D or TRC.

#include <cctype>
#include <filesystem>
#include <string>
#include <vector>

#include "CommandSupport.h"
#include "Commands.h"
#include "skelfit/core/Error.h"
#include "skelfit/core/TrialIO.h"

namespace skelfit::cli {

namespace {

constexpr const char* kConvertUsage =
    "usage: skelfit convert IN OUT [--processor intel|dec|mips] [--storage float|int] "
    "[--units mm|cm|m]";

}  // namespace

int runConvert(const Arguments& arguments) {
  std::vector<std::string> files;
  C3dWriteOptions options;
  bool c3dOptionGiven = false;
  for (std::size_t i = 0; i < arguments.size(); ++i) {
    const std::string& argument = arguments[i];
    if (argument == "--processor" || argument == "--storage" || argument == "--units") {
      if (i + 1 >= arguments.size()) {
        printError(argument + " needs a value (" + kConvertUsage + ")");
        return kExitBadInput;
      }
      const std::string& value = arguments[++i];
      c3dOptionGiven = true;
      if (argument == "--processor") {
        if (value == "intel") {
          options.processor = C3dProcessor::kIntel;
        } else if (value == "dec") {
          options.processor = C3dProcessor::kDec;
        } else if (value == "mips") {
          options.processor = C3dProcessor::kMips;
        } else {
          printError("--processor must be intel, dec or mips, not '" + value + "'");
          return kExitBadInput;
        }
      } else if (argument == "--storage") {
        if (value != "float" && value != "int") {
          printError("--storage must be float or int, not '" + value + "'");
          return kExitBadInput;
        }
        options.floatStorage = value == "float";
      } else {
        if (value != "mm" && value != "cm" && value != "m") {
          printError("--units must be mm, cm or m, not '" + value + "'");
          return kExitBadInput;
        }
        options.units = value;
      }
    } else if (!argument.empty() && argument[0] == '-') {
      printError("unknown option '" + argument + "' (" + kConvertUsage + ")");
      return kExitBadInput;
    } else {
      files.push_back(argument);
    }
  }
  if (files.size() != 2 || files[0].empty() || files[1].empty()) {
    printError(kConvertUsage);
    return kExitBadInput;
  }
  const std::string& input = files[0];
  const std::string& output = files[1];
  const std::string outputExtension = lowerExtension(output);
  if (outputExtension != ".c3d" && outputExtension != ".trc") {
    printError(output + ": output must end in .c3d or .trc");
    return kExitBadInput;
  }
  if (outputExtension == ".trc" && c3dOptionGiven) {
    printError(output + ": --processor, --storage and --units apply to C3D output only");
    return kExitBadInput;
  }
  MarkerTrial trial;
  try {
    trial = readTrial(input);
  } catch (const InputError& error) {
    printError(error.file().empty() ? input + ": " + error.problem() : error.what());
    return kExitBadInput;
  } catch (const std::exception& error) {
    printError(input + ": " + error.what());
    return kExitBadInput;
  }
  // Failing to write the output is a failed job (exit 1), not bad input.
  try {
    if (outputExtension == ".c3d") {
      writeC3d(trial, output, options);
    } else {
      writeTrc(trial, output);
    }
    return kExitOk;
  } catch (const std::exception& error) {
    printError(errorMessage(error, output));
    return kExitFailed;
  }
}

}  // namespace skelfit::cli
