// skelfit-real-actors: fits the real actors of tests/data/real with the solver (local then global
// stage, as `skelfit fit` runs them) and compares them with what their labs measured:
//
// The fits see only the marker set's markers of a file (not Nexus's outputs nor unlabelled
// points, which the partition would take for markers).
//
// - HDM05 actor bd (cmu41 marker set) against the lab's ASF skeleton: femur, tibia and humerus,
//   left and right, the fit's length beside the ASF's, the signed difference, the mean |diff|
//   and the marker residual RMS;
// - the Plug-in Gait movement trial (plugin-gait marker set) against the joint centres Vicon
//   Nexus wrote into the same file (LFEO/RFEO the knees, LTIO/RTIO the ankles, LHUO/RHUO the
//   elbows, LRAO/RRAO the wrists, LCLO/RCLO the shoulders): per joint the mean distance over the
//   frames where both are known, for the local stage's per-frame estimates and the whole fit, and
//   the mean over knees and ankles; for the whole fit also the hips, knees and ankles against
//   Plug-in Gait's definitions with the fitted flexion axes in place of the wands
//   (compareWithChordCentres), and the hips', knees' and elbows' flexion against the angles
//   Nexus's centres give (compareFlexionWithNexus), and the knee axes against the axes Nexus's
//   own femur and tibia frames turn about (compareKneeAxesWithNexusSegments); then the static
//   trial solved with the fitted skeleton (solveTrial), compared the same way;
// - OpenSim's subject01 (opensim-gait2354 marker set): the skeleton fitted to its walk, solved on
//   its static trial, against the midpoints of that trial's femoral epicondyle and malleolus
//   markers (the knees and ankles by their anatomical definitions; the walk lacks those markers).
//
//   skelfit-real-actors [--data DIR] [--threads N] [--global JSON]
//   skelfit-real-actors --prepare SOURCE [--data DIR]
//
// --global takes global settings as the project file stores them (globalSettingsFromJson), e.g.
// '{"free_offsets": false}', to compare settings without rebuilding.
// --data is the folder of the cut trials (default tests/data/real). --prepare rewrites them from
// the labs' original files in SOURCE (the folder holding hdm05/ and plugin-gait/ as staged from
// their repositories), with the project's C3D reader and writer: HDM05 bd scene 05-01 frames
// 1201-5400 (10-45 s, the arm exercises and the knee bends), every second one (60 Hz, all 44
// points); the Plug-in Gait trials whole (every frame), keeping the points of the plugin-gait
// marker set, Nexus's segment origins (PELO, LFEO, ... RHNO) and its femurs' proximal and lateral
// axis points (LFEP, LFEL, RFEP, RFEL), without the unlabelled points,
// angles, forces, moments and powers. The ASF is copied as it is.
//
// Exit codes: 0 done, 1 a fit failed, 2 bad input (`skelfit-real-actors: FILE: problem`).

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <iostream>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include "RealActors.h"
#include "TestSupport.h"
#include "skelfit/core/Error.h"
#include "skelfit/core/Resources.h"
#include "skelfit/core/TrialIO.h"
#include "skelfit/solver/GlobalStage.h"
#include "skelfit/solver/LocalStage.h"
#include "skelfit/solver/TrialSolve.h"

using namespace skelfit;
namespace fs = std::filesystem;

namespace {

const char* kHdmTrial = "hdm05/HDM_bd_05-01_cut.c3d";
const char* kHdmAsf = "hdm05/HDM_bd.asf";
const char* kGaitMovement = "plugin-gait/Movement_trial_cut.c3d";
const char* kGaitStatic = "plugin-gait/Static_trial_cut.c3d";
// In tests/data, whatever --data says (the TRCs are kept whole, under trc/).
const char* kOpenSimWalk = "trc/opensim-gait2354/subject01_walk1.trc";
const char* kOpenSimStatic = "trc/opensim-gait2354/subject01_static.trc";

struct AsfBone {
  const char* bone;  // the fit's "<Parent>-<Child>"
  const char* asf;   // the ASF's bone
};
const AsfBone kAsfBones[] = {{"LeftUpLeg-LeftLeg", "lfemur"},     {"RightUpLeg-RightLeg", "rfemur"},
                             {"LeftLeg-LeftFoot", "ltibia"},      {"RightLeg-RightFoot", "rtibia"},
                             {"LeftArm-LeftForeArm", "lhumerus"}, {"RightArm-RightForeArm", "rhumerus"}};

struct Fit {
  LocalResult local;
  GlobalResult global;
};

/// The fit of the marker set's markers of `trial` (the file's other points, such as Nexus's
/// joint centres or unlabelled points, are left out).
Fit fitTrial(const MarkerTrial& file, const std::string& markerSetName, int threads,
            GlobalSettings global) {
  const SkeletonTemplate humanoid = loadTemplate("humanoid");
  const MarkerSet markerSet = loadMarkerSet(markerSetName);
  const MarkerTrial trial = test::markerSetMarkersOnly(file, markerSet);
  Fit fit;
  LocalSettings local;
  // 0: every core, as for the global stage (the local stage's adjustment wants a count).
  local.adjustment.threads =
      threads > 0 ? std::min(threads, 64)
                  : static_cast<int>(std::clamp(std::thread::hardware_concurrency(), 1u, 64u));
  fit.local = runLocalStage(trial, humanoid, markerSet, local);
  if (!fit.local.adjustment.done) throw std::runtime_error("the local stage produced no skeleton");
  global.threads = threads;
  fit.global = runGlobalStage(trial, fit.local, markerSet, global);
  return fit;
}

double boneLength(const SkeletonTemplate& skeleton, const std::string& bone) {
  const Articulation& a = skeleton.articulation(skeleton.find(bone.substr(bone.find('-') + 1)));
  return a.lengthScale * a.restTranslation.norm();
}

std::vector<std::vector<Eigen::Vector3d>> localJoints(const LocalResult& local, int frames,
                                                      int articulations) {
  std::vector<std::vector<Eigen::Vector3d>> joints(
      frames, std::vector<Eigen::Vector3d>(articulations, Eigen::Vector3d::Constant(NAN)));
  for (const JointEstimate& joint : local.joints) {
    if (joint.articulation < 0) continue;
    for (int f = 0; f < frames && f < static_cast<int>(joint.positions.size()); ++f) {
      joints[f][joint.articulation] = joint.positions[f];
    }
  }
  return joints;
}

/// Mean over frames of the difference (fit - Nexus) along the knee's flexion axis, signed toward
/// the axis' direction in the lab, and its mean size across it, mm.
void kneeAxisSplit(const MarkerTrial& trial, const std::string& point, int joint,
                   const SkeletonTemplate& skeleton, const std::vector<Pose>& poses,
                   const std::vector<std::uint8_t>& posed, double* along, double* across) {
  const int m = trial.markerIndex(point);
  *along = *across = NAN;
  if (m < 0 || skeleton.articulation(joint).dofs.size() != 1) return;
  double sumAlong = 0.0, sumAcross = 0.0;
  int frames = 0;
  std::vector<Eigen::Isometry3d> world;
  for (int f = 0; f < trial.frameCount() && f < static_cast<int>(poses.size()); ++f) {
    if (trial.isMissing(f, m) || !posed[f]) continue;
    forwardKinematics(skeleton, poses[f], &world);
    const Eigen::Vector3d axis = world[joint].linear() * skeleton.articulation(joint).dofs[0].axis;
    const Eigen::Vector3d d = world[joint].translation() - trial.position(f, m);
    sumAlong += d.dot(axis);
    sumAcross += (d - axis * d.dot(axis)).norm();
    ++frames;
  }
  if (frames == 0) return;
  *along = sumAlong / frames;
  *across = sumAcross / frames;
}

/// Prints one line per Nexus joint centre and returns the mean over knees and ankles. With the
/// fit's poses, a knee's line also splits the difference along and across its flexion axis (the
/// solver puts a knee on its axis nearest the hip; Plug-in Gait halfway between the condyles).
double printNexusComparison(const char* title, const MarkerTrial& trial,
                            const SkeletonTemplate& skeleton,
                            const std::vector<std::vector<Eigen::Vector3d>>& joints,
                            const std::vector<Pose>* poses = nullptr,
                            const std::vector<std::uint8_t>* posed = nullptr) {
  std::printf("   %s\n", title);
  double kneesAndAnkles = 0.0;
  int counted = 0;
  for (const test::NexusJointCentre& centre : test::nexusJointCentres()) {
    int frames = 0;
    const double mean =
        test::meanDistance(trial, centre.point, skeleton.find(centre.joint), joints, &frames);
    std::printf("     %-13s vs %s  mean %7.1f mm over %4d frames", centre.joint.c_str(),
                centre.point.c_str(), mean, frames);
    double along = NAN, across = NAN;
    if (poses && posed) {
      kneeAxisSplit(trial, centre.point, skeleton.find(centre.joint), skeleton, *poses, *posed,
                    &along, &across);
    }
    if (std::isfinite(along)) {
      std::printf("  (along its axis %+.1f, across %.1f)", along, across);
    }
    std::printf("\n");
    const bool lower = centre.point.substr(1, 2) == "FE" || centre.point.substr(1, 2) == "TI";
    if (lower) {
      kneesAndAnkles += mean;
      ++counted;
    }
  }
  const double mean = kneesAndAnkles / std::max(1, counted);
  std::printf("     knees and ankles: mean %.1f mm\n", mean);
  return mean;
}

/// Hips, knees and ankles against Plug-in Gait with the fitted axes in place of the wands
/// (test::compareWithChordCentres); returns the mean over knees and ankles.
double printChordComparison(const MarkerTrial& trial, const SkeletonTemplate& skeleton,
                            const std::vector<Pose>& poses, const std::vector<std::uint8_t>& posed) {
  std::printf("   against Plug-in Gait with the fitted flexion axes in place of the wands\n");
  double sum = 0.0;
  int counted = 0;
  for (const test::ChordComparison& row : test::compareWithChordCentres(trial, skeleton, poses, posed)) {
    std::printf("     %-13s mean %7.1f mm over %4d frames", row.joint.c_str(), row.mean, row.frames);
    if (std::isfinite(row.inward)) {
      std::printf("  (into the joint %+.1f, proximal %+.1f)", row.inward, row.proximal);
    }
    if (std::isfinite(row.axisAngleDeg)) {
      std::printf("  fitted axis %.1f deg from Nexus's", row.axisAngleDeg);
    }
    std::printf("\n");
    if (row.joint.find("UpLeg") == std::string::npos) {
      sum += row.mean;
      ++counted;
    }
  }
  const double mean = sum / std::max(1, counted);
  std::printf("     knees and ankles: mean %.1f mm\n", mean);
  return mean;
}

/// The hips', knees' and elbows' flexion against the angles Nexus's joint centres give
/// (test::compareFlexionWithNexus).
void printFlexionComparison(const MarkerTrial& trial, const SkeletonTemplate& skeleton,
                            const std::vector<Pose>& poses, const std::vector<std::uint8_t>& posed) {
  std::printf("   flexion against the angles of Nexus's joint centres (hip: in Plug-in Gait's pelvis)\n");
  for (const test::FlexionComparison& row : test::compareFlexionWithNexus(trial, skeleton, poses, posed)) {
    std::printf("     %-13s %s Nexus %+6.1f to %+6.1f deg, fit - Nexus %+5.1f deg, SD %.1f deg",
                row.joint.c_str(), row.joint.find("UpLeg") != std::string::npos  ? "hip  "
                : row.joint.find("Arm") != std::string::npos ? "elbow"
                                                              : "knee ",
                row.nexusLow, row.nexusHigh, row.offset, row.sd);
    // A still trial's angles hardly move: their correlation would be noise.
    if (row.nexusHigh - row.nexusLow >= 10.0) std::printf(", correlation %.3f", row.correlation);
    std::printf(" over %d frames\n", row.frames);
  }
}

/// The fitted knee axes against the axes Nexus's own femur and tibia frames turn about
/// (test::compareKneeAxesWithNexusSegments).
void printKneeAxes(const MarkerTrial& trial, const SkeletonTemplate& skeleton,
                   const std::vector<Pose>& poses, const std::vector<std::uint8_t>& posed) {
  std::printf("   knee axes against the axis Nexus's femur and tibia frames turn about\n");
  for (const test::KneeAxisComparison& row :
       test::compareKneeAxesWithNexusSegments(trial, skeleton, poses, posed)) {
    std::printf("     %-13s fitted %.1f deg from it, Nexus's (the thigh wand's) %.1f deg "
                "(%.2f of the turn about it) over %d frames\n",
                row.joint.c_str(), row.fitToFunctionalDeg, row.nexusToFunctionalDeg, row.share,
                row.frames);
  }
}

void prepare(const fs::path& source, const fs::path& data) {
  fs::create_directories(data / "hdm05");
  fs::create_directories(data / "plugin-gait");
  const MarkerTrial hdm = readC3d(source / "hdm05" / "HDM_bd_05-01_01_120.c3d");
  writeC3d(test::cutTrial(hdm, 1200, 5400, 2), data / kHdmTrial);
  fs::copy_file(source / "hdm05" / "HDM_bd.asf", data / kHdmAsf,
                fs::copy_options::overwrite_existing);
  std::vector<std::string> keep;
  const MarkerSet plugInGait = loadMarkerSet("plugin-gait");
  for (const MarkerSetEntry& entry : plugInGait.entries()) keep.push_back(entry.label);
  for (const std::string& origin : test::nexusSegmentOrigins()) keep.push_back(origin);
  for (const std::string& point : test::nexusFemurAxisPoints()) keep.push_back(point);
  for (const std::string& point : test::nexusTibiaAxisPoints()) keep.push_back(point);
  for (const auto& [from, to] : {std::pair<const char*, const char*>{"Movement_trial.c3d", kGaitMovement},
                                 {"Static_trial.c3d", kGaitStatic}}) {
    const MarkerTrial trial = readC3d(source / "plugin-gait" / from);
    std::vector<std::string> present;
    for (const std::string& label : keep) {
      if (trial.markerIndex(label) >= 0) present.push_back(label);
    }
    writeC3d(test::cutTrial(trial, 0, trial.frameCount(), 1, present), data / to);
  }
  fs::copy_file(source / "plugin-gait" / "LICENSE_pyCGM", data / "plugin-gait" / "LICENSE_pyCGM",
                fs::copy_options::overwrite_existing);
  // The staged originals are read-only; the copies are ordinary files of the repository.
  for (const fs::path& copy : {data / kHdmAsf, data / "plugin-gait" / "LICENSE_pyCGM"}) {
    fs::permissions(copy, fs::perms::owner_write, fs::perm_options::add);
  }
  std::printf("wrote %s, %s, %s, %s\n", (data / kHdmTrial).c_str(), (data / kHdmAsf).c_str(),
              (data / kGaitMovement).c_str(), (data / kGaitStatic).c_str());
}

}  // namespace

int main(int argc, char** argv) {
  fs::path data = test::testDataFile("real");
  fs::path source;
  int threads = 0;
  GlobalSettings global;
  try {
    const std::vector<std::string> args(argv + 1, argv + argc);
    for (size_t i = 0; i < args.size(); ++i) {
      const std::string& option = args[i];
      if (i + 1 >= args.size()) throw std::invalid_argument(option + ": missing value");
      const std::string& value = args[++i];
      if (option == "--data") {
        data = value;
      } else if (option == "--prepare") {
        source = value;
      } else if (option == "--global") {
        global = globalSettingsFromJson(value, "--global");
      } else if (option == "--threads") {
        const double number = test::parseNumberOption(option, value);
        if (number < 0 || number > 1024 || number != std::floor(number)) {
          throw std::invalid_argument("--threads: expected a count in 0..1024");
        }
        threads = static_cast<int>(number);
      } else {
        throw std::invalid_argument("unknown option " + option);
      }
    }
  } catch (const std::exception& error) {
    std::cerr << "skelfit-real-actors: " << error.what() << "\n";
    return 2;
  }

  MarkerTrial hdm, movement, still, openSimWalk, openSimStatic;
  std::map<std::string, double> asf;
  try {
    if (!source.empty()) {
      prepare(source, data);
      return 0;
    }
    hdm = readC3d(data / kHdmTrial);
    asf = test::readAsfBoneLengths(data / kHdmAsf);
    movement = readC3d(data / kGaitMovement);
    still = readC3d(data / kGaitStatic);
    openSimWalk = readTrc(test::testDataFile(kOpenSimWalk));
    openSimStatic = readTrc(test::testDataFile(kOpenSimStatic));
  } catch (const std::exception& error) {
    std::cerr << "skelfit-real-actors: " << error.what() << "\n";
    return 2;
  }

  bool failed = false;
  std::printf("== HDM05 bd vs its ASF (%s, %d frames at %g Hz, cmu41)\n", kHdmTrial,
              hdm.frameCount(), hdm.rate());
  try {
    const Fit fit = fitTrial(hdm, "cmu41", threads, global);
    double sum = 0.0;
    for (const AsfBone& bone : kAsfBones) {
      const double lab = asf.at(bone.asf);
      const double fitted = boneLength(fit.global.skeleton, bone.bone);
      double localLength = 0.0;
      for (const BoneEstimate& b : fit.local.bones) {
        if (b.name == bone.bone) localLength = b.adjusted > 0.0 ? b.adjusted : b.median;
      }
      std::printf("   %-22s %-8s lab %6.1f  local %6.1f (%+6.1f)  fit %6.1f  diff %+6.1f mm\n",
                  bone.bone, bone.asf, lab, localLength, localLength - lab, fitted, fitted - lab);
      sum += std::abs(fitted - lab);
    }
    std::printf("   mean |diff| %.1f mm, marker residual RMS %.2f mm\n", sum / std::size(kAsfBones),
                fit.global.rms);
  } catch (const std::exception& error) {
    std::printf("   fit failed: %s\n", error.what());
    failed = true;
  }

  std::printf("== Plug-in Gait vs Vicon Nexus (%s, %d frames at %g Hz, plugin-gait)\n",
              kGaitMovement, movement.frameCount(), movement.rate());
  try {
    const Fit fit = fitTrial(movement, "plugin-gait", threads, global);
    const SkeletonTemplate& skeleton = fit.global.skeleton;
    printNexusComparison("local stage", movement, skeleton,
                         localJoints(fit.local, movement.frameCount(), skeleton.articulationCount()));
    printNexusComparison("whole fit", movement, skeleton,
                         test::posedJoints(skeleton, fit.global.poses, fit.global.posed),
                         &fit.global.poses, &fit.global.posed);
    printChordComparison(movement, skeleton, fit.global.poses, fit.global.posed);
    printFlexionComparison(movement, skeleton, fit.global.poses, fit.global.posed);
    printKneeAxes(movement, skeleton, fit.global.poses, fit.global.posed);
    std::printf("   knee and ankle landmarks from their nominal spots:");
    for (const GlobalResult::Landmark& landmark : fit.global.landmarks) {
      const std::string& label = landmark.label;
      if (label.size() == 4 && (label.substr(1) == "KNE" || label.substr(1) == "ANK")) {
        std::printf(" %s %.1f", label.c_str(), landmark.distanceMm);
      }
    }
    std::printf(" mm\n   marker residual RMS %.2f mm\n", fit.global.rms);
    TrialSolveSettings solve;
    solve.motion.threads = threads;
    const TrialSolution solution =
        solveTrial(test::markerSetMarkersOnly(still, loadMarkerSet("plugin-gait")), skeleton, solve);
    std::printf("== Plug-in Gait static trial solved with that skeleton (%s, %d frames)\n",
                kGaitStatic, still.frameCount());
    printNexusComparison("solved", still, skeleton,
                         test::posedJoints(skeleton, solution.motion.poses, solution.motion.posed));
    printChordComparison(still, skeleton, solution.motion.poses, solution.motion.posed);
    printFlexionComparison(still, skeleton, solution.motion.poses, solution.motion.posed);
    std::printf("   marker residual RMS %.2f mm\n", solution.motion.rms);
  } catch (const std::exception& error) {
    std::printf("   fit failed: %s\n", error.what());
    failed = true;
  }

  std::printf("== OpenSim subject01's walk (%s, %d frames at %g Hz, opensim-gait2354), solved on "
              "its static trial, vs the epicondyle and malleolus midpoints\n",
              kOpenSimWalk, openSimWalk.frameCount(), openSimWalk.rate());
  try {
    const Fit fit = fitTrial(openSimWalk, "opensim-gait2354", threads, global);
    TrialSolveSettings solve;
    solve.motion.threads = threads;
    const TrialSolution solution = solveTrial(openSimStatic, fit.global.skeleton, solve);
    std::vector<test::MidpointComparison> rows = test::openSimEpicondylesAndMalleoli();
    test::compareWithMarkerMidpoints(openSimStatic, fit.global.skeleton, solution.motion.poses,
                                     solution.motion.posed, &rows);
    double sum = 0.0;
    for (const test::MidpointComparison& row : rows) {
      std::printf("     %-12s vs %s / %s  mean %6.1f mm over %4d frames\n", row.joint.c_str(),
                  row.lateral.c_str(), row.medial.c_str(), row.mean, row.frames);
      sum += row.mean / rows.size();
    }
    std::printf("     knees and ankles: mean %.1f mm\n", sum);
    std::printf("   marker residual RMS %.2f mm on the walk, %.2f mm on the static trial\n",
                fit.global.rms, solution.motion.rms);
  } catch (const std::exception& error) {
    std::printf("   fit failed: %s\n", error.what());
    failed = true;
  }
  return failed ? 1 : 0;
}
