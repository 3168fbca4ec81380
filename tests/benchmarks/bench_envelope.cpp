// Benchmarks of the envelope on a generated adult actor (the humanoid with the cmu41 markers):
// building the 20k-face skin (target: 2 s on two cores) and deforming it to a pose.
//   skelfit_benchmarks --benchmark_filter=Envelope --benchmark_repetitions=5
#include <benchmark/benchmark.h>

#include "GymGenerator.h"
#include "skelfit/envelope/Envelope.h"

using namespace skelfit;

namespace {

const test::GymTruth& envelopeActor() {
  static const test::GymTruth truth = [] {
    test::GymOptions options;
    options.seed = 1;
    options.durationSeconds = 2.0;
    options.rate = 30.0;
    return test::generateGym(options).truth;
  }();
  return truth;
}

void EnvelopeBuild20k(benchmark::State& state) {
  const SkeletonTemplate& skeleton = envelopeActor().skeleton;
  envelope::EnvelopeSettings settings;
  settings.faceBudget = 20000;
  size_t faces = 0;
  for (auto _ : state) {
    const envelope::Envelope built = envelope::buildEnvelope(skeleton, settings);
    faces = built.triangles.size();
    benchmark::DoNotOptimize(faces);
  }
  state.SetLabel(std::to_string(faces) + " faces, grid " + std::to_string(settings.gridMm) + " mm");
}
BENCHMARK(EnvelopeBuild20k)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1)
    ->Repetitions(5)
    ->ReportAggregatesOnly(true);

void EnvelopeDeform(benchmark::State& state) {
  const test::GymTruth& truth = envelopeActor();
  static const envelope::Envelope built = envelope::buildEnvelope(truth.skeleton);
  size_t frame = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(
        envelope::deform(built, truth.skeleton, truth.poses[frame++ % truth.poses.size()]));
  }
  state.SetLabel(std::to_string(built.vertices.size()) + " vertices");
}
BENCHMARK(EnvelopeDeform)->Unit(benchmark::kMicrosecond);

}  // namespace
