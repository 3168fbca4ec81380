// Benchmarks of the local stage on a 60 s, 120 Hz, 41-marker gym: the spread matrix, the rigid
// sets for a new threshold (what the studio recomputes while theta is dragged, alone and as a
// whole move of the studio's slider), the joint estimation and the whole stage with the skeleton
// adjustment.
#include <benchmark/benchmark.h>

#include "GymGenerator.h"
#include "skelfit/core/Resources.h"
#include "skelfit/solver/LocalStage.h"
#if SKELFIT_BENCHMARKS_HAVE_APP
#include <QApplication>
#include <QSlider>
#include <QUndoStack>
#include <memory>

#include "skelfit/app/document/Document.h"
#include "skelfit/app/document/PartitionEditing.h"
#include "skelfit/app/panels/PartitionPanel.h"
#endif

using namespace skelfit;

namespace {

const test::GymTrial& gym() {
  static const test::GymTrial trial = [] {
    return test::generateGym(test::realisticGymOptions(5, 60.0));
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

#if SKELFIT_BENCHMARKS_HAVE_APP
// What the studio's partition panel does on every move of the theta slider: the sets for the new
// threshold, each associated with its segment, as the record the document stores.
void StudioThetaRecompute60s(benchmark::State& state) {
  const MarkerTrial& trial = gym().trial;
  const SpreadMatrix spreads = computeSpreadMatrix(trial);
  double threshold = 5.0;
  for (auto _ : state) {
    threshold = threshold > 40.0 ? 5.0 : threshold * 1.1;
    benchmark::DoNotOptimize(
        app::recomputePartition(trial, spreads, threshold, true, &cmu41(), &humanoid()));
  }
  state.SetLabel(std::to_string(trial.markerCount()) + " markers, " +
                 std::to_string(trial.frameCount()) + " frames");
}
BENCHMARK(StudioThetaRecompute60s)->Unit(benchmark::kMillisecond);

// A whole move of the partition panel's theta slider within one drag, as the user sees it: the
// sets recomputed, the undo command merged, the document's signals, the set list rebuilt with its
// conflicts and the panel's readout (no 3D view: widgets on Qt's offscreen platform).
void StudioThetaSliderMove60s(benchmark::State& state) {
  static int argc = 1;
  static char name[] = "skelfit_benchmarks";
  static char* argv[] = {name, nullptr};
  if (!QApplication::instance()) {
    qputenv("QT_QPA_PLATFORM", "offscreen");
    new QApplication(argc, argv);  // lives until the program ends
  }
  app::Document document;
  document.setSkeletonTemplate(humanoid());
  document.setMarkerSet(cmu41());
  document.setTrial(std::make_shared<const MarkerTrial>(gym().trial));
  app::PartitionPanel panel;
  panel.setDocument(&document);
  panel.waitForSpreads();
  QSlider* slider = panel.thresholdSlider();
  slider->setSliderDown(true);  // one drag: the moves merge into one undo command
  const int low = app::PartitionPanel::sliderPosition(5.0);
  const int high = app::PartitionPanel::sliderPosition(40.0);
  int position = low;
  for (auto _ : state) {
    position = position >= high ? low : position + 7;
    slider->setValue(position);
  }
  slider->setSliderDown(false);
  state.SetLabel(std::to_string(document.undoStack()->count()) + " undo command(s), " +
                 std::to_string(document.partition().sets.size()) + " sets at the end");
}
BENCHMARK(StudioThetaSliderMove60s)->Unit(benchmark::kMillisecond);
#endif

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
