// solveTrial (a session trial solved with a fixed, calibrated skeleton) and gapFilledTrial, on
// generated takes solved with the actor's true skeleton: accuracy, flagged frames, the same result
// for any thread count, progress and cancellation, the gap-filled trial's samples and mask.
#include <gtest/gtest.h>

#include <cmath>

#include "GymGenerator.h"
#include "skelfit/core/Error.h"
#include "skelfit/solver/TrialSolve.h"

using namespace skelfit;

namespace {

test::GymTrial walk(double seconds, double gaps) {
  test::GymOptions options;
  options.seed = 5;
  options.take = 3;
  options.motion = test::GymMotion::kWalk;
  options.durationSeconds = seconds;
  options.noiseMm = 0.3;
  options.gapFraction = gaps;
  return test::generateGym(options);
}

// RMS distance of every joint centre to the truth over posed frames (mm).
double jointRms(const test::GymTrial& take, const TrialSolution& solution) {
  double sum = 0.0;
  int count = 0;
  for (size_t f = 0; f < solution.motion.poses.size(); ++f) {
    if (!solution.motion.posed[f]) continue;
    const auto joints = jointPositions(solution.motion.skeleton, solution.motion.poses[f]);
    for (size_t j = 0; j < joints.size(); ++j) {
      sum += (joints[j] - take.truth.joints[f][j]).squaredNorm();
      ++count;
    }
  }
  return std::sqrt(sum / count);
}

}  // namespace

TEST(TrialSolve, TheTrueSkeletonReproducesTheTrueMotion) {
  const test::GymTrial take = walk(4.0, 0.02);
  const TrialSolution solution = solveTrial(take.trial, take.truth.skeleton, TrialSolveSettings{});
  ASSERT_FALSE(solution.cancelled);
  EXPECT_EQ(solution.markers.size(), 41u);
  EXPECT_TRUE(solution.unknownLabels.empty());
  EXPECT_TRUE(solution.flaggedFrames().empty());
  const double rms = jointRms(take, solution);
  std::printf("joint-centre RMS %.2f mm, marker residual RMS %.2f mm\n", rms, solution.motion.rms);
  EXPECT_LT(rms, 2.0);
  EXPECT_LT(solution.motion.rms, 1.0);
  EXPECT_EQ(solution.motion.frameRms.size(), static_cast<size_t>(take.trial.frameCount()));
}

TEST(TrialSolve, FramesWithTooFewMarkersAreFlaggedNotGuessed) {
  test::GymTrial take = walk(3.0, 0.0);
  // Frames 100-109: all but 5 markers hidden (the rule needs max(4, 41 / 4) = 10).
  for (int f = 100; f < 110; ++f) {
    for (int k = 5; k < take.trial.markerCount(); ++k) take.trial.setMissing(f, k);
  }
  const TrialSolution solution = solveTrial(take.trial, take.truth.skeleton, TrialSolveSettings{});
  EXPECT_EQ(solution.minimumSeen, 10);
  std::vector<int> expected;
  for (int f = 100; f < 110; ++f) expected.push_back(f);
  EXPECT_EQ(solution.flaggedFrames(), expected);
  EXPECT_TRUE(std::isnan(solution.motion.frameRms[105]));
  EXPECT_EQ(solution.seenMarkers[105], 5);
  // The frames after the hole are solved again from scratch and match the truth.
  EXPECT_LT(jointRms(take, solution), 2.0);
  // The filled trial leaves the flagged frames' gaps missing.
  const FilledTrial filled = gapFilledTrial(take.trial, solution);
  EXPECT_TRUE(filled.trial.isMissing(105, 20));
  EXPECT_TRUE(filled.trial.isMissing(105, take.trial.markerCount()));  // no joint centre either
  EXPECT_FALSE(filled.trial.isMissing(111, 20));
}

TEST(TrialSolve, TheResultIsTheSameForAnyThreadCount) {
  // Longer than one chunk, so that chunk boundaries are crossed.
  const test::GymTrial take = walk(12.0, 0.03);
  TrialSolveSettings one, three;
  one.motion.threads = 1;
  three.motion.threads = 3;
  const TrialSolution a = solveTrial(take.trial, take.truth.skeleton, one);
  const TrialSolution b = solveTrial(take.trial, take.truth.skeleton, three);
  ASSERT_EQ(a.motion.poses.size(), b.motion.poses.size());
  for (size_t f = 0; f < a.motion.poses.size(); ++f) {
    ASSERT_EQ(a.motion.poses[f].rootPosition, b.motion.poses[f].rootPosition) << f;
    ASSERT_EQ(a.motion.poses[f].dofValues, b.motion.poses[f].dofValues) << f;
  }
  EXPECT_LT(jointRms(take, a), 2.0);
}

TEST(TrialSolve, ReportsProgressAndCanBeCancelled) {
  const test::GymTrial take = walk(4.0, 0.0);
  std::vector<double> fractions;
  const TrialSolution done = solveTrial(take.trial, take.truth.skeleton, TrialSolveSettings{},
                                        [&](const std::string& stage, double fraction, double) {
                                          EXPECT_EQ(stage, "trial");
                                          fractions.push_back(fraction);
                                          return true;
                                        });
  EXPECT_FALSE(done.cancelled);
  ASSERT_GE(fractions.size(), 3u);
  EXPECT_TRUE(std::is_sorted(fractions.begin(), fractions.end()));
  EXPECT_EQ(fractions.back(), 1.0);
  int calls = 0;
  const TrialSolution cancelled =
      solveTrial(take.trial, take.truth.skeleton, TrialSolveSettings{},
                 [&](const std::string&, double, double) { return ++calls < 2; });
  EXPECT_TRUE(cancelled.cancelled);
  EXPECT_EQ(calls, 2);
}

TEST(TrialSolve, GapsAreFilledAndFlaggedOriginalSamplesKept) {
  const test::GymTrial take = walk(4.0, 0.04);
  const TrialSolution solution = solveTrial(take.trial, take.truth.skeleton, TrialSolveSettings{});
  const FilledTrial filled = gapFilledTrial(take.trial, solution);
  const int markers = take.trial.markerCount();
  const int points = filled.trial.markerCount();
  ASSERT_EQ(points, markers + take.truth.skeleton.articulationCount());
  int gaps = 0;
  double squares = 0.0;
  for (int f = 0; f < take.trial.frameCount(); ++f) {
    for (int k = 0; k < markers; ++k) {
      const bool mask = filled.filledMask[static_cast<size_t>(f) * points + k];
      ASSERT_FALSE(filled.trial.isMissing(f, k));
      if (take.trial.isMissing(f, k)) {
        EXPECT_TRUE(mask);
        squares +=
            (filled.trial.position(f, k) - take.truth.cleanMarkers.position(f, k)).squaredNorm();
        ++gaps;
      } else {
        EXPECT_FALSE(mask);
        ASSERT_EQ(filled.trial.position(f, k), take.trial.position(f, k));
      }
    }
    for (int j = markers; j < points; ++j) {
      EXPECT_TRUE(filled.filledMask[static_cast<size_t>(f) * points + j]);
      EXPECT_LT((filled.trial.position(f, j) - take.truth.joints[f][j - markers]).norm(), 6.0);
    }
  }
  int counted = 0;
  for (int n : filled.filledSamples) counted += n;
  EXPECT_EQ(counted, gaps);
  ASSERT_GT(gaps, 0);
  const double rms = std::sqrt(squares / gaps);
  std::printf("%d gap samples filled, RMS %.2f mm from the hidden true markers\n", gaps, rms);
  EXPECT_LT(rms, 3.0);
}

TEST(TrialSolve, ASkeletonWithoutTheTrialsMarkersIsRejected) {
  const test::GymTrial take = walk(1.0, 0.0);
  SkeletonTemplate bare = take.truth.skeleton;
  for (int a = 0; a < bare.articulationCount(); ++a) bare.articulation(a).markers.clear();
  try {
    solveTrial(take.trial, bare, TrialSolveSettings{});
    FAIL() << "expected an InputError";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what())
                  .find("none of the trial's markers is placed on the fitted skeleton"),
              std::string::npos)
        << error.what();
  }
}
