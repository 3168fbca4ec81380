// Marker sets: the bundled sets, validation errors, and matching the labels of real trials.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <nlohmann/json.hpp>
#include <set>

#include "skelfit/core/Error.h"
#include "skelfit/core/MarkerSet.h"
#include "skelfit/core/Resources.h"
#include "skelfit/core/SkeletonTemplate.h"

using namespace skelfit;
using Json = nlohmann::ordered_json;

namespace {

// Label lists of real trials (POINT:LABELS read with ezc3d, trailing spaces removed), kept here so
// that the tests do not need the files.
// POINT:LABELS of CMU 01_01.c3d, 42 points.
const std::vector<std::string> k0101 = {
    "LBWT", "RBWT", "LFWT", "LTHI", "RFRM", "RTHI", "RWRB", "RWRA", "STRN", "T10", "RFIN", "RUPA",
    "LKNE", "RKNE", "LUPA", "CLAV", "LELB", "RSHO", "LFRM", "LSHN", "RSHN", "LBHD", "LFHD", "RBHD",
    "RFHD", "RANK", "LANK", "RHEE", "LHEE", "LTOE", "RTOE", "LMT5", "RMT5", "RFWT", "RELB", "RBAC",
    "LSHO", "C7", "LWRA", "LFIN", "LWRB", "RBAC-1",
};

// POINT:LABELS of CMU 85_02.c3d, 41 points.
const std::vector<std::string> k8502 = {
    "Male:LFWT", "Male:RFWT", "Male:LBWT", "Male:RBWT", "Male:LTHI", "Male:LKNE", "Male:LSHN",
    "Male:LANK", "Male:LHEE", "Male:LMT5", "Male:LTOE", "Male:RTHI", "Male:RKNE", "Male:RSHN",
    "Male:RANK", "Male:RHEE", "Male:RMT5", "Male:RTOE", "Male:CLAV", "Male:STRN", "Male:C7",
    "Male:T10", "Male:RBAC", "Male:LFHD", "Male:RFHD", "Male:LBHD", "Male:RBHD", "Male:LSHO",
    "Male:LUPA", "Male:LELB", "Male:LFRM", "Male:LWRA", "Male:LWRB", "Male:LFIN", "Male:RSHO",
    "Male:RUPA", "Male:RELB", "Male:RFRM", "Male:RWRA", "Male:RWRB", "Male:RFIN",
};

// POINT:LABELS of HDM05 HDM_bd_05-01_01_120.c3d, 44 points.
const std::vector<std::string> kHdm05 = {
    "*0", "*1", "*2", "Bastian:LFHD", "Bastian:RFHD", "Bastian:LBHD", "Bastian:RBHD", "Bastian:C7",
    "Bastian:T10", "Bastian:CLAV", "Bastian:STRN", "Bastian:RBAC", "Bastian:LSHO", "Bastian:LUPA",
    "Bastian:LELB", "Bastian:LFRM", "Bastian:LWRA", "Bastian:LWRB", "Bastian:LFIN", "Bastian:RSHO",
    "Bastian:RUPA", "Bastian:RELB", "Bastian:RFRM", "Bastian:RWRA", "Bastian:RWRB", "Bastian:RFIN",
    "Bastian:LFWT", "Bastian:RFWT", "Bastian:LBWT", "Bastian:RBWT", "Bastian:LTHI", "Bastian:LKNE",
    "Bastian:LSHN", "Bastian:LANK", "Bastian:LHEE", "Bastian:LTOE", "Bastian:LMT5", "Bastian:RTHI",
    "Bastian:RKNE", "Bastian:RSHN", "Bastian:RANK", "Bastian:RHEE", "Bastian:RTOE", "Bastian:RMT5",
};

// POINT:LABELS of kinematics_tennis_serve.c3d (Plug-in Gait), 39 points.
const std::vector<std::string> kTennisServe = {
    "Derrick:C7", "Derrick:CLAV", "Derrick:LANK", "Derrick:LASI", "Derrick:LBHD", "Derrick:LELB",
    "Derrick:LFHD", "Derrick:LFIN", "Derrick:LFRM", "Derrick:LHEE", "Derrick:LKNE", "Derrick:LPSI",
    "Derrick:LSHO", "Derrick:LTHI", "Derrick:LTIB", "Derrick:LTOE", "Derrick:LUPA", "Derrick:LWRA",
    "Derrick:LWRB", "Derrick:RANK", "Derrick:RASI", "Derrick:RBAK", "Derrick:RBHD", "Derrick:RELB",
    "Derrick:RFHD", "Derrick:RFIN", "Derrick:RFRM", "Derrick:RHEE", "Derrick:RKNE", "Derrick:RPSI",
    "Derrick:RSHO", "Derrick:RTHI", "Derrick:RTIB", "Derrick:RTOE", "Derrick:RUPA", "Derrick:RWRA",
    "Derrick:RWRB", "Derrick:STRN", "Derrick:T10",
};

// POINT:LABELS of kinematics_tennis_serve_2players.c3d, 78 points.
const std::vector<std::string> kTennisTwoPlayers = {
    "Derrick:C7", "Derrick:CLAV", "Derrick:LANK", "Derrick:LASI", "Derrick:LBHD", "Derrick:LELB",
    "Derrick:LFHD", "Derrick:LFIN", "Derrick:LFRM", "Derrick:LHEE", "Derrick:LKNE", "Derrick:LPSI",
    "Derrick:LSHO", "Derrick:LTHI", "Derrick:LTIB", "Derrick:LTOE", "Derrick:LUPA", "Derrick:LWRA",
    "Derrick:LWRB", "Derrick:RANK", "Derrick:RASI", "Derrick:RBAK", "Derrick:RBHD", "Derrick:RELB",
    "Derrick:RFHD", "Derrick:RFIN", "Derrick:RFRM", "Derrick:RHEE", "Derrick:RKNE", "Derrick:RPSI",
    "Derrick:RSHO", "Derrick:RTHI", "Derrick:RTIB", "Derrick:RTOE", "Derrick:RUPA", "Derrick:RWRA",
    "Derrick:RWRB", "Derrick:STRN", "Derrick:T10", "Viktor:C7", "Viktor:CLAV", "Viktor:LANK",
    "Viktor:LASI", "Viktor:LBHD", "Viktor:LELB", "Viktor:LFHD", "Viktor:LFIN", "Viktor:LFRM",
    "Viktor:LHEE", "Viktor:LKNE", "Viktor:LPSI", "Viktor:LSHO", "Viktor:LTHI", "Viktor:LTIB",
    "Viktor:LTOE", "Viktor:LUPA", "Viktor:LWRA", "Viktor:LWRB", "Viktor:RANK", "Viktor:RASI",
    "Viktor:RBAK", "Viktor:RBHD", "Viktor:RELB", "Viktor:RFHD", "Viktor:RFIN", "Viktor:RFRM",
    "Viktor:RHEE", "Viktor:RKNE", "Viktor:RPSI", "Viktor:RSHO", "Viktor:RTHI", "Viktor:RTIB",
    "Viktor:RTOE", "Viktor:RUPA", "Viktor:RWRA", "Viktor:RWRB", "Viktor:STRN", "Viktor:T10",
};

// POINT:LABELS of Plug-in Gait Static_trial.c3d (markers, model outputs, unlabelled points),
// 179 points.
const std::vector<std::string> kPigStatic = {
    "LFHD", "RFHD", "LBHD", "RBHD", "C7", "T10", "CLAV", "STRN", "RBAK", "LSHO", "LUPA", "LELB",
    "LFRM", "LWRA", "LWRB", "LFIN", "RSHO", "RUPA", "RELB", "RFRM", "RWRA", "RWRB", "RFIN", "LASI",
    "RASI", "LPSI", "RPSI", "LTHI", "LKNE", "LTIB", "LANK", "LHEE", "LTOE", "RTHI", "RKNE", "RTIB",
    "RANK", "RHEE", "RTOE", "PELO", "PELA", "PELL", "PELP", "LFEO", "LFEA", "LFEL", "LFEP", "LTIO",
    "LTIA", "LTIL", "LTIP", "LFOO", "LFOA", "LFOL", "LFOP", "LTOO", "LTOA", "LTOL", "LTOP", "RFEO",
    "RFEA", "RFEL", "RFEP", "RTIO", "RTIA", "RTIL", "RTIP", "RFOO", "RFOA", "RFOL", "RFOP", "RTOO",
    "RTOA", "RTOL", "RTOP", "HEDO", "HEDA", "HEDL", "HEDP", "LCLO", "LCLA", "LCLL", "LCLP", "RCLO",
    "RCLA", "RCLL", "RCLP", "TRXO", "TRXA", "TRXL", "TRXP", "LHUO", "LHUA", "LHUL", "LHUP", "LRAO",
    "LRAA", "LRAL", "LRAP", "LHNO", "LHNA", "LHNL", "LHNP", "RHUO", "RHUA", "RHUL", "RHUP", "RRAO",
    "RRAA", "RRAL", "RRAP", "RHNO", "RHNA", "RHNL", "RHNP", "*115", "*116", "*117", "*118", "*119",
    "*120", "*121", "*122", "*123", "*124", "*125", "*126", "*127", "*128", "*129", "*130", "*131",
    "*132", "*133", "*134", "*135", "*136", "*137", "*138", "*139", "*140", "*141", "*142", "*143",
    "*144", "*145", "*146", "*147", "*148", "*149", "*150", "*151", "*152", "LHipAngles",
    "LKneeAngles", "LAbsAnkleAngle", "LAnkleAngles", "RHipAngles", "RKneeAngles", "RAnkleAngles",
    "RAbsAnkleAngle", "LPelvisAngles", "RPelvisAngles", "LFootProgressAngles",
    "RFootProgressAngles", "RNeckAngles", "LNeckAngles", "RSpineAngles", "LSpineAngles",
    "LShoulderAngles", "LElbowAngles", "LWristAngles", "RShoulderAngles", "RElbowAngles",
    "RWristAngles", "RThoraxAngles", "LThoraxAngles", "RHeadAngles", "LHeadAngles",
};

// POINT:LABELS of Plug-in Gait Movement_trial.c3d, 239 points.
const std::vector<std::string> kPigMovement = {
    "LBHD", "T10", "CLAV", "STRN", "RBAK", "LSHO", "LUPA", "LELB", "LFRM", "LWRA", "LWRB", "LFIN",
    "RSHO", "RUPA", "RELB", "RFRM", "RWRA", "RWRB", "RFIN", "LASI", "RASI", "LPSI", "RPSI", "LTHI",
    "LKNE", "LTIB", "LANK", "LTOE", "RTHI", "RKNE", "RTIB", "RANK", "RHEE", "RTOE", "PELO", "PELA",
    "PELL", "PELP", "LFEO", "LFEA", "LFEL", "LFEP", "LTIO", "LTIA", "LTIL", "LTIP", "LFOO", "LFOA",
    "LFOL", "LFOP", "LTOO", "LTOA", "LTOL", "LTOP", "RFEO", "RFEA", "RFEL", "RFEP", "RTIO", "RTIA",
    "RTIL", "RTIP", "RFOO", "RFOA", "RFOL", "RFOP", "RTOO", "RTOA", "RTOL", "RTOP", "HEDO", "HEDA",
    "HEDL", "HEDP", "LCLO", "LCLA", "LCLL", "LCLP", "RCLO", "RCLA", "RCLL", "RCLP", "TRXO", "TRXA",
    "TRXL", "TRXP", "LHUO", "LHUA", "LHUL", "LHUP", "LRAO", "LRAA", "LRAL", "LRAP", "LHNO", "LHNA",
    "LHNL", "LHNP", "RHUO", "RHUA", "RHUL", "RHUP", "RRAO", "RRAA", "RRAL", "RRAP", "RHNO", "RHNA",
    "RHNL", "RHNP", "RBHD", "LFHD", "RFHD", "C7", "LHEE", "*115", "*116", "*117", "*118", "*119",
    "*120", "*121", "*122", "*123", "*124", "*125", "*126", "*127", "*128", "*129", "*130", "*131",
    "*132", "*133", "*134", "*135", "*136", "*137", "*138", "*139", "*140", "*141", "*142", "*143",
    "*144", "*145", "*146", "*147", "*148", "*149", "*150", "*151", "*152", "*153", "*154", "*155",
    "*156", "LHipAngles", "LKneeAngles", "LAbsAnkleAngle", "LAnkleAngles", "RHipAngles",
    "RKneeAngles", "RAnkleAngles", "RAbsAnkleAngle", "LPelvisAngles", "RPelvisAngles",
    "LFootProgressAngles", "RFootProgressAngles", "RNeckAngles", "LNeckAngles", "RSpineAngles",
    "LSpineAngles", "LShoulderAngles", "LElbowAngles", "LWristAngles", "RShoulderAngles",
    "RElbowAngles", "RWristAngles", "RThoraxAngles", "LThoraxAngles", "RHeadAngles", "LHeadAngles",
    "LHipPower", "LKneePower", "LAnklePower", "RHipPower", "RKneePower", "RAnklePower",
    "LWaistPower", "RWaistPower", "LNeckPower", "RNeckPower", "LShoulderPower", "RShoulderPower",
    "LElbowPower", "RElbowPower", "LWristPower", "RWristPower", "LGroundReactionForce",
    "LNormalisedGRF", "RGroundReactionForce", "RNormalisedGRF", "LAnkleForce", "RAnkleForce",
    "RKneeForce", "LKneeForce", "RHipForce", "LHipForce", "LWaistForce", "RWaistForce",
    "LNeckForce", "RNeckForce", "LShoulderForce", "RShoulderForce", "LElbowForce", "RElbowForce",
    "LWristForce", "RWristForce", "LGroundReactionMoment", "RGroundReactionMoment", "LAnkleMoment",
    "RAnkleMoment", "RKneeMoment", "LKneeMoment", "RHipMoment", "LHipMoment", "LWaistMoment",
    "RWaistMoment", "LNeckMoment", "RNeckMoment", "LShoulderMoment", "RShoulderMoment",
    "LElbowMoment", "RElbowMoment", "LWristMoment", "RWristMoment", "CentreOfMass",
    "CentreOfMassFloor",
};

// POINT:LABELS of Vicon nick_freeform_001.c3d (53 markers, another marker set), 53 points.
const std::vector<std::string> kViconFreeform = {
    "Nick01:ARIEL", "Nick01:LFHD", "Nick01:LBHD", "Nick01:RFHD", "Nick01:RBHD", "Nick01:C7",
    "Nick01:T10", "Nick01:CLAV", "Nick01:STRN", "Nick01:LFSH", "Nick01:LBSH", "Nick01:LUPA",
    "Nick01:LELB", "Nick01:LIEL", "Nick01:LOWR", "Nick01:LIWR", "Nick01:LWRE", "Nick01:LIHAND",
    "Nick01:LOHAND", "Nick01:RFSH", "Nick01:RBSH", "Nick01:RUPA", "Nick01:RELB", "Nick01:RIEL",
    "Nick01:ROWR", "Nick01:RIWR", "Nick01:RWRE", "Nick01:RIHAND", "Nick01:ROHAND", "Nick01:LFWT",
    "Nick01:LMWT", "Nick01:LBWT", "Nick01:RFWT", "Nick01:RMWT", "Nick01:RBWT", "Nick01:LHIP",
    "Nick01:LKNE", "Nick01:LKNI", "Nick01:LSHN", "Nick01:LANK", "Nick01:LHEL", "Nick01:LMT5",
    "Nick01:LMT1", "Nick01:LTOE", "Nick01:RHIP", "Nick01:RKNE", "Nick01:RKNI", "Nick01:RSHN",
    "Nick01:RANK", "Nick01:RHEL", "Nick01:RMT5", "Nick01:RMT1", "Nick01:RTOE",
};

const std::vector<std::string> kPluginGaitLabels = {
    "LFHD", "RFHD", "LBHD", "RBHD", "C7",   "T10",  "CLAV", "STRN", "RBAK", "LSHO",
    "LELB", "LWRA", "LWRB", "LFIN", "RSHO", "RELB", "RWRA", "RWRB", "RFIN", "LASI",
    "RASI", "LPSI", "RPSI", "LTHI", "LKNE", "LTIB", "LANK", "LHEE", "LTOE", "RTHI",
    "RKNE", "RTIB", "RANK", "RHEE", "RTOE", "LUPA", "LFRM", "RUPA", "RFRM"};

MarkerSetEntry entry(const std::string& label, const std::string& segment, double weight = 1.0) {
  MarkerSetEntry e;
  e.label = label;
  e.segment = segment;
  e.weight = weight;
  return e;
}

std::set<std::string> labelsOf(const MarkerSet& markerSet) {
  std::set<std::string> labels;
  for (const auto& entry : markerSet.entries()) labels.insert(entry.label);
  return labels;
}

std::vector<std::string> labelsAt(const std::vector<std::string>& labels,
                                  const std::vector<int>& indices) {
  std::vector<std::string> out;
  for (int i : indices) out.push_back(labels.at(i));
  return out;
}

std::vector<std::string> entryLabelsAt(const MarkerSet& markerSet,
                                       const std::vector<int>& indices) {
  std::vector<std::string> out;
  for (int i : indices) out.push_back(markerSet.entries().at(i).label);
  return out;
}

/// Checks that every trial marker is accounted for exactly once and that matched markers carry
/// the label of their entry.
void expectConsistent(const MarkerSet& markerSet, const std::vector<std::string>& labels,
                      const MarkerMatch& match) {
  ASSERT_EQ(match.entryOfMarker.size(), labels.size());
  std::set<int> seenEntries;
  for (size_t i = 0; i < labels.size(); ++i) {
    const int entry = match.entryOfMarker[i];
    const bool unlabelled = std::count(match.unlabelled.begin(), match.unlabelled.end(), i) > 0;
    const bool unknown = std::count(match.unknown.begin(), match.unknown.end(), i) > 0;
    const bool derived = std::count(match.derived.begin(), match.derived.end(), i) > 0;
    EXPECT_EQ((entry >= 0) + unlabelled + unknown + derived, 1) << labels[i];
    EXPECT_EQ(derived, markerSet.isDerivedPoint(labels[i]) && entry < 0 && !unknown) << labels[i];
    if (entry >= 0) {
      EXPECT_TRUE(seenEntries.insert(entry).second) << labels[i];
      EXPECT_EQ(MarkerSet::stripSubject(labels[i]), markerSet.entries()[entry].label);
    }
  }
  for (int entry : match.absent) EXPECT_EQ(seenEntries.count(entry), 0u);
  EXPECT_EQ(seenEntries.size() + match.absent.size(), markerSet.entries().size());
}

Json smallSet() {
  return Json::parse(R"({
    "format": "skelfit-markerset", "version": 1, "name": "small", "template": "humanoid",
    "units": "mm",
    "markers": [
      {"label": "LKNE", "segment": "LeftUpLeg", "position": [50, -420, 0], "weight": 0.5},
      {"label": "LTHI", "segment": "LeftUpLeg", "position": [70, -200, 20], "noisy": true},
      {"label": "LANK", "segment": "LeftLeg"}
    ]})");
}

InputError parseError(const Json& document) {
  try {
    parseMarkerSet(document.dump(), "small.json");
  } catch (const InputError& error) {
    return error;
  }
  ADD_FAILURE() << "no error for " << document.dump();
  return InputError(ErrorKind::kIo, "", "");
}

}  // namespace

TEST(MarkerSet, BundledSetsLoadAndFitTheHumanoid) {
  const SkeletonTemplate humanoid = loadTemplate("humanoid");
  const MarkerSet cmu = loadMarkerSet("cmu41");
  const MarkerSet gait = loadMarkerSet("plugin-gait");
  EXPECT_EQ(cmu.name(), "cmu41");
  EXPECT_EQ(gait.name(), "plugin-gait");
  EXPECT_EQ(cmu.templateName(), "humanoid");
  EXPECT_EQ(gait.templateName(), "humanoid");
  EXPECT_EQ(cmu.size(), 41);
  EXPECT_EQ(gait.size(), 39);
  std::string why;
  EXPECT_TRUE(cmu.isCompatible(humanoid, &why)) << why;
  EXPECT_TRUE(gait.isCompatible(humanoid, &why)) << why;
  EXPECT_EQ(labelsOf(gait), std::set<std::string>(kPluginGaitLabels.begin(),
                                                  kPluginGaitLabels.end()));
  // The CMU set is the trial 01_01's labels without its extra RBAC-1.
  std::set<std::string> cmuLabels(k0101.begin(), k0101.end());
  cmuLabels.erase("RBAC-1");
  EXPECT_EQ(labelsOf(cmu), cmuLabels);
  // OpenSim's gait2354 set: the walking trial's 41 labels and the static trial's 8 medial and
  // lateral knee and ankle markers, which are optional.
  const MarkerSet opensim = loadMarkerSet("opensim-gait2354");
  EXPECT_EQ(opensim.size(), 49);
  EXPECT_TRUE(opensim.isCompatible(humanoid, &why)) << why;
  int optional = 0;
  for (const auto& entry : opensim.entries()) {
    const bool epicondyle = entry.label.find(".Knee.") != std::string::npos ||
                            entry.label.find(".Ankle.") != std::string::npos;
    EXPECT_EQ(entry.optional, epicondyle) << entry.label;
    optional += entry.optional;
  }
  EXPECT_EQ(optional, 8);
  EXPECT_EQ(bundledMarkerSetNames(),
            (std::vector<std::string>{"cmu41", "opensim-gait2354", "plugin-gait"}));
  for (const MarkerSet* set : {&cmu, &gait, &opensim}) {
    for (const auto& entry : set->entries()) {
      EXPECT_TRUE(entry.localPosition.has_value()) << entry.label;
      EXPECT_FALSE(entry.description.empty()) << entry.label;
    }
  }
}

TEST(MarkerSet, PluginGaitSegmentsWeightsAndNoisyClass) {
  const MarkerSet gait = loadMarkerSet("plugin-gait");
  const std::map<std::string, std::string> segment = {
      {"LFHD", "Head"},         {"RBHD", "Head"},          {"C7", "Spine1"},
      {"T10", "Spine1"},        {"CLAV", "Spine1"},        {"STRN", "Spine1"},
      {"RBAK", "Spine1"},       {"LSHO", "LeftShoulder"},  {"RSHO", "RightShoulder"},
      {"LUPA", "LeftArm"},      {"LELB", "LeftArm"},       {"RELB", "RightArm"},
      {"LFRM", "LeftForeArm"},  {"LWRA", "LeftForeArm"},   {"RWRB", "RightForeArm"},
      {"LFIN", "LeftHand"},     {"RFIN", "RightHand"},     {"LASI", "Hips"},
      {"RASI", "Hips"},         {"LPSI", "Hips"},          {"RPSI", "Hips"},
      {"LTHI", "LeftUpLeg"},    {"LKNE", "LeftUpLeg"},     {"RKNE", "RightUpLeg"},
      {"LTIB", "LeftLeg"},      {"LANK", "LeftLeg"},       {"RANK", "RightLeg"},
      {"LHEE", "LeftFoot"},     {"LTOE", "LeftFoot"},      {"RTOE", "RightFoot"}};
  for (const auto& [label, name] : segment) {
    const int i = gait.find(label);
    ASSERT_GE(i, 0) << label;
    EXPECT_EQ(gait.entries()[i].segment, name) << label;
  }
  const std::set<std::string> overJoints = {"LSHO", "RSHO", "LELB", "RELB",
                                            "LKNE", "RKNE", "LANK", "RANK"};
  const std::set<std::string> softTissue = {"LTHI", "RTHI", "LTIB", "RTIB", "LUPA",
                                            "RUPA", "LFRM", "RFRM", "RBAK"};
  for (const auto& entry : gait.entries()) {
    // The scapula marker slides with the arm: weighted down like cmu41's RBAC.
    const bool lowWeight = overJoints.count(entry.label) > 0 || entry.label == "RBAK";
    EXPECT_EQ(entry.weight, lowWeight ? 0.5 : 1.0) << entry.label;
    EXPECT_EQ(entry.noisy, softTissue.count(entry.label) > 0) << entry.label;
  }
}

TEST(MarkerSet, NominalPositionsMirrorAndSitNearTheirBones) {
  const SkeletonTemplate humanoid = loadTemplate("humanoid");
  for (const std::string name : {"cmu41", "plugin-gait", "opensim-gait2354"}) {
    const MarkerSet set = loadMarkerSet(name);
    for (const auto& entry : set.entries()) {
      // Left markers have a right twin on the mirror segment at the mirrored place, except the
      // upper and lower arm markers, which Plug-in Gait places asymmetrically on purpose.
      if (entry.label[0] == 'L') {
        std::string twinLabel = entry.label;
        twinLabel[0] = 'R';
        const int twin = set.find(twinLabel);
        ASSERT_GE(twin, 0) << name << " " << entry.label;
        const MarkerSetEntry& right = set.entries()[twin];
        const Articulation& a = humanoid.articulation(humanoid.find(entry.segment));
        EXPECT_EQ(a.symmetricWith.empty() ? a.name : a.symmetricWith, right.segment)
            << entry.label;
        const Eigen::Vector3d mirrored = Eigen::Vector3d(-1, 1, 1).cwiseProduct(
            *entry.localPosition);
        const bool asymmetric =
            name == "plugin-gait" && (entry.label == "LUPA" || entry.label == "LFRM");
        if (asymmetric) {
          EXPECT_GT((mirrored - *right.localPosition).norm(), 10.0) << entry.label;
        } else {
          EXPECT_LT((mirrored - *right.localPosition).norm(), 1e-9) << entry.label;
        }
        // (A medial marker of the left leg or forearm sits toward the midline of the limb.)
        if (entry.label.find(".Med") == std::string::npos) {
          EXPECT_GE(entry.localPosition->x(), 0.0) << entry.label << " is on the actor's left";
        }
      }
      // Within a hand's breadth of the segment's bones (joint to each child joint or end site).
      const int segment = humanoid.find(entry.segment);
      const Articulation& a = humanoid.articulation(segment);
      std::vector<Eigen::Vector3d> ends;
      for (int child : humanoid.children(segment)) {
        ends.push_back(humanoid.articulation(child).restTranslation);
      }
      if (a.endSite) ends.push_back(*a.endSite);
      ASSERT_FALSE(ends.empty());
      double nearest = std::numeric_limits<double>::infinity();
      for (const Eigen::Vector3d& end : ends) {
        const double t = std::clamp(entry.localPosition->dot(end) / end.squaredNorm(), 0.0, 1.0);
        nearest = std::min(nearest, (*entry.localPosition - t * end).norm());
      }
      EXPECT_LT(nearest, 150.0) << name << " " << entry.label;
      EXPECT_GT(nearest, 10.0) << name << " " << entry.label << " is inside the bone";
    }
  }
}

TEST(MarkerSet, MarkerSetRoundTrip) {
  const MarkerSet gait = loadMarkerSet("plugin-gait");
  const MarkerSet copy = parseMarkerSet(markerSetToJson(gait), "copy.json");
  EXPECT_EQ(copy.name(), gait.name());
  EXPECT_EQ(copy.templateName(), gait.templateName());
  EXPECT_EQ(copy.description(), gait.description());
  ASSERT_EQ(copy.size(), gait.size());
  for (int i = 0; i < gait.size(); ++i) {
    const auto& a = gait.entries()[i];
    const auto& b = copy.entries()[i];
    EXPECT_EQ(a.label, b.label);
    EXPECT_EQ(a.segment, b.segment);
    EXPECT_EQ(a.weight, b.weight);
    EXPECT_EQ(a.noisy, b.noisy);
    EXPECT_TRUE(a.localPosition == b.localPosition) << a.label;
    EXPECT_EQ(a.description, b.description);
  }
  EXPECT_EQ(copy.derivedPoints(), gait.derivedPoints());
  EXPECT_EQ(gait.derivedPoints().size(), 76u);
  // A set without derived points writes none.
  EXPECT_EQ(markerSetToJson(loadMarkerSet("cmu41")).find("derivedPoints"), std::string::npos);
}

TEST(MarkerSet, ValidationErrors) {
  struct Case {
    std::string what;
    std::function<void(Json&)> change;
    std::string message;
    ErrorKind kind = ErrorKind::kInvalid;
  };
  const std::vector<Case> cases = {
      {"duplicate label", [](Json& d) { d["markers"][2]["label"] = "LKNE"; },
       "markers[2] \"LKNE\": duplicate label (also markers[0] \"LKNE\")"},
      {"duplicate label ignoring case", [](Json& d) { d["markers"][2]["label"] = "lthi"; },
       "markers[2] \"lthi\": duplicate label (also markers[1] \"LTHI\")"},
      {"negative weight", [](Json& d) { d["markers"][1]["weight"] = -0.5; },
       "markers[1] \"LTHI\": \"weight\" must not be negative"},
      {"weight as string", [](Json& d) { d["markers"][1]["weight"] = "1"; },
       "markers[1] \"LTHI\": \"weight\" must be a number, not a string"},
      {"missing segment", [](Json& d) { d["markers"][2].erase("segment"); },
       "markers[2] \"LANK\": missing field \"segment\""},
      {"missing label", [](Json& d) { d["markers"][2].erase("label"); },
       "markers[2]: missing field \"label\""},
      {"empty label", [](Json& d) { d["markers"][2]["label"] = ""; },
       "markers[2]: \"label\" must not be empty"},
      {"label with subject", [](Json& d) { d["markers"][2]["label"] = "Daniel:LANK"; },
       "markers[2] \"Daniel:LANK\": marker \"Daniel:LANK\": label must not contain ':'"},
      {"label like an unlabelled point", [](Json& d) { d["markers"][2]["label"] = "*3"; },
       "label looks like an unlabelled point"},
      {"position of 2", [](Json& d) { d["markers"][0]["position"] = {1, 2}; },
       "markers[0] \"LKNE\": \"position\" must be an array of 3 numbers"},
      {"noisy as number", [](Json& d) { d["markers"][0]["noisy"] = 0; },
       "markers[0] \"LKNE\": \"noisy\" must be true or false, not a number"},
      {"unknown field", [](Json& d) { d["markers"][0]["wieght"] = 1; },
       "markers[0] \"LKNE\": unknown field \"wieght\""},
      {"marker not an object", [](Json& d) { d["markers"][0] = "LKNE"; },
       "markers[0]: must be an object, not a string"},
      {"no markers", [](Json& d) { d["markers"] = Json::array(); }, "\"markers\" is empty"},
      {"missing name", [](Json& d) { d.erase("name"); }, "missing field \"name\""},
      {"newer version", [](Json& d) { d["version"] = 3; },
       "skelfit-markerset version 3 was written by a newer SkelFit", ErrorKind::kVersion},
      {"wrong format", [](Json& d) { d["format"] = "skelfit-template"; },
       "\"format\" is \"skelfit-template\", expected \"skelfit-markerset\""},
      {"other units", [](Json& d) { d["units"] = "cm"; }, "only \"mm\" is supported",
       ErrorKind::kUnsupported},
      {"derived points not an array", [](Json& d) { d["derivedPoints"] = "PELO"; },
       "\"derivedPoints\" must be an array, not a string"},
      {"derived point not a string", [](Json& d) { d["derivedPoints"] = {"PELO", 3}; },
       "derivedPoints[1]: \"derived point\" must be a string, not a number"},
      {"derived point that is a marker", [](Json& d) { d["derivedPoints"] = {"PELO", "lknE"}; },
       "derivedPoints[1]: derived point \"lknE\": is also a marker of the set"},
      {"derived point twice", [](Json& d) { d["derivedPoints"] = {"PELO", "pelo"}; },
       "derivedPoints[1]: derived point \"pelo\": duplicate label"},
      {"derived point with a subject", [](Json& d) { d["derivedPoints"] = {"Daniel:PELO"}; },
       "derivedPoints[0]: derived point \"Daniel:PELO\": label must not contain ':'"},
      {"derived point like an unlabelled point", [](Json& d) { d["derivedPoints"] = {"*7"}; },
       "derivedPoints[0]: derived point \"*7\": label looks like an unlabelled point"},
  };
  for (const Case& c : cases) {
    Json document = smallSet();
    c.change(document);
    const InputError error = parseError(document);
    EXPECT_EQ(error.kind(), c.kind) << c.what;
    EXPECT_EQ(error.file(), "small.json") << c.what;
    EXPECT_NE(error.problem().find(c.message), std::string::npos)
        << c.what << ": got \"" << error.problem() << "\"";
  }
  // An unknown bundled name lists the bundled sets.
  try {
    loadMarkerSet("plugin-giat");
    FAIL() << "no error";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("(bundled: cmu41, opensim-gait2354, plugin-gait"), std::string::npos)
        << error.what();
  }
}

TEST(MarkerSet, AddEntryFindAndLabelHelpers) {
  MarkerSet set;
  set.addEntry(entry("LFHD", "Head"));
  set.addEntry(entry("lfhd2", "Head"));
  EXPECT_THROW(set.addEntry(entry("LFHD", "Head")), InputError);
  EXPECT_THROW(set.addEntry(entry("Lfhd", "Head")), InputError);
  EXPECT_THROW(set.addEntry(entry("", "Head")), InputError);
  EXPECT_THROW(set.addEntry(entry("RFHD", "")), InputError);
  EXPECT_THROW(set.addEntry(entry("RFHD", "Head", -1.0)), InputError);
  EXPECT_THROW(set.addEntry(entry("RFHD", "Head", std::nan(""))), InputError);
  EXPECT_EQ(set.size(), 2);

  EXPECT_EQ(set.find("LFHD"), 0);
  EXPECT_EQ(set.find("lfhd"), 0);
  EXPECT_EQ(set.find("LFHD2"), 1);
  EXPECT_EQ(set.find("RFHD"), -1);
  // Exact matches win over case-insensitive ones.
  MarkerSet cased;
  cased.addEntry(entry("Probe1", "Hips"));
  EXPECT_EQ(cased.find("PROBE1"), 0);

  EXPECT_EQ(MarkerSet::stripSubject("Daniel:LFHD"), "LFHD");
  EXPECT_EQ(MarkerSet::stripSubject("LFHD"), "LFHD");
  EXPECT_EQ(MarkerSet::stripSubject("Lab:Daniel:LFHD"), "LFHD");
  EXPECT_EQ(MarkerSet::stripSubject("Daniel:LFHD   "), "LFHD");
  EXPECT_EQ(MarkerSet::stripSubject("Daniel:"), "");

  EXPECT_TRUE(MarkerSet::isUnlabelled(""));
  EXPECT_TRUE(MarkerSet::isUnlabelled("   "));
  EXPECT_TRUE(MarkerSet::isUnlabelled("*0"));
  EXPECT_TRUE(MarkerSet::isUnlabelled("*12"));
  EXPECT_TRUE(MarkerSet::isUnlabelled("*115 "));
  EXPECT_FALSE(MarkerSet::isUnlabelled("*"));
  EXPECT_FALSE(MarkerSet::isUnlabelled("*A"));
  EXPECT_FALSE(MarkerSet::isUnlabelled("LFHD"));
  EXPECT_FALSE(MarkerSet::isUnlabelled("RBAC-1"));
}

TEST(MarkerSet, DerivedPointsAreNeitherMatchedNorUnknown) {
  MarkerSet set;
  set.addEntry(entry("LKNE", "LeftUpLeg"));
  set.addDerivedPoint("LFEO");
  EXPECT_THROW(set.addDerivedPoint("lfeo"), InputError);
  EXPECT_THROW(set.addDerivedPoint("LKNE"), InputError);
  EXPECT_THROW(set.addDerivedPoint(" LFEA"), InputError);
  EXPECT_THROW(set.addEntry(entry("Lfeo", "LeftUpLeg")), InputError);
  EXPECT_EQ(set.derivedPoints(), std::vector<std::string>{"LFEO"});
  EXPECT_TRUE(set.isDerivedPoint("LFEO"));
  EXPECT_TRUE(set.isDerivedPoint("Daniel:lfeo"));
  EXPECT_FALSE(set.isDerivedPoint("LKNE"));
  EXPECT_EQ(set.find("LFEO"), -1);

  // Derived points of the subject are listed as derived; another subject's are unknown, as its
  // markers are.
  const std::vector<std::string> labels = {"Daniel:LKNE", "Daniel:LFEO", "Viktor:LFEO", "LFEA",
                                           "*3"};
  const MarkerMatch match = set.match(labels);
  expectConsistent(set, labels, match);
  EXPECT_EQ(match.derived, std::vector<int>{1});
  EXPECT_EQ(match.unknown, (std::vector<int>{2, 3}));
  EXPECT_EQ(match.unlabelled, std::vector<int>{4});
  EXPECT_EQ(match.matchedCount(), 1);
}

TEST(MarkerSet, MatchCmu0101KeepsTheExtraRbac1) {
  const MarkerSet cmu = loadMarkerSet("cmu41");
  const MarkerMatch match = cmu.match(k0101);
  expectConsistent(cmu, k0101, match);
  EXPECT_EQ(match.subject, "");
  EXPECT_EQ(match.matchedCount(), 41);
  EXPECT_TRUE(match.absent.empty());
  EXPECT_TRUE(match.unlabelled.empty());
  EXPECT_EQ(labelsAt(k0101, match.unknown), std::vector<std::string>{"RBAC-1"});
  EXPECT_EQ(match.entryOfMarker[0], cmu.find("LBWT"));
  EXPECT_EQ(match.entryOfMarker.back(), -1);
}

TEST(MarkerSet, MatchCmuTrialsWithSubjectPrefixes) {
  const MarkerSet cmu = loadMarkerSet("cmu41");
  const MarkerMatch match = cmu.match(k8502);
  expectConsistent(cmu, k8502, match);
  EXPECT_EQ(match.subject, "Male");
  EXPECT_EQ(match.matchedCount(), 41);
  EXPECT_TRUE(match.unknown.empty());
  EXPECT_TRUE(match.absent.empty());
  EXPECT_EQ(match.entryOfMarker[0], cmu.find("LFWT"));
}

TEST(MarkerSet, MatchHdm05WithUnlabelledPoints) {
  const MarkerSet cmu = loadMarkerSet("cmu41");
  const MarkerMatch match = cmu.match(kHdm05);
  expectConsistent(cmu, kHdm05, match);
  EXPECT_EQ(match.subject, "Bastian");
  EXPECT_EQ(match.matchedCount(), 41);
  EXPECT_EQ(labelsAt(kHdm05, match.unlabelled), (std::vector<std::string>{"*0", "*1", "*2"}));
  EXPECT_TRUE(match.unknown.empty());
  EXPECT_TRUE(match.absent.empty());
}

TEST(MarkerSet, MatchPluginGaitTrials) {
  const MarkerSet gait = loadMarkerSet("plugin-gait");
  // Tennis serve: one subject, prefixed, all 39 markers.
  MarkerMatch match = gait.match(kTennisServe);
  expectConsistent(gait, kTennisServe, match);
  EXPECT_EQ(match.subject, "Derrick");
  EXPECT_EQ(match.matchedCount(), 39);
  EXPECT_TRUE(match.unknown.empty() && match.absent.empty() && match.unlabelled.empty());

  // Static trial: 39 markers, then Nexus's segment axes (the set's derived points: origin,
  // anterior, lateral and proximal points of its 19 segments), unlabelled points and model
  // outputs (unknown to the set: the file's POINT groups say what they are).
  match = gait.match(kPigStatic);
  expectConsistent(gait, kPigStatic, match);
  EXPECT_EQ(match.subject, "");
  EXPECT_EQ(match.matchedCount(), 39);
  for (int i = 0; i < 39; ++i) EXPECT_EQ(match.entryOfMarker[i], gait.find(kPigStatic[i]));
  ASSERT_EQ(match.derived.size(), 19u * 4u);
  for (size_t i = 0; i < match.derived.size(); ++i) EXPECT_EQ(match.derived[i], 39 + int(i));
  EXPECT_EQ(kPigStatic[match.derived.front()], "PELO");
  EXPECT_EQ(kPigStatic[match.derived.back()], "RHNP");
  EXPECT_EQ(match.unlabelled.size(), 38u);
  EXPECT_EQ(match.unknown.size(), 26u);
  EXPECT_EQ(kPigStatic[match.unknown.front()], "LHipAngles");
  EXPECT_EQ(kPigStatic[match.unknown.back()], "LHeadAngles");

  // Movement trial: the markers are in another order (LFHD after the model outputs).
  match = gait.match(kPigMovement);
  expectConsistent(gait, kPigMovement, match);
  EXPECT_EQ(match.matchedCount(), 39);
  EXPECT_TRUE(match.absent.empty());
  EXPECT_EQ(match.unlabelled.size(), 42u);
  const int lfhd = gait.find("LFHD");
  const auto at = std::find(match.entryOfMarker.begin(), match.entryOfMarker.end(), lfhd);
  ASSERT_NE(at, match.entryOfMarker.end());
  EXPECT_EQ(kPigMovement[at - match.entryOfMarker.begin()], "LFHD");
}

TEST(MarkerSet, MatchTwoSubjectsFirstPrefixWins) {
  const MarkerSet gait = loadMarkerSet("plugin-gait");
  MarkerMatch match = gait.match(kTennisTwoPlayers);
  expectConsistent(gait, kTennisTwoPlayers, match);
  EXPECT_EQ(match.subject, "Derrick");
  EXPECT_EQ(match.matchedCount(), 39);
  ASSERT_EQ(match.unknown.size(), 39u);
  for (const std::string& label : labelsAt(kTennisTwoPlayers, match.unknown)) {
    EXPECT_EQ(label.rfind("Viktor:", 0), 0u) << label;
  }
  for (int i = 0; i < 39; ++i) EXPECT_GE(match.entryOfMarker[i], 0);

  // The other order: Viktor first wins, even where Derrick's markers come later in the file.
  std::vector<std::string> reversed(kTennisTwoPlayers.rbegin(), kTennisTwoPlayers.rend());
  match = gait.match(reversed);
  expectConsistent(gait, reversed, match);
  EXPECT_EQ(match.subject, "Viktor");
  for (const std::string& label : labelsAt(reversed, match.unknown)) {
    EXPECT_EQ(label.rfind("Derrick:", 0), 0u) << label;
  }

  // Without prefixes, a repeated label: the first one wins, the next is unknown.
  const std::vector<std::string> repeated = {"LKNE", "LANK", "LKNE  ", "*3"};
  match = gait.match(repeated);
  expectConsistent(gait, repeated, match);
  EXPECT_EQ(match.entryOfMarker[0], gait.find("LKNE"));
  EXPECT_EQ(match.entryOfMarker[2], -1);
  EXPECT_EQ(match.unknown, std::vector<int>{2});
  EXPECT_EQ(match.unlabelled, std::vector<int>{3});
  EXPECT_EQ(match.absent.size(), 37u);
}

TEST(MarkerSet, MatchAnotherMarkerSetListsAbsentEntries) {
  const MarkerSet cmu = loadMarkerSet("cmu41");
  const MarkerMatch match = cmu.match(kViconFreeform);
  expectConsistent(cmu, kViconFreeform, match);
  EXPECT_EQ(match.subject, "Nick01");
  // Shared with cmu41: head, spine, UPA, ELB, waist, KNE, SHN, ANK, MT5, TOE.
  const std::set<std::string> absent = {"RBAC", "LSHO", "RSHO", "LFRM", "RFRM", "LWRA", "LWRB",
                                        "RWRA", "RWRB", "LFIN", "RFIN", "LTHI", "RTHI", "LHEE",
                                        "RHEE"};
  const std::vector<std::string> absentLabels = entryLabelsAt(cmu, match.absent);
  EXPECT_EQ(std::set<std::string>(absentLabels.begin(), absentLabels.end()), absent);
  EXPECT_EQ(match.matchedCount(), 41 - static_cast<int>(absent.size()));
  const std::vector<std::string> unknown = labelsAt(kViconFreeform, match.unknown);
  EXPECT_NE(std::find(unknown.begin(), unknown.end(), "Nick01:ARIEL"), unknown.end());
  EXPECT_NE(std::find(unknown.begin(), unknown.end(), "Nick01:LHEL"), unknown.end());
}

TEST(MarkerSet, IsCompatibleAndAttach) {
  SkeletonTemplate humanoid = loadTemplate("humanoid");
  const MarkerSet gait = loadMarkerSet("plugin-gait");
  // Markers already on the template are replaced.
  MarkerAttachment old;
  old.label = "OLD";
  humanoid.articulation(humanoid.find("Head")).markers.push_back(old);
  attachMarkerSet(gait, &humanoid);
  std::string why;
  EXPECT_TRUE(humanoid.isValid(&why)) << why;
  EXPECT_EQ(humanoid.segmentOfMarker("OLD"), -1);
  size_t total = 0;
  for (const Articulation& a : humanoid.articulations()) total += a.markers.size();
  EXPECT_EQ(total, 39u);
  const int thigh = humanoid.find("LeftUpLeg");
  EXPECT_EQ(humanoid.segmentOfMarker("LKNE"), thigh);
  EXPECT_EQ(humanoid.segmentOfMarker("LTHI"), thigh);
  for (const MarkerAttachment& m : humanoid.articulation(thigh).markers) {
    const MarkerSetEntry& entry = gait.entries()[gait.find(m.label)];
    EXPECT_EQ(m.weight, entry.weight);
    EXPECT_EQ(m.noisy, entry.noisy);
    EXPECT_TRUE(m.localPosition == entry.localPosition);
  }
  // A set naming a segment the template lacks is refused and leaves the template alone.
  MarkerSet tail;
  tail.setName("tail");
  tail.addEntry(entry("LKNE", "LeftUpLeg"));
  tail.addEntry(entry("TAIL", "Tail"));
  EXPECT_FALSE(tail.isCompatible(humanoid, &why));
  EXPECT_NE(why.find("marker \"TAIL\" rides on segment \"Tail\""), std::string::npos) << why;
  EXPECT_FALSE(tail.isCompatible(humanoid, nullptr));
  EXPECT_THROW(attachMarkerSet(tail, &humanoid), InputError);
  EXPECT_EQ(humanoid.segmentOfMarker("LTHI"), thigh);
}

TEST(MarkerSet, BestBundledSetMatchesMostLabelsAndTiesGoToTheSmallerSet) {
  // Labels both cmu41 (41 entries) and plugin-gait (39) name: a tie, and the smaller set explains
  // the same markers with fewer absent ones; the subject prefix comes along.
  const std::vector<std::string> shared = {"Actor:LFHD", "Actor:RFHD", "Actor:C7", "Actor:LKNE",
                                           "*3"};
  std::optional<MarkerSetFit> best = bestBundledMarkerSet(shared);
  ASSERT_TRUE(best.has_value());
  EXPECT_EQ(best->name, "plugin-gait");
  EXPECT_EQ(best->matched, 4);
  EXPECT_EQ(best->entries, 39);
  EXPECT_EQ(best->subject, "Actor");
  // One label only cmu41 names breaks the tie its way.
  std::vector<std::string> cmu = shared;
  cmu.push_back("Actor:LFWT");
  best = bestBundledMarkerSet(cmu);
  ASSERT_TRUE(best.has_value());
  EXPECT_EQ(best->name, "cmu41");
  EXPECT_EQ(best->matched, 5);
  best = bestBundledMarkerSet({"L.Knee.Lat", "R.Knee.Lat", "LKNE"});
  ASSERT_TRUE(best.has_value());
  EXPECT_EQ(best->name, "opensim-gait2354");
  EXPECT_EQ(best->subject, "");
  EXPECT_FALSE(bestBundledMarkerSet({"Foo", "*1"}).has_value());
  EXPECT_FALSE(bestBundledMarkerSet({}).has_value());
  // Enough to be offered for the trial: three markers and a third of the labelled ones (the
  // unlabelled "*3" does not count).
  EXPECT_EQ(bestBundledMarkerSet(shared)->labelled, 4);
  EXPECT_TRUE(bestBundledMarkerSet(shared)->namesTheTrial());
  const std::vector<std::string> chair = {"Probe1", "Probe2", "Sternum", "ArmL1", "GloveL1"};
  best = bestBundledMarkerSet(chair);
  ASSERT_TRUE(best.has_value());
  EXPECT_EQ(best->name, "opensim-gait2354");
  EXPECT_EQ(best->matched, 1);
  EXPECT_FALSE(best->namesTheTrial());
  std::vector<std::string> many = shared;  // 4 of 13 labelled markers: under a third
  for (int i = 0; i < 9; ++i) many.push_back("Extra" + std::to_string(i));
  EXPECT_FALSE(bestBundledMarkerSet(many)->namesTheTrial());
  many.pop_back();  // 4 of 12: a third
  EXPECT_TRUE(bestBundledMarkerSet(many)->namesTheTrial());
}
