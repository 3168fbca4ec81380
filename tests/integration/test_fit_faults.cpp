// `skelfit fit` and `skelfit solve` on a generated gym (and a zoo actor in a Y-up lab) with issue
// 14's capture faults injected
// (LKNE and LTHI swapped for 5 s, LFWT on a ghost 80 mm away in 40 scattered frames, LUPA coming
// off and lying on the floor, RFIN missing in alternate 1 s stretches): report.json names every
// fault with its frames, the warnings say so, and the fit stays close to the intact trial's fit
// (which `--faults ignore` does not).
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <nlohmann/json.hpp>

#include "FaultInjection.h"
#include "GymGenerator.h"
#include "TestSupport.h"
#include "skelfit/core/TrialIO.h"

using namespace skelfit;
using namespace skelfit::test;

namespace {

struct Gym {
  std::filesystem::path directory;
  GymTrial gym;
  InjectedFaults injected;
};

// A 20 s noise-only gym of seed 31, intact and with the faults injected, as C3D files.
const Gym& gym() {
  static const Gym g = [] {
    Gym r;
    r.directory = scratchDirectory("fit-faults");
    GymOptions options = realisticGymOptions(31, 20.0);
    makeNoiseOnly(&options);
    r.gym = generateGym(options);
    writeC3d(r.gym.trial, r.directory / "gym.c3d");
    writeC3d(injectFaults(r.gym.trial, {}, &r.injected), r.directory / "faulted.c3d");
    return r;
  }();
  return g;
}

// The same seed's realistic gym (0.5 mm noise, 12 mm skin artefact, 3 % gaps) with the faults
// injected, and the intact gym with the samples they corrupt hidden instead (hideInjectedFaults),
// as C3D files in the same folder.
// Returns what was injected.
const InjectedFaults& writeRealisticGym() {
  static const InjectedFaults written = [] {
    const GymTrial realistic = generateGym(realisticGymOptions(31, 20.0));
    InjectedFaults injected;
    const FaultInjection injection;
    writeC3d(injectFaults(realistic.trial, injection, &injected),
             gym().directory / "realistic-faulted.c3d");
    writeC3d(hideInjectedFaults(realistic.trial, injection, injected),
             gym().directory / "realistic-hidden.c3d");
    return injected;
  }();
  return written;
}

// The kind report.json gives each marker that the default FaultInjection faults.
const std::map<std::string, std::string> kInjectedKinds = {
    {"LFWT", "ghost"}, {"LKNE", "swap"}, {"LTHI", "swap"}, {"LUPA", "detached"}, {"RFIN", "gap"}};

// `skelfit fit` of one of the gym's files into DIR/out (once per test process).
const CommandResult& fit(const std::string& trial, const std::string& out,
                         const std::vector<std::string>& extra = {}) {
  static std::map<std::string, CommandResult> done;
  if (!done.count(out)) {
    std::vector<std::string> arguments = {"fit", (gym().directory / trial).string(), "--out",
                                          (gym().directory / out).string(), "--threads", "2"};
    arguments.insert(arguments.end(), extra.begin(), extra.end());
    done[out] = runSkelfit(arguments);
  }
  return done[out];
}

const CommandResult& intactFit() {
  return fit("gym.c3d", "intact", {"--project", (gym().directory / "actor.skelfit").string()});
}

nlohmann::json report(const std::string& out) {
  return nlohmann::json::parse(readFileBytes(gym().directory / out / "report.json"));
}

// Largest |bone difference| over the limb bones and the mean over the evaluated joints of their
// mean distance over the frames, between two fits (every bone and joint in both).
std::pair<double, double> difference(const std::string& a, const std::string& b) {
  const FitDifference d = compareFitOutputs(gym().directory / a, gym().directory / b);
  EXPECT_TRUE(d.sameJointColumns);
  EXPECT_EQ(d.bones.size(), limbBoneNames().size());
  EXPECT_EQ(d.joints.size(), evaluatedJointNames().size());
  return {d.worstBone, d.jointsMean};
}

// [[first, last], ...] as report.json gives it, file frame numbers (the generator's start at 1).
nlohmann::json ranges(const std::vector<FrameRange>& frames) {
  nlohmann::json out = nlohmann::json::array();
  for (const FrameRange& r : frames) out.push_back({r.first + 1, r.last + 1});
  return out;
}

// Fits STEM-faulted.c3d and STEM-hidden.c3d of the gym's folder, expects every injected fault
// named, the detached marker from within 0.05 s of its fall's start, and returns the worst limb
// bone and the joints' mean between the two fits.
std::pair<double, double> faultedAgainstHidden(const std::string& stem,
                                               const InjectedFaults& injected) {
  const CommandResult& faulted = fit(stem + "-faulted.c3d", stem + "-faulted");
  EXPECT_EQ(faulted.exitCode, 0) << faulted.standardError;
  const CommandResult& hidden = fit(stem + "-hidden.c3d", stem + "-hidden");
  EXPECT_EQ(hidden.exitCode, 0) << hidden.standardError;
  if (faulted.exitCode != 0 || hidden.exitCode != 0) return {NAN, NAN};
  const nlohmann::json faultedReport = report(stem + "-faulted");
  std::map<std::string, std::string> kinds;
  for (const auto& fault : faultedReport["faults"]) {
    kinds[fault["marker"]] = fault["kind"];
    if (fault["marker"] != "LUPA") continue;
    const int from = fault["frames"][0][0].get<int>() - 1;
    EXPECT_GE(from, injected.detachedFrom);
    EXPECT_LE(from, injected.detachedFrom + 6);
  }
  EXPECT_EQ(kinds, kInjectedKinds) << faultedReport["faults"].dump();
  return difference(stem + "-hidden", stem + "-faulted");
}

}  // namespace

TEST(FitFaults, ReportNamesEveryInjectedFaultAndStaysCloseToTheIntactFit) {
  const Gym& f = gym();
  const CommandResult& intact = intactFit();
  ASSERT_EQ(intact.exitCode, 0) << intact.standardError;
  const CommandResult& faulted = fit("faulted.c3d", "faulted");
  ASSERT_EQ(faulted.exitCode, 0) << faulted.standardError;
  EXPECT_TRUE(report("intact")["faults"].empty());
  const auto faults = report("faulted")["faults"];
  std::map<std::string, nlohmann::json> byMarker;
  for (const auto& fault : faults) {
    ASSERT_FALSE(byMarker.count(fault["marker"])) << fault.dump();
    byMarker[fault["marker"]] = fault;
  }
  ASSERT_EQ(byMarker.size(), 5u) << faults.dump();
  EXPECT_EQ(byMarker["LKNE"]["kind"], "swap");
  EXPECT_EQ(byMarker["LKNE"]["partner"], "LTHI");
  EXPECT_EQ(byMarker["LKNE"]["frames"], ranges(f.injected.swap));
  EXPECT_EQ(byMarker["LTHI"]["kind"], "swap");
  EXPECT_EQ(byMarker["LTHI"]["partner"], "LKNE");
  EXPECT_EQ(byMarker["LTHI"]["frames"], ranges(f.injected.swap));
  EXPECT_EQ(byMarker["LFWT"]["kind"], "ghost");
  std::vector<FrameRange> ghosts;
  for (int g : f.injected.ghostFrames) ghosts.push_back({g, g});
  EXPECT_EQ(byMarker["LFWT"]["frames"], ranges(ghosts));
  EXPECT_EQ(byMarker["LFWT"]["frame_count"], 40);
  EXPECT_EQ(byMarker["LUPA"]["kind"], "detached");
  ASSERT_EQ(byMarker["LUPA"]["frames"].size(), 1u);
  const int detachedFrom = byMarker["LUPA"]["frames"][0][0].get<int>() - 1;
  EXPECT_GE(detachedFrom, f.injected.detachedFrom);
  EXPECT_LE(detachedFrom, f.injected.detachedFrom + 18);  // within 0.15 s of the fall's start
  EXPECT_EQ(byMarker["LUPA"]["frames"][0][1], f.gym.trial.frameCount());
  EXPECT_EQ(byMarker["RFIN"]["kind"], "gap");
  EXPECT_EQ(byMarker["RFIN"]["frames"], ranges(f.injected.dropped));
  // A warning line per fault, before the stages' warnings.
  const auto warnings = report("faulted")["warnings"];
  ASSERT_GE(warnings.size(), 5u);
  EXPECT_EQ(warnings[3].get<std::string>(),
            "marker LTHI: label swapped with LKNE in frames " +
                std::to_string(f.injected.swap[0].first + 1) + "-" +
                std::to_string(f.injected.swap[0].last + 1) +
                " (600 frames); samples given to LKNE");
  EXPECT_EQ(warnings[4].get<std::string>().rfind("marker LKNE: label swapped with LTHI", 0), 0u);
  EXPECT_EQ(report("faulted")["fault_detection"], true);

  // Issue 14's target: limb bones within 2 mm and joint centres within 1.5 mm (mean) of the
  // intact fit. Measured 0.35 mm and 0.06 mm (0.08 mm while the swap's samples were left out;
  // with the faults ignored: 2.4 mm and 6.0 mm).
  const auto [bone, joints] = difference("intact", "faulted");
  std::printf("  faults detected: worst limb bone %.2f mm, joints mean %.2f mm\n", bone, joints);
  EXPECT_LT(bone, 2.0);
  EXPECT_LT(joints, 1.5);
}

// A swap found loses nothing: its samples exchanged back, the trial with only the swap injected
// fits to the intact trial's skeleton and joints, byte for byte.
TEST(FitFaults, ASwapAloneFitsAsTheIntactTrial) {
  const Gym& f = gym();
  ASSERT_EQ(intactFit().exitCode, 0) << intactFit().standardError;
  FaultInjection swapOnly;
  swapOnly.ghost = swapOnly.detached = swapOnly.dropped = "";
  InjectedFaults injected;
  writeC3d(injectFaults(f.gym.trial, swapOnly, &injected), f.directory / "swapped.c3d");
  ASSERT_EQ(injected.swap.size(), 1u);
  const CommandResult& swapped =
      fit("swapped.c3d", "swapped", {"--project", (f.directory / "swapped.skelfit").string()});
  ASSERT_EQ(swapped.exitCode, 0) << swapped.standardError;
  const auto faults = report("swapped")["faults"];
  ASSERT_EQ(faults.size(), 2u) << faults.dump();
  for (const auto& fault : faults) {
    EXPECT_EQ(fault["kind"], "swap");
    EXPECT_EQ(fault["frames"], ranges(injected.swap));
  }
  for (const char* file : {"skeleton.bvh", "joints.csv"}) {
    EXPECT_EQ(readFileBytes(f.directory / "swapped" / file),
              readFileBytes(f.directory / "intact" / file))
        << file;
  }
}

TEST(FitFaults, WithSkinArtefactTheFitIsThatOfTheFaultySamplesHiddenExactly) {
  // Under skin artefact the lost samples themselves move the fit: the intact trial's fit and the
  // one with the lost samples hidden (the swap's exchanged back) differ by 4.8 mm on the right
  // forearm-and-hand bone (the hand's one marker, RFIN, seen in half the frames). The detector
  // cannot do better than knowing exactly which samples are faulty; it does that well: measured
  // 0.05 mm on the worst bone and 0.03 mm on the joints' mean between the two fits (with the
  // faults ignored: 11.7 mm and 6.9 mm from the intact fit). LUPA is found from 3 frames after
  // its fall's start, though the falling marker passes the elbow marker at its usual distance
  // (15 while the onset followed the distance's drift threshold, which the 45 % of the trial
  // spent on the floor had widened).
  const auto [bone, joints] = faultedAgainstHidden("realistic", writeRealisticGym());
  std::printf("  faults detected against hidden exactly: worst limb bone %.2f mm, joints mean "
              "%.2f mm\n", bone, joints);
  EXPECT_LT(bone, 0.5);
  EXPECT_LT(joints, 0.3);
}

// The same faults on an actor shaped unlike the template (a zoo actor: joints and markers off the
// template's, its motion varied) in a Y-up lab at a seeded heading, with the realistic gym's noise,
// skin artefact and gaps: the detector is tied neither to the template's actor nor to a Z-up lab
// (the detached marker lies on a floor along y). Measured: every fault named, LUPA's fall found
// 3 frames after it starts, and 0.11 mm on the worst bone and 0.02 mm on the joints' mean from the
// fit with the lost samples hidden exactly; that fit is 2.61 mm and 1.09 mm from the intact one.
TEST(FitFaults, OnAZooActorInAYUpLabTheFitIsThatOfTheFaultySamplesHidden) {
  const auto directory = gym().directory;
  const GymOptions options = zooGymOptions(3, 20.0);
  ASSERT_EQ(options.lab, GymLab::kYUp);
  const GymTrial zoo = generateGym(options);
  FaultInjection injection;
  injection.up = 1;
  InjectedFaults injected;
  writeC3d(injectFaults(zoo.trial, injection, &injected), directory / "zoo-faulted.c3d");
  writeC3d(hideInjectedFaults(zoo.trial, injection, injected), directory / "zoo-hidden.c3d");
  const auto [bone, joints] = faultedAgainstHidden("zoo", injected);
  std::printf("  zoo actor, Y up: faults detected against hidden exactly: worst limb bone %.2f mm, "
              "joints mean %.2f mm\n", bone, joints);
  EXPECT_LT(bone, 0.5);
  EXPECT_LT(joints, 0.3);
}

TEST(FitFaults, IgnoredFaultsMoveTheFit) {
  // --faults ignore: nothing reported, and the local stage's skeleton is far from the intact
  // trial's (measured: 206 mm on the left thigh, joints 53 mm on average; 1.7 mm and 0.9 mm with
  // the faults found).
  const CommandResult intact =
      runSkelfit({"fit", (gym().directory / "gym.c3d").string(), "--stage", "local", "--out",
                  (gym().directory / "intact-local").string(), "--threads", "2"});
  ASSERT_EQ(intact.exitCode, 0) << intact.standardError;
  const CommandResult& ignored =
      fit("faulted.c3d", "ignored-local", {"--stage", "local", "--faults", "ignore"});
  ASSERT_EQ(ignored.exitCode, 0) << ignored.standardError;
  EXPECT_EQ(report("ignored-local")["fault_detection"], false);
  EXPECT_TRUE(report("ignored-local")["faults"].empty());
  const auto [bone, joints] = difference("intact-local", "ignored-local");
  std::printf("  faults ignored (local stage): worst limb bone %.2f mm, joints mean %.2f mm\n",
              bone, joints);
  EXPECT_GT(bone, 20.0);
  EXPECT_GT(joints, 10.0);
}

TEST(FitFaults, SolveNamesTheFaultsAndFillsThem) {
  // The faulted trial solved with the intact fit's skeleton: the same faults named, the ghost
  // frames of LFWT filled from the skeleton (near the clean position).
  const Gym& f = gym();
  ASSERT_EQ(intactFit().exitCode, 0) << intactFit().standardError;
  const auto out = f.directory / "solved";
  const CommandResult solved =
      runSkelfit({"solve", "--project", (f.directory / "actor.skelfit").string(),
                  (f.directory / "faulted.c3d").string(), "--out", out.string(), "--threads", "2"});
  ASSERT_EQ(solved.exitCode, 0) << solved.standardError;
  const auto solveReport = nlohmann::json::parse(readFileBytes(out / "faulted" / "report.json"));
  std::map<std::string, std::string> kinds;
  for (const auto& fault : solveReport["faults"]) kinds[fault["marker"]] = fault["kind"];
  EXPECT_EQ(kinds, kInjectedKinds);
  EXPECT_EQ(solveReport["warnings"].size(), 5u);
  const MarkerTrial filled = readTrial(out / "faulted" / "filled.c3d");
  const int m = filled.markerIndex("LFWT");
  for (int g : f.injected.ghostFrames) {
    ASSERT_FALSE(filled.isMissing(g, m));
    EXPECT_LT((filled.position(g, m) - f.gym.truth.cleanMarkers.position(g, m)).norm(), 3.0) << g;
  }
  // The swap's samples written back under their own labels: the intact file's, exactly.
  const MarkerTrial intact = readTrial(f.directory / "gym.c3d");
  for (const char* label : {"LKNE", "LTHI"}) {
    const int k = filled.markerIndex(label);
    for (int g = f.injected.swap[0].first; g <= f.injected.swap[0].last; ++g) {
      ASSERT_FALSE(filled.isMissing(g, k));
      ASSERT_EQ(filled.position(g, k), intact.position(g, intact.markerIndex(label)))
          << label << " " << g;
    }
  }
}
