// skelfit-bone-accuracy: measures the accuracy of the whole fit (local then global stage, as
// `skelfit fit` runs them, on the trial read back from a C3D file) on generated realistic gyms over
// several seeds, against the generator's truth, and prints one table row per seed:
//   the signed error of the 8 evaluated limb bones (mm), the worst of them, the joint-centre
//   RMS over frames (mean and worst over the 12 evaluated joints: hips, knees, ankles,
//   gleno-humeral, elbows, wrists), the marker residual RMS, the global stage's time and the
//   name of the worst joint.
//
//   skelfit-bone-accuracy [--seeds 31,4,12,77] [--seconds S] [--noise MM] [--artefact MM]
//                         [--gaps FRACTION] [--range FRACTION] [--global JSON]
//
// --global takes global settings as the project file stores them (globalSettingsFromJson), e.g.
// '{"huber_mm": 20}', to compare settings without rebuilding.

#include <cmath>
#include <cstdio>
#include <exception>
#include <iostream>
#include <string>
#include <thread>
#include <vector>

#include "GymGenerator.h"
#include "TestSupport.h"
#include "skelfit/core/Resources.h"
#include "skelfit/core/TrialIO.h"
#include "skelfit/solver/GlobalStage.h"
#include "skelfit/solver/LocalStage.h"

using namespace skelfit;

namespace {

const char* kJoints[] = {"LeftUpLeg",   "RightUpLeg",   "LeftLeg",  "RightLeg",
                         "LeftFoot",    "RightFoot",    "LeftArm",  "RightArm",
                         "LeftForeArm", "RightForeArm", "LeftHand", "RightHand"};
const char* kBones[] = {"LeftUpLeg-LeftLeg",    "RightUpLeg-RightLeg",   "LeftLeg-LeftFoot",
                        "RightLeg-RightFoot",   "LeftArm-LeftForeArm",   "RightArm-RightForeArm",
                        "LeftForeArm-LeftHand", "RightForeArm-RightHand"};
const char* kBoneColumns[] = {"LThigh", "RThigh", "LShank", "RShank",
                              "LUpArm", "RUpArm", "LFore",  "RFore"};

}  // namespace

int main(int argc, char** argv) {
  test::GymOptions options = test::realisticGymOptions(31);
  std::vector<unsigned> seeds = {31, 4, 12, 77};
  GlobalSettings settings;
  try {
    test::parseToolArguments(argc, argv, &options, [&](const std::string& option,
                                                       const std::string& value) {
      if (option == "--seeds") {
        seeds.clear();
        for (double seed : test::parseNumberListOption(option, value)) {
          seeds.push_back(static_cast<unsigned>(seed));
        }
      } else if (option == "--global") {
        settings = globalSettingsFromJson(value, "--global");
      } else {
        return false;
      }
      return true;
    });
  } catch (const std::exception& error) {
    std::cerr << "skelfit-bone-accuracy: " << error.what() << "\n";
    return 2;
  }

  const SkeletonTemplate humanoid = loadTemplate("humanoid");
  const MarkerSet markerSet = loadMarkerSet(options.markerSet);
  std::printf("%5s", "seed");
  for (const char* column : kBoneColumns) std::printf(" %7s", column);
  std::printf(" %7s %7s %7s %7s %7s  %s\n", "|bone|", "jMean", "jWorst", "resid", "globalS",
              "worst joint");
  double worstBone = 0.0, worstMean = 0.0, worstJoint = 0.0, worstResidual = 0.0;
  for (unsigned seed : seeds) {
    options.seed = seed;
    test::GymTrial gym = test::generateGym(options);
    gym.trial = test::throughC3dFile(gym.trial, "bone-accuracy");
    LocalSettings local;
    local.adjustment.threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
    const LocalResult localResult = runLocalStage(gym.trial, humanoid, markerSet, local);
    if (!localResult.adjustment.done) {
      std::printf("%5u  local stage produced no skeleton\n", seed);
      continue;
    }
    const GlobalResult result = runGlobalStage(gym.trial, localResult, markerSet, settings);
    const SkeletonTemplate& fitted = result.skeleton;
    std::printf("%5u", seed);
    double seedBone = 0.0;
    for (const char* bone : kBones) {
      const std::string name(bone);
      const int child = fitted.find(name.substr(name.find('-') + 1));
      const Articulation& a = fitted.articulation(child);
      const double error =
          a.lengthScale * a.restTranslation.norm() - gym.truth.boneLengths.at(name);
      std::printf(" %+7.2f", error);
      seedBone = std::max(seedBone, std::abs(error));
    }
    std::vector<double> squares(std::size(kJoints), 0.0);
    int posedFrames = 0;
    for (size_t f = 0; f < result.poses.size(); ++f) {
      if (!result.posed[f]) continue;
      const auto joints = jointPositions(fitted, result.poses[f]);
      for (size_t i = 0; i < std::size(kJoints); ++i) {
        const int j = fitted.find(kJoints[i]);
        squares[i] += (joints[j] - gym.truth.joints[f][j]).squaredNorm();
      }
      ++posedFrames;
    }
    double sum = 0.0, seedWorst = 0.0;
    const char* worstName = "";
    for (size_t i = 0; i < squares.size(); ++i) {
      const double rms = std::sqrt(squares[i] / std::max(1, posedFrames));
      sum += rms;
      if (rms > seedWorst) {
        seedWorst = rms;
        worstName = kJoints[i];
      }
    }
    const double mean = sum / std::size(kJoints);
    double globalSeconds = 0.0;
    for (const auto& [stage, seconds] : result.timings) {
      if (stage == "global") globalSeconds = seconds;
    }
    std::printf(" %7.2f %7.2f %7.2f %7.2f %7.2f  %s\n", seedBone, mean, seedWorst, result.rms,
                globalSeconds, worstName);
    std::fflush(stdout);
    worstBone = std::max(worstBone, seedBone);
    worstMean = std::max(worstMean, mean);
    worstJoint = std::max(worstJoint, seedWorst);
    worstResidual = std::max(worstResidual, result.rms);
  }
  std::printf(
      "over seeds: worst bone %.2f mm, worst joint mean %.2f mm, worst joint %.2f mm, "
      "worst residual %.2f mm\n",
      worstBone, worstMean, worstJoint, worstResidual);
  return 0;
}
