// libFuzzer harness: the C3D reader on arbitrary bytes. Bad input must raise InputError; any
// other exception, a crash or a sanitizer report is a finding.
#include <cstddef>
#include <cstdint>
#include <string>

#include "skelfit/core/Error.h"
#include "skelfit/core/TrialIO.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const skelfit::MarkerTrial trial =
        skelfit::parseC3d(std::string(reinterpret_cast<const char*>(data), size), "fuzz.c3d");
    // Touch what was read: every sample and label.
    volatile double sum = trial.missingFraction();
    for (int f = 0; f < trial.frameCount(); ++f) {
      for (int m = 0; m < trial.markerCount(); ++m) {
        if (!trial.isMissing(f, m)) sum = sum + trial.position(f, m).x();
      }
    }
    for (const std::string& label : trial.labels()) sum = sum + static_cast<double>(label.size());
  } catch (const skelfit::InputError&) {
  }
  return 0;
}
