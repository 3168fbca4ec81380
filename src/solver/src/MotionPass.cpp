#include "MotionPass.h"

#include <Eigen/SVD>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <thread>

namespace skelfit::motion {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Mean of two poses of the same skeleton (angles averaged, root orientations slerped).
Pose meanPose(const Pose& a, const Pose& b) {
  Pose mean = a;
  mean.rootPosition = 0.5 * (a.rootPosition + b.rootPosition);
  mean.rootOrientation = a.rootOrientation.slerp(0.5, b.rootOrientation);
  for (size_t k = 0; k < a.dofValues.size(); ++k) {
    double other = b.dofValues[k];
    while (other - a.dofValues[k] > M_PI) other -= 2 * M_PI;
    while (other - a.dofValues[k] < -M_PI) other += 2 * M_PI;
    mean.dofValues[k] = 0.5 * (a.dofValues[k] + other);
  }
  return mean;
}

// A starting pose from nothing but the frame's observations: every DOF at rest, the root placed
// by the rigid fit (Kabsch) of the segment with the most seen targets (at least three) to their
// observations; with no such segment, the root translated so that the seen targets' centroid
// matches.
Pose rigidStart(const SkeletonTemplate& skeleton, const std::vector<PointTarget>& targets,
                const Eigen::Vector3d* observed, const std::uint8_t* seen) {
  Pose rest;
  rest.dofValues = skeleton.restDofValues();
  std::vector<Eigen::Isometry3d> world;
  forwardKinematics(skeleton, rest, &world);
  std::vector<int> count(skeleton.articulationCount(), 0);
  for (size_t k = 0; k < targets.size(); ++k) {
    if (seen[k] && targets[k].weight > 0) ++count[targets[k].segment];
  }
  const int best = static_cast<int>(std::max_element(count.begin(), count.end()) - count.begin());
  Pose start = rest;
  if (count[best] >= 3) {
    // o ~ A x with A = [R | t] the segment's lab transform; the root's is A * world[best]^-1.
    Eigen::Vector3d meanLocal = Eigen::Vector3d::Zero(), meanObserved = Eigen::Vector3d::Zero();
    for (size_t k = 0; k < targets.size(); ++k) {
      if (!seen[k] || targets[k].weight <= 0 || targets[k].segment != best) continue;
      meanLocal += targets[k].local;
      meanObserved += observed[k];
    }
    meanLocal /= count[best];
    meanObserved /= count[best];
    Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
    for (size_t k = 0; k < targets.size(); ++k) {
      if (!seen[k] || targets[k].weight <= 0 || targets[k].segment != best) continue;
      covariance += (observed[k] - meanObserved) * (targets[k].local - meanLocal).transpose();
    }
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(covariance,
                                                Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d fix = Eigen::Matrix3d::Identity();
    fix(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
    Eigen::Isometry3d segment = Eigen::Isometry3d::Identity();
    segment.linear() = svd.matrixU() * fix * svd.matrixV().transpose();
    segment.translation() = meanObserved - segment.linear() * meanLocal;
    const Eigen::Isometry3d root = segment * world[best].inverse();
    start.rootPosition = root.translation();
    start.rootOrientation = Eigen::Quaterniond(root.linear()).normalized();
    return start;
  }
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();
  int seenCount = 0;
  for (size_t k = 0; k < targets.size(); ++k) {
    if (!seen[k] || targets[k].weight <= 0) continue;
    offset += observed[k] - world[targets[k].segment] * targets[k].local;
    ++seenCount;
  }
  if (seenCount > 0) start.rootPosition = offset / seenCount;
  return start;
}

// A target this far from its prediction after a cold start (mm) marks its segment's
// articulation as caught in another basin.
constexpr double kMisfitMm = 20.0;

// A restart must lower the RMS residual by 10 % and this much (mm) to be taken.
constexpr double kRestartGainMm = 0.1;
// Frames between two restarts of warm-started frames.
constexpr int kRestartSpacing = 30;

// Per articulation: 1 when a seen target of its segment (or of a DOF-less descendant segment) is
// farther than kMisfitMm from its prediction. False when there is none.
bool findMisfits(const SkeletonTemplate& skeleton, const std::vector<PointTarget>& targets,
                 const PoseSolver& solver, const Eigen::Vector3d* observed,
                 const std::uint8_t* seen, const Pose& pose, std::vector<std::uint8_t>* misfit) {
  std::vector<Eigen::Vector3d> predicted;
  solver.predict(pose, &predicted);
  misfit->assign(skeleton.articulationCount(), 0);
  bool any = false;
  for (size_t k = 0; k < targets.size(); ++k) {
    if (!seen[k] || targets[k].weight <= 0) continue;
    if ((observed[k] - predicted[k]).norm() <= kMisfitMm) continue;
    int a = targets[k].segment;
    while (a > 0 && skeleton.articulation(a).dofs.empty()) a = skeleton.articulation(a).parent;
    if (a > 0) {  // the root articulation's DOFs are held
      (*misfit)[a] = 1;
      any = true;
    }
  }
  return any;
}

// After a cold start (or a warm-started frame that shows a misfit), an articulation whose
// segment still has a target farther than kMisfitMm
// (or the nearest ancestor with DOFs, when it has none) is restarted from a grid of its DOF values
// (-180, -90, 0 and 90 degrees for each), the whole pose solved again from each, and the best
// kept. This finds the calibration's configuration of segments that few markers determine (a
// shoulder girdle with one marker may have been calibrated turned by half a turn).
// The restarts solve with `solver`'s settings (no prior).
void restartMisfitJoints(const SkeletonTemplate& skeleton, const std::vector<PointTarget>& targets,
                         const PoseSolver& solver, const Eigen::Vector3d* observed,
                         const std::uint8_t* seen, Pose* pose) {
  const double kGrid[] = {-M_PI, -M_PI / 2, 0.0, M_PI / 2};
  std::vector<std::uint8_t> misfit;
  findMisfits(skeleton, targets, solver, observed, seen, *pose, &misfit);
  PoseFitReport best = solver.solve(observed, seen, pose);
  for (int a = 1; a < skeleton.articulationCount(); ++a) {
    if (!misfit[a]) continue;
    const int dofs = static_cast<int>(skeleton.articulation(a).dofs.size());
    const int offset = skeleton.dofOffset(a);
    int combinations = 1;
    for (int d = 0; d < dofs; ++d) combinations *= 4;
    for (int c = 0; c < combinations; ++c) {
      Pose candidate = *pose;
      for (int d = 0, code = c; d < dofs; ++d, code /= 4) {
        candidate.dofValues[offset + d] =
            skeleton.articulation(a).dofs[d].restValue + kGrid[code % 4];
      }
      const PoseFitReport report = solver.solve(observed, seen, &candidate);
      // Only a clearly better fit replaces the pose: equivalent configurations (a hand with one
      // marker turned about it) keep the one nearer the rest pose.
      if (report.rmsMm < 0.9 * best.rmsMm - kRestartGainMm) {
        best = report;
        *pose = candidate;
      }
    }
  }
  // An articulation turned more than a quarter turn from rest by these solves is tried back at
  // rest: when that fits as well (a hand with one marker turned about it), the rest side is kept.
  for (int a = 1; a < skeleton.articulationCount(); ++a) {
    const int offset = skeleton.dofOffset(a);
    bool far = false;
    for (size_t d = 0; d < skeleton.articulation(a).dofs.size(); ++d) {
      const double rest = skeleton.articulation(a).dofs[d].restValue;
      far =
          far || std::abs(std::remainder(pose->dofValues[offset + d] - rest, 2 * M_PI)) > M_PI / 2;
    }
    if (!far) continue;
    Pose candidate = *pose;
    for (size_t d = 0; d < skeleton.articulation(a).dofs.size(); ++d) {
      candidate.dofValues[offset + d] = skeleton.articulation(a).dofs[d].restValue;
    }
    const PoseFitReport report = solver.solve(observed, seen, &candidate);
    if (report.rmsMm <= best.rmsMm + kRestartGainMm) {
      best = report;
      *pose = candidate;
    }
  }
}

}  // namespace

int minimumSeenMarkers(int markerCount, const MotionPassOptions& options) {
  // Enough markers to fix the root and most limbs.
  return options.minimumSeen > 0 ? options.minimumSeen : std::max(4, markerCount / 4);
}

bool solveMotion(const SkeletonTemplate& skeleton, const std::vector<PointTarget>& targets,
                 const MarkerTrial& trial, const std::vector<GlobalMarker>& markers,
                 const GlobalSettings& settings, int threads, std::vector<Pose>* poses,
                 std::vector<std::uint8_t>* posed, const GlobalProgress& progress,
                 const MotionPassOptions& options) {
  const int frames = trial.frameCount();
  const int markerCount = static_cast<int>(markers.size());
  const int minimumSeen = minimumSeenMarkers(markerCount, options);
  const std::vector<std::uint8_t>* active = options.active;
  posed->assign(frames, 0);
  std::vector<std::uint8_t> seenAll(static_cast<size_t>(frames) * markerCount);
  std::vector<Eigen::Vector3d> observedAll(static_cast<size_t>(frames) * markerCount);
  for (int f = 0; f < frames; ++f) {
    int seen = 0;
    for (int k = 0; k < markerCount; ++k) {
      const bool s = !trial.isMissing(f, markers[k].trialMarker);
      seenAll[f * markerCount + k] = s;
      observedAll[f * markerCount + k] = trial.position(f, markers[k].trialMarker);
      seen += s;
    }
    (*posed)[f] = seen >= minimumSeen;
  }
  PoseSolverSettings poseSettings;
  poseSettings.maxIterations = settings.poseIterations;
  poseSettings.huberMm = settings.huberMm;
  poseSettings.restWeight = settings.restWeight;
  poseSettings.respectLimits = settings.jointLimits;
  // A cold start begins far from the answer (every DOF at rest): solved by continuation, the
  // rest weight lowered from 100 times its value and no robust loss at first, so that the limbs
  // reach their basin before the regular solve.
  std::vector<PoseSolverSettings> coldStages;
  for (const double factor : {100.0, 10.0, 1.0}) {
    PoseSolverSettings stage = poseSettings;
    stage.maxIterations = std::max(30, 3 * settings.poseIterations);
    stage.restWeight = factor * std::max(settings.restWeight, 1.0);
    stage.huberMm = factor > 1.0 ? 0.0 : poseSettings.huberMm;
    coldStages.push_back(stage);
  }

  // Chunks [chunkStart[c], chunkStart[c + 1]), the same for any thread count.
  std::vector<int> chunkStart;
  const int chunkFrames = options.chunkFrames > 0 ? options.chunkFrames : std::max(1, frames);
  for (int f = 0; f < frames; f += chunkFrames) chunkStart.push_back(f);
  chunkStart.push_back(frames);
  const int chunks = static_cast<int>(chunkStart.size()) - 1;
  const int overlap = options.chunkFrames > 0 ? std::max(0, options.overlapFrames) : 0;
  // Every chunk starts from the poses before the pass: a chunk's overlap must not see the poses
  // its neighbour has already written back.
  const std::vector<Pose> startPoses = overlap > 0 ? *poses : std::vector<Pose>();
  const std::vector<Pose>& start = overlap > 0 ? startPoses : *poses;
  threads = std::max(1, std::min(threads, chunks));
  std::atomic<int> nextChunk{0};
  std::atomic<long long> done{0};
  std::atomic<bool> cancelled{false};
  // The final pass adds symmetric smoothing sweeps (prior: the mean of both neighbours),
  // alternately forward and backward.
  const int sweeps = (options.finalPass && settings.smoothnessWeight > 0)
                         ? 1 + std::max(1, options.smoothingSweeps)
                         : 1;
  long long totalWork = 0;
  for (int c = 0; c < chunks; ++c) {
    totalWork +=
        std::min(frames, chunkStart[c + 1] + overlap) - std::max(0, chunkStart[c] - overlap);
  }
  totalWork = std::max(1LL, totalWork * sweeps);

  auto work = [&](bool reportProgress) {
    PoseSolver solver(skeleton, targets, poseSettings);
    PoseSolver coldSolver(skeleton, targets, coldStages.front());
    PoseSolverSettings smooth = poseSettings;
    std::vector<Pose> local;
    std::vector<std::uint8_t> misfit;
    for (int chunk = nextChunk++; chunk < chunks && !cancelled; chunk = nextChunk++) {
      // The chunk's frames with their overlap, solved in a buffer of their own.
      const int begin = std::max(0, chunkStart[chunk] - overlap);
      const int end = std::min(frames, chunkStart[chunk + 1] + overlap);
      local.assign(start.begin() + begin, start.begin() + end);
      for (int sweep = 0; sweep < sweeps && !cancelled; ++sweep) {
        const Pose* previous = nullptr;
        Pose previousPose;
        int lastRestart = begin - kRestartSpacing;
        const bool backward = sweep > 0 && sweep % 2 == 0;
        for (int step = 0; step < end - begin; ++step) {
          const int f = backward ? end - 1 - step : begin + step;
          if (active && !(*active)[f]) continue;  // not solved in this pass; keeps its pose
          if (!(*posed)[f]) {
            previous = nullptr;
            continue;
          }
          const Eigen::Vector3d* observed = &observedAll[static_cast<size_t>(f) * markerCount];
          const std::uint8_t* seen = &seenAll[static_cast<size_t>(f) * markerCount];
          Pose& pose = local[f - begin];
          if (sweep == 0 && previous) {
            pose = *previous;  // warm start from the neighbour
          } else if (sweep == 0 && options.coldStart) {
            pose = rigidStart(skeleton, targets, observed, seen);
            for (const PoseSolverSettings& stage : coldStages) {
              coldSolver.setSettings(stage);
              coldSolver.solve(observed, seen, &pose);
            }
            if (options.restartMisfits) {
              restartMisfitJoints(skeleton, targets, coldSolver, observed, seen, &pose);
            }
          }
          const Pose* prior = nullptr;
          Pose mean;
          if (settings.smoothnessWeight > 0) {
            // Sweep 0: the previous frame (unless only the later sweeps smooth); then both
            // neighbours as they are now.
            const Pose* lower = sweep == 0 ? (options.smoothFirstSweep ? previous : nullptr)
                                : (f > begin && (*posed)[f - 1]) ? &local[f - 1 - begin]
                                                                 : nullptr;
            const Pose* upper =
                sweep > 0 && f + 1 < end && (*posed)[f + 1] ? &local[f + 1 - begin] : nullptr;
            if (lower && upper) {
              mean = meanPose(*lower, *upper);
              prior = &mean;
              smooth.priorWeight = settings.smoothnessWeight * std::sqrt(2.0);
            } else if (lower || upper) {
              prior = lower ? lower : upper;
              smooth.priorWeight = settings.smoothnessWeight;
            }
            solver.setSettings(smooth);
          }
          solver.solve(observed, seen, &pose, prior);
          // A warm-started frame whose markers show an articulation in another basin (a marker
          // of a segment hidden at the cold start reappears far off) is restarted, at most every
          // kRestartSpacing frames.
          if (sweep == 0 && options.coldStart && options.restartMisfits &&
              f - lastRestart >= kRestartSpacing &&
              findMisfits(skeleton, targets, solver, observed, seen, pose, &misfit)) {
            coldSolver.setSettings(coldStages.back());
            restartMisfitJoints(skeleton, targets, coldSolver, observed, seen, &pose);
            lastRestart = f;
          }
          previousPose = pose;
          previous = &previousPose;
          const long long count = ++done;
          if (reportProgress && progress && count % 200 == 0) {
            const double fraction =
                options.progressBase + options.progressSpan * double(count) / double(totalWork);
            if (!progress(options.stageName, std::min(fraction, 1.0), 0.0)) cancelled = true;
          }
          if (cancelled) return;
        }
      }
      std::copy(local.begin() + (chunkStart[chunk] - begin),
                local.begin() + (chunkStart[chunk + 1] - begin),
                poses->begin() + chunkStart[chunk]);
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(work, false);
  work(true);
  for (auto& thread : pool) thread.join();
  // Frames that could not be posed keep the nearest posed neighbour's pose (flagged unposed).
  int last = -1;
  for (int f = 0; f < frames; ++f) {
    if ((*posed)[f]) {
      last = f;
    } else if (last >= 0) {
      (*poses)[f] = (*poses)[last];
    }
  }
  return !cancelled;
}

void motionResiduals(const SkeletonTemplate& skeleton, const MarkerTrial& trial,
                     const std::vector<GlobalMarker>& markers,
                     const std::vector<PointTarget>& targets,
                     const std::vector<Pose>& poses, const std::vector<std::uint8_t>& posed,
                     std::vector<double>* markerRms, std::vector<double>* frameRms, double* rms) {
  const int frames = trial.frameCount();
  const int markerCount = static_cast<int>(markers.size());
  markerRms->assign(markerCount, 0.0);
  frameRms->assign(frames, kNaN);
  std::vector<int> markerSamples(markerCount, 0);
  double total = 0.0;
  int totalSamples = 0;
  std::vector<Eigen::Isometry3d> world;
  for (int f = 0; f < frames; ++f) {
    if (!posed[f]) continue;
    forwardKinematics(skeleton, poses[f], &world);
    double frameSum = 0.0;
    int frameSamples = 0;
    for (int k = 0; k < markerCount; ++k) {
      if (trial.isMissing(f, markers[k].trialMarker) || !targets[k].local.allFinite()) continue;
      const Eigen::Vector3d o = trial.position(f, markers[k].trialMarker);
      const Eigen::Isometry3d& frame = world[markers[k].segment];
      const double d2 = (o - frame * targets[k].nearestPoint(frame.inverse() * o)).squaredNorm();
      (*markerRms)[k] += d2;
      ++markerSamples[k];
      frameSum += d2;
      ++frameSamples;
    }
    if (frameSamples > 0) (*frameRms)[f] = std::sqrt(frameSum / frameSamples);
    total += frameSum;
    totalSamples += frameSamples;
  }
  for (int k = 0; k < markerCount; ++k) {
    (*markerRms)[k] = markerSamples[k] ? std::sqrt((*markerRms)[k] / markerSamples[k]) : kNaN;
  }
  *rms = totalSamples ? std::sqrt(total / totalSamples) : kNaN;
}

}  // namespace skelfit::motion
