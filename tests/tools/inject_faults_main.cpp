// skelfit-inject-faults: writes a marker trial with capture faults injected (issue 14's case by
// default: LKNE and LTHI swapped for 5 s from 30 % of the trial, LFWT on a ghost 80 mm away in 40
// scattered frames, LUPA coming off at 55 % and lying on the floor, RFIN missing in alternate 1 s
// stretches), and prints what it injected (file frame numbers).
//
//   skelfit-inject-faults IN OUT [--seed N] [--swap A,B] [--ghost M] [--detach M] [--drop M]
//                         [--drop-seconds S] [--ghost-frames N] [--up x|y|z]
//                         [--as-gaps]
//
// --drop-seconds sets the length of the dropped marker's alternate stretches (default 1 s; one
// frame's time drops every other frame).
// A label may be given without the file's subject prefix; "-" injects nothing of that kind.
// --as-gaps writes the intact trial with the samples those faults lose hidden instead
// (test::hideInjectedFaults; a swap loses none, its labels exchanged back): fitted and compared
// with the intact trial's fit, it measures what the lost samples alone cost, the floor under any
// fault detection.

#include <cstdio>
#include <iostream>
#include <string>

#include "FaultInjection.h"
#include "TestSupport.h"
#include "skelfit/core/TrialIO.h"

using namespace skelfit;

int main(int argc, char** argv) {
  if (argc < 3) {
    std::cerr << "usage: skelfit-inject-faults IN OUT [--seed N] [--swap A,B] [--ghost M] "
                 "[--detach M] [--drop M] [--drop-seconds S] [--ghost-frames N] [--up x|y|z] "
                 "[--as-gaps]\n";
    return 2;
  }
  const std::string in = argv[1], out = argv[2];
  test::FaultInjection injection;
  bool asGaps = false;
  try {
    for (int i = 3; i < argc; i += 2) {
      const std::string option = argv[i];
      if (option == "--as-gaps") {
        asGaps = true;
        --i;  // a flag: no value follows
        continue;
      }
      if (i + 1 >= argc) throw std::invalid_argument(option + ": no value given");
      std::string value = argv[i + 1];
      const std::string label = value == "-" ? std::string() : value;
      if (option == "--seed") {
        injection.seed = static_cast<unsigned>(test::parseNumberOption(option, value));
      } else if (option == "--swap") {
        const size_t comma = value.find(',');
        if (value != "-" && comma == std::string::npos) {
          throw std::invalid_argument("--swap: expected A,B");
        }
        injection.swapA = value == "-" ? "" : value.substr(0, comma);
        injection.swapB = value == "-" ? "" : value.substr(comma + 1);
      } else if (option == "--ghost") {
        injection.ghost = label;
      } else if (option == "--ghost-frames") {
        injection.ghostFrames = static_cast<int>(test::parseNumberOption(option, value));
      } else if (option == "--detach") {
        injection.detached = label;
      } else if (option == "--drop") {
        injection.dropped = label;
      } else if (option == "--drop-seconds") {
        injection.dropSeconds = test::parseNumberOption(option, value);
        if (!(injection.dropSeconds > 0.0)) {
          throw std::invalid_argument("--drop-seconds: expected > 0");
        }
      } else if (option == "--up") {
        if (value != "x" && value != "y" && value != "z") {
          throw std::invalid_argument("--up: expected x, y or z");
        }
        injection.up = value[0] - 'x';
      } else {
        throw std::invalid_argument("unknown option '" + option + "'");
      }
    }
    const MarkerTrial trial = readTrial(in);
    test::InjectedFaults injected;
    const MarkerTrial faulted = test::injectFaults(trial, injection, &injected);
    writeC3d(asGaps ? test::hideInjectedFaults(trial, injection, injected) : faulted, out);
    if (asGaps) std::printf("as gaps: the faults' samples hidden, nothing corrupted\n");
    const int first = trial.firstFrame();
    if (!injected.swap.empty()) {
      std::printf("swap %s,%s frames %d-%d\n", injection.swapA.c_str(), injection.swapB.c_str(),
                  injected.swap[0].first + first, injected.swap[0].last + first);
    }
    if (!injected.ghostFrames.empty()) {
      std::printf("ghost %s %zu frames:", injection.ghost.c_str(), injected.ghostFrames.size());
      for (int f : injected.ghostFrames) std::printf(" %d", f + first);
      std::printf("\n");
    }
    if (injected.detachedFrom >= 0) {
      std::printf("detached %s from frame %d\n", injection.detached.c_str(),
                  injected.detachedFrom + first);
    }
    if (!injected.dropped.empty()) {
      std::printf("dropped %s in %zu stretches from frame %d\n", injection.dropped.c_str(),
                  injected.dropped.size(), injected.dropped[0].first + first);
    }
  } catch (const std::exception& error) {
    std::cerr << "skelfit-inject-faults: " << error.what() << "\n";
    return 2;
  }
  return 0;
}
