// skelfit info FILE: one JSON object describing a marker trial.

#include <iostream>
#include <nlohmann/json.hpp>

#include "CommandSupport.h"
#include "Commands.h"
#include "skelfit/core/Error.h"
#include "skelfit/core/MarkerCopies.h"
#include "skelfit/core/TrialIO.h"

namespace skelfit::cli {

int runInfo(const Arguments& arguments) {
  if (arguments.size() != 1 || arguments[0].empty() || arguments[0][0] == '-') {
    printError("usage: skelfit info FILE");
    return kExitBadInput;
  }
  const std::string& file = arguments[0];
  try {
    const MarkerTrial trial = readTrial(file);
    nlohmann::ordered_json out;
    out["markers"] = trial.markerCount();
    out["labels"] = trial.labels();
    out["frames"] = trial.frameCount();
    out["rate"] = trial.rate();
    out["units"] = trial.sourceUnits();
    out["first_frame"] = trial.firstFrame();
    out["missing_fraction"] = trial.missingFraction();
    out["warnings"] = trial.warnings();
    // Exact copies of other markers; without a marker set, a labelled marker is kept over an
    // unlabelled `*N` one, else the first of the two in the file.
    nlohmann::ordered_json copies = nlohmann::ordered_json::array();
    const std::vector<int> copyOf = duplicateMarkers(trial, MarkerSet{});
    for (int m = 0; m < trial.markerCount(); ++m) {
      if (copyOf[m] >= 0) {
        copies.push_back({{"marker", trial.labels()[m]}, {"of", trial.labels()[copyOf[m]]}});
      }
    }
    out["copies"] = copies;
    // Model outputs by the C3D group that lists them ({"ANGLES": ["LHipAngles", ...]}).
    nlohmann::ordered_json outputs = nlohmann::ordered_json::object();
    for (int m = 0; m < trial.markerCount(); ++m) {
      if (trial.isModelOutput(m)) outputs[trial.pointGroup(m)].push_back(trial.labels()[m]);
    }
    out["model_outputs"] = outputs;
    std::cout << out.dump() << "\n";
    return kExitOk;
  } catch (const std::exception& error) {
    printError(errorMessage(error, file));
    return kExitBadInput;
  }
}

}  // namespace skelfit::cli
