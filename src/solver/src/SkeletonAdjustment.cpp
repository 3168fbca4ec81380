#include "skelfit/solver/SkeletonAdjustment.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <map>
#include <memory>
#include <thread>

#include "MotionPass.h"
#include "skelfit/solver/CostFunctors.h"
#include "skelfit/solver/PoseSolver.h"

namespace skelfit {

bool AdjustmentSettings::isValid(std::string* why) const {
  auto fail = [&](const char* message) {
    if (why) *why = message;
    return false;
  };
  if (!(unobservedPriorFactor >= 1.0)) return fail("adjustment.unobservedPriorFactor must be >= 1");
  if (calibrationFrames < 1) return fail("adjustment.calibrationFrames must be at least 1");
  if (!(lengthPriorWeight >= 0.0) || !(dofPriorWeight >= 0.0) || !(rootOrientationWeight >= 0.0)) {
    return fail("adjustment prior weights must be non-negative");
  }
  if (!(minScale > 0.0 && minScale < 1.0 && maxScale > 1.0)) {
    return fail("adjustment scale bounds must satisfy 0 < minScale < 1 < maxScale");
  }
  if (maxIterations < 1 || poseIterations < 1) return fail("adjustment iterations must be >= 1");
  if (threads < 1 || threads > 64) return fail("adjustment.threads must be within 1..64");
  return true;
}

namespace {

// How the articulations map to parameter blocks.
struct Layout {
  std::vector<int> dofSize;             // 0 when the DOFs are not parameters, 4 for a quaternion
  std::vector<uint8_t> quaternion;      // the DOF block is a quaternion
  std::vector<int> scaleIndex;          // index into the coefficient array, -1 when fixed
  std::vector<int> targets;             // articulations with estimates
  std::vector<std::vector<int>> chain;  // per target: root ... target
};

// Per-frame parameters.
struct FrameState {
  double rootPosition[3] = {0, 0, 0};
  double rootQuaternion[4] = {1, 0, 0, 0};
  std::vector<std::vector<double>> dofs;  // per articulation, layout-sized
};

Eigen::Quaterniond dofQuaternion(const Articulation& a, const double* values) {
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  for (size_t k = 0; k < a.dofs.size(); ++k) q = q * Eigen::AngleAxisd(values[k], a.dofs[k].axis);
  return q.normalized();
}

// Solves `problem` silently on one thread, to function and parameter tolerance `tolerance`; its
// final cost. One thread: with more, Ceres 2.1 sums the cost and gradient in the order its
// threads take the residual blocks, and the results would differ in their last bits from run to
// run.
double solveQuietly(ceres::Problem* problem, ceres::LinearSolverType solver, int iterations,
                    double tolerance) {
  ceres::Solver::Options options;
  options.linear_solver_type = solver;
  options.max_num_iterations = iterations;
  options.function_tolerance = tolerance;
  options.gradient_tolerance = 1e-10;
  options.parameter_tolerance = tolerance;
  options.logging_type = ceres::SILENT;
  options.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(options, problem, &summary);
  return summary.final_cost;
}

class Adjuster {
 public:
  Adjuster(const SkeletonTemplate& skeleton, const std::vector<Track>& targets,
           const std::vector<double>& targetWeights, const AdjustmentSettings& settings)
      : skeleton_(skeleton), targets_(targets), weights_(targetWeights), settings_(settings) {
    const int n = skeleton.articulationCount();
    layout_.dofSize.assign(n, 0);
    layout_.quaternion.assign(n, 0);
    layout_.scaleIndex.assign(n, -1);
    std::vector<uint8_t> involved(n, 0), scaled(n, 0);
    for (int j = 0; j < n; ++j) {
      bool any = false;
      if (j < static_cast<int>(targets.size())) {
        for (const auto& p : targets[j]) {
          if (isKnown(p)) {
            any = true;
            break;
          }
        }
      }
      if (!any) continue;
      layout_.targets.push_back(j);
      std::vector<int> chain;
      for (int a = j; a >= 0; a = skeleton.articulation(a).parent) chain.push_back(a);
      std::reverse(chain.begin(), chain.end());
      for (size_t k = 0; k + 1 < chain.size(); ++k) involved[chain[k]] = 1;
      for (int a : chain) {
        if (skeleton.articulation(a).restTranslation.norm() > 1e-9) scaled[a] = 1;
      }
      layout_.chain.push_back(std::move(chain));
    }
    for (int a = 0; a < n; ++a) {
      const Articulation& art = skeleton.articulation(a);
      if (!involved[a] || art.dofs.empty()) continue;
      bool orthogonal = art.dofs.size() == 3;
      for (size_t i = 0; orthogonal && i < 3; ++i) {
        for (size_t k = i + 1; k < 3; ++k) {
          orthogonal = orthogonal && std::abs(art.dofs[i].axis.dot(art.dofs[k].axis)) < 1e-6;
        }
      }
      layout_.quaternion[a] = orthogonal;
      layout_.dofSize[a] = orthogonal ? 4 : static_cast<int>(art.dofs.size());
    }
    // Coefficients: one per scaled articulation, shared with its mirror when symmetric.
    for (int a = 0; a < n; ++a) {
      if (!scaled[a]) continue;
      const Articulation& art = skeleton.articulation(a);
      const int mirror =
          settings.symmetric && !art.symmetricWith.empty() ? skeleton.find(art.symmetricWith) : -1;
      if (mirror >= 0 && mirror < a && layout_.scaleIndex[mirror] >= 0) {
        layout_.scaleIndex[a] = layout_.scaleIndex[mirror];
      } else {
        layout_.scaleIndex[a] = scaleCount_++;
      }
    }
    initialScales();
  }

  const Layout& layout() const { return layout_; }

  // Initial coefficients from the bone means; constrained bones, priors and the median.
  void initialScales() {
    const int n = skeleton_.articulationCount();
    scales_.assign(scaleCount_, std::numeric_limits<double>::quiet_NaN());
    priors_.assign(scaleCount_, 1.0);
    observed_.assign(scaleCount_, 0);
    std::vector<double> sum(scaleCount_, 0.0);
    std::vector<int> count(scaleCount_, 0);
    std::vector<double> observed;
    for (int c = 0; c < n; ++c) {
      const Articulation& art = skeleton_.articulation(c);
      const int s = layout_.scaleIndex[c];
      if (s < 0 || art.parent < 0) continue;
      const Track* child = track(c);
      const Track* parent = track(art.parent);
      if (!child || !parent) continue;
      double total = 0.0;
      int frames = 0;
      for (size_t f = 0; f < child->size(); ++f) {
        if (isKnown((*child)[f]) && isKnown((*parent)[f])) {
          total += ((*child)[f] - (*parent)[f]).norm();
          ++frames;
        }
      }
      if (frames == 0) continue;
      const double scale = total / frames / art.restTranslation.norm();
      sum[s] += scale;
      ++count[s];
      observed.push_back(scale);
    }
    double median = 1.0;
    if (!observed.empty()) {
      std::sort(observed.begin(), observed.end());
      median = observed[observed.size() / 2];
    }
    median_ = median;
    for (int s = 0; s < scaleCount_; ++s) {
      const double value = count[s] ? sum[s] / count[s] : median;
      scales_[s] = std::clamp(value, settings_.minScale, settings_.maxScale);
      priors_[s] = scales_[s];
      observed_[s] = count[s] > 0;
    }
  }

  const Track* track(int a) const {
    if (a >= static_cast<int>(targets_.size()) || targets_[a].empty()) return nullptr;
    return &targets_[a];
  }

  int knownTargets(int frame) const {
    int count = 0;
    for (int j : layout_.targets) count += isKnown(targets_[j][frame]);
    return count;
  }

  FrameState restState() const {
    FrameState state;
    const int n = skeleton_.articulationCount();
    state.dofs.resize(n);
    for (int a = 0; a < n; ++a) {
      const Articulation& art = skeleton_.articulation(a);
      if (layout_.dofSize[a] == 0) continue;
      std::vector<double> rest;
      for (const Dof& d : art.dofs) rest.push_back(d.restValue);
      if (layout_.quaternion[a]) {
        const Eigen::Quaterniond q = dofQuaternion(art, rest.data());
        state.dofs[a] = {q.w(), q.x(), q.y(), q.z()};
      } else {
        state.dofs[a] = rest;
      }
    }
    return state;
  }

  // Places the root of a state from a lab-from-root-segment guess.
  void applyRootGuess(const Eigen::Isometry3d& guess, FrameState* state) const {
    const Articulation& root = skeleton_.articulation(0);
    std::vector<double> values = rootDofValues(*state);
    Eigen::Isometry3d local = localTransform(root, values.data());
    local.translation() = rootScale() * root.restTranslation;
    const Eigen::Isometry3d base = guess * local.inverse();
    const Eigen::Quaterniond q(base.linear());
    for (int i = 0; i < 3; ++i) state->rootPosition[i] = base.translation()[i];
    state->rootQuaternion[0] = q.w();
    state->rootQuaternion[1] = q.x();
    state->rootQuaternion[2] = q.y();
    state->rootQuaternion[3] = q.z();
  }

  double rootScale() const {
    const int s = layout_.scaleIndex[0];
    return s >= 0 ? scales_[s] : 1.0;
  }

  std::vector<double> rootDofValues(const FrameState& state) const {
    const Articulation& root = skeleton_.articulation(0);
    std::vector<double> values(root.dofs.size(), 0.0);
    for (size_t k = 0; k < root.dofs.size(); ++k) values[k] = root.dofs[k].restValue;
    if (layout_.dofSize[0] > 0 && !layout_.quaternion[0]) values = state.dofs[0];
    return values;
  }

  // Adds one frame's residuals to a problem. Targets and weights are stored in the given arrays
  // (which must outlive the problem).
  void addFrame(ceres::Problem* problem, int frame, FrameState* state,
                std::vector<Eigen::Vector3d>* targetStore, std::vector<double>* weightStore,
                const Eigen::Quaterniond* rootPrior, double priorScale) {
    const int n = skeleton_.articulationCount();
    targetStore->assign(n, Eigen::Vector3d::Zero());
    weightStore->assign(n, 0.0);
    problem->AddParameterBlock(state->rootPosition, 3);
    problem->AddParameterBlock(state->rootQuaternion, 4, new ceres::QuaternionManifold);
    for (size_t t = 0; t < layout_.targets.size(); ++t) {
      const int j = layout_.targets[t];
      const Eigen::Vector3d& y = targets_[j][frame];
      if (isKnown(y)) {
        (*targetStore)[j] = y;
        (*weightStore)[j] = weights_[j];
      }
      std::vector<double*> blocks = {state->rootPosition, state->rootQuaternion};
      std::vector<int> sizes;
      std::map<double*, int> indexOf;
      auto blockIndex = [&](double* pointer, int size) {
        auto it = indexOf.find(pointer);
        if (it != indexOf.end()) return it->second;
        blocks.push_back(pointer);
        sizes.push_back(size);
        const int index = static_cast<int>(blocks.size()) - 1;
        indexOf[pointer] = index;
        return index;
      };
      std::vector<ChainLink> links;
      const auto& chain = layout_.chain[t];
      for (size_t k = 0; k < chain.size(); ++k) {
        const int a = chain[k];
        const Articulation& art = skeleton_.articulation(a);
        ChainLink link;
        link.translation = art.restTranslation;
        link.rest = art.restRotation;
        if (k + 1 < chain.size()) {
          if (layout_.dofSize[a] > 0) {
            link.dofBlock = blockIndex(state->dofs[a].data(), layout_.dofSize[a]);
            link.quaternion = layout_.quaternion[a];
            if (!link.quaternion) {
              for (const Dof& d : art.dofs) link.axes.push_back(d.axis);
            }
          } else {
            // DOFs held at rest: fold them into the rest rotation.
            std::vector<double> rest;
            for (const Dof& d : art.dofs) rest.push_back(d.restValue);
            link.rest = art.restRotation * dofQuaternion(art, rest.data());
          }
        }
        const int s = layout_.scaleIndex[a];
        if (s >= 0) {
          link.scaleBlock = blockIndex(&scales_[s], 1);
        } else {
          link.fixedScale = art.lengthScale;
        }
        links.push_back(std::move(link));
      }
      problem->AddResidualBlock(
          ChainJointCost::Create(std::move(links), sizes, &(*targetStore)[j], &(*weightStore)[j]),
          nullptr, blocks);
    }
    for (int a = 0; a < n; ++a) {
      if (layout_.dofSize[a] == 0 || !problem->HasParameterBlock(state->dofs[a].data())) continue;
      const Articulation& art = skeleton_.articulation(a);
      std::vector<double> rest;
      for (const Dof& d : art.dofs) rest.push_back(d.restValue);
      const double w = settings_.dofPriorWeight * priorScale;
      double* block = state->dofs[a].data();
      if (layout_.quaternion[a]) {
        problem->SetManifold(block, new ceres::QuaternionManifold);
        const Eigen::Quaterniond q = dofQuaternion(art, rest.data());
        if (w > 0.0) {
          problem->AddResidualBlock(
              QuaternionPriorCost::Create(Eigen::Vector4d(q.w(), q.x(), q.y(), q.z()), w), nullptr,
              block);
        }
      } else if (w > 0.0) {
        if (art.dofs.size() == 1) {
          problem->AddResidualBlock(
              AnglePriorCost<1>::Create(Eigen::Matrix<double, 1, 1>(rest[0]), w), nullptr, block);
        } else if (art.dofs.size() == 2) {
          problem->AddResidualBlock(AnglePriorCost<2>::Create(Eigen::Vector2d(rest[0], rest[1]), w),
                                    nullptr, block);
        } else if (art.dofs.size() == 3) {
          problem->AddResidualBlock(
              AnglePriorCost<3>::Create(Eigen::Vector3d(rest[0], rest[1], rest[2]), w), nullptr,
              block);
        }
      }
    }
    if (rootPrior && settings_.rootOrientationWeight > 0.0) {
      problem->AddResidualBlock(
          QuaternionPriorCost::Create(
              Eigen::Vector4d(rootPrior->w(), rootPrior->x(), rootPrior->y(), rootPrior->z()),
              settings_.rootOrientationWeight * priorScale),
          nullptr, state->rootQuaternion);
    }
  }

  // Solves one frame's pose with the coefficients fixed.
  double solvePose(int frame, FrameState* state, const Eigen::Quaterniond* rootPrior,
                   int iterations) {
    ceres::Problem::Options problemOptions;
    problemOptions.enable_fast_removal = false;
    ceres::Problem problem(problemOptions);
    std::vector<Eigen::Vector3d> targetStore;
    std::vector<double> weightStore;
    addFrame(&problem, frame, state, &targetStore, &weightStore, rootPrior, 1.0);
    for (double& s : scales_) {
      if (problem.HasParameterBlock(&s)) problem.SetParameterBlockConstant(&s);
    }
    return solveQuietly(&problem, ceres::DENSE_QR, iterations, 1e-8);
  }

  std::vector<double>& scales() { return scales_; }
  const std::vector<double>& priors() const { return priors_; }
  bool observed(int s) const { return observed_[s] != 0; }
  double median() const { return median_; }
  const SkeletonTemplate& skeleton() const { return skeleton_; }
  const AdjustmentSettings& settings() const { return settings_; }

  Pose toPose(const FrameState& state, const Pose* previous) const {
    Pose pose;
    pose.rootPosition =
        Eigen::Vector3d(state.rootPosition[0], state.rootPosition[1], state.rootPosition[2]);
    pose.rootOrientation = Eigen::Quaterniond(state.rootQuaternion[0], state.rootQuaternion[1],
                                              state.rootQuaternion[2], state.rootQuaternion[3])
                               .normalized();
    pose.dofValues = skeleton_.restDofValues();
    for (int a = 0; a < skeleton_.articulationCount(); ++a) {
      if (layout_.dofSize[a] == 0) continue;
      const Articulation& art = skeleton_.articulation(a);
      const int offset = skeleton_.dofOffset(a);
      if (!layout_.quaternion[a]) {
        for (size_t k = 0; k < art.dofs.size(); ++k) pose.dofValues[offset + k] = state.dofs[a][k];
        continue;
      }
      const auto& q = state.dofs[a];
      const Eigen::Matrix3d rotation =
          Eigen::Quaterniond(q[0], q[1], q[2], q[3]).normalized().toRotationMatrix();
      const Eigen::Vector3d axes[3] = {art.dofs[0].axis, art.dofs[1].axis, art.dofs[2].axis};
      Eigen::Vector3d near(art.dofs[0].restValue, art.dofs[1].restValue, art.dofs[2].restValue);
      if (previous) {
        near = Eigen::Vector3d(previous->dofValues[offset], previous->dofValues[offset + 1],
                               previous->dofValues[offset + 2]);
      }
      const Eigen::Vector3d angles = decomposeRotation(rotation, axes[0], axes[1], axes[2], &near);
      for (int k = 0; k < 3; ++k) pose.dofValues[offset + k] = angles[k];
    }
    return pose;
  }

 private:
  const SkeletonTemplate& skeleton_;
  const std::vector<Track>& targets_;
  const std::vector<double>& weights_;
  AdjustmentSettings settings_;
  Layout layout_;
  int scaleCount_ = 0;
  std::vector<double> scales_, priors_;
  std::vector<uint8_t> observed_;  // the bone of the coefficient has a length estimate
  double median_ = 1.0;
};

// One run of adjustSkeleton: its inputs (targets padded to every frame and articulation), the
// adjuster, the calibration frames and their states, and the result.
struct Adjustment {
  Adjustment(const SkeletonTemplate& skeleton, const std::vector<Track>& targets,
             const std::vector<double>& targetWeights,
             const std::vector<Eigen::Isometry3d>& rootGuess,
             const std::vector<std::uint8_t>& rootGuessValid, const AdjustmentSettings& settings,
             const std::function<bool(double)>& progress);

  AdjustmentResult run();

  // The stages, each false when the progress callback cancels.
  bool solveCalibrationPoses(const std::vector<int>& usable);
  void solveCoefficients();
  void applyCoefficients();
  bool solveEveryFrame();
  void measureResiduals();

  bool hasGuess(int f) const {
    return f < static_cast<int>(rootGuess.size()) && f < static_cast<int>(rootGuessValid.size()) &&
           rootGuessValid[f];
  }
  // The root orientation the guess gives frame f from `state`, as a prior; false without one.
  bool rootPrior(int f, Eigen::Quaterniond* q, const FrameState& state) const {
    if (!hasGuess(f)) return false;
    FrameState probe = state;
    adjuster.applyRootGuess(rootGuess[f], &probe);
    *q = Eigen::Quaterniond(probe.rootQuaternion[0], probe.rootQuaternion[1],
                            probe.rootQuaternion[2], probe.rootQuaternion[3]);
    return true;
  }
  // Frames [begin, end) with the fitted coefficients, forward and backward from the calibration
  // frame `calibrationIndex` (within the range), each warm-started from its neighbour.
  void solveRange(size_t calibrationIndex, int begin, int end);

  const SkeletonTemplate& skeleton;
  const std::vector<Eigen::Isometry3d>& rootGuess;
  const std::vector<std::uint8_t>& rootGuessValid;
  const AdjustmentSettings& settings;
  const std::function<bool(double)>& progress;
  const int n;
  int frames = 0;
  std::vector<Track> padded;
  std::vector<double> weights;
  Adjuster adjuster;
  const Layout& layout;
  AdjustmentResult result;
  int minTargets = 0;
  std::vector<int> calibration;
  std::vector<FrameState> states;  // per calibration frame
  // Stage 3's targets, solver settings, the calibration frames' poses and the frames solved.
  std::vector<PointTarget> pointTargets;
  PoseSolverSettings poseSettings;
  std::vector<Pose> calibrationPoses;
  std::vector<uint8_t> solved;
};

int longestTrack(const std::vector<Track>& targets) {
  int frames = 0;
  for (const auto& t : targets) frames = std::max(frames, static_cast<int>(t.size()));
  return frames;
}

std::vector<Track> paddedTargets(const std::vector<Track>& targets, int n, int frames) {
  std::vector<Track> padded(targets);
  padded.resize(n);
  for (auto& t : padded) {
    if (static_cast<int>(t.size()) < frames) t.resize(frames, unknownPosition());
  }
  return padded;
}

std::vector<double> paddedWeights(const std::vector<double>& targetWeights, int n) {
  std::vector<double> weights(targetWeights);
  weights.resize(n, 1.0);
  return weights;
}

Adjustment::Adjustment(const SkeletonTemplate& skeleton, const std::vector<Track>& targets,
                       const std::vector<double>& targetWeights,
                       const std::vector<Eigen::Isometry3d>& rootGuess,
                       const std::vector<std::uint8_t>& rootGuessValid,
                       const AdjustmentSettings& settings,
                       const std::function<bool(double)>& progress)
    : skeleton(skeleton),
      rootGuess(rootGuess),
      rootGuessValid(rootGuessValid),
      settings(settings),
      progress(progress),
      n(skeleton.articulationCount()),
      frames(longestTrack(targets)),
      padded(paddedTargets(targets, n, frames)),
      weights(paddedWeights(targetWeights, n)),
      adjuster(skeleton, padded, weights, settings),
      layout(adjuster.layout()) {
  result.skeleton = skeleton;
}

// 1. Calibration frames, evenly spaced over the usable ones: poses with the initial
// coefficients, warm-started in sequence.
bool Adjustment::solveCalibrationPoses(const std::vector<int>& usable) {
  const int count = std::min<int>(settings.calibrationFrames, static_cast<int>(usable.size()));
  for (int k = 0; k < count; ++k) {
    calibration.push_back(
        usable[static_cast<size_t>((static_cast<double>(k) + 0.5) * usable.size() / count)]);
  }
  states.resize(calibration.size());
  FrameState current = adjuster.restState();
  const double poseShare = 0.2;
  for (size_t k = 0; k < calibration.size(); ++k) {
    const int f = calibration[k];
    if (hasGuess(f)) adjuster.applyRootGuess(rootGuess[f], &current);
    Eigen::Quaterniond prior;
    const bool withPrior = rootPrior(f, &prior, current);
    adjuster.solvePose(f, &current, withPrior ? &prior : nullptr,
                       k == 0 ? 4 * settings.poseIterations : settings.poseIterations);
    states[k] = current;
    if (progress && !progress(poseShare * (k + 1) / calibration.size())) return false;
  }
  return true;
}

// 2. Coefficients and calibration poses together.
void Adjustment::solveCoefficients() {
  ceres::Problem problem;
  std::vector<std::vector<Eigen::Vector3d>> targetStores(calibration.size());
  std::vector<std::vector<double>> weightStores(calibration.size());
  std::vector<Eigen::Quaterniond> priors(calibration.size());
  for (size_t k = 0; k < calibration.size(); ++k) {
    const bool withPrior = rootPrior(calibration[k], &priors[k], states[k]);
    adjuster.addFrame(&problem, calibration[k], &states[k], &targetStores[k], &weightStores[k],
                      withPrior ? &priors[k] : nullptr, 1.0);
  }
  auto& scales = adjuster.scales();
  const double priorWeight =
      settings.lengthPriorWeight * std::sqrt(static_cast<double>(calibration.size()));
  std::vector<double> restLength(scales.size(), 0.0);
  for (int a = 0; a < n; ++a) {
    const int s = layout.scaleIndex[a];
    if (s >= 0) {
      restLength[s] = std::max(restLength[s], skeleton.articulation(a).restTranslation.norm());
    }
  }
  for (size_t s = 0; s < scales.size(); ++s) {
    if (!problem.HasParameterBlock(&scales[s]) || priorWeight <= 0.0) continue;
    const double factor =
        adjuster.observed(static_cast<int>(s)) ? 1.0 : settings.unobservedPriorFactor;
    problem.AddResidualBlock(
        ScalePriorCost::Create(adjuster.priors()[s], priorWeight * restLength[s] * factor), nullptr,
        &scales[s]);
  }
  solveQuietly(&problem, ceres::SPARSE_NORMAL_CHOLESKY, settings.maxIterations, 1e-7);
  result.calibrationFrameCount = static_cast<int>(calibration.size());
}

// The coefficients into the skeleton: clamped to the settings' range, and the median one for a
// bone no estimated joint constrains.
void Adjustment::applyCoefficients() {
  const auto& scales = adjuster.scales();
  for (int a = 0; a < n; ++a) {
    Articulation& art = result.skeleton.articulation(a);
    const int s = layout.scaleIndex[a];
    if (s >= 0) {
      art.lengthScale = std::clamp(scales[s], settings.minScale, settings.maxScale);
      if (art.lengthScale != scales[s]) result.clamped.push_back(a);
    } else if (art.restTranslation.norm() > 1e-9) {
      art.lengthScale = adjuster.median();
      result.unconstrained.push_back(a);
    }
  }
}

void Adjustment::solveRange(size_t calibrationIndex, int begin, int end) {
  const PoseSolver solver(result.skeleton, pointTargets, poseSettings);
  std::vector<Eigen::Vector3d> observed(pointTargets.size());
  std::vector<uint8_t> seen(pointTargets.size());
  const int start = std::clamp(calibration[calibrationIndex], begin, end - 1);
  for (int direction : {+1, -1}) {
    Pose pose = calibrationPoses[calibrationIndex];
    for (int f = direction > 0 ? start : start - 1; f >= begin && f < end; f += direction) {
      if (adjuster.knownTargets(f) >= minTargets) {
        for (size_t t = 0; t < pointTargets.size(); ++t) {
          const Eigen::Vector3d& y = padded[pointTargets[t].segment][f];
          seen[t] = isKnown(y);
          observed[t] = seen[t] ? y : Eigen::Vector3d::Zero();
        }
        solver.solve(observed.data(), seen.data(), &pose);
        solved[f] = 1;
      }
      result.poses[f] = pose;
    }
  }
}

// 3. Every frame with the coefficients fixed (PoseSolver: analytic Jacobians, rotation-matrix
// ball joints), in chunks of about motion::kChunkFrames (at most one per calibration frame, the
// same for any thread count) that start from the calibration frame nearest their middle and run
// forward and backward from it, each frame warm-started from its neighbour; the threads take
// the chunks in turn.
bool Adjustment::solveEveryFrame() {
  for (int j : layout.targets) {
    pointTargets.push_back(PointTarget{j, Eigen::Vector3d::Zero(), weights[j]});
  }
  poseSettings.maxIterations = settings.poseIterations;
  poseSettings.huberMm = 0.0;
  poseSettings.priorWeight = 0.0;
  poseSettings.restWeight = settings.dofPriorWeight;
  poseSettings.respectLimits = false;
  poseSettings.stepTolerance = 1e-5;
  calibrationPoses.resize(calibration.size());
  for (size_t k = 0; k < calibration.size(); ++k) {
    calibrationPoses[k] = adjuster.toPose(states[k], k > 0 ? &calibrationPoses[k - 1] : nullptr);
  }
  solved.assign(frames, 0);
  const int chunks = std::clamp((frames + motion::kChunkFrames / 2) / motion::kChunkFrames, 1,
                                static_cast<int>(calibration.size()));
  std::atomic<int> nextChunk{0};
  auto solveChunks = [&]() {
    for (int chunk = nextChunk++; chunk < chunks; chunk = nextChunk++) {
      const int begin = static_cast<int>(static_cast<long>(frames) * chunk / chunks);
      const int end = static_cast<int>(static_cast<long>(frames) * (chunk + 1) / chunks);
      size_t best = 0;
      for (size_t k = 0; k < calibration.size(); ++k) {
        if (std::abs(calibration[k] - (begin + end) / 2) <
            std::abs(calibration[best] - (begin + end) / 2)) {
          best = k;
        }
      }
      solveRange(best, begin, end);
    }
  };
  std::vector<std::thread> workers;
  for (int t = 1; t < std::min(settings.threads, chunks); ++t) workers.emplace_back(solveChunks);
  solveChunks();
  for (auto& w : workers) w.join();
  return !progress || progress(0.95);
}

// The joints' RMS distance from their targets over the solved frames, per joint and overall.
void Adjustment::measureResiduals() {
  for (int f = 0; f < frames; ++f) result.posed[f] = solved[f];
  std::vector<double> sum(n, 0.0);
  std::vector<int> counts(n, 0);
  double total = 0.0;
  int totalCount = 0;
  for (int f = 0; f < frames; ++f) {
    if (!solved[f]) continue;
    const auto joints = jointPositions(result.skeleton, result.poses[f]);
    for (int j : layout.targets) {
      if (!isKnown(padded[j][f])) continue;
      const double e = (joints[j] - padded[j][f]).squaredNorm();
      sum[j] += e;
      ++counts[j];
      total += e;
      ++totalCount;
    }
  }
  for (int j = 0; j < n; ++j) result.jointRms[j] = counts[j] ? std::sqrt(sum[j] / counts[j]) : 0.0;
  result.rmsResidual = totalCount ? std::sqrt(total / totalCount) : 0.0;
}

AdjustmentResult Adjustment::run() {
  result.poses.assign(frames, Pose{});
  result.posed.assign(frames, 0);
  result.jointRms.assign(n, 0.0);
  if (frames == 0 || layout.targets.empty()) return result;
  minTargets = std::min<int>(3, static_cast<int>(layout.targets.size()));
  std::vector<int> usable;  // the frames with enough targets known
  for (int f = 0; f < frames; ++f) {
    if (adjuster.knownTargets(f) >= minTargets) usable.push_back(f);
  }
  if (usable.empty()) return result;

  using Clock = std::chrono::steady_clock;
  auto seconds = [](Clock::time_point t) {
    return std::chrono::duration<double>(Clock::now() - t).count();
  };
  auto clock = Clock::now();
  if (!solveCalibrationPoses(usable)) return result;
  result.calibrationPoseSeconds = seconds(clock);
  clock = Clock::now();
  solveCoefficients();
  result.coefficientSeconds = seconds(clock);
  clock = Clock::now();
  if (progress && !progress(0.4)) return result;
  applyCoefficients();
  const bool goOn = solveEveryFrame();
  result.poseSeconds = seconds(clock);
  if (!goOn) return result;
  measureResiduals();
  result.done = true;
  if (progress) progress(1.0);
  return result;
}

}  // namespace

AdjustmentResult adjustSkeleton(const SkeletonTemplate& skeleton, const std::vector<Track>& targets,
                                const std::vector<double>& targetWeights,
                                const std::vector<Eigen::Isometry3d>& rootGuess,
                                const std::vector<std::uint8_t>& rootGuessValid,
                                const AdjustmentSettings& settings,
                                const std::function<bool(double)>& progress) {
  Adjustment adjustment(skeleton, targets, targetWeights, rootGuess, rootGuessValid, settings,
                        progress);
  return adjustment.run();
}

}  // namespace skelfit
