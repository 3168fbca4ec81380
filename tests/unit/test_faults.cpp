// detectFaults (capture faults found from the data: label swaps, ghosts, markers that came off,
// long gaps) on generated gyms with faults injected: each kind found on the right marker and
// frames, nothing found on intact gyms with skin artefact; withoutFaults, the warnings and the
// report's JSON; solveTrial leaving faulted samples out and filling them.
#include <gtest/gtest.h>

#include <algorithm>
#include <nlohmann/json.hpp>
#include <set>

#include "FaultInjection.h"
#include "GymGenerator.h"
#include "TestSupport.h"
#include "skelfit/core/Resources.h"
#include "skelfit/core/TrialIO.h"
#include "skelfit/solver/Faults.h"
#include "skelfit/solver/LocalStage.h"
#include "skelfit/solver/TrialSolve.h"

using namespace skelfit;

namespace {

// Per sample (frame-major, frames x markers): the kind of fault covering it (a non-gap kind over
// a gap), or -1.
std::vector<int> faultKindPerSample(const MarkerTrial& trial, const FaultReport& report) {
  std::vector<int> kinds(static_cast<size_t>(trial.frameCount()) * trial.markerCount(), -1);
  for (const MarkerFault& fault : report.faults) {
    if (fault.marker < 0 || fault.marker >= trial.markerCount()) continue;
    for (const FrameRange& r : fault.frames) {
      for (int f = std::max(0, r.first); f <= std::min(r.last, trial.frameCount() - 1); ++f) {
        int& k = kinds[static_cast<size_t>(f) * trial.markerCount() + fault.marker];
        if (k < 0 || fault.kind != FaultKind::kGap) k = static_cast<int>(fault.kind);
      }
    }
  }
  return kinds;
}

// A 12 s gym of seed 31: noise only, or realistic (0.5 mm noise, 12 mm skin artefact, 3 % gaps).
test::GymTrial gym(bool realistic, unsigned seed = 31) {
  test::GymOptions options = test::realisticGymOptions(seed, 12.0);
  if (!realistic) test::makeNoiseOnly(&options);
  return test::generateGym(options);
}

const MarkerSet& cmu41() {
  static const MarkerSet set = loadMarkerSet("cmu41");
  return set;
}

FaultReport detect(const MarkerTrial& trial) {
  return detectFaults(trial, markerSetGroups(trial, cmu41()));
}

std::vector<const MarkerFault*> faultsOf(const FaultReport& report, const std::string& label) {
  std::vector<const MarkerFault*> found;
  for (const MarkerFault& fault : report.faults) {
    if (fault.label == label) found.push_back(&fault);
  }
  return found;
}

std::vector<int> framesOf(const MarkerFault& fault) {
  std::vector<int> frames;
  for (const FrameRange& r : fault.frames) {
    for (int f = r.first; f <= r.last; ++f) frames.push_back(f);
  }
  return frames;
}

// The gaps of at least `minimum` frames of a marker.
std::vector<FrameRange> longGaps(const MarkerTrial& trial, int marker, int minimum) {
  std::vector<FrameRange> gaps;
  int start = -1;
  for (int f = 0; f <= trial.frameCount(); ++f) {
    const bool missing = f < trial.frameCount() && trial.isMissing(f, marker);
    if (missing && start < 0) start = f;
    if (!missing && start >= 0) {
      if (f - start >= minimum) gaps.push_back({start, f - 1});
      start = -1;
    }
  }
  return gaps;
}

// Every injected fault found on its marker with its frames, and nothing else but long gaps that
// are there.
void expectInjectedFound(const MarkerTrial& intact, const MarkerTrial& faulted,
                         const test::InjectedFaults& injected, const FaultReport& report) {
  const double rate = faulted.rate();
  // The swap: both markers, exactly the swapped frames, each naming the other.
  for (const auto& [label, partner] : {std::pair{"LKNE", "LTHI"}, std::pair{"LTHI", "LKNE"}}) {
    const auto faults = faultsOf(report, label);
    ASSERT_EQ(faults.size(), 1u) << label;
    EXPECT_EQ(faults[0]->kind, FaultKind::kSwap) << label;
    EXPECT_EQ(faults[0]->partner, partner);
    EXPECT_EQ(faults[0]->frames, injected.swap) << label;
  }
  // The ghosts: exactly the ghost frames.
  {
    const auto faults = faultsOf(report, "LFWT");
    ASSERT_EQ(faults.size(), 1u);
    EXPECT_EQ(faults[0]->kind, FaultKind::kGhost);
    EXPECT_EQ(framesOf(*faults[0]), injected.ghostFrames);
  }
  // The detached marker: from within 0.05 s of the fall's start to the end (measured 3 frames at
  // 120 Hz on both gyms; it falls across the arm, past LELB at its usual distance, so that
  // distance's drift threshold alone found it 15 frames late under skin artefact); its segment
  // mate LELB is not faulted.
  {
    const auto faults = faultsOf(report, "LUPA");
    ASSERT_EQ(faults.size(), 1u);
    EXPECT_EQ(faults[0]->kind, FaultKind::kDetached);
    ASSERT_EQ(faults[0]->frames.size(), 1u);
    EXPECT_GE(faults[0]->frames[0].first, injected.detachedFrom);
    EXPECT_LE(faults[0]->frames[0].first, injected.detachedFrom + static_cast<int>(0.05 * rate));
    EXPECT_EQ(faults[0]->frames[0].last, faulted.frameCount() - 1);
    EXPECT_TRUE(faultsOf(report, "LELB").empty());
  }
  // RFIN's hidden stretches (1 s each): reported as long gaps, with any the gym had.
  {
    const int r = faulted.markerIndex("RFIN");
    const auto faults = faultsOf(report, "RFIN");
    ASSERT_EQ(faults.size(), 1u);
    EXPECT_EQ(faults[0]->kind, FaultKind::kGap);
    EXPECT_EQ(faults[0]->frames, longGaps(faulted, r, static_cast<int>(rate)));
    EXPECT_GE(faults[0]->frames.size(), injected.dropped.size());
  }
  // Nothing on the other markers but the long gaps they have.
  for (const MarkerFault& fault : report.faults) {
    if (fault.label == "LKNE" || fault.label == "LTHI" || fault.label == "LFWT" ||
        fault.label == "LUPA" || fault.label == "RFIN") {
      continue;
    }
    EXPECT_EQ(fault.kind, FaultKind::kGap) << fault.label;
    EXPECT_EQ(fault.frames, longGaps(intact, fault.marker, static_cast<int>(rate))) << fault.label;
  }
}

// Every fault's warning, one a line, for failure messages.
std::string warnings(const FaultReport& report, const MarkerTrial& trial) {
  std::string text;
  for (const MarkerFault& fault : report.faults) text += faultWarning(fault, trial) + "\n";
  return text;
}

}  // namespace

TEST(Faults, IntactGymsWithSkinArtefactHaveNone) {
  // Realistic gyms (12 mm artefact, 3 % gaps) of four actors, and a zoo actor: no swap, ghost or
  // detached marker, only the long gaps there are.
  std::vector<test::GymTrial> gyms;
  for (unsigned seed : {31u, 4u, 12u, 77u}) gyms.push_back(gym(true, seed));
  gyms.push_back(test::generateGym(test::zooGymOptions(3, 12.0)));
  for (const test::GymTrial& g : gyms) {
    const FaultReport report = detect(g.trial);
    for (const MarkerFault& fault : report.faults) {
      EXPECT_EQ(fault.kind, FaultKind::kGap) << fault.label << ": " << faultWarning(fault, g.trial);
      EXPECT_EQ(fault.frames, longGaps(g.trial, fault.marker, 120));
    }
    EXPECT_EQ(report.excludedSamples(), 0);
  }
}

TEST(Faults, InjectedFaultsFoundOnTheirMarkersAndFrames) {
  for (bool realistic : {false, true}) {
    SCOPED_TRACE(realistic ? "realistic gym" : "noise-only gym");
    const test::GymTrial g = gym(realistic);
    test::InjectedFaults injected;
    const MarkerTrial faulted = test::injectFaults(g.trial, {}, &injected);
    ASSERT_EQ(injected.ghostFrames.size(), 40u);
    const FaultReport report = detect(faulted);
    expectInjectedFound(g.trial, faulted, injected, report);
  }
}

TEST(Faults, RealTrialFaultsFoundAndIntactTrialClean) {
  // HDM05 actor bd (tests/data/real: 35 s at 60 Hz, CMU labels with the subject prefix
  // "Bastian:", real skin artefact): nothing found intact; with issue 14's faults injected, each
  // one on its marker with its frames.
  const MarkerTrial intact = readTrial(test::testDataFile("real/hdm05/HDM_bd_05-01_cut.c3d"));
  const FaultReport clean = detect(intact);
  EXPECT_EQ(clean.excludedSamples(), 0) << warnings(clean, intact);
  test::InjectedFaults injected;
  const MarkerTrial faulted = test::injectFaults(intact, {}, &injected);
  const FaultReport report = detect(faulted);
  auto only = [&](const std::string& label) {
    const auto faults = faultsOf(report, "Bastian:" + label);
    EXPECT_EQ(faults.size(), 1u) << label << "\n" << warnings(report, faulted);
    return faults.empty() ? MarkerFault{} : *faults[0];
  };
  const MarkerFault knee = only("LKNE"), thigh = only("LTHI"), waist = only("LFWT"),
                    arm = only("LUPA"), finger = only("RFIN");
  EXPECT_EQ(knee.kind, FaultKind::kSwap);
  EXPECT_EQ(knee.partner, "Bastian:LTHI");
  EXPECT_EQ(knee.frames, injected.swap);
  EXPECT_EQ(thigh.frames, injected.swap);
  EXPECT_EQ(waist.kind, FaultKind::kGhost);
  EXPECT_EQ(framesOf(waist), injected.ghostFrames);
  EXPECT_EQ(arm.kind, FaultKind::kDetached);
  ASSERT_EQ(arm.frames.size(), 1u);
  EXPECT_GE(arm.frames[0].first, injected.detachedFrom);
  // Within 0.1 s of its fall's start (measured 5 frames at 60 Hz).
  EXPECT_LE(arm.frames[0].first, injected.detachedFrom + static_cast<int>(0.1 * faulted.rate()));
  EXPECT_EQ(arm.frames[0].last, faulted.frameCount() - 1);
  EXPECT_EQ(finger.kind, FaultKind::kGap);
  EXPECT_EQ(finger.frames, longGaps(faulted, faulted.markerIndex("Bastian:RFIN"), 60));
  // Nothing else but the long gaps the trial has.
  for (const MarkerFault& fault : report.faults) {
    if (fault.kind == FaultKind::kGap || fault.marker == knee.marker ||
        fault.marker == thigh.marker || fault.marker == waist.marker ||
        fault.marker == arm.marker) {
      continue;
    }
    ADD_FAILURE() << faultWarning(fault, faulted);
  }
}

TEST(Faults, MarkerMovingWithAnotherSegmentIsDetached) {
  // LBWT (a pelvis marker, three mates) sticks to the left thigh from 6 s on: it keeps its offset
  // from LTHI, so its distances to the pelvis markers drift as the hip moves.
  const test::GymTrial g = gym(false);
  MarkerTrial trial = g.trial;
  const int b = trial.markerIndex("LBWT"), t = trial.markerIndex("LTHI");
  const int from = 6 * 120;
  const Eigen::Vector3d offset = trial.position(from, b) - trial.position(from, t);
  for (int f = from; f < trial.frameCount(); ++f) {
    trial.setPosition(f, b, trial.position(f, t) + offset);
  }
  const FaultReport report = detect(trial);
  ASSERT_EQ(report.faults.size(), 1u) << warnings(report, trial);
  const MarkerFault& fault = report.faults[0];
  EXPECT_EQ(fault.label, "LBWT");
  EXPECT_EQ(fault.kind, FaultKind::kDetached);
  ASSERT_EQ(fault.frames.size(), 1u);
  EXPECT_GE(fault.frames[0].first, from);
  EXPECT_EQ(fault.frames[0].last, trial.frameCount() - 1);
  // The stretch begins by the first frame where a distance to a mate is 30 mm off.
  int broken = from;
  auto off = [&](int f) {
    for (const char* mate : {"LFWT", "RFWT", "RBWT"}) {
      const int k = trial.markerIndex(mate);
      const double reference = (trial.position(from, b) - trial.position(from, k)).norm();
      if (std::abs((trial.position(f, b) - trial.position(f, k)).norm() - reference) > 30.0) {
        return true;
      }
    }
    return false;
  };
  while (broken < trial.frameCount() && !off(broken)) ++broken;
  EXPECT_LE(fault.frames[0].first, broken);
}

TEST(Faults, SwapAcrossSegmentsEndingWithTheTrial) {
  // LANK and RANK swapped from 9 s to the end: one swap stretch each, to the last frame.
  const test::GymTrial g = gym(false);
  test::FaultInjection injection;
  injection.swapA = "LANK";
  injection.swapB = "RANK";
  injection.swapStart = 0.75;
  injection.swapSeconds = 100.0;
  injection.ghost = injection.detached = injection.dropped = "";
  test::InjectedFaults injected;
  const MarkerTrial faulted = test::injectFaults(g.trial, injection, &injected);
  const FaultReport report = detect(faulted);
  ASSERT_EQ(report.faults.size(), 2u) << warnings(report, faulted);
  for (const MarkerFault& fault : report.faults) {
    EXPECT_EQ(fault.kind, FaultKind::kSwap);
    EXPECT_EQ(fault.frames, (std::vector<FrameRange>{{9 * 120, faulted.frameCount() - 1}}));
  }
  EXPECT_EQ(report.faults[0].label, "LANK");
  EXPECT_EQ(report.faults[0].partner, "RANK");
}

// withoutFaults leaves the faulted samples out and gives the swapped ones back their labels: in
// the swap's frames both markers' samples are the intact trial's, to the bit.
TEST(Faults, WithoutFaultsMissesTheFaultedSamplesAndExchangesSwapsBack) {
  const test::GymTrial g = gym(false);
  test::InjectedFaults injected;
  const MarkerTrial faulted = test::injectFaults(g.trial, {}, &injected);
  const FaultReport report = detect(faulted);
  const MarkerTrial clean = withoutFaults(faulted, report);
  const std::vector<int> kinds = faultKindPerSample(faulted, report);
  int removed = 0, exchanged = 0;
  for (int f = 0; f < faulted.frameCount(); ++f) {
    for (int m = 0; m < faulted.markerCount(); ++m) {
      const int kind = kinds[static_cast<size_t>(f) * faulted.markerCount() + m];
      const bool faultedSample = kind >= 0 && kind != static_cast<int>(FaultKind::kGap);
      if (kind == static_cast<int>(FaultKind::kSwap)) {
        ASSERT_EQ(clean.isMissing(f, m), g.trial.isMissing(f, m)) << f << " " << m;
        if (!clean.isMissing(f, m)) {
          ASSERT_EQ(clean.position(f, m), g.trial.position(f, m)) << f << " " << m;
          ++exchanged;
        }
      } else if (faultedSample) {
        EXPECT_TRUE(clean.isMissing(f, m));
        removed += !faulted.isMissing(f, m);
      } else {
        ASSERT_EQ(clean.isMissing(f, m), faulted.isMissing(f, m));
        if (!clean.isMissing(f, m)) {
          ASSERT_EQ(clean.position(f, m), faulted.position(f, m));
        }
      }
    }
  }
  EXPECT_EQ(removed, report.excludedSamples());
  EXPECT_EQ(exchanged, report.relabelledSamples());  // the gym has no gaps in the swap
  EXPECT_EQ(exchanged, 2 * (injected.swap[0].last - injected.swap[0].first + 1));
  EXPECT_EQ(kinds[static_cast<size_t>(injected.ghostFrames[0]) * faulted.markerCount() +
                  faulted.markerIndex("LFWT")],
            static_cast<int>(FaultKind::kGhost));
}

TEST(Faults, WarningsAndJson) {
  MarkerTrial trial({"A", "B"}, 300, 120.0);
  trial.setFirstFrame(11);
  FaultReport report;
  report.faults.push_back({0, "A", FaultKind::kSwap, "B", {{10, 19}}});
  report.faults.push_back({1, "B", FaultKind::kGhost, "", {{3, 3}, {40, 41}}});
  report.faults.push_back(
      {1, "B", FaultKind::kGap, "", {{100, 219}, {230, 239}, {241, 242}, {250, 251}, {260, 299}}});
  EXPECT_EQ(faultWarning(report.faults[0], trial),
            "marker A: label swapped with B in frames 21-30 (10 frames); samples given to B");
  EXPECT_EQ(faultWarning(report.faults[1], trial),
            "marker B: ghost (jumps away and back) in frames 14, 51-52 (3 frames); left out of the "
            "fit");
  EXPECT_EQ(faultWarning(report.faults[2], trial),
            "marker B: long gap in frames 111-230, 241-250, 252-253, 261-262, ... (5 stretches) "
            "(174 frames)");
  EXPECT_EQ(faultsJson(report, trial),
            "[{\"marker\":\"A\",\"kind\":\"swap\",\"partner\":\"B\","
            "\"frames\":[[21,30]],\"frame_count\":10},{\"marker\":\"B\",\"kind\":\"ghost\","
            "\"frames\":[[14,14],[51,52]],\"frame_count\":3},{\"marker\":\"B\",\"kind\":\"gap\","
            "\"frames\":[[111,230],[241,250],[252,253],[261,262],[271,310]],\"frame_count\":174}]");
  EXPECT_EQ(report.excludedSamples(), 3);
  EXPECT_EQ(report.relabelledSamples(), 10);
}

// withoutFaults gives a swapped label's samples to its partner where the partner has none left:
// seen from one side (A carrying B's marker while B's label is hidden) B gets them where its
// label is missing and keeps its own; seen from both, the pair's samples are exchanged.
TEST(Faults, WithoutFaultsGivesASwappedLabelsSamplesToItsPartner) {
  MarkerTrial trial({"A", "B", "C"}, 30, 100.0);
  const auto at = [](int f, int m) { return Eigen::Vector3d(f, m, 1.0); };
  for (int f = 0; f < 30; ++f) {
    for (int m = 0; m < 3; ++m) {
      if (m != 1 || f < 10 || f >= 15) trial.setPosition(f, m, at(f, m));
    }
  }
  FaultReport oneSided;
  oneSided.faults.push_back({0, "A", FaultKind::kSwap, "B", {{10, 19}}});
  MarkerTrial out = withoutFaults(trial, oneSided);
  for (int f = 0; f < 30; ++f) {
    const bool inSwap = f >= 10 && f <= 19;
    EXPECT_EQ(out.isMissing(f, 0), inSwap) << f;
    if (!inSwap) {
      EXPECT_EQ(out.position(f, 0), at(f, 0)) << f;
    }
    ASSERT_FALSE(out.isMissing(f, 1)) << f;
    EXPECT_EQ(out.position(f, 1), f >= 10 && f < 15 ? at(f, 0) : at(f, 1)) << f;
    EXPECT_EQ(out.position(f, 2), at(f, 2)) << f;
  }
  FaultReport pair = oneSided;
  pair.faults.push_back({1, "B", FaultKind::kSwap, "A", {{10, 19}}});
  out = withoutFaults(trial, pair);
  for (int f = 0; f < 30; ++f) {
    const bool inSwap = f >= 10 && f <= 19;
    EXPECT_EQ(out.position(f, 1), inSwap ? at(f, 0) : at(f, 1)) << f;
    // A's label gets B's samples where B's label has them (frames 15-19).
    EXPECT_EQ(out.isMissing(f, 0), f >= 10 && f < 15) << f;
    if (!out.isMissing(f, 0)) {
      EXPECT_EQ(out.position(f, 0), inSwap ? at(f, 1) : at(f, 0)) << f;
    }
  }
  EXPECT_EQ(pair.excludedSamples(), 0);
  EXPECT_EQ(pair.relabelledSamples(), 20);
}

TEST(Faults, SettingsAndGroups) {
  FaultSettings settings;
  std::string why;
  EXPECT_TRUE(settings.isValid(&why));
  settings.ghostMaxFrames = 4;
  EXPECT_FALSE(settings.isValid(&why));
  EXPECT_EQ(why, "ghostMaxFrames must be 1 to 3");
  settings = {};
  settings.breakSpread = 0.0;
  EXPECT_FALSE(settings.isValid(&why));
  EXPECT_EQ(why, "breakSpread must be > 0");
  // Disabled: nothing found.
  const test::GymTrial g = gym(false);
  const MarkerTrial faulted = test::injectFaults(g.trial, {});
  FaultSettings off;
  off.enabled = false;
  EXPECT_TRUE(detectFaults(faulted, markerSetGroups(faulted, cmu41()), off).faults.empty());
  // The marker set's groups and the fitted skeleton's agree for the generated actor (prefix
  // stripped: "Actor:LFHD").
  MarkerTrial prefixed = g.trial;
  for (int m = 0; m < prefixed.markerCount(); ++m) {
    prefixed.setLabel(m, "Actor:" + prefixed.labels()[m]);
  }
  auto sorted = [](std::vector<std::vector<int>> groups) {
    for (auto& group : groups) std::sort(group.begin(), group.end());
    std::sort(groups.begin(), groups.end());
    return groups;
  };
  const auto fromSet = sorted(markerSetGroups(prefixed, cmu41()));
  EXPECT_EQ(fromSet, sorted(skeletonGroups(prefixed, g.truth.skeleton)));
  ASSERT_FALSE(fromSet.empty());
  // Hips: LFWT, RFWT, LBWT, RBWT.
  const std::vector<int> hips = {g.trial.markerIndex("LFWT"), g.trial.markerIndex("RFWT"),
                                 g.trial.markerIndex("LBWT"), g.trial.markerIndex("RBWT")};
  std::vector<int> expected = hips;
  std::sort(expected.begin(), expected.end());
  EXPECT_NE(std::find(fromSet.begin(), fromSet.end(), expected), fromSet.end());
}

TEST(Faults, TrialSolveLeavesFaultsOutAndFillsThem) {
  // A walk of the seed's actor solved with its true skeleton: with the faults injected, the
  // solve names them, and its joints stay within 1 mm RMS of the intact solve's.
  test::GymOptions options;
  options.seed = 31;
  options.take = 2;
  options.motion = test::GymMotion::kWalk;
  options.durationSeconds = 10.0;
  const test::GymTrial walk = test::generateGym(options);
  test::FaultInjection injection;
  injection.swapSeconds = 3.0;
  test::InjectedFaults injected;
  const MarkerTrial faulted = test::injectFaults(walk.trial, injection, &injected);
  TrialSolveSettings settings;
  settings.motion.threads = 2;
  const TrialSolution intact = solveTrial(walk.trial, walk.truth.skeleton, settings);
  const TrialSolution solved = solveTrial(faulted, walk.truth.skeleton, settings);
  std::set<std::pair<std::string, FaultKind>> named;
  for (const MarkerFault& fault : solved.faults.faults) named.insert({fault.label, fault.kind});
  EXPECT_EQ(named, (std::set<std::pair<std::string, FaultKind>>{{"LKNE", FaultKind::kSwap},
                                                                 {"LTHI", FaultKind::kSwap},
                                                                 {"LFWT", FaultKind::kGhost},
                                                                 {"LUPA", FaultKind::kDetached},
                                                                 {"RFIN", FaultKind::kGap}}));
  EXPECT_TRUE(intact.faults.faults.empty());
  double sum = 0.0;
  int count = 0;
  for (int f = 0; f < faulted.frameCount(); ++f) {
    const auto a = jointPositions(intact.motion.skeleton, intact.motion.poses[f]);
    const auto b = jointPositions(solved.motion.skeleton, solved.motion.poses[f]);
    for (size_t j = 0; j < a.size(); ++j) {
      sum += (a[j] - b[j]).squaredNorm();
      ++count;
    }
  }
  EXPECT_LT(std::sqrt(sum / count), 1.0);
  // filled.c3d's LFWT at a ghost frame is the skeleton's prediction, near the true position,
  // and marked filled.
  const FilledTrial filled = gapFilledTrial(faulted, solved);
  const int m = faulted.markerIndex("LFWT");
  const int f = injected.ghostFrames[5];
  EXPECT_LT((filled.trial.position(f, m) - walk.truth.cleanMarkers.position(f, m)).norm(), 3.0);
  EXPECT_TRUE(filled.filledMask[static_cast<size_t>(f) * filled.trial.markerCount() + m]);
}

TEST(Faults, LabelTakingAHiddenMarkerOfAnotherSegmentIsDetached) {
  // From 4 s to 6 s the right foot's other markers and the right wrist's RWRA are hidden, and the
  // label RTOE carries RWRA's trajectory (as Vicon's Nick01 trial gives RIWR's to RTOE in its
  // last 126 frames): RTOE is taken for detached in exactly those frames, and nothing else is.
  const test::GymTrial g = gym(true);
  MarkerTrial trial = g.trial;
  const int toe = trial.markerIndex("RTOE"), wrist = trial.markerIndex("RWRA");
  const int from = 4 * 120, to = 6 * 120 - 1;
  for (int f = from; f <= to; ++f) {
    for (const char* mate : {"RHEE", "RMT5"}) trial.setMissing(f, trial.markerIndex(mate));
    const Eigen::Vector3d taken = g.truth.cleanMarkers.position(f, wrist);
    trial.setMissing(f, wrist);
    trial.setPosition(f, toe, taken);
  }
  const FaultReport report = detect(trial);
  const auto faults = faultsOf(report, "RTOE");
  ASSERT_EQ(faults.size(), 1u) << warnings(report, trial);
  EXPECT_EQ(faults[0]->kind, FaultKind::kDetached);
  EXPECT_EQ(faults[0]->frames, (std::vector<FrameRange>{{from, to}})) << warnings(report, trial);
  for (const MarkerFault& fault : report.faults) {
    if (fault.label == "RTOE") continue;
    EXPECT_EQ(fault.kind, FaultKind::kGap) << faultWarning(fault, trial);
  }
  // The intact trial: no such fault (the realistic gym's wrist and foot are never rigid).
  for (const MarkerFault& fault : detect(g.trial).faults) {
    EXPECT_EQ(fault.kind, FaultKind::kGap) << faultWarning(fault, g.trial);
  }
}

TEST(Faults, LabelsExchangedFromTheFirstFrameUntilAGapAreASwap) {
  // LANK's and LMT5's labels exchanged from the first frame until both are hidden at 2 s (for
  // 0.5 s), as Vicon's Nick01 trial starts with LIWR's and LOHAND's exchanged: no jump shows the
  // exchange, but over those frames each label keeps the other marker's usual distances to its
  // mates (the heel and toe, the knee). Both are named, with each other, over exactly those
  // frames; the same trial intact has no such fault.
  const test::GymTrial g = gym(true);
  MarkerTrial trial = g.trial;
  const int ankle = trial.markerIndex("LANK"), foot = trial.markerIndex("LMT5");
  const int hiddenFrom = 2 * 120, hiddenTo = hiddenFrom + 60 - 1;
  for (int f = 0; f <= hiddenTo; ++f) {
    if (f >= hiddenFrom) {
      trial.setMissing(f, ankle);
      trial.setMissing(f, foot);
      continue;
    }
    const bool ankleSeen = !g.trial.isMissing(f, ankle), footSeen = !g.trial.isMissing(f, foot);
    const Eigen::Vector3d a = g.trial.position(f, ankle), b = g.trial.position(f, foot);
    if (footSeen) {
      trial.setPosition(f, ankle, b);
    } else {
      trial.setMissing(f, ankle);
    }
    if (ankleSeen) {
      trial.setPosition(f, foot, a);
    } else {
      trial.setMissing(f, foot);
    }
  }
  const FaultReport report = detect(trial);
  for (const auto& [label, partner] : {std::pair{"LANK", "LMT5"}, std::pair{"LMT5", "LANK"}}) {
    const auto faults = faultsOf(report, label);
    ASSERT_EQ(faults.size(), 1u) << label << "\n" << warnings(report, trial);
    EXPECT_EQ(faults[0]->kind, FaultKind::kSwap) << label;
    EXPECT_EQ(faults[0]->partner, partner) << label;
    // Its stretches of visibility before the gap (a 0.1 s occlusion does not end one): every
    // sample it has there, and nothing after.
    const std::vector<int> frames = framesOf(*faults[0]);
    ASSERT_FALSE(frames.empty());
    EXPECT_GE(frames.front(), 0);
    EXPECT_LE(frames.back(), hiddenFrom - 1) << label;
    const int marker = trial.markerIndex(label);
    for (int f = 0; f < hiddenFrom; ++f) {
      if (trial.isMissing(f, marker)) continue;
      EXPECT_TRUE(std::binary_search(frames.begin(), frames.end(), f)) << label << " " << f;
    }
  }
  for (const MarkerFault& fault : report.faults) {
    if (fault.label == "LANK" || fault.label == "LMT5") continue;
    EXPECT_EQ(fault.kind, FaultKind::kGap) << faultWarning(fault, trial);
  }
  for (const MarkerFault& fault : detect(g.trial).faults) {
    EXPECT_EQ(fault.kind, FaultKind::kGap) << faultWarning(fault, g.trial);
  }
}

// Ghosts where the median window cannot judge them: a sample seen alone between gaps (a tracked
// fragment jumping to a reflection for one frame), the last sample of a stretch before a gap,
// and two ghosts one frame apart (neither may serve as the other's knot). The same gaps without
// the ghosts are no fault.
TEST(Faults, GhostsBetweenGapsAtStretchEndsAndOneFrameApart) {
  const test::GymTrial g = gym(false);
  MarkerTrial gapped = g.trial;
  const int m = gapped.markerIndex("LFWT");
  for (int f : {300, 301, 302, 303, 305, 306, 307}) gapped.setMissing(f, m);  // 304 alone
  for (int f = 611; f <= 620; ++f) gapped.setMissing(f, m);                  // 610 ends a stretch
  const FaultReport clean = detect(gapped);
  EXPECT_TRUE(faultsOf(clean, "LFWT").empty()) << warnings(clean, gapped);

  MarkerTrial ghosted = gapped;
  const std::vector<int> ghostFrames = {304, 610, 900, 902};
  for (int f : ghostFrames) {
    ghosted.setPosition(f, m, ghosted.position(f, m) + Eigen::Vector3d(250.0, -120.0, 400.0));
  }
  const FaultReport report = detect(ghosted);
  const auto faults = faultsOf(report, "LFWT");
  ASSERT_EQ(faults.size(), 1u) << warnings(report, ghosted);
  EXPECT_EQ(faults[0]->kind, FaultKind::kGhost);
  EXPECT_EQ(framesOf(*faults[0]), ghostFrames);
  EXPECT_EQ(report.faults.size(), clean.faults.size() + 1) << warnings(report, ghosted);
}

// A fit checks for faults the points it puts on segments through their rigid sets too (a
// Plug-in Gait walk's unlabelled cluster markers): there a ghost of a point outside the marker
// set is found; with fitExtras false, or when every point is in the set, the groups are the
// marker set's.
TEST(Faults, FitGroupsTakeInThePointsFittedThroughTheirRigidSets) {
  const test::GymTrial g = gym(false);
  const SkeletonTemplate humanoid = loadTemplate("humanoid");
  auto sorted = [](std::vector<std::vector<int>> groups) {
    for (auto& group : groups) std::sort(group.begin(), group.end());
    std::sort(groups.begin(), groups.end());
    return groups;
  };
  const LocalSettings settings;
  ASSERT_TRUE(settings.fitExtras);
  EXPECT_EQ(sorted(faultGroupsForFit(g.trial, humanoid, cmu41(), settings)),
            sorted(markerSetGroups(g.trial, cmu41())));

  MarkerTrial trial = g.trial;
  const int m = trial.markerIndex("LFWT");
  trial.setLabel(m, "LASIS2");
  const std::vector<int> ghostFrames = {200, 650, 1100};
  for (int f : ghostFrames) {
    trial.setPosition(f, m, trial.position(f, m) + Eigen::Vector3d(0.0, 300.0, 150.0));
  }
  const auto groups = faultGroupsForFit(trial, humanoid, cmu41(), settings);
  const auto pelvis = std::find_if(groups.begin(), groups.end(), [&](const auto& group) {
    return std::count(group.begin(), group.end(), trial.markerIndex("RFWT")) > 0;
  });
  ASSERT_NE(pelvis, groups.end());
  EXPECT_EQ(std::count(pelvis->begin(), pelvis->end(), m), 1);
  const FaultReport report = detectFaults(trial, groups);
  const auto faults = faultsOf(report, "LASIS2");
  ASSERT_EQ(faults.size(), 1u) << warnings(report, trial);
  EXPECT_EQ(faults[0]->kind, FaultKind::kGhost);
  EXPECT_EQ(framesOf(*faults[0]), ghostFrames);

  LocalSettings setOnly;
  setOnly.fitExtras = false;
  EXPECT_EQ(sorted(faultGroupsForFit(trial, humanoid, cmu41(), setOnly)),
            sorted(markerSetGroups(trial, cmu41())));
  EXPECT_TRUE(faultsOf(detectFaults(trial, markerSetGroups(trial, cmu41())), "LASIS2").empty());
}
