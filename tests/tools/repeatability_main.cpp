// skelfit-repeatability: fits one generated realistic gym again and again (local then global
// stage, as `skelfit fit` runs them, on the trial read back from a C3D file) with the given thread
// counts, and prints per run the largest difference from the first run (mm) of
//   local:        the local stage alone (its adjusted bones and per-frame joints);
//   global:       the global stage alone, started from the first run's local result (bones,
//                 joints and fitted marker positions of every frame);
//   uncalibrated: the same without the calibration (max_iterations 0), so its motion passes only;
//   fit:          the whole fit, local and global stage with the run's threads;
// and the run's time. "identical" when every figure is bit for bit the first run's; "repeat" gives
// the same against the previous run with the same thread count, and "truth" the fit's worst limb
// bone error and its worst joint-centre RMS over the frames against the generator's truth.
//
//   skelfit-repeatability [--seed N] [--threads 1,2,2,4] [--seconds S] [--noise MM]
//                         [--artefact MM] [--gaps FRACTION] [--range FRACTION]

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <iostream>
#include <string>
#include <vector>

#include "GymGenerator.h"
#include "TestSupport.h"
#include "skelfit/core/Resources.h"
#include "skelfit/core/TrialIO.h"
#include "skelfit/solver/GlobalStage.h"
#include "skelfit/solver/LocalStage.h"

using namespace skelfit;

namespace {

// Largest differences (mm) between two fits of the same trial; `exact` when nothing differs.
struct Difference {
  double bones = 0.0, joints = 0.0, markers = 0.0;
  bool exact = true;
};

// Bone lengths (mm) of a fitted skeleton, template order.
std::vector<double> boneLengths(const SkeletonTemplate& skeleton) {
  std::vector<double> lengths;
  for (const Articulation& a : skeleton.articulations()) {
    lengths.push_back(a.lengthScale * a.restTranslation.norm());
  }
  return lengths;
}

void compareValues(const std::vector<double>& a, const std::vector<double>& b, double* largest,
                   bool* exact) {
  for (size_t i = 0; i < a.size() && i < b.size(); ++i) {
    if (a[i] != b[i] && !(std::isnan(a[i]) && std::isnan(b[i]))) *exact = false;
    if (std::isfinite(a[i]) && std::isfinite(b[i])) {
      *largest = std::max(*largest, std::abs(a[i] - b[i]));
    }
  }
  if (a.size() != b.size()) *exact = false;
}

// Point positions of one fit: every frame's posed points, flattened (NaN where unknown).
std::vector<double> flatten(const std::vector<std::vector<Eigen::Vector3d>>& points) {
  std::vector<double> values;
  for (const auto& frame : points) {
    for (const Eigen::Vector3d& p : frame) values.insert(values.end(), {p.x(), p.y(), p.z()});
  }
  return values;
}

// Largest distance between corresponding points (and whether all are bit-identical).
void comparePoints(const std::vector<std::vector<Eigen::Vector3d>>& a,
                   const std::vector<std::vector<Eigen::Vector3d>>& b, double* largest,
                   bool* exact) {
  double unused = 0.0;
  compareValues(flatten(a), flatten(b), &unused, exact);
  for (size_t f = 0; f < a.size() && f < b.size(); ++f) {
    for (size_t i = 0; i < a[f].size() && i < b[f].size(); ++i) {
      const double d = (a[f][i] - b[f][i]).norm();
      if (std::isfinite(d)) *largest = std::max(*largest, d);
    }
  }
}

struct Fit {
  std::vector<double> bones;
  std::vector<std::vector<Eigen::Vector3d>> joints, markers;
  double worstBone = 0.0, worstJoint = 0.0;  ///< against the truth, mm
};

// The fit's worst limb bone error and worst joint-centre RMS against the truth.
void compareWithTruth(const SkeletonTemplate& skeleton, const test::GymTruth& truth, Fit* fit) {
  for (const std::string& name : test::limbBoneNames()) {
    const int child = skeleton.find(name.substr(name.find('-') + 1));
    fit->worstBone =
        std::max(fit->worstBone, std::abs(fit->bones[child] - truth.boneLengths.at(name)));
  }
  for (const std::string& joint : test::evaluatedJointNames()) {
    const int j = skeleton.find(joint);
    double sum = 0.0;
    int count = 0;
    for (size_t f = 0; f < fit->joints.size(); ++f) {
      if (fit->joints[f].empty() || !fit->joints[f][j].allFinite()) continue;
      sum += (fit->joints[f][j] - truth.joints[f][j]).squaredNorm();
      ++count;
    }
    if (count > 0) fit->worstJoint = std::max(fit->worstJoint, std::sqrt(sum / count));
  }
}

Fit localFit(const LocalResult& local, const test::GymTruth& truth) {
  Fit fit;
  const AdjustmentResult& adjustment = local.adjustment;
  fit.bones = boneLengths(adjustment.skeleton);
  for (size_t f = 0; f < adjustment.poses.size(); ++f) {
    fit.joints.push_back(adjustment.posed[f]
                             ? jointPositions(adjustment.skeleton, adjustment.poses[f])
                             : std::vector<Eigen::Vector3d>());
  }
  compareWithTruth(adjustment.skeleton, truth, &fit);
  return fit;
}

Fit globalFit(const MarkerTrial& trial, const GlobalResult& result,
              const std::vector<GlobalMarker>& markers, const test::GymTruth& truth) {
  Fit fit;
  fit.bones = boneLengths(result.skeleton);
  const MarkerTrial fitted = fittedTrial(trial, result, markers);
  const int joints = result.skeleton.articulationCount();
  for (int f = 0; f < fitted.frameCount(); ++f) {
    fit.joints.emplace_back();
    fit.markers.emplace_back();
    for (int p = 0; p < fitted.markerCount(); ++p) {
      const Eigen::Vector3d position =
          fitted.isMissing(f, p) ? Eigen::Vector3d::Constant(std::nan("")) : fitted.position(f, p);
      (p < joints ? fit.joints : fit.markers).back().push_back(position);
    }
  }
  compareWithTruth(result.skeleton, truth, &fit);
  return fit;
}

Difference compare(const Fit& a, const Fit& b) {
  Difference d;
  compareValues(a.bones, b.bones, &d.bones, &d.exact);
  comparePoints(a.joints, b.joints, &d.joints, &d.exact);
  comparePoints(a.markers, b.markers, &d.markers, &d.exact);
  return d;
}

void printDifference(const char* what, const Fit& fit, const Difference& d,
                     const Difference* repeat, double seconds) {
  std::printf("  %-12s bones %8.2e joints %8.2e markers %8.2e %-9s", what, d.bones, d.joints,
              d.markers, d.exact ? "identical" : "differ");
  if (repeat) {
    std::printf(" repeat %8.2e %8.2e %8.2e %-9s", repeat->bones, repeat->joints, repeat->markers,
                repeat->exact ? "identical" : "differ");
  }
  std::printf(" truth %6.2f %6.2f  %6.2f s\n", fit.worstBone, fit.worstJoint, seconds);
}

double secondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

int main(int argc, char** argv) {
  test::GymOptions options = test::realisticGymOptions(31);
  std::vector<int> threadCounts = {1, 2, 2, 4};
  try {
    test::parseToolArguments(argc, argv, &options, [&](const std::string& option,
                                                       const std::string& value) {
      if (option == "--seed") {
        options.seed = static_cast<unsigned>(test::parseNumberOption(option, value));
      } else if (option == "--threads") {
        threadCounts.clear();
        for (double threads : test::parseNumberListOption(option, value)) {
          if (!(threads >= 1 && threads <= 64)) {
            throw std::invalid_argument("--threads: counts must be within 1..64");
          }
          threadCounts.push_back(static_cast<int>(threads));
        }
      } else {
        return false;
      }
      return true;
    });
  } catch (const std::exception& error) {
    std::cerr << "skelfit-repeatability: " << error.what() << "\n";
    return 2;
  }

  const SkeletonTemplate humanoid = loadTemplate("humanoid");
  const MarkerSet markerSet = loadMarkerSet(options.markerSet);
  test::GymTrial gym = test::generateGym(options);
  const MarkerTrial trial = test::throughC3dFile(gym.trial, "repeatability");
  std::printf("seed %u, %.0f s, %d frames; largest difference from the first run, mm\n",
              options.seed, options.durationSeconds, trial.frameCount());

  LocalResult firstLocal;
  std::vector<GlobalMarker> firstMarkers;
  std::vector<std::array<Fit, 4>> all;
  for (size_t run = 0; run < threadCounts.size(); ++run) {
    const int threads = threadCounts[run];
    std::printf("run %zu: %d thread%s\n", run + 1, threads, threads == 1 ? "" : "s");
    LocalSettings local;
    local.adjustment.threads = threads;
    auto start = std::chrono::steady_clock::now();
    const LocalResult localResult = runLocalStage(trial, humanoid, markerSet, local);
    const double localSeconds = secondsSince(start);
    if (!localResult.adjustment.done) {
      std::printf("  the local stage produced no skeleton\n");
      return 1;
    }
    if (run == 0) {
      firstLocal = localResult;
      firstMarkers = globalMarkers(trial, firstLocal, markerSet);
    }
    GlobalSettings global;
    global.threads = threads;
    GlobalSettings uncalibrated = global;
    uncalibrated.maxIterations = 0;
    std::array<Fit, 4> fits;
    double seconds[4];
    fits[0] = localFit(localResult, gym.truth);
    seconds[0] = localSeconds;
    start = std::chrono::steady_clock::now();
    fits[1] = globalFit(trial, runGlobalStage(trial, firstLocal, markerSet, global), firstMarkers,
                        gym.truth);
    seconds[1] = secondsSince(start);
    start = std::chrono::steady_clock::now();
    fits[2] = globalFit(trial, runGlobalStage(trial, firstLocal, markerSet, uncalibrated),
                        firstMarkers, gym.truth);
    seconds[2] = secondsSince(start);
    start = std::chrono::steady_clock::now();
    const std::vector<GlobalMarker> markers = globalMarkers(trial, localResult, markerSet);
    fits[3] =
        globalFit(trial, runGlobalStage(trial, localResult, markerSet, global), markers, gym.truth);
    seconds[3] = secondsSince(start) + localSeconds;
    all.push_back(fits);
    // The previous run with the same thread count, if any.
    int previous = -1;
    for (size_t earlier = 0; earlier < run; ++earlier) {
      if (threadCounts[earlier] == threads) previous = static_cast<int>(earlier);
    }
    const char* names[] = {"local", "global", "uncalibrated", "fit"};
    for (int stage = 0; stage < 4; ++stage) {
      Difference repeat;
      if (previous >= 0) repeat = compare(fits[stage], all[previous][stage]);
      printDifference(names[stage], fits[stage], compare(fits[stage], all[0][stage]),
                      previous >= 0 ? &repeat : nullptr, seconds[stage]);
    }
    std::fflush(stdout);
  }
  return 0;
}
