// Benchmarks of the global stage on a 60 s, 120 Hz, 41-marker gym (local stage first, as the
// CLI does) and of the per-frame pose solve with a fixed skeleton (frames per second).
#include <benchmark/benchmark.h>

#include "GymGenerator.h"
#include "skelfit/core/Resources.h"
#include "skelfit/solver/GlobalStage.h"
#include "skelfit/solver/LocalStage.h"
#include "skelfit/solver/PoseSolver.h"

using namespace skelfit;

namespace {

struct Prepared {
  test::GymTrial gym;
  MarkerSet markerSet;
  LocalResult local;
};

const Prepared& prepared() {
  static const Prepared data = [] {
    Prepared p;
    p.gym = test::generateGym(test::realisticGymOptions(7, 60.0));
    p.markerSet = loadMarkerSet("cmu41");
    p.local = runLocalStage(p.gym.trial, loadTemplate("humanoid"), p.markerSet, LocalSettings{});
    return p;
  }();
  return data;
}

void GlobalStage60s(benchmark::State& state) {
  const Prepared& p = prepared();
  GlobalSettings settings;
  settings.threads = static_cast<int>(state.range(0));
  for (auto _ : state) {
    benchmark::DoNotOptimize(runGlobalStage(p.gym.trial, p.local, p.markerSet, settings));
  }
  state.counters["frames_per_second"] = benchmark::Counter(
      p.gym.trial.frameCount(), benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(GlobalStage60s)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

// A fixed, calibrated skeleton: every frame's pose warm-started from the previous one.
void PoseSolveFixedSkeleton(benchmark::State& state) {
  const test::GymTrial& gym = prepared().gym;
  const SkeletonTemplate& skeleton = gym.truth.skeleton;
  std::vector<PointTarget> targets;
  std::vector<int> trialMarker;
  for (int k = 0; k < gym.trial.markerCount(); ++k) {
    const int segment = skeleton.segmentOfMarker(gym.trial.labels()[k]);
    for (const auto& attachment : skeleton.articulation(segment).markers) {
      if (attachment.label != gym.trial.labels()[k]) continue;
      targets.push_back({segment, *attachment.localPosition, attachment.weight});
      trialMarker.push_back(k);
    }
  }
  PoseSolverSettings settings;
  settings.priorWeight = 2.0;
  PoseSolver solver(skeleton, targets, settings);
  std::vector<Eigen::Vector3d> observed(targets.size());
  std::vector<std::uint8_t> seen(targets.size());
  int frame = 0;
  Pose pose = gym.truth.poses[0];
  Pose previous = pose;
  for (auto _ : state) {
    for (size_t k = 0; k < targets.size(); ++k) {
      seen[k] = !gym.trial.isMissing(frame, trialMarker[k]);
      observed[k] = gym.trial.position(frame, trialMarker[k]);
    }
    benchmark::DoNotOptimize(solver.solve(observed.data(), seen.data(), &pose, &previous));
    previous = pose;
    frame = (frame + 1) % gym.trial.frameCount();
    if (frame == 0) pose = previous = gym.truth.poses[0];
  }
  state.counters["frames_per_second"] =
      benchmark::Counter(1, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(PoseSolveFixedSkeleton)->Unit(benchmark::kMicrosecond);

}  // namespace
