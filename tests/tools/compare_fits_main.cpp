// skelfit-compare-fits: how far one `skelfit fit` output lies from another of the same trial (a
// faulted trial's fit against the intact one's): per limb bone the difference of report.json's
// lengths, per evaluated joint (hips, knees, ankles, gleno-humeral joints, elbows, wrists) the
// mean distance over the frames both place it (joints.csv), then the worst bone, the mean over
// the joints, and the faults the second report names.
//
//   skelfit-compare-fits REFERENCE_DIR OTHER_DIR

#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>

#include "TestSupport.h"

using namespace skelfit;

int main(int argc, char** argv) {
  if (argc != 3) {
    std::cerr << "usage: skelfit-compare-fits REFERENCE_DIR OTHER_DIR\n";
    return 2;
  }
  try {
    const std::filesystem::path a = argv[1], b = argv[2];
    const test::FitDifference d = test::compareFitOutputs(a, b);
    for (const auto& [bone, diff] : d.bones) std::printf("bone  %-24s %+8.2f mm\n", bone.c_str(), diff);
    for (const auto& [joint, mean] : d.joints) {
      std::printf("joint %-24s %8.2f mm\n", joint.c_str(), mean);
    }
    std::printf("worst bone %.2f mm (%s), joints mean %.2f mm, worst joint %.2f mm (%s)\n",
                d.worstBone, d.worstBoneName.c_str(), d.jointsMean, d.worstJoint,
                d.worstJointName.c_str());
    const auto reportB = nlohmann::json::parse(test::readFileBytes(b / "report.json"));
    if (reportB.contains("faults")) {
      for (const auto& fault : reportB["faults"]) {
        std::printf("fault %-8s %-9s %4d frames in %zu stretches\n",
                    fault["marker"].get<std::string>().c_str(),
                    fault["kind"].get<std::string>().c_str(), fault["frame_count"].get<int>(),
                    fault["frames"].size());
      }
    }
  } catch (const std::exception& error) {
    std::cerr << "skelfit-compare-fits: " << error.what() << "\n";
    return 2;
  }
  return 0;
}
