// Real actors of tests/data/real (see third_party_notes/real-actors.md): the ASF reader, the cut
// trials and the Nexus joint centres they keep.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <tuple>

#include "FaultInjection.h"
#include "RealActors.h"
#include "TestSupport.h"
#include "skelfit/core/Error.h"
#include "skelfit/core/Resources.h"
#include "skelfit/core/TrialIO.h"
#include "skelfit/solver/GlobalStage.h"
#include "skelfit/solver/LocalStage.h"
#include "skelfit/solver/TrialSolve.h"

using namespace skelfit;
using namespace skelfit::test;

namespace {

std::string errorOf(const std::filesystem::path& file) {
  try {
    readAsfBoneLengths(file);
  } catch (const InputError& error) {
    return error.what();
  }
  return "";
}

// The HDM05 cut with cmu41's markers and its local stage (two threads), computed once.
struct Hdm05Cut {
  MarkerSet cmu41;
  MarkerTrial trial;
  LocalResult local;
};

const Hdm05Cut& hdm05Cut() {
  static const Hdm05Cut cut = [] {
    Hdm05Cut c;
    c.cmu41 = loadMarkerSet("cmu41");
    c.trial =
        markerSetMarkersOnly(readC3d(testDataFile("real/hdm05/HDM_bd_05-01_cut.c3d")), c.cmu41);
    LocalSettings local;
    local.adjustment.threads = 2;
    c.local = runLocalStage(c.trial, loadTemplate("humanoid"), c.cmu41, local);
    return c;
  }();
  return cut;
}

// The local stage, then the global stage from it, on two threads with the default settings;
// nothing when the local stage fits no skeleton.
std::optional<GlobalResult> wholeFit(const MarkerTrial& trial, const MarkerSet& markerSet) {
  LocalSettings local;
  local.adjustment.threads = 2;
  const LocalResult localResult = runLocalStage(trial, loadTemplate("humanoid"), markerSet, local);
  if (!localResult.adjustment.done) return std::nullopt;
  GlobalSettings global;
  global.threads = 2;
  return runGlobalStage(trial, localResult, markerSet, global);
}

}  // namespace

TEST(RealActors, AsfLengthsAreInchesOverTheUnitInMillimetres) {
  const auto lengths = readAsfBoneLengths(testDataFile("real/hdm05/HDM_bd.asf"));
  EXPECT_EQ(lengths.size(), 30u);
  // HDM_bd.asf: ":units length 0.45"; lfemur 7.34031, rfemur 7.43932, ltibia 6.9833,
  // rtibia 7.11893, lhumerus 4.83125, rhumerus 4.61118.
  const double mm = 25.4 / 0.45;
  EXPECT_DOUBLE_EQ(lengths.at("lfemur"), 7.34031 * mm);
  EXPECT_DOUBLE_EQ(lengths.at("rfemur"), 7.43932 * mm);
  EXPECT_DOUBLE_EQ(lengths.at("ltibia"), 6.9833 * mm);
  EXPECT_DOUBLE_EQ(lengths.at("rtibia"), 7.11893 * mm);
  EXPECT_DOUBLE_EQ(lengths.at("lhumerus"), 4.83125 * mm);
  EXPECT_DOUBLE_EQ(lengths.at("rhumerus"), 4.61118 * mm);
  EXPECT_NEAR(lengths.at("lfemur"), 414.32, 0.01);
  EXPECT_NEAR(lengths.at("rhumerus"), 260.27, 0.01);
}

TEST(RealActors, AsfReaderNamesTheFileAndTheProblem) {
  const auto dir = scratchDirectory("asf");
  const std::string head = ":version 1.10\n:units\n  mass 1.0\n  length 0.45\n  angle deg\n";
  writeFileBytes(dir / "ok.asf", head + ":bonedata\n begin\n  id 1\n  name a\n  length 2.0\n end\n"
                                        ":hierarchy\n begin\n  root a\n end\n");
  const auto ok = readAsfBoneLengths(dir / "ok.asf");
  ASSERT_EQ(ok.size(), 1u);
  EXPECT_DOUBLE_EQ(ok.at("a"), 2.0 * 25.4 / 0.45);
  writeFileBytes(dir / "inches.asf", ":bonedata\n begin\n name b\n length 1\n end\n");
  EXPECT_DOUBLE_EQ(readAsfBoneLengths(dir / "inches.asf").at("b"), 25.4);

  writeFileBytes(dir / "nobones.asf", head);
  EXPECT_EQ(errorOf(dir / "nobones.asf"), (dir / "nobones.asf").string() + ": no :bonedata section");
  writeFileBytes(dir / "nolength.asf", head + ":bonedata\n begin\n  name femur\n end\n");
  EXPECT_EQ(errorOf(dir / "nolength.asf"),
            (dir / "nolength.asf").string() + ": bone femur has no length");
  writeFileBytes(dir / "badlength.asf", head + ":bonedata\n begin\n  name femur\n  length -3\n end\n");
  EXPECT_EQ(errorOf(dir / "badlength.asf"),
            (dir / "badlength.asf").string() +
                ": the length of bone femur is not a positive number: '-3'");
  writeFileBytes(dir / "badunit.asf", ":units\n length zero\n:bonedata\n");
  EXPECT_EQ(errorOf(dir / "badunit.asf"),
            (dir / "badunit.asf").string() + ": :units length is not a positive number: 'zero'");
  writeFileBytes(dir / "twice.asf",
                 head + ":bonedata\n begin\n name a\n length 1\n end\n begin\n name a\n length 2\n end\n");
  EXPECT_EQ(errorOf(dir / "twice.asf"), (dir / "twice.asf").string() + ": bone a is named twice");
  writeFileBytes(dir / "open.asf", head + ":bonedata\n begin\n name a\n length 1\n");
  EXPECT_EQ(errorOf(dir / "open.asf"),
            (dir / "open.asf").string() + ": bone block of line 7 has no 'end'");
  EXPECT_EQ(errorOf(dir / "absent.asf"), (dir / "absent.asf").string() + ": cannot be read");
}

TEST(RealActors, CutTrialKeepsEveryStepthFrameAndTheChosenMarkers) {
  MarkerTrial trial({"A", "B", "C"}, 10, 100.0);
  trial.setFirstFrame(5);
  for (int f = 0; f < 10; ++f) {
    for (int m = 0; m < 3; ++m) trial.setPosition(f, m, Eigen::Vector3d(f, m, f * m));
  }
  trial.setMissing(4, 2);
  const MarkerTrial cut = cutTrial(trial, 2, 9, 2, {"C", "A"});
  EXPECT_EQ(cut.frameCount(), 4);  // source frames 2, 4, 6, 8
  EXPECT_EQ(cut.rate(), 50.0);
  EXPECT_EQ(cut.firstFrame(), 7);
  EXPECT_EQ(cut.labels(), (std::vector<std::string>{"A", "C"}));  // the trial's order
  EXPECT_EQ(cut.position(3, 0), Eigen::Vector3d(8, 0, 0));
  EXPECT_EQ(cut.position(2, 1), Eigen::Vector3d(6, 2, 12));
  EXPECT_TRUE(cut.isMissing(1, 1));
  EXPECT_FALSE(cut.isMissing(1, 0));
  EXPECT_EQ(cutTrial(trial, 0, 10, 1).labels().size(), 3u);
  EXPECT_THROW(cutTrial(trial, 5, 5, 1), std::invalid_argument);
  EXPECT_THROW(cutTrial(trial, 0, 11, 1), std::invalid_argument);
  EXPECT_THROW(cutTrial(trial, 0, 10, 0), std::invalid_argument);
  EXPECT_THROW(cutTrial(trial, 0, 10, 1, {"D"}), std::invalid_argument);
}

TEST(RealActors, Hdm05CutIsEverySecondFrameOfTenToFortyFiveSeconds) {
  const MarkerTrial trial = readC3d(testDataFile("real/hdm05/HDM_bd_05-01_cut.c3d"));
  EXPECT_EQ(trial.frameCount(), 2100);
  EXPECT_EQ(trial.rate(), 60.0);
  EXPECT_EQ(trial.firstFrame(), 1201);
  EXPECT_EQ(trial.markerCount(), 44);
  EXPECT_EQ(trial.missingFraction(), 0.0);
  EXPECT_EQ(trial.labels()[0], "*0");
  EXPECT_EQ(trial.labels()[3], "Bastian:LFHD");
  EXPECT_EQ(loadMarkerSet("cmu41").match(trial.labels()).matchedCount(), 41);
  // Source frames 1201 and 5399 (0-based 1200 and 5398) of HDM_bd_05-01_01_120.c3d, exactly.
  const int lfhd = trial.markerIndex("Bastian:LFHD");
  EXPECT_EQ(trial.position(0, lfhd).cast<float>(),
            Eigen::Vector3f(-19.4639149f, -30.4516106f, 1734.23486f));
  EXPECT_EQ(trial.position(2099, lfhd).cast<float>(),
            Eigen::Vector3f(-493.69281f, -243.17337f, 1671.57361f));
}

TEST(RealActors, PluginGaitCutsKeepTheMarkersAndNexusSegmentOrigins) {
  const MarkerSet plugInGait = loadMarkerSet("plugin-gait");
  for (const auto& [file, frames, first] :
       {std::tuple<const char*, int, int>{"real/plugin-gait/Movement_trial_cut.c3d", 323, 695},
        {"real/plugin-gait/Static_trial_cut.c3d", 498, 1}}) {
    const MarkerTrial trial = readC3d(testDataFile(file));
    EXPECT_EQ(trial.frameCount(), frames) << file;
    EXPECT_EQ(trial.firstFrame(), first) << file;
    EXPECT_EQ(trial.rate(), 120.0) << file;
    EXPECT_EQ(trial.markerCount(), 66) << file;
    EXPECT_EQ(plugInGait.match(trial.labels()).matchedCount(), 39) << file;
    for (const std::string& origin : nexusSegmentOrigins()) {
      const int m = trial.markerIndex(origin);
      ASSERT_GE(m, 0) << origin << " in " << file;
      EXPECT_EQ(trial.seenCount(m), frames) << origin << " in " << file;
    }
    for (const std::string& point : nexusFemurAxisPoints()) {
      EXPECT_EQ(trial.seenCount(trial.markerIndex(point)), frames) << point << " in " << file;
    }
    for (const std::string& point : nexusTibiaAxisPoints()) {
      ASSERT_GE(trial.markerIndex(point), 0) << point << " in " << file;
      EXPECT_EQ(trial.seenCount(trial.markerIndex(point)), frames) << point << " in " << file;
    }
    for (const NexusJointCentre& centre : nexusJointCentres()) {
      EXPECT_GE(trial.markerIndex(centre.point), 0) << centre.point;
    }
    // What the fits see: the 39 markers, not Nexus's outputs.
    const MarkerTrial markers = markerSetMarkersOnly(trial, plugInGait);
    EXPECT_EQ(markers.markerCount(), 39) << file;
    EXPECT_EQ(markers.frameCount(), frames) << file;
    EXPECT_LT(markers.markerIndex("LFEO"), 0) << file;
    EXPECT_GE(markers.markerIndex("LKNE"), 0) << file;
    EXPECT_LT(trial.markerIndex("LKneeAngles"), 0);
    EXPECT_LT(trial.markerIndex("*115"), 0);
    EXPECT_LT(trial.markerIndex("LFEA"), 0);
  }
  // Nexus's knee centre sits a fixed distance from the knee marker (Plug-in Gait's chord
  // function: half the knee width plus the marker's offset), the ankle's from the ankle marker.
  const MarkerTrial still = readC3d(testDataFile("real/plugin-gait/Static_trial_cut.c3d"));
  const int rtio = still.markerIndex("RTIO");
  EXPECT_EQ(still.position(0, rtio).cast<float>(),
            Eigen::Vector3f(-726.583252f, 112.707321f, -101.281326f));
  for (int f = 0; f < still.frameCount(); f += 50) {
    EXPECT_NEAR((still.position(f, still.markerIndex("LFEO")) -
                 still.position(f, still.markerIndex("LKNE"))).norm(), 79.0, 0.1);
    EXPECT_NEAR((still.position(f, still.markerIndex("LTIO")) -
                 still.position(f, still.markerIndex("LANK"))).norm(), 49.5, 0.1);
  }
}

// compareKneeAxesWithNexusSegments on a made knee: Nexus's femur frame fixed, its lateral axis
// the rest pose's knee axis, and the tibia turning 0 to 90 degrees about an axis 30 degrees from
// it (turned about the femur's long axis): the functional axis is that one, 30 degrees from both
// the wand's and the fitted axis, the turn entirely about it.
TEST(RealActors, KneeAxesAgainstNexusSegmentsFindTheAxisTheTibiaTurnsAbout) {
  const SkeletonTemplate skeleton = loadTemplate("humanoid");
  const int frames = 40;
  std::vector<std::string> labels;
  for (const char* side : {"L", "R"}) {
    for (const char* point : {"FEO", "FEL", "FEP", "TIO", "TIL", "TIP"}) {
      labels.push_back(side + std::string(point));
    }
  }
  MarkerTrial trial(labels, frames, 100.0);
  Pose rest;
  rest.dofValues.assign(skeleton.dofCount(), 0.0);
  std::vector<Eigen::Isometry3d> world;
  forwardKinematics(skeleton, rest, &world);
  constexpr double kTilt = 30.0 * M_PI / 180.0;
  for (int s = 0; s < 2; ++s) {
    const Articulation& knee = skeleton.articulation(skeleton.find(s == 0 ? "LeftLeg" : "RightLeg"));
    const Eigen::Vector3d lateral =
        (world[knee.parent].linear() * (knee.restRotation * knee.dofs[0].axis)).normalized();
    Eigen::Vector3d up = Eigen::Vector3d::UnitY() - lateral * lateral.y();
    up.normalize();
    const Eigen::Vector3d turnAxis = std::cos(kTilt) * lateral + std::sin(kTilt) * up.cross(lateral);
    const Eigen::Vector3d origin(100.0 * (s == 0 ? 1 : -1), 500.0, 0.0);
    for (int f = 0; f < frames; ++f) {
      const Eigen::Matrix3d turn =
          Eigen::AngleAxisd(0.5 * M_PI * f / (frames - 1), turnAxis).toRotationMatrix();
      const Eigen::Vector3d points[6] = {origin,
                                         origin + 50.0 * lateral,
                                         origin + 400.0 * up,
                                         origin + turn * (-400.0 * up),
                                         origin + turn * (-400.0 * up + 50.0 * lateral),
                                         origin + turn * (-300.0 * up)};
      for (int k = 0; k < 6; ++k) trial.setPosition(f, 6 * s + k, points[k]);
    }
  }
  const std::vector<Pose> poses(frames, rest);
  const std::vector<std::uint8_t> posed(frames, 1);
  const std::vector<KneeAxisComparison> rows =
      compareKneeAxesWithNexusSegments(trial, skeleton, poses, posed);
  ASSERT_EQ(rows.size(), 2u);
  for (const KneeAxisComparison& row : rows) {
    EXPECT_EQ(row.frames, frames) << row.joint;
    EXPECT_NEAR(row.share, 1.0, 1e-9) << row.joint;
    EXPECT_NEAR(row.nexusToFunctionalDeg, 30.0, 1e-6) << row.joint;
    EXPECT_NEAR(row.fitToFunctionalDeg, 30.0, 1e-6) << row.joint;
    EXPECT_NEAR(row.fitToNexusDeg, 0.0, 1e-6) << row.joint;
  }
  // A trial without the tibia's points is refused, naming the point.
  MarkerTrial without({"LFEO"}, 1, 100.0);
  try {
    compareKneeAxesWithNexusSegments(without, skeleton, {rest}, {1});
    ADD_FAILURE() << "a trial without LFEL was compared";
  } catch (const std::invalid_argument& error) {
    EXPECT_STREQ(error.what(), "the trial has no point LFEL");
  }
}

// chordJointCentre is Plug-in Gait's chord function: given Nexus's own knee flexion axis (its
// femur's lateral axis, into the knee), its hip centre (the femur's proximal axis point) and the
// knee marker, it gives back Nexus's knee centre in every
// frame of both trials; the right angle and the distance hold for any axis.
TEST(RealActors, ChordJointCentreIsPluginGaitsKneeCentreWithItsOwnAxis) {
  for (const char* file : {"real/plugin-gait/Movement_trial_cut.c3d",
                           "real/plugin-gait/Static_trial_cut.c3d"}) {
    const MarkerTrial trial = readC3d(testDataFile(file));
    for (const std::string side : {"L", "R"}) {
      const int hip = trial.markerIndex(side + "FEP"), lateral = trial.markerIndex(side + "FEL"),
                knee = trial.markerIndex(side + "FEO"), kne = trial.markerIndex(side + "KNE");
      ASSERT_GE(std::min({hip, lateral, knee, kne}), 0) << file;
      int checked = 0;
      for (int f = 0; f < trial.frameCount(); ++f) {
        if (trial.isMissing(f, kne)) continue;
        const Eigen::Vector3d h = trial.position(f, hip), k = trial.position(f, kne),
                              centre = trial.position(f, knee);
        // Nexus's lateral axis points to the actor's left on both sides.
        const Eigen::Vector3d left = trial.position(f, lateral) - centre;
        const Eigen::Vector3d into = side == "L" ? -left : left;
        const double distance = (centre - k).norm();
        const Eigen::Vector3d x = chordJointCentre(h, k, distance, into);
        ASSERT_LT((x - centre).norm(), 0.05) << file << " " << side << " frame " << f;
        const Eigen::Vector3d tilted = chordJointCentre(h, k, distance, into + 0.5 * (h - k).normalized() +
                                                                           Eigen::Vector3d(0.3, -0.2, 0.1));
        EXPECT_NEAR((tilted - k).norm(), distance, 1e-9);
        EXPECT_NEAR((tilted - k).dot(tilted - h), 0.0, 1e-6);
        ++checked;
      }
      EXPECT_GT(checked, trial.frameCount() / 2) << file;
    }
  }
  const Eigen::Vector3d nowhere = chordJointCentre(Eigen::Vector3d(0, 400, 0), Eigen::Vector3d::Zero(),
                                                   500.0, Eigen::Vector3d::UnitX());
  EXPECT_FALSE(nowhere.allFinite());
}

// The Plug-in Gait walk's whole fit against Nexus. Nexus's knee centres follow the thigh wands,
// which this actor wears turned about the femur: Nexus's own knee angles (in the original file)
// reach 49 and 58 deg of varus, with flexion up to 103 and 87 deg, varus against flexion
// correlated 0.92 and 0.94 over the walk (slopes 0.47 and 0.74: cross-talk from axes turned about
// 25 and 37 deg), and the fitted knee axes lie 38 and 45 deg from Nexus's. Compared with its segment
// origins, the fitted knees and ankles are 51.9 mm off, 54 and 65 mm of it across the fitted
// axes. With Plug-in Gait's chord function turned to the fitted axes (the wands' planes through
// them) they are 28.6 mm off (knees 26 and 31, ankles 34 and 23; the knees 19-23 mm nearer the
// knee marker along the axis and 16-19 mm distal of its level), and the hips 7.4 and 13.4 mm from
// Nexus's (its hip centres come from a regression on the pelvis). Bounds with margin.
// The Plug-in Gait walk as the file holds it (markers and Nexus's outputs) and its whole fit on
// the marker set's markers, computed once.
struct PluginGaitWalk {
  MarkerTrial file;
  std::optional<GlobalResult> fit;
};

const PluginGaitWalk& pluginGaitWalk() {
  static const PluginGaitWalk walk = [] {
    PluginGaitWalk w;
    const MarkerSet plugInGait = loadMarkerSet("plugin-gait");
    w.file = readC3d(testDataFile("real/plugin-gait/Movement_trial_cut.c3d"));
    w.fit = wholeFit(markerSetMarkersOnly(w.file, plugInGait), plugInGait);
    return w;
  }();
  return walk;
}

TEST(RealActors, PluginGaitWalkAgainstNexusWithTheFittedAxes) {
  const MarkerTrial& file = pluginGaitWalk().file;
  const std::optional<GlobalResult>& fit = pluginGaitWalk().fit;
  ASSERT_TRUE(fit);
  EXPECT_LE(fit->rms, 5.0);
  const std::vector<ChordComparison> rows =
      compareWithChordCentres(file, fit->skeleton, fit->poses, fit->posed);
  ASSERT_EQ(rows.size(), 6u);
  double kneesAndAnkles = 0.0;
  for (const ChordComparison& row : rows) {
    EXPECT_EQ(row.frames, 323) << row.joint;
    if (row.joint.find("UpLeg") != std::string::npos) {
      EXPECT_LE(row.mean, 15.0) << row.joint;
      EXPECT_TRUE(std::isnan(row.inward)) << row.joint;
    } else {
      EXPECT_LE(row.mean, 45.0) << row.joint;
      kneesAndAnkles += row.mean / 4.0;
    }
    EXPECT_EQ(std::isfinite(row.axisAngleDeg), row.joint.find("Leg") != std::string::npos &&
                                                    row.joint.find("UpLeg") == std::string::npos)
        << row.joint;
  }
  EXPECT_LE(kneesAndAnkles, 35.0);
}

// The walk's hip, knee and elbow flexion, frame by frame, against the angles Nexus's own joint
// centres give (this actor walks crouched: hips 27-59 deg, knees 1-99 deg; its elbows move
// 9-15 deg). Today the curves differ by an offset (hips +7 / +9, knees +6 / +13, elbows -11 / -8
// deg: where the centres sit; Nexus's knees are 54-64 mm from the fitted ones) and otherwise
// follow each other to an SD of 0.7-3.2 deg, correlation 0.992 to 0.999 for hips and knees.
TEST(RealActors, PluginGaitWalkFlexionFollowsNexus) {
  const std::optional<GlobalResult>& fit = pluginGaitWalk().fit;
  ASSERT_TRUE(fit);
  const std::vector<FlexionComparison> rows =
      compareFlexionWithNexus(pluginGaitWalk().file, fit->skeleton, fit->poses, fit->posed);
  ASSERT_EQ(rows.size(), 6u);
  const char* joints[] = {"LeftUpLeg", "LeftLeg", "LeftForeArm",
                          "RightUpLeg", "RightLeg", "RightForeArm"};
  const double leastRange[] = {20.0, 80.0, 5.0};  // Nexus's: a crouched walk's
  for (int r = 0; r < 6; ++r) {
    const FlexionComparison& row = rows[r];
    EXPECT_EQ(row.joint, joints[r]);
    EXPECT_EQ(row.frames, 323) << row.joint;
    if (r % 3 != 2) {
      EXPECT_GE(row.correlation, 0.98) << row.joint;
    }
    EXPECT_LE(row.sd, 5.0) << row.joint;
    EXPECT_LE(std::abs(row.offset), 20.0) << row.joint;
    EXPECT_GT(row.nexusHigh - row.nexusLow, leastRange[r % 3]) << row.joint;
  }
}

// The walk's knee flexion axes against the axes Nexus's own femur and tibia frames turn about.
// Nexus's knee axis (its femur's lateral axis) follows the thigh wand; the functional axis of its
// frames does not (a frame turned on its bone by a constant rotation leaves the relative turn's
// axis where it is). Today: the fitted axes 8.5 and 8.1 deg from the functional ones, Nexus's
// own 34.5 and 43.4 deg (0.95 and 0.96 of the turn about that one axis; the same from the raw
// file's FEA-based frames by an independent script: 34.5 and 43.2 deg). With Nexus's knee
// centres 79.0 and 76.5 mm from the knee markers along its axes, that angle alone puts them
// 47 and 57 mm from centres on the functional axes: most of the 54 and 64 mm the fitted knees
// are from Nexus's. Bounds with margin.
TEST(RealActors, PluginGaitWalkKneeAxesAreTheKneesNotTheWands) {
  const std::optional<GlobalResult>& fit = pluginGaitWalk().fit;
  ASSERT_TRUE(fit);
  const std::vector<KneeAxisComparison> rows = compareKneeAxesWithNexusSegments(
      pluginGaitWalk().file, fit->skeleton, fit->poses, fit->posed);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].joint, "LeftLeg");
  EXPECT_EQ(rows[1].joint, "RightLeg");
  for (const KneeAxisComparison& row : rows) {
    EXPECT_EQ(row.frames, 323) << row.joint;
    EXPECT_GE(row.share, 0.9) << row.joint;  // the knee turns about one axis
    EXPECT_LE(row.fitToFunctionalDeg, 12.0) << row.joint;
    EXPECT_GE(row.nexusToFunctionalDeg, 30.0) << row.joint;
    EXPECT_GE(row.fitToNexusDeg, 30.0) << row.joint;
  }
}

// The walk's gleno-humeral centres against Nexus's shoulder joint centres (CLO, which Plug-in
// Gait places below the shoulder marker by its offset): today 14.1 mm (left) and 7.0 mm (right;
// 5.5 and 22.8 mm, the right 21 mm higher than Nexus's, while the marker sets put the acromion
// 45 mm above the joint instead of Rab's 61 mm; the local stage's 37 and 193 mm). Bounds with
// margin.
TEST(RealActors, PluginGaitWalkShouldersNearNexus) {
  const MarkerTrial& file = pluginGaitWalk().file;
  const std::optional<GlobalResult>& fit = pluginGaitWalk().fit;
  ASSERT_TRUE(fit);
  const std::vector<std::vector<Eigen::Vector3d>> joints =
      posedJoints(fit->skeleton, fit->poses, fit->posed);
  for (const auto& [point, joint, bound] :
       {std::tuple<const char*, const char*, double>{"LCLO", "LeftArm", 20.0},
        std::tuple<const char*, const char*, double>{"RCLO", "RightArm", 15.0}}) {
    const int j = fit->skeleton.find(joint);
    ASSERT_GE(file.markerIndex(point), 0) << point;
    ASSERT_GE(j, 0) << joint;
    int frames = 0;
    const double mean = meanDistance(file, point, j, joints, &frames);
    EXPECT_EQ(frames, 323) << joint;
    EXPECT_LT(mean, bound) << joint;
  }
}

// The whole fit of HDM05 bd against the lab's ASF. The bounds hold the solver to what it gives
// today with margin, so that a change making a real actor worse fails: mean |diff| 17.4 mm,
// residual 6.9 mm (19.5 mm and 6.6 mm with the free joint offsets before the landmark prior's
// residual was a vector and its nominal offsets followed the actor's size rather than the
// start's bone coefficients; 23.7 mm and 8.4 mm length-only; 29.5 mm and
// 9.0 mm before the initial tracking kept to the joint limits, 58.0 mm and 10.0 mm with the
// earlier placement prior along the bone). The target (issue 12) is 15 mm and 10 mm. The margin
// is wide because this trial leaves the hips and ankles weakly determined: small changes of the
// settings move single bones here by 10 to 30 mm.
TEST(RealActors, Hdm05FitStaysWithinTodaysDistanceOfTheAsf) {
  const Hdm05Cut& cut = hdm05Cut();
  ASSERT_EQ(cut.trial.markerCount(), 41);
  const auto asf = readAsfBoneLengths(testDataFile("real/hdm05/HDM_bd.asf"));
  ASSERT_TRUE(cut.local.adjustment.done);
  GlobalSettings global;
  global.threads = 2;
  const GlobalResult result = runGlobalStage(cut.trial, cut.local, cut.cmu41, global);
  double sum = 0.0;
  for (const auto& [bone, name] : {std::pair<std::string, std::string>{"LeftLeg", "lfemur"},
                                   {"RightLeg", "rfemur"}, {"LeftFoot", "ltibia"},
                                   {"RightFoot", "rtibia"}, {"LeftForeArm", "lhumerus"},
                                   {"RightForeArm", "rhumerus"}}) {
    const Articulation& a = result.skeleton.articulation(result.skeleton.find(bone));
    sum += std::abs(a.lengthScale * a.restTranslation.norm() - asf.at(name));
  }
  EXPECT_LE(sum / 6.0, 25.0);
  EXPECT_LE(result.rms, 8.5);
}

// cmu41's CLAV and STRN sit midway between the sternoclavicular joints, and the landmark prior
// holds them relative to both. Held from the left joint alone, the right one, which nothing else
// pins on this trial, settled 132 mm below the left (the clavicles 231 and 112 mm from the
// thorax's origin, the fit judged bad for their asymmetry); now they are at one level, 213 and
// 221 mm from it.
TEST(RealActors, Hdm05SternoclavicularJointsSitAtOneLevel) {
  const Hdm05Cut& cut = hdm05Cut();
  ASSERT_TRUE(cut.local.adjustment.done);
  GlobalSettings global;
  global.threads = 2;
  const GlobalResult result = runGlobalStage(cut.trial, cut.local, cut.cmu41, global);
  const Articulation& left = result.skeleton.articulation(result.skeleton.find("LeftShoulder"));
  const Articulation& right = result.skeleton.articulation(result.skeleton.find("RightShoulder"));
  const Eigen::Vector3d l = left.lengthScale * left.restTranslation;
  const Eigen::Vector3d r = right.lengthScale * right.restTranslation;
  std::printf("sternoclavicular joints in the thorax: (%.1f, %.1f, %.1f) and (%.1f, %.1f, %.1f)\n",
              l.x(), l.y(), l.z(), r.x(), r.y(), r.z());
  EXPECT_LT(std::abs(l.y() - r.y()), 20.0);  // the template's up
  EXPECT_GT(l.x(), r.x());                    // each on its own side
  EXPECT_LT(std::abs(l.norm() - r.norm()) / (0.5 * (l.norm() + r.norm())), 0.1);
  int midline = 0;
  for (const GlobalResult::Landmark& landmark : result.landmarks) {
    const std::string& label = landmark.label;
    if (label.size() >= 4 && (label.compare(label.size() - 4, 4, "CLAV") == 0 ||
                              label.compare(label.size() - 4, 4, "STRN") == 0)) {
      EXPECT_LT(landmark.distanceMm, 30.0) << label << " from " << landmark.joint;
      ++midline;
    }
  }
  EXPECT_EQ(midline, 2);
}

// The calibration reaches its minimum within its default 10 iterations on a real actor whose
// landmarks sit far from the marker set's nominal spots: with the landmark prior's residual its
// length |v| - tolerance rather than the vector, Gauss-Newton took every sideways move of a
// landmark for free, the steps achieved a fifth of the predicted decrease, and 10 iterations
// ended at 1.78 times the cost that 40 reach (1.90e5 against 1.07e5); now 1.04 times (1.00e5
// against 9.6e4). Fixed priors (prior_noise_mm 0), so that both solve the same problem.
TEST(RealActors, Hdm05CalibrationConvergesWithinItsIterations) {
  const Hdm05Cut& cut = hdm05Cut();
  ASSERT_TRUE(cut.local.adjustment.done);
  GlobalSettings global;
  global.threads = 2;
  global.priorNoiseMm = 0.0;
  global.polishIterations = 1;
  ASSERT_EQ(global.maxIterations, 10);
  const GlobalResult ten = runGlobalStage(cut.trial, cut.local, cut.cmu41, global);
  global.maxIterations = 40;
  const GlobalResult forty = runGlobalStage(cut.trial, cut.local, cut.cmu41, global);
  ASSERT_GT(forty.finalCost, 0.0);
  EXPECT_LE(forty.finalCost, ten.finalCost);
  EXPECT_LE(ten.finalCost, 1.1 * forty.finalCost) << ten.finalCost << " vs " << forty.finalCost;
}

// HDM05's files carry three unlabelled trajectories, `*0`, `*1` and `*2`, that repeat LFWT, CLAV
// and LFHD sample for sample. Fitted as markers of their own they doubled those markers' weight
// and put the global stage in another basin: `skelfit fit` of the cut trial ended at a marker
// residual of 16.4 mm against 8.4 mm without them. Now they are ignored, and said to be copies.
TEST(RealActors, Hdm05ExactCopiesOfMarkersAreIgnoredAndNamed) {
  const std::filesystem::path out = scratchDirectory("hdm05-copies") / "fit";
  const CommandResult result =
      runSkelfit({"fit", testDataFile("real/hdm05/HDM_bd_05-01_cut.c3d").string(), "--markerset",
                  "cmu41", "--out", out.string(), "--threads", "2", "--quiet"});
  ASSERT_EQ(result.exitCode, 0) << result.standardError;
  const auto report = nlohmann::json::parse(readFileBytes(out / "report.json"));
  std::vector<std::string> copies;
  for (const auto& warning : report["warnings"]) {
    const std::string text = warning.get<std::string>();
    if (text.find("exact copy") != std::string::npos) copies.push_back(text);
  }
  const char* tail = " (the same position in every frame where both are seen); it is ignored";
  EXPECT_EQ(copies, (std::vector<std::string>{
                        std::string("marker *0 is an exact copy of Bastian:LFWT") + tail,
                        std::string("marker *1 is an exact copy of Bastian:CLAV") + tail,
                        std::string("marker *2 is an exact copy of Bastian:LFHD") + tail}));
  for (const char* copy : {"*0", "*1", "*2"}) {
    EXPECT_TRUE(report["markers"][copy]["segment"].is_null()) << copy;
    EXPECT_EQ(report["markers"][copy]["source"], "duplicate") << copy;
  }
  EXPECT_LE(report["residuals"]["rms"].get<double>(), 10.0);
}

// Issue 14's faults (LKNE and LTHI swapped for 5 s, LFWT on a ghost in 40 frames, LUPA coming
// off, RFIN missing half the time) injected into the HDM05 cut: every one is named, and the fit
// is that of the lost samples hidden exactly (hideInjectedFaults: the ghost, detached and dropped
// samples; the swap's exchanged back). Measured: 0.88 mm (worst limb bone) and 1.13 mm (joints
// mean) from that fit (2.3 and 1.4 mm while the swap's samples were left out, against the fit
// with them hidden too). The target against the intact fit, 2 and 1.5 mm, is met on generated
// gyms, not here, and no detector could meet it: this cut's fit moves by millimetres with a few
// samples, and the lost samples alone move it 14.5 and 6.5 mm (8.1 and 5.3 mm with the swap's
// hidden as well); the faulted fit is 15.3 and 6.9 mm from the intact one (8.2 and 5.0 mm while
// the swap's samples were left out; 21.0 and 6.9 mm while the landmark prior scaled with the
// start's coefficient of its bone, which this trial's local stage gets 100-200 mm wrong in
// different ways with and without the faulty samples).
TEST(RealActors, Hdm05WithCaptureFaultsStaysNearTheIntactFit) {
  const std::filesystem::path dir = scratchDirectory("hdm05-faults");
  const MarkerTrial intact = readC3d(testDataFile("real/hdm05/HDM_bd_05-01_cut.c3d"));
  InjectedFaults injected;
  writeC3d(injectFaults(intact, {}, &injected), dir / "faulted.c3d");
  writeC3d(hideInjectedFaults(intact, {}, injected), dir / "hidden.c3d");
  std::map<std::string, nlohmann::json> reports;
  for (const auto& [name, file] :
       {std::pair<std::string, std::string>{"intact", testDataFile("real/hdm05/HDM_bd_05-01_cut.c3d").string()},
        {"faulted", (dir / "faulted.c3d").string()},
        {"hidden", (dir / "hidden.c3d").string()}}) {
    const CommandResult result = runSkelfit({"fit", file, "--markerset", "cmu41", "--out",
                                             (dir / name).string(), "--threads", "2", "--quiet"});
    ASSERT_EQ(result.exitCode, 0) << result.standardError;
    reports[name] = nlohmann::json::parse(readFileBytes(dir / name / "report.json"));
  }
  EXPECT_TRUE(reports["intact"]["faults"].empty()) << reports["intact"]["faults"].dump();
  std::map<std::string, std::string> kinds;
  for (const auto& fault : reports["faulted"]["faults"]) {
    kinds[fault["marker"].get<std::string>()] = fault["kind"].get<std::string>();
  }
  EXPECT_EQ(kinds, (std::map<std::string, std::string>{{"Bastian:LKNE", "swap"},
                                                        {"Bastian:LTHI", "swap"},
                                                        {"Bastian:LFWT", "ghost"},
                                                        {"Bastian:LUPA", "detached"},
                                                        {"Bastian:RFIN", "gap"}}));
  const FitDifference d = compareFitOutputs(dir / "intact", dir / "faulted");
  ASSERT_TRUE(d.sameJointColumns);
  ASSERT_EQ(d.bones.size(), limbBoneNames().size());
  ASSERT_EQ(d.joints.size(), evaluatedJointNames().size());
  std::printf("  HDM05 cut, faults detected: worst limb bone %.2f mm, joints mean %.2f mm\n",
              d.worstBone, d.jointsMean);
  EXPECT_LE(d.worstBone, 18.0);
  EXPECT_LE(d.jointsMean, 8.0);
  const FitDifference exact = compareFitOutputs(dir / "hidden", dir / "faulted");
  ASSERT_TRUE(exact.sameJointColumns);
  std::printf("  against the lost samples hidden exactly: worst limb bone %.2f mm, joints mean "
              "%.2f mm\n", exact.worstBone, exact.jointsMean);
  EXPECT_LE(exact.worstBone, 2.5);
  EXPECT_LE(exact.jointsMean, 2.0);
}

// CMU's 85_02: fast whole-body motion in which the initialisation's frame-to-frame tracking lost
// the pelvis for 1.8 s (frames 440-650). The fit's motion was warm-started from those poses and
// kept them: pelvis and thigh markers 100-250 mm off, frame residuals up to 73 mm, 21.7 mm over
// the trial. Its last pass now tracks as `skelfit solve` does (rigid starts, grid restarts,
// smoothing both ways): 8.8 mm, every frame under 24 mm, and the solve of the same trial with
// the fitted skeleton agrees with the fit.
TEST(RealActors, Cmu85FastMotionKeepsTrackOfThePelvis) {
  const auto directory = scratchDirectory("cmu-85");
  const std::string trial = testDataFile("c3d/cmu/85_02.c3d").string();
  const std::string project = (directory / "actor.skelfit").string();
  CommandResult result = runSkelfit({"fit", trial, "--project", project, "--out",
                                     (directory / "fit").string(), "--threads", "2", "--quiet"});
  ASSERT_EQ(result.exitCode, 0) << result.standardError;
  const auto report = nlohmann::json::parse(readFileBytes(directory / "fit" / "report.json"));
  const double rms = report["residuals"]["rms"].get<double>();
  EXPECT_LT(rms, 10.0);
  double worst = 0.0;
  for (const auto& frame : report["residuals"]["frame_rms"]) {
    if (frame.is_number()) worst = std::max(worst, frame.get<double>());
  }
  EXPECT_LT(worst, 30.0);
  result = runSkelfit({"solve", "--project", project, "gym", "--out",
                       (directory / "solved").string(), "--threads", "2", "--quiet"});
  ASSERT_EQ(result.exitCode, 0) << result.standardError;
  const auto solved =
      nlohmann::json::parse(readFileBytes(directory / "solved" / "gym" / "report.json"));
  EXPECT_NEAR(solved["residuals"]["rms"].get<double>(), rms, 0.5);
}

// OpenSim's example subject01 (gait2354 markers): the skeleton fitted to its 2.5 s walk, with the
// bundled opensim-gait2354 set (nominal placements, not this subject's), solved on the static
// trial, against the static trial's anatomical joint centres: the knee midway between the
// femoral epicondyle markers, the ankle midway between the malleoli (markers the walk does not
// carry). Measured: knees 19.6 (left) and 6.5 mm (right), ankles 26.5 and 29.5 mm, 20.5 mm
// mean; marker residual 4.85 mm on the walk, 6.15 mm on the static trial.
TEST(RealActors, OpenSimWalkAgainstTheStaticTrialsEpicondylesAndMalleoli) {
  const MarkerSet opensim = loadMarkerSet("opensim-gait2354");
  const MarkerTrial walk = readTrc(testDataFile("trc/opensim-gait2354/subject01_walk1.trc"));
  ASSERT_EQ(walk.markerCount(), 41);
  ASSERT_EQ(opensim.match(walk.labels()).matchedCount(), 41);
  const std::optional<GlobalResult> whole = wholeFit(walk, opensim);
  ASSERT_TRUE(whole);
  const GlobalResult& fit = *whole;
  EXPECT_LE(fit.rms, 7.0);
  // The walk's knee angles are a walk's: each knee's flexion from about 0 deg at heel strike to
  // about 65 deg in swing. Measured: -6.7 to 66.1 and -4.6 to 65.8 deg. The thigh's and the shank's turns about the knee's axis are gauges the offsets
  // fix (global::parentGaugeAxis); when a prior held them, this walk ended with the thighs swept
  // back 31 deg at rest and the knees reading 27 to 152 deg.
  for (const std::string side : {"Left", "Right"}) {
    const int knee = fit.skeleton.dofOffset(fit.skeleton.find(side + "Leg"));
    double low = 1e9, high = -1e9;
    for (const Pose& pose : fit.poses) {
      low = std::min(low, pose.dofValues[knee] * 180.0 / M_PI);
      high = std::max(high, pose.dofValues[knee] * 180.0 / M_PI);
    }
    EXPECT_GE(low, -15.0) << side;
    EXPECT_LE(low, 10.0) << side;
    EXPECT_GE(high, 50.0) << side;
    EXPECT_LE(high, 80.0) << side;
  }

  const MarkerTrial still = readTrc(testDataFile("trc/opensim-gait2354/subject01_static.trc"));
  ASSERT_EQ(still.frameCount(), 300);
  TrialSolveSettings solve;
  solve.motion.threads = 2;
  const TrialSolution solution = solveTrial(still, fit.skeleton, solve);
  EXPECT_EQ(solution.unknownLabels.size(), 8u);  // the epicondyles and malleoli
  std::vector<MidpointComparison> rows = openSimEpicondylesAndMalleoli();
  compareWithMarkerMidpoints(still, fit.skeleton, solution.motion.poses, solution.motion.posed,
                             &rows);
  ASSERT_EQ(rows.size(), 4u);
  double sum = 0.0;
  for (const MidpointComparison& row : rows) {
    EXPECT_EQ(row.frames, still.frameCount()) << row.joint;
    EXPECT_LE(row.mean, 35.0) << row.joint;
    sum += row.mean;
  }
  EXPECT_LE(sum / 4.0, 25.0);
}
