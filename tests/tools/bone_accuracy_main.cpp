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
//                         [--zoo] [--lab zup|yup|alternate] [--heading DEG] [--noise-only]
//                         [--extended] [--truth-start]
//
// --global takes global settings as the project file stores them (globalSettingsFromJson), e.g.
// '{"huber_mm": 20}', to compare settings without rebuilding.
//
// --zoo fits zoo actors (GymActor::kZoo: joint and marker placement off the template's, the
// motion varied; seeds 1-8 by default), in a Y-up lab for odd seeds and a Z-up lab for even ones
// unless --lab says otherwise, at a seeded heading unless --heading says otherwise, and prints the
// extended table: per actor the lab, the signed error of the 8 limb bones, the worst bone, the
// joint-centre RMS mean and worst (named) of the local stage's per-frame estimates and of the
// whole fit, the marker residual, how many of the 8 limb bones lie within 2 standard deviations
// (GlobalResult::boneLengthSd) of the truth, the global stage's time; then a line of means, the
// mean RMS of each joint over the actors for both stages and, per bone, over how many actors it
// was within 2 SD; then the same per-joint means for the trunk and shoulder-girdle joints
// (test::trunkJointNames: lumbar, thoracic, neck, head and sternoclavicular joints; nan where the
// local stage does not estimate one), the whole fit's mean and worst over all 18 joints, and how
// many of those joints' RMS errors lie within twice their precision
// (GlobalResult::JointOffset::precision), the ratio of error to precision over them (median, RMS,
// 90th percentile: 1 where the precision says what the error is) and those beyond twice it,
// named with their error and precision; without skin artefact also how many lie within
// max(local + 0.5, 1.5) mm (the noise-only bound; 1.5 mm where the local stage has no
// estimate), naming those beyond it.
// --extended prints that table for template actors too. --noise-only is the preset of 0.2 mm
// noise, no skin artefact and no gaps (explicit --noise, --artefact, --gaps still override it).
// --truth-start hands the global stage the generator's true skeleton in place of the local
// stage's (the local stage's poses and joint estimates stay): a fit that ends where it ends from
// its own start has found the least-squares optimum of the markers, not a basin its start chose.
// The landmark prior then measures the marker set's nominal placements from the true joints, so
// where the actor's joints sit far from the template's relative to the markers (a forearm's
// carrying angle turns its wrist 20-65 mm off the template's line) that prior pulls the fit.

#include <algorithm>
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

const char* kBoneColumns[] = {"LThigh", "RThigh", "LShank", "RShank",
                              "LUpArm", "RUpArm", "LFore",  "RFore"};

/// Mean and worst (named) of some joints' RMS distances to the truth over the frames where the
/// joint is known (by default the 12 evaluated joints).
struct JointFigures {
  double mean = 0.0;
  double worst = 0.0;
  std::string worstName;
  std::vector<double> rms;  ///< per joint of `names`
};

JointFigures jointFigures(const std::vector<std::vector<Eigen::Vector3d>>& truth,
                          const std::vector<std::vector<Eigen::Vector3d>>& estimate,
                          const SkeletonTemplate& skeleton,
                          const std::vector<std::string>& names = test::evaluatedJointNames()) {
  JointFigures out;
  double sum = 0.0;
  for (const std::string& name : names) {
    const int j = skeleton.find(name);
    double squares = 0.0;
    int frames = 0;
    for (size_t f = 0; f < estimate.size() && f < truth.size(); ++f) {
      if (estimate[f].empty() || !estimate[f][j].allFinite()) continue;
      squares += (estimate[f][j] - truth[f][j]).squaredNorm();
      ++frames;
    }
    const double rms = frames > 0 ? std::sqrt(squares / frames) : NAN;
    out.rms.push_back(rms);
    sum += rms;
    if (std::isnan(out.worst)) continue;  // a joint never estimated stays the worst
    if (std::isnan(rms) || rms > out.worst) {
      out.worst = rms;
      out.worstName = name;
    }
  }
  out.mean = sum / names.size();
  return out;
}

std::string labName(test::GymLab lab) { return lab == test::GymLab::kYUp ? "Yup" : "Zup"; }

}  // namespace

int main(int argc, char** argv) {
  // Flags (options without a value) first, so that the presets they select can be overridden.
  bool zoo = false, noiseOnly = false, extended = false, truthStart = false;
  std::vector<char*> rest = {argv[0]};
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--zoo") {
      zoo = true;
    } else if (arg == "--noise-only") {
      noiseOnly = true;
    } else if (arg == "--extended") {
      extended = true;
    } else if (arg == "--truth-start") {
      truthStart = true;
    } else {
      rest.push_back(argv[i]);
    }
  }
  test::GymOptions options = test::realisticGymOptions(31);
  if (noiseOnly) test::makeNoiseOnly(&options);
  std::vector<unsigned> seeds = {31, 4, 12, 77};
  if (zoo) seeds = {1, 2, 3, 4, 5, 6, 7, 8};
  std::string lab = "alternate";
  GlobalSettings settings;
  try {
    test::parseToolArguments(
        static_cast<int>(rest.size()), rest.data(), &options,
        [&](const std::string& option, const std::string& value) {
          if (option == "--seeds") {
            seeds.clear();
            for (double seed : test::parseNumberListOption(option, value)) {
              if (seed < 0 || seed > 4294967295.0 || seed != std::floor(seed)) {
                throw std::invalid_argument("--seeds: expected non-negative integers");
              }
              seeds.push_back(static_cast<unsigned>(seed));
            }
          } else if (option == "--global") {
            settings = globalSettingsFromJson(value, "--global");
          } else if (option == "--lab") {
            if (value != "zup" && value != "yup" && value != "alternate") {
              throw std::invalid_argument("--lab: expected zup, yup or alternate");
            }
            lab = value;
          } else if (option == "--heading") {
            const double degrees = test::parseNumberOption(option, value);
            if (!std::isfinite(degrees)) throw std::invalid_argument("--heading: expected degrees");
            options.headingDegrees = degrees;
          } else {
            return false;
          }
          return true;
        });
  } catch (const std::exception& error) {
    std::cerr << "skelfit-bone-accuracy: " << error.what() << "\n";
    return 2;
  }
  if (zoo) {
    options.actor = test::GymActor::kZoo;
    extended = true;
  } else if (lab != "alternate") {
    options.lab = lab == "yup" ? test::GymLab::kYUp : test::GymLab::kZUp;
  }

  const SkeletonTemplate humanoid = loadTemplate("humanoid");
  const MarkerSet markerSet = loadMarkerSet(options.markerSet);
  if (extended) {
    std::printf("%5s %3s", "seed", "lab");
    for (const char* column : kBoneColumns) std::printf(" %7s", column);
    std::printf(" %7s %7s %7s %7s %7s %7s %4s %7s  %-12s %s\n", "|bone|", "lMean", "lWorst",
                "jMean", "jWorst", "resid", "2SD", "globalS", "local worst", "worst joint");
  } else {
    std::printf("%5s", "seed");
    for (const char* column : kBoneColumns) std::printf(" %7s", column);
    std::printf(" %7s %7s %7s %7s %7s  %s\n", "|bone|", "jMean", "jWorst", "resid", "globalS",
                "worst joint");
  }
  double worstBone = 0.0, worstMean = 0.0, worstJoint = 0.0, worstResidual = 0.0;
  // Sums for the extended table's line of means.
  int actors = 0, within = 0, bonesCounted = 0;
  // Joints (evaluated and trunk) whose RMS error is within twice their precision
  // (GlobalResult::JointOffset::precision), and those that have one.
  int jointsWithin = 0, jointsWithPrecision = 0;
  std::string beyondPrecision;  // the others: seed, joint, RMS error (precision)
  std::vector<double> precisionRatios;  // RMS error / precision, per joint with one
  // Joints whose RMS is within max(local + 0.5, 1.5) mm, of those counted; the others, named.
  int jointsWithinBound = 0, jointsBounded = 0;
  std::string beyondBound;
  std::vector<int> withinPerBone(test::limbBoneNames().size(), 0);
  std::vector<double> localPerJoint(test::evaluatedJointNames().size(), 0.0),
      wholePerJoint(test::evaluatedJointNames().size(), 0.0),
      localPerTrunkJoint(test::trunkJointNames().size(), 0.0),
      wholePerTrunkJoint(test::trunkJointNames().size(), 0.0);
  // Over the evaluated and the trunk joints together: the whole fit's mean and worst per actor.
  double sumAllMean = 0.0, sumAllWorst = 0.0;
  double sumBone = 0.0, sumAbsBone = 0.0, sumLocalMean = 0.0, sumLocalWorst = 0.0, sumMean = 0.0,
         sumWorst = 0.0, sumResidual = 0.0;
  for (unsigned seed : seeds) {
    options.seed = seed;
    if (zoo) {
      const bool yUp = lab == "alternate" ? seed % 2 == 1 : lab == "yup";
      options.lab = yUp ? test::GymLab::kYUp : test::GymLab::kZUp;
    }
    test::GymTrial gym = test::generateGym(options);
    gym.trial = test::throughC3dFile(gym.trial, "bone-accuracy");
    LocalSettings local;
    local.adjustment.threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
    LocalResult localResult = runLocalStage(gym.trial, humanoid, markerSet, local);
    if (truthStart) localResult.adjustment.skeleton = gym.truth.skeleton;
    if (!localResult.adjustment.done) {
      std::printf("%5u  local stage produced no skeleton\n", seed);
      continue;
    }
    const GlobalResult result = runGlobalStage(gym.trial, localResult, markerSet, settings);
    const SkeletonTemplate& fitted = result.skeleton;
    std::printf("%5u", seed);
    if (extended) std::printf(" %3s", labName(options.lab).c_str());
    double seedBone = 0.0;
    int seedWithin = 0;
    for (size_t b = 0; b < test::limbBoneNames().size(); ++b) {
      const std::string& name = test::limbBoneNames()[b];
      const int child = fitted.find(name.substr(name.find('-') + 1));
      const Articulation& a = fitted.articulation(child);
      const double error =
          a.lengthScale * a.restTranslation.norm() - gym.truth.boneLengths.at(name);
      std::printf(" %+7.2f", error);
      seedBone = std::max(seedBone, std::abs(error));
      sumAbsBone += std::abs(error);
      const auto sd = result.boneLengthSd.find(name);
      if (sd != result.boneLengthSd.end() && std::abs(error) <= 2.0 * sd->second) {
        ++seedWithin;
        if (extended) ++withinPerBone[b];
      }
    }
    std::vector<std::vector<Eigen::Vector3d>> fittedJoints(result.poses.size());
    for (size_t f = 0; f < result.poses.size(); ++f) {
      if (result.posed[f]) fittedJoints[f] = jointPositions(fitted, result.poses[f]);
    }
    const JointFigures whole = jointFigures(gym.truth.joints, fittedJoints, fitted);
    double globalSeconds = 0.0;
    for (const auto& [stage, seconds] : result.timings) {
      if (stage == "global") globalSeconds = seconds;
    }
    if (extended) {
      std::vector<std::vector<Eigen::Vector3d>> localJoints(
          gym.trial.frameCount(),
          std::vector<Eigen::Vector3d>(humanoid.articulationCount(),
                                       Eigen::Vector3d::Constant(NAN)));
      for (const JointEstimate& joint : localResult.joints) {
        if (joint.articulation < 0) continue;
        for (size_t f = 0; f < joint.positions.size() && f < localJoints.size(); ++f) {
          localJoints[f][joint.articulation] = joint.positions[f];
        }
      }
      const JointFigures localFigures = jointFigures(gym.truth.joints, localJoints, humanoid);
      const JointFigures localTrunk =
          jointFigures(gym.truth.joints, localJoints, humanoid, test::trunkJointNames());
      const JointFigures wholeTrunk =
          jointFigures(gym.truth.joints, fittedJoints, fitted, test::trunkJointNames());
      for (size_t j = 0; j < test::trunkJointNames().size(); ++j) {
        localPerTrunkJoint[j] += localTrunk.rms[j];
        wholePerTrunkJoint[j] += wholeTrunk.rms[j];
      }
      const double evaluated = static_cast<double>(test::evaluatedJointNames().size());
      const double trunk = static_cast<double>(test::trunkJointNames().size());
      sumAllMean += (whole.mean * evaluated + wholeTrunk.mean * trunk) / (evaluated + trunk);
      sumAllWorst += std::max(whole.worst, wholeTrunk.worst);
      const auto countWithin = [&](const std::vector<std::string>& names, const JointFigures& f) {
        for (size_t j = 0; j < names.size(); ++j) {
          const GlobalResult::JointOffset* joint = result.jointOffset(names[j]);
          if (joint == nullptr || !std::isfinite(joint->precision)) continue;
          ++jointsWithPrecision;
          precisionRatios.push_back(f.rms[j] / joint->precision);
          if (f.rms[j] <= 2.0 * joint->precision) {
            ++jointsWithin;
          } else {
            char text[96];
            std::snprintf(text, sizeof text, " %u:%s %.1f (%.1f)", seed, names[j].c_str(),
                          f.rms[j], joint->precision);
            beyondPrecision += text;
          }
        }
      };
      countWithin(test::evaluatedJointNames(), whole);
      countWithin(test::trunkJointNames(), wholeTrunk);
      // The noise-only bound: every joint's RMS within max(local + 0.5, 1.5) mm (1.5 where the
      // local stage has no estimate).
      const auto countBound = [&](const std::vector<std::string>& names, const JointFigures& l,
                                  const JointFigures& w) {
        for (size_t j = 0; j < names.size(); ++j) {
          const double bound = std::isfinite(l.rms[j]) ? std::max(l.rms[j] + 0.5, 1.5) : 1.5;
          ++jointsBounded;
          if (w.rms[j] <= bound) {
            ++jointsWithinBound;
          } else {
            char text[96];
            std::snprintf(text, sizeof text, " %u:%s %.2f (local %.2f)", seed, names[j].c_str(),
                          w.rms[j], l.rms[j]);
            beyondBound += text;
          }
        }
      };
      countBound(test::evaluatedJointNames(), localFigures, whole);
      countBound(test::trunkJointNames(), localTrunk, wholeTrunk);
      std::printf(" %7.2f %7.2f %7.2f %7.2f %7.2f %7.2f %2d/8 %7.2f  %-12s %s\n", seedBone,
                  localFigures.mean, localFigures.worst, whole.mean, whole.worst, result.rms,
                  seedWithin, globalSeconds, localFigures.worstName.c_str(),
                  whole.worstName.c_str());
      ++actors;
      for (size_t j = 0; j < test::evaluatedJointNames().size(); ++j) {
        localPerJoint[j] += localFigures.rms[j];
        wholePerJoint[j] += whole.rms[j];
      }
      within += seedWithin;
      bonesCounted += 8;
      sumBone += seedBone;
      sumLocalMean += localFigures.mean;
      sumLocalWorst += localFigures.worst;
      sumMean += whole.mean;
      sumWorst += whole.worst;
      sumResidual += result.rms;
    } else {
      std::printf(" %7.2f %7.2f %7.2f %7.2f %7.2f  %s\n", seedBone, whole.mean, whole.worst,
                  result.rms, globalSeconds, whole.worstName.c_str());
    }
    std::fflush(stdout);
    worstBone = std::max(worstBone, seedBone);
    worstMean = std::max(worstMean, whole.mean);
    worstJoint = std::max(worstJoint, whole.worst);
    worstResidual = std::max(worstResidual, result.rms);
  }
  if (extended && actors > 0) {
    std::printf(
        "means over %d actors: worst bone %.2f mm, mean |bone| %.2f mm, local joints mean %.2f "
        "worst %.2f mm, whole fit joints mean %.2f worst %.2f mm, residual %.2f mm, within 2 SD "
        "%d/%d (%.0f %%)\n",
        actors, sumBone / actors, sumAbsBone / bonesCounted, sumLocalMean / actors,
        sumLocalWorst / actors, sumMean / actors, sumWorst / actors, sumResidual / actors, within,
        bonesCounted, 100.0 * within / bonesCounted);
    std::printf("joint RMS per joint, mean over actors (local / whole fit):");
    for (size_t j = 0; j < test::evaluatedJointNames().size(); ++j) {
      std::printf(" %s %.1f/%.1f", test::evaluatedJointNames()[j].c_str(),
                  localPerJoint[j] / actors, wholePerJoint[j] / actors);
    }
    std::printf("\n");
    std::printf("trunk and shoulder girdle joints, RMS mean over actors (local / whole fit):");
    for (size_t j = 0; j < test::trunkJointNames().size(); ++j) {
      std::printf(" %s %.1f/%.1f", test::trunkJointNames()[j].c_str(),
                  localPerTrunkJoint[j] / actors, wholePerTrunkJoint[j] / actors);
    }
    std::printf("\n");
    std::printf("all %zu joints (evaluated and trunk), whole fit: mean %.2f mm, worst %.2f mm "
                "(means over actors)\n",
                test::evaluatedJointNames().size() + test::trunkJointNames().size(),
                sumAllMean / actors, sumAllWorst / actors);
    std::printf("joints within twice their precision: %d/%d (%.0f %%)\n", jointsWithin,
                jointsWithPrecision,
                jointsWithPrecision > 0 ? 100.0 * jointsWithin / jointsWithPrecision : 0.0);
    if (!precisionRatios.empty()) {
      std::vector<double> sorted = precisionRatios;
      std::sort(sorted.begin(), sorted.end());
      double squares = 0.0;
      for (double r : sorted) squares += r * r;
      std::printf("RMS error / precision over those joints: median %.2f, RMS %.2f, 90th "
                  "percentile %.2f\n",
                  sorted[sorted.size() / 2], std::sqrt(squares / sorted.size()),
                  sorted[std::min(sorted.size() - 1, sorted.size() * 9 / 10)]);
    }
    std::printf("beyond twice their precision (seed:joint RMS (precision), mm):%s\n",
                beyondPrecision.empty() ? " none" : beyondPrecision.c_str());
    if (options.skinArtefactMm == 0.0) {
      std::printf("joints within max(local + 0.5, 1.5) mm: %d/%d; beyond (seed:joint whole "
                  "fit):%s\n",
                  jointsWithinBound, jointsBounded,
                  beyondBound.empty() ? " none" : beyondBound.c_str());
    }
    std::printf("within 2 SD per bone:");
    for (size_t b = 0; b < test::limbBoneNames().size(); ++b) {
      std::printf(" %s %d/%d", kBoneColumns[b], withinPerBone[b], actors);
    }
    std::printf("\n");
  }
  std::printf(
      "over seeds: worst bone %.2f mm, worst joint mean %.2f mm, worst joint %.2f mm, "
      "worst residual %.2f mm\n",
      worstBone, worstMean, worstJoint, worstResidual);
  return 0;
}
