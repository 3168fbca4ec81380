// skelfit-compare-fits: how far one `skelfit fit` output lies from another of the same trial (a
// faulted trial's fit against the intact one's): per limb bone the difference of report.json's
// lengths, per evaluated joint (hips, knees, ankles, gleno-humeral joints, elbows, wrists) the
// mean distance over the frames both place it (joints.csv), then the worst bone, the mean over
// the joints, and the faults the second report names.
//
//   skelfit-compare-fits REFERENCE_DIR OTHER_DIR

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>

#include "TestSupport.h"

using namespace skelfit;

namespace {

const char* kBones[] = {"LeftUpLeg-LeftLeg",    "RightUpLeg-RightLeg",   "LeftLeg-LeftFoot",
                        "RightLeg-RightFoot",   "LeftArm-LeftForeArm",   "RightArm-RightForeArm",
                        "LeftForeArm-LeftHand", "RightForeArm-RightHand"};
const char* kJoints[] = {"LeftUpLeg",   "RightUpLeg",   "LeftLeg",  "RightLeg",
                         "LeftFoot",    "RightFoot",    "LeftArm",  "RightArm",
                         "LeftForeArm", "RightForeArm", "LeftHand", "RightHand"};

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::cerr << "usage: skelfit-compare-fits REFERENCE_DIR OTHER_DIR\n";
    return 2;
  }
  try {
    const std::filesystem::path a = argv[1], b = argv[2];
    const auto reportA = nlohmann::json::parse(test::readFileBytes(a / "report.json"));
    const auto reportB = nlohmann::json::parse(test::readFileBytes(b / "report.json"));
    double worstBone = 0.0;
    std::string worstBoneName;
    for (const char* bone : kBones) {
      if (!reportA["bones"].contains(bone) || !reportB["bones"].contains(bone)) continue;
      const double d = reportB["bones"][bone].get<double>() - reportA["bones"][bone].get<double>();
      std::printf("bone  %-24s %+8.2f mm\n", bone, d);
      if (std::abs(d) > worstBone) {
        worstBone = std::abs(d);
        worstBoneName = bone;
      }
    }
    std::vector<std::string> namesA, namesB;
    const auto jointsA = test::readJointsCsv(a / "joints.csv", &namesA);
    const auto jointsB = test::readJointsCsv(b / "joints.csv", &namesB);
    double sum = 0.0, worstJoint = 0.0;
    int counted = 0;
    std::string worstJointName;
    for (const char* joint : kJoints) {
      const auto ia = std::find(namesA.begin(), namesA.end(), joint) - namesA.begin();
      const auto ib = std::find(namesB.begin(), namesB.end(), joint) - namesB.begin();
      if (ia == static_cast<long>(namesA.size()) || ib == static_cast<long>(namesB.size())) {
        continue;
      }
      double total = 0.0;
      int frames = 0;
      for (size_t f = 0; f < jointsA.size() && f < jointsB.size(); ++f) {
        const Eigen::Vector3d& pa = jointsA[f][ia];
        const Eigen::Vector3d& pb = jointsB[f][ib];
        if (!pa.allFinite() || !pb.allFinite()) continue;
        total += (pa - pb).norm();
        ++frames;
      }
      if (frames == 0) continue;
      const double mean = total / frames;
      std::printf("joint %-24s %8.2f mm\n", joint, mean);
      sum += mean;
      ++counted;
      if (mean > worstJoint) {
        worstJoint = mean;
        worstJointName = joint;
      }
    }
    std::printf("worst bone %.2f mm (%s), joints mean %.2f mm, worst joint %.2f mm (%s)\n",
                worstBone, worstBoneName.c_str(), counted ? sum / counted : NAN, worstJoint,
                worstJointName.c_str());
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
