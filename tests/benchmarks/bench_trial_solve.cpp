// Benchmark of solving a session trial with a fixed, calibrated skeleton (solveTrial): a 60 s,
// 120 Hz, 41-marker walk, every frame's pose warm-started from the previous one, with the
// smoothing sweep; frames per second for one and two threads.
#include <benchmark/benchmark.h>

#include "GymGenerator.h"
#include "skelfit/solver/TrialSolve.h"

using namespace skelfit;

namespace {

const test::GymTrial& walk60s() {
  static const test::GymTrial trial = [] {
    test::GymOptions options;
    options.seed = 7;
    options.take = 1;
    options.motion = test::GymMotion::kWalk;
    options.durationSeconds = 60.0;
    options.noiseMm = 0.5;
    options.skinArtefactMm = 8.0;
    options.gapFraction = 0.03;
    return test::generateGym(options);
  }();
  return trial;
}

void TrialSolve60s(benchmark::State& state) {
  const test::GymTrial& walk = walk60s();
  TrialSolveSettings settings;
  settings.motion.threads = static_cast<int>(state.range(0));
  for (auto _ : state) {
    benchmark::DoNotOptimize(solveTrial(walk.trial, walk.truth.skeleton, settings));
  }
  state.counters["frames_per_second"] =
      benchmark::Counter(walk.trial.frameCount(), benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(TrialSolve60s)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
