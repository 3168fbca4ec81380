// Benchmarks of the local stage on a 60 s, 120 Hz, 41-marker gym: the spread matrix, the rigid
// sets for a new threshold (what the studio recomputes while theta is dragged), the joint
// estimation and the whole stage with the skeleton adjustment.
#include <benchmark/benchmark.h>

#include "GymGenerator.h"
#include "skelfit/core/Resources.h"
#include "skelfit/solver/LocalStage.h"

using namespace skelfit;

namespace {

const test::GymTrial& gym() {
  static const test::GymTrial trial = [] {
    test::GymOptions options;
    options.seed = 5;
    options.durationSeconds = 60.0;
    options.rate = 120.0;
    options.noiseMm = 0.5;
    options.skinArtefactMm = 12.0;
    options.gapFraction = 0.03;
    return test::generateGym(options);
  }();
  return trial;
}

const SkeletonTemplate& humanoid() {
  static const SkeletonTemplate skeleton = loadTemplate("humanoid");
  return skeleton;
}

const MarkerSet& cmu41() {
  static const MarkerSet markerSet = loadMarkerSet("cmu41");
  return markerSet;
}

void SpreadMatrix60s(benchmark::State& state) {
  const MarkerTrial& trial = gym().trial;
  for (auto _ : state) benchmark::DoNotOptimize(computeSpreadMatrix(trial));
  state.SetLabel(std::to_string(trial.markerCount()) + " markers, " +
                 std::to_string(trial.frameCount()) + " frames");
}
BENCHMARK(SpreadMatrix60s)->Unit(benchmark::kMillisecond);

void CliqueRecompute(benchmark::State& state) {
  const SpreadMatrix spreads = computeSpreadMatrix(gym().trial);
  double threshold = 5.0;
  for (auto _ : state) {
    threshold = threshold > 40.0 ? 5.0 : threshold * 1.1;  // a new theta every time
    benchmark::DoNotOptimize(partitionMarkers(spreads, threshold));
  }
}
BENCHMARK(CliqueRecompute)->Unit(benchmark::kMillisecond);

void ThresholdSearch(benchmark::State& state) {
  const SpreadMatrix spreads = computeSpreadMatrix(gym().trial);
  for (auto _ : state) benchmark::DoNotOptimize(searchThreshold(spreads, 17));
}
BENCHMARK(ThresholdSearch)->Unit(benchmark::kMillisecond);

void JointEstimation60s(benchmark::State& state) {
  const MarkerTrial& trial = gym().trial;
  LocalSettings settings;
  const SpreadMatrix spreads = computeSpreadMatrix(trial);
  const PartitionResult partition = partitionMarkers(spreads, settings.threshold);
  const auto assignments = assignMarkers(trial, cmu41(), humanoid(), partition, {});
  for (auto _ : state) {
    benchmark::DoNotOptimize(estimateJoints(trial, humanoid(), assignments, settings, nullptr));
  }
}
BENCHMARK(JointEstimation60s)->Unit(benchmark::kMillisecond);

void LocalStageWithoutAdjustment60s(benchmark::State& state) {
  LocalSettings settings;
  settings.adjustment.enabled = false;
  for (auto _ : state) {
    benchmark::DoNotOptimize(runLocalStage(gym().trial, humanoid(), cmu41(), settings));
  }
}
BENCHMARK(LocalStageWithoutAdjustment60s)->Unit(benchmark::kMillisecond);

void LocalStageWithAdjustment60s(benchmark::State& state) {
  LocalSettings settings;
  settings.adjustment.threads = 1;
  for (auto _ : state) {
    const LocalResult result = runLocalStage(gym().trial, humanoid(), cmu41(), settings);
    state.counters["calibration_pose_s"] = result.adjustment.calibrationPoseSeconds;
    state.counters["coefficient_s"] = result.adjustment.coefficientSeconds;
    state.counters["pose_s"] = result.adjustment.poseSeconds;
    benchmark::DoNotOptimize(result);
  }
}
BENCHMARK(LocalStageWithAdjustment60s)->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
