// Vicon subjects (.vsk, .vst): the expression evaluator, reading Nick01.vsk and Test.vsk (exact
// values from the files), segment names, the marker set converted to the humanoid template, the
// template, writing a fitted skeleton back (round trip to 0.01 mm) and hostile input.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <fstream>
#include <random>

#include "TestSupport.h"
#include "skelfit/core/Error.h"
#include "skelfit/core/Resources.h"
#include "skelfit/core/Vicon.h"

using namespace skelfit;
using namespace skelfit::test;

namespace {

const ViconSubject& nick01() {
  static const ViconSubject subject = readViconSubject(testDataFile("vicon/Nick01.vsk"));
  return subject;
}

const ViconSubject& pluginGait() {
  static const ViconSubject subject = readViconSubject(testDataFile("vicon/Test.vsk"));
  return subject;
}

const ViconSegment& segment(const ViconSubject& subject, const std::string& name) {
  const int index = subject.findSegment(name);
  EXPECT_GE(index, 0) << name;
  return subject.segments.at(index);
}

const ViconMarker& marker(const ViconSubject& subject, const std::string& label) {
  for (const ViconMarker& m : subject.markers) {
    if (m.label == label) return m;
  }
  ADD_FAILURE() << label;
  return subject.markers.at(0);
}

double lookupNone(const std::string& name) {
  throw InputError(ErrorKind::kInvalid, "", "undefined parameter \"" + name + "\"");
}

/// The message of the InputError a call throws ("" when none).
template <class Call>
std::string errorOf(Call&& call) {
  try {
    call();
  } catch (const InputError& error) {
    return error.what();
  }
  return "";
}

std::string wrap(const std::string& parameters, const std::string& skeleton,
                 const std::string& markers = "") {
  return "<?xml version=\"1.0\"?>\n<KinematicModel>\n<Parameters>\n" + parameters +
         "</Parameters>\n<Skeleton>\n" + skeleton + "</Skeleton>\n<MarkerSet><Markers>\n" +
         markers + "</Markers></MarkerSet>\n</KinematicModel>\n";
}

const std::string kLegSkeleton =
    "<Segment NAME=\"Hips\" POSITION=\"0 0 0\" ORIENTATION=\"0 0 0\">\n"
    "<JointFree/>\n"
    "<Segment NAME=\"LeftUpLeg\" POSITION=\"HipWidth 0 0\" ORIENTATION=\"0 0 0\">\n"
    "<JointBall/>\n"
    "</Segment>\n"
    "</Segment>\n";

}  // namespace

// --- Expressions ---------------------------------------------------------------------------------

TEST(ViconExpression, EvaluatesSumsProductsSignsAndParentheses) {
  const std::map<std::string, double> values = {{"LeftLegLength", 877.0}, {"a", 2.0}, {"b", 5.0}};
  auto lookup = [&](const std::string& name) { return values.at(name); };
  // The StaticParameter expression of Test.vsk.
  EXPECT_DOUBLE_EQ(evaluateViconExpression("( 0.1288 * LeftLegLength ) - 48.56", lookup, "f", ""),
                   0.1288 * 877.0 - 48.56);
  EXPECT_DOUBLE_EQ(evaluateViconExpression("-a + 2*(b-3)", lookup, "f", ""), 2.0);
  EXPECT_DOUBLE_EQ(evaluateViconExpression("--a", lookup, "f", ""), 2.0);
  EXPECT_DOUBLE_EQ(evaluateViconExpression("b / a - 1e1", lookup, "f", ""), -7.5);
  EXPECT_DOUBLE_EQ(evaluateViconExpression("-0", lookup, "f", ""), 0.0);
  EXPECT_DOUBLE_EQ(evaluateViconExpression("1.79769e+308", lookup, "f", ""), 1.79769e+308);
}

TEST(ViconExpression, SyntaxErrorsNameTheFileThePlaceAndTheText) {
  EXPECT_EQ(errorOf([] { evaluateViconExpression("1 +", lookupNone, "s.vsk", "line 4: X"); }),
            "s.vsk: line 4: X: expression ends early in \"1 +\"");
  EXPECT_EQ(errorOf([] { evaluateViconExpression("(1 + 2", lookupNone, "s.vsk", "line 4"); }),
            "s.vsk: line 4: missing ')' in \"(1 + 2\"");
  EXPECT_EQ(errorOf([] { evaluateViconExpression("1 $ 2", lookupNone, "s.vsk", "line 4"); }),
            "s.vsk: line 4: unexpected character '$' in \"1 $ 2\"");
  EXPECT_EQ(errorOf([] { evaluateViconExpression("1 / (2 - 2)", lookupNone, "s.vsk", "l"); }),
            "s.vsk: l: division by zero in \"1 / (2 - 2)\"");
  EXPECT_EQ(errorOf([] { evaluateViconExpression("2 3", lookupNone, "s.vsk", "l"); }),
            "s.vsk: l: unexpected '3' in \"2 3\"");
  EXPECT_EQ(errorOf([] { evaluateViconExpression("12abc", lookupNone, "s.vsk", "l"); }),
            "s.vsk: l: bad number \"12a\" in \"12abc\"");
  EXPECT_EQ(errorOf([] { evaluateViconExpression("1e999", lookupNone, "s.vsk", "l"); }),
            "s.vsk: l: bad number \"1e999\" in \"1e999\"");
  EXPECT_EQ(errorOf([] { evaluateViconExpression(std::string(100, '(') + "1" +
                                                     std::string(100, ')'),
                                                 lookupNone, "s.vsk", "l"); })
                .substr(0, 38),
            "s.vsk: l: expression nested too deeply");
}

TEST(ViconExpression, VectorsSplitAtSpacesButNotAroundOperators) {
  EXPECT_EQ(splitViconVector("0 -UpperLegLength 0", 3, "f", ""),
            (std::vector<std::string>{"0", "-UpperLegLength", "0"}));
  EXPECT_EQ(splitViconVector("-FWT_Root_X Waist_Y RFWT_Root_Z", 3, "f", ""),
            (std::vector<std::string>{"-FWT_Root_X", "Waist_Y", "RFWT_Root_Z"}));
  EXPECT_EQ(splitViconVector("( a + b ) -c 2*d", 3, "f", ""),
            (std::vector<std::string>{"( a + b )", "-c", "2*d"}));
  EXPECT_EQ(splitViconVector("a - b c d", 3, "f", ""),
            (std::vector<std::string>{"a - b", "c", "d"}));
  EXPECT_EQ(errorOf([] { splitViconVector("0 - a 0", 3, "s.vsk", "line 9: POSITION"); }),
            "s.vsk: line 9: POSITION: expected 3 values, found 2 in \"0 - a 0\"");
}

// --- Reading the real files ----------------------------------------------------------------------

TEST(ViconReader, Nick01SkeletonAndMarkersHoldTheFilesValues) {
  const ViconSubject& subject = nick01();
  EXPECT_EQ(subject.segments.size(), 30u);
  EXPECT_EQ(subject.markers.size(), 53u);
  EXPECT_EQ(subject.sticks.size(), 73u);
  EXPECT_EQ(subject.segments[0].name, "Hips");
  EXPECT_EQ(subject.segments[0].joint, ViconJointType::kFree);
  EXPECT_EQ(subject.segments[0].mean.size(), 6u);
  EXPECT_EQ(subject.segments[0].covariance.size(), 36u);
  EXPECT_EQ(subject.segments[0].covariance[35], 100000000.0);
  const ViconSegment& leftUpLeg = segment(subject, "LeftUpLeg");
  EXPECT_EQ(leftUpLeg.position, Eigen::Vector3d(116.705, 0, 0));  // HipWidth
  EXPECT_EQ(leftUpLeg.joint, ViconJointType::kBall);
  EXPECT_EQ(leftUpLeg.axes.size(), 3u);
  const ViconSegment& rightLeg = segment(subject, "RightLeg");
  EXPECT_EQ(rightLeg.position, Eigen::Vector3d(0, -429.072, 0));  // -UpperLegLength
  EXPECT_EQ(rightLeg.joint, ViconJointType::kHinge);
  EXPECT_EQ(rightLeg.axes.at(0), Eigen::Vector3d(1, 0, 0));
  EXPECT_EQ(rightLeg.line, 194);
  EXPECT_EQ(subject.segments[rightLeg.parent].name, "RightUpLeg");
  EXPECT_EQ(segment(subject, "LeftFoot").position, Eigen::Vector3d(0, -388.764, 0));
  EXPECT_EQ(segment(subject, "LeftFoot").orientation, Eigen::Vector3d(0.261799, 0, 0));
  EXPECT_EQ(segment(subject, "LeftShoulder").orientation, Eigen::Vector3d(0, 0, -1.5708));
  EXPECT_EQ(segment(subject, "LeftForeArm").position, Eigen::Vector3d(0, 265.116, 0));
  EXPECT_EQ(segment(subject, "L_Toe_End").joint, ViconJointType::kDummy);
  EXPECT_EQ(segment(subject, "L_Wrist_End").joint, ViconJointType::kBall);
  const ViconMarker& lkne = marker(subject, "LKNE");
  EXPECT_EQ(lkne.segment, "LeftUpLeg");
  EXPECT_EQ(lkne.position, Eigen::Vector3d(58.0227, -420.533, 41.5222));
  EXPECT_FALSE(lkne.optional);
  EXPECT_EQ(lkne.line, 304);
  EXPECT_EQ(marker(subject, "RTOE").position, Eigen::Vector3d(-0.252859, 7.10251, 43.4747));
  EXPECT_EQ(subject.sticks.front().marker1, "LFWT");
  EXPECT_EQ(subject.sticks.front().marker2, "LBWT");
  EXPECT_DOUBLE_EQ(subject.parameters.value("UpperArmLength", ""), 265.116);
}

TEST(ViconReader, PluginGaitSubjectUsesJointPrePositionsTargetsAndExpressions) {
  const ViconSubject& subject = pluginGait();
  EXPECT_EQ(subject.segments.size(), 22u);
  EXPECT_EQ(subject.markers.size(), 39u);
  EXPECT_EQ(subject.sticks.size(), 54u);
  EXPECT_DOUBLE_EQ(subject.parameters.value("LeftAsisTrocanterDistance", ""),
                   0.1288 * 877.0 - 48.56);
  EXPECT_EQ(segment(subject, "Root").orientation, Eigen::Vector3d(-0.0, 2.221441, 2.221441));
  EXPECT_EQ(segment(subject, "L_Femur").position, Eigen::Vector3d(123.81272125244141, 0, 0));
  EXPECT_EQ(segment(subject, "R_Tibia").position, Eigen::Vector3d(0, -427.69656372070312, 0));
  const ViconSegment& elbow = segment(subject, "L_Elbow");
  EXPECT_EQ(elbow.joint, ViconJointType::kHardySpicer);
  ASSERT_EQ(elbow.axes.size(), 2u);
  EXPECT_EQ(elbow.axes[1], Eigen::Vector3d(0, 1, 0));
  EXPECT_EQ(elbow.orientation, Eigen::Vector3d(1.57, 0, 0));
  EXPECT_EQ(segment(subject, "L_Wrist").axes.at(0), Eigen::Vector3d(0, 0, 1));
  EXPECT_EQ(segment(subject, "L_Toe").joint, ViconJointType::kDummy);
  const ViconMarker& lfhd = marker(subject, "LFHD");
  EXPECT_EQ(lfhd.segment, "Head");
  EXPECT_EQ(lfhd.position,
            Eigen::Vector3d(45.175941467285156, 136.20779418945312, 151.55781555175781));
  EXPECT_EQ(marker(subject, "RASI").position,
            Eigen::Vector3d(-153.25460815429687, 74.610702514648438, 77.469841003417969));
  EXPECT_EQ(marker(subject, "LWRB").position,
            Eigen::Vector3d(0, 227.62712097167969, -31.906095504760742));
  EXPECT_TRUE(marker(subject, "LUPA").optional);
  EXPECT_FALSE(marker(subject, "LELB").optional);
}

TEST(ViconNames, UsualVariantsMapToTheHumanoidsNames) {
  const std::map<std::string, std::string> expected = {
      {"Root", "Hips"},          {"Pelvis", "Hips"},           {"LowerBack", "Spine1"},
      {"Thorax", "Spine1"},      {"L_Femur", "LeftUpLeg"},     {"R_Tibia", "RightLeg"},
      {"L_Foot", "LeftFoot"},    {"LeftToe", "LeftToeBase"},   {"R_Toe", "RightToeBase"},
      {"L_Collar", "LeftShoulder"}, {"R_Humerus", "RightArm"}, {"L_Elbow", "LeftForeArm"},
      {"R_Wrist", "RightHand"},  {"LeftUpLeg", "LeftUpLeg"},   {"RThigh", "RightUpLeg"},
      {"L_Toe_End", "L_Toe_End"}, {"LeftHandThumb", "LeftHandThumb"}, {"Spine", "Spine"}};
  for (const auto& [vicon, humanoid] : expected) {
    EXPECT_EQ(canonicalSegmentName(vicon), humanoid) << vicon;
  }
}

// --- Marker sets ---------------------------------------------------------------------------------

TEST(ViconMarkerSet, Nick01OnTheHumanoidKeepsLabelsAndPlacementButNotTheCalibratedLengths) {
  const SkeletonTemplate humanoid = loadTemplate("humanoid");
  const MarkerSet set = viconMarkerSet(nick01(), humanoid);
  ASSERT_EQ(set.size(), 53);
  std::string why;
  EXPECT_TRUE(set.isCompatible(humanoid, &why)) << why;
  const MarkerSetEntry& lkne = set.entries()[set.find("LKNE")];
  EXPECT_EQ(lkne.segment, "LeftUpLeg");
  // Along the thigh (-Y, 429.072 mm in the VSK, 420 mm in the humanoid) the position is scaled to
  // the humanoid's thigh; across it, kept.
  EXPECT_NEAR(lkne.localPosition->x(), 58.0227, 1e-9);
  EXPECT_NEAR(lkne.localPosition->y(), -420.533 * 420.0 / 429.072, 1e-9);
  EXPECT_NEAR(lkne.localPosition->z(), 41.5222, 1e-9);
  EXPECT_EQ(lkne.weight, 0.5);
  EXPECT_TRUE(lkne.landmark);
  const MarkerSetEntry& lshn = set.entries()[set.find("LSHN")];
  EXPECT_EQ(lshn.segment, "LeftLeg");
  EXPECT_TRUE(lshn.noisy);
  EXPECT_FALSE(lshn.landmark);
  EXPECT_NEAR(lshn.localPosition->y(), -179.824 * 410.0 / 388.764, 1e-9);
  EXPECT_EQ(set.entries()[set.find("LTOE")].segment, "LeftToeBase");
  EXPECT_EQ(set.entries()[set.find("C7")].segment, "Spine1");
  EXPECT_EQ(set.entries()[set.find("LUPA")].noisy, true);
  // The left elbow marker: the VSK's upper arm runs along its segment's Y, turned -90 degrees
  // about Z (to the actor's left, +X); the humanoid's runs along +X, 290 mm.
  const MarkerSetEntry& lelb = set.entries()[set.find("LELB")];
  EXPECT_EQ(lelb.segment, "LeftArm");
  EXPECT_NEAR(lelb.localPosition->x(), 265.65 * 290.0 / 265.116, 1e-3);
  EXPECT_NEAR(lelb.localPosition->y(), 8.76882, 1e-3);
  EXPECT_NEAR(lelb.localPosition->z(), -6.69099, 1e-3);
  // Head and toe markers: their segments end in end sites (Head_End at 115 mm, L_Toe_End at
  // 75 mm: constants, not calibrated lengths), so nothing is scaled; the humanoid's Head and toe
  // frames are the model axes, as the VSK's Head and LeftToe (the foot's 15 degree pitch undone
  // by the toe's) are.
  const MarkerSetEntry& ariel = set.entries()[set.find("ARIEL")];
  EXPECT_EQ(ariel.segment, "Head");
  EXPECT_NEAR(ariel.localPosition->x(), -2.04344, 1e-9);
  EXPECT_NEAR(ariel.localPosition->y(), 225.923, 1e-9);
  EXPECT_NEAR(ariel.localPosition->z(), -40.7273, 1e-9);
  const MarkerSetEntry& ltoe = set.entries()[set.find("LTOE")];
  EXPECT_NEAR(ltoe.localPosition->x(), 1.16393, 1e-9);
  EXPECT_NEAR(ltoe.localPosition->y(), 15.991, 1e-9);
  EXPECT_NEAR(ltoe.localPosition->z(), 53.4657, 1e-9);
  // The front and back shoulder markers ride the scapula: weight 0.5, no landmark.
  for (const char* label : {"LFSH", "LBSH", "RFSH", "RBSH"}) {
    const MarkerSetEntry& shoulder = set.entries()[set.find(label)];
    EXPECT_EQ(shoulder.weight, 0.5) << label;
    EXPECT_TRUE(shoulder.noisy) << label;
    EXPECT_FALSE(shoulder.landmark) << label;
  }
  // The clavicle markers on a segment with one child (the shoulder joint): LFSH at (-29.644,
  // 188.781, 77.2663) on the VSK's 221.745 mm collar, which runs from the thorax's middle along
  // +X; on the humanoid's 161.8 mm clavicle, which runs to (150, 10, -60), the along component is
  // scaled and the rest turned with the bone.
  const MarkerSetEntry& lfsh = set.entries()[set.find("LFSH")];
  EXPECT_EQ(lfsh.segment, "LeftShoulder");
  {
    const Eigen::Vector3d bone(150, 10, -60);
    // In the model axes the collar's Y is +X and its X is -Y: LFSH is (188.781, 29.644,
    // 77.2663), of which (0, 29.644, 77.2663) is across the bone.
    const Eigen::Vector3d across(0, 29.644, 77.2663);
    const Eigen::Vector3d expected =
        188.781 * bone.norm() / 221.745 * bone.normalized() +
        Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitX(), bone).toRotationMatrix() *
            across;
    // (the file writes the collar's turn as 1.5708 rad, hence 1e-3 mm)
    EXPECT_LT((*lfsh.localPosition - expected).norm(), 1e-3) << lfsh.localPosition->transpose();
  }
  // Written and read back as JSON, nothing changes.
  const MarkerSet again = parseMarkerSet(markerSetToJson(set), "again.json");
  ASSERT_EQ(again.size(), set.size());
  for (int i = 0; i < set.size(); ++i) {
    EXPECT_EQ(again.entries()[i].localPosition, set.entries()[i].localPosition);
    EXPECT_EQ(again.entries()[i].landmark, set.entries()[i].landmark);
    EXPECT_EQ(again.entries()[i].noisy, set.entries()[i].noisy);
  }
}

TEST(ViconMarkerSet, OnItsOwnTemplateThePositionsAreTheFiles) {
  const SkeletonTemplate own = viconTemplate(nick01());
  const MarkerSet set = viconMarkerSet(nick01(), own);
  for (const ViconMarker& m : nick01().markers) {
    const MarkerSetEntry& entry = set.entries()[set.find(m.label)];
    EXPECT_EQ(entry.segment, canonicalSegmentName(m.segment));
    EXPECT_LT((*entry.localPosition - m.position).norm(), 1e-9) << m.label;
  }
}

TEST(ViconMarkerSet, PluginGaitStatusAndSegmentsOnTheHumanoid) {
  const MarkerSet set = viconMarkerSet(pluginGait(), loadTemplate("humanoid"));
  ASSERT_EQ(set.size(), 39);
  EXPECT_TRUE(set.entries()[set.find("LUPA")].optional);
  EXPECT_TRUE(set.entries()[set.find("RFRM")].optional);
  EXPECT_FALSE(set.entries()[set.find("LASI")].optional);
  EXPECT_EQ(set.entries()[set.find("LASI")].segment, "Hips");
  EXPECT_EQ(set.entries()[set.find("LFIN")].segment, "LeftHand");
  EXPECT_EQ(set.entries()[set.find("LWRA")].segment, "LeftForeArm");
  EXPECT_EQ(set.entries()[set.find("RTHI")].segment, "RightUpLeg");
  EXPECT_EQ(set.entries()[set.find("RBAK")].segment, "Spine1");
  EXPECT_EQ(set.entries()[set.find("RBAK")].weight, 0.5);
  // The optional flag survives the JSON format.
  const MarkerSet again = parseMarkerSet(markerSetToJson(set), "again.json");
  EXPECT_TRUE(again.entries()[again.find("LUPA")].optional);
  EXPECT_FALSE(again.entries()[again.find("LASI")].optional);
}

TEST(ViconMarkerSet, SegmentsWithoutAMatchAreAllNamed) {
  const SkeletonTemplate leg = parseTemplate(
      R"({"format": "skelfit-template", "version": 1, "name": "leg", "articulations": [
          {"name": "Hips", "parent": null, "offset": [0, 0, 0]},
          {"name": "LeftUpLeg", "parent": "Hips", "offset": [88, 0, 0]}]})",
      "leg.json");
  const std::string message = errorOf([&] { viconMarkerSet(nick01(), leg); });
  EXPECT_NE(message.find("Nick01.vsk: segments with markers have no match in template \"leg\": "),
            std::string::npos)
      << message;
  EXPECT_NE(message.find("\"Head\" (ARIEL LFHD LBHD RFHD RBHD)"), std::string::npos) << message;
  EXPECT_NE(message.find("\"LeftToe\" (LTOE)"), std::string::npos) << message;
  EXPECT_EQ(message.find("\"LeftUpLeg\""), std::string::npos) << message;
}

TEST(MarkerSetJson, LandmarkDefaultsToNotNoisyAndOlderFilesLoad) {
  const MarkerSet set = parseMarkerSet(
      R"({"format": "skelfit-markerset", "version": 1, "name": "s", "markers": [
          {"label": "LKNE", "segment": "LeftUpLeg"},
          {"label": "LTHI", "segment": "LeftUpLeg", "noisy": true},
          {"label": "LWAND", "segment": "LeftUpLeg", "landmark": false, "optional": true}]})",
      "s.json");
  EXPECT_TRUE(set.entries()[0].landmark);
  EXPECT_FALSE(set.entries()[0].optional);
  EXPECT_FALSE(set.entries()[1].landmark);
  EXPECT_FALSE(set.entries()[2].landmark);
  EXPECT_TRUE(set.entries()[2].optional);
  const std::string json = markerSetToJson(set);
  EXPECT_EQ(json.find("\"landmark\": true"), std::string::npos);
  EXPECT_NE(json.find("\"noisy\": false,\n      \"landmark\": false,\n      \"optional\": true"),
            std::string::npos)
      << json;
  // The bundled sets are written back unchanged by the new fields.
  const MarkerSet cmu = loadMarkerSet("cmu41");
  EXPECT_EQ(markerSetToJson(cmu).find("landmark"), std::string::npos);
  EXPECT_FALSE(cmu.entries()[cmu.find("LTHI")].landmark);
  EXPECT_TRUE(cmu.entries()[cmu.find("LKNE")].landmark);
}

// --- Template ------------------------------------------------------------------------------------

TEST(ViconTemplate, Nick01BecomesAValidTemplateWithTheHumanoidsNames) {
  const SkeletonTemplate skeleton = viconTemplate(nick01());
  std::string why;
  ASSERT_TRUE(skeleton.isValid(&why)) << why;
  EXPECT_EQ(skeleton.articulationCount(), 30);
  for (const char* name : {"Hips", "Spine", "Spine1", "Neck", "Head", "LeftShoulder", "LeftArm",
                           "LeftForeArm", "LeftHand", "LeftUpLeg", "LeftLeg", "LeftFoot",
                           "LeftToeBase", "RightToeBase", "L_Toe_End", "LeftHandThumb"}) {
    EXPECT_GE(skeleton.find(name), 0) << name;
  }
  const Articulation& knee = skeleton.articulation(skeleton.find("LeftLeg"));
  EXPECT_EQ(knee.restTranslation, Eigen::Vector3d(0, -429.072, 0));
  ASSERT_EQ(knee.dofs.size(), 1u);
  EXPECT_EQ(knee.dofs[0].axis, Eigen::Vector3d(1, 0, 0));
  EXPECT_EQ(knee.symmetricWith, "RightLeg");
  EXPECT_EQ(skeleton.articulation(0).dofs.size(), 0u);  // the free root: pose per frame
  EXPECT_EQ(skeleton.articulation(skeleton.find("LeftUpLeg")).dofs.size(), 3u);
  EXPECT_EQ(skeleton.articulation(skeleton.find("L_Toe_End")).dofs.size(), 0u);
  const Eigen::Quaterniond shoulder =
      skeleton.articulation(skeleton.find("LeftShoulder")).restRotation;
  EXPECT_LT((shoulder * Eigen::Vector3d::UnitY() - Eigen::Vector3d::UnitX()).norm(), 1e-5);
  const SkeletonTemplate gait = viconTemplate(pluginGait());
  ASSERT_TRUE(gait.isValid(&why)) << why;
  EXPECT_EQ(gait.articulation(gait.find("LeftForeArm")).dofs.size(), 2u);  // L_Elbow
  EXPECT_EQ(gait.articulation(0).name, "Hips");                             // Root
  EXPECT_EQ(gait.articulation(0).restRotation.coeffs(), Eigen::Quaterniond::Identity().coeffs());
}

// --- Writing -------------------------------------------------------------------------------------

namespace {

/// A fitted-looking skeleton: the humanoid with bone scales and the subject's markers, moved.
SkeletonTemplate fittedHumanoid(const ViconSubject& subject, unsigned seed) {
  SkeletonTemplate skeleton = loadTemplate("humanoid");
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> scale(0.9, 1.15), shift(-15.0, 15.0);
  for (int i = 1; i < skeleton.articulationCount(); ++i) {
    skeleton.articulation(i).lengthScale = scale(random);
  }
  MarkerSet set = viconMarkerSet(subject, skeleton);
  MarkerSet moved;
  for (MarkerSetEntry entry : set.entries()) {
    *entry.localPosition += Eigen::Vector3d(shift(random), shift(random), shift(random));
    moved.addEntry(entry);
  }
  attachMarkerSet(moved, &skeleton);
  return skeleton;
}

/// Rest joint positions (model frame) and marker positions of a template, by name and label.
void restGeometry(const SkeletonTemplate& skeleton, std::map<std::string, Eigen::Vector3d>* joints,
                  std::map<std::string, Eigen::Vector3d>* markers) {
  Pose pose;
  pose.dofValues = skeleton.restDofValues();
  std::vector<Eigen::Isometry3d> frames;
  forwardKinematics(skeleton, pose, &frames);
  for (int i = 0; i < skeleton.articulationCount(); ++i) {
    (*joints)[skeleton.articulation(i).name] = frames[i].translation();
    for (const MarkerAttachment& m : skeleton.articulation(i).markers) {
      (*markers)[m.label] = frames[i] * *m.localPosition;
    }
  }
}

/// Compares the fitted skeleton with a subject read back, joint by joint and marker by marker.
void expectSameGeometry(const SkeletonTemplate& fitted, const ViconSubject& readBack,
                        size_t expectedJoints) {
  SkeletonTemplate back = viconTemplate(readBack);
  attachMarkerSet(viconMarkerSet(readBack, back), &back);
  std::map<std::string, Eigen::Vector3d> fittedJoints, fittedMarkers, backJoints, backMarkers;
  restGeometry(fitted, &fittedJoints, &fittedMarkers);
  restGeometry(back, &backJoints, &backMarkers);
  size_t compared = 0;
  for (const auto& [name, position] : backJoints) {
    const int match = matchViconSegment(fitted, name);
    if (match < 0) continue;
    const std::string& fittedName = fitted.articulation(match).name;
    EXPECT_LT((position - fittedJoints.at(fittedName)).norm(), 0.01) << name;
    ++compared;
  }
  EXPECT_EQ(compared, expectedJoints);
  EXPECT_EQ(backMarkers.size(), fittedMarkers.size());
  for (const auto& [label, position] : fittedMarkers) {
    ASSERT_TRUE(backMarkers.count(label)) << label;
    EXPECT_LT((backMarkers.at(label) - position).norm(), 0.01) << label;
  }
}

}  // namespace

TEST(ViconWriter, Nick01StructureWithAFittedSkeletonReadsBackTo10Micrometres) {
  const SkeletonTemplate fitted = fittedHumanoid(nick01(), 7);
  const std::string text = viconSubjectWithFit(nick01(), fitted);
  const ViconSubject back = parseViconSubject(text, "back.vsk");
  // The structure: the same segments, joints, markers and sticks.
  ASSERT_EQ(back.segments.size(), nick01().segments.size());
  for (size_t i = 0; i < back.segments.size(); ++i) {
    EXPECT_EQ(back.segments[i].name, nick01().segments[i].name);
    EXPECT_EQ(back.segments[i].joint, nick01().segments[i].joint);
    EXPECT_EQ(back.segments[i].parent, nick01().segments[i].parent);
    EXPECT_EQ(back.segments[i].orientation, nick01().segments[i].orientation);
  }
  EXPECT_EQ(back.markers.size(), 53u);
  EXPECT_EQ(back.sticks.size(), 73u);
  expectSameGeometry(fitted, back, 21);
  // The fitted lengths are in the named parameters: the left thigh keeps UpperLegLength, the
  // right one (another length) gets its own.
  const double leftThigh = 420.0 * fitted.articulation(fitted.find("LeftLeg")).lengthScale;
  const double rightThigh = 420.0 * fitted.articulation(fitted.find("RightLeg")).lengthScale;
  EXPECT_NEAR(back.parameters.value("UpperLegLength", ""), leftThigh, 1e-9);
  EXPECT_NEAR(back.parameters.value("UpperLegLength_RightLeg", ""), rightThigh, 1e-9);
  EXPECT_NE(text.find("POSITION=\"0 -UpperLegLength_RightLeg 0\""), std::string::npos);
  EXPECT_NE(text.find("POSITION=\"LKNE_L_Femur_X LKNE_L_Femur_Y LKNE_L_Femur_Z\""),
            std::string::npos);
}

TEST(ViconWriter, PluginGaitStructureWithAFittedSkeletonReadsBackTo10Micrometres) {
  const SkeletonTemplate fitted = fittedHumanoid(pluginGait(), 11);
  const ViconSubject back = parseViconSubject(viconSubjectWithFit(pluginGait(), fitted), "b.vsk");
  ASSERT_EQ(back.segments.size(), 22u);
  EXPECT_EQ(back.markers.size(), 39u);
  expectSameGeometry(fitted, back, 19);
}

TEST(ViconWriter, SubjectBuiltFromTheSkeletonAloneReadsBackTo10Micrometres) {
  const SkeletonTemplate fitted = fittedHumanoid(nick01(), 3);
  const ViconSubject back =
      parseViconSubject(viconSubjectFromSkeleton(fitted, "actor"), "actor.vsk");
  EXPECT_EQ(back.segments.size(), static_cast<size_t>(fitted.articulationCount()));
  EXPECT_EQ(back.segments[0].joint, ViconJointType::kFree);
  EXPECT_EQ(back.segments[back.findSegment("LeftLeg")].joint, ViconJointType::kHinge);
  expectSameGeometry(fitted, back, static_cast<size_t>(fitted.articulationCount()));
}

// --- Hostile input -------------------------------------------------------------------------------

TEST(ViconHostile, BadFilesAreRefusedNamingTheFileAndThePlace) {
  const std::string good = wrap("<Parameter NAME=\"HipWidth\" VALUE=\"90\"/>\n", kLegSkeleton);
  EXPECT_NO_THROW(parseViconSubject(good, "good.vsk"));
  struct Case {
    std::string text, expected;
  };
  const std::vector<Case> cases = {
      {"<KinematicModel><Skeleton>", "bad.vsk: line 1: not well-formed XML ("},
      {"<?xml version=\"1.0\"?>\n<!DOCTYPE k [<!ENTITY a \"aaaa\">]>\n<KinematicModel/>",
       "bad.vsk: line 2: a DOCTYPE is not allowed"},
      {"<Model/>", "bad.vsk: not a Vicon subject: the root element must be <KinematicModel>"},
      {wrap("<Parameter NAME=\"HipWidth\" VALUE=\"90\"/>\n",
            "<Segment NAME=\"Hips\"><JointSpiral/></Segment>\n"),
       "bad.vsk: line 7: Segment \"Hips\": unknown joint type <JointSpiral>"},
      {wrap("<Parameter NAME=\"HipWidth\" VALUE=\"90\"/>\n",
            "<Segment NAME=\"Hips\" POSITION=\"0 (HipWidth 0\"><JointFree/></Segment>\n"),
       "bad.vsk: line 7: Segment \"Hips\" POSITION: missing ')' in \"0 (HipWidth 0\""},
      {wrap("<Parameter NAME=\"HipWidth\" VALUE=\"1e300\"/>\n", kLegSkeleton),
       "bad.vsk: line 4: parameter \"HipWidth\": absurd value 1e300"},
      {wrap("<Parameter NAME=\"HipWidth\" VALUE=\"90\"/>\n<Parameter NAME=\"HipWidth\" "
            "VALUE=\"91\"/>\n",
            kLegSkeleton),
       "bad.vsk: line 5: parameter \"HipWidth\" is defined twice (also line 4)"},
      {wrap("", kLegSkeleton),
       "bad.vsk: line 8: Segment \"LeftUpLeg\" POSITION: undefined parameter \"HipWidth\""},
      {wrap("<Parameter NAME=\"HipWidth\" EXPRESSION=\"Half * 2\"/>\n"
            "<Parameter NAME=\"Half\" EXPRESSION=\"HipWidth / 2\"/>\n",
            kLegSkeleton),
       "bad.vsk: line 4: parameter \"HipWidth\": defined through itself (HipWidth -> Half -> "
       "HipWidth)"},
      {wrap("<Parameter NAME=\"HipWidth\" VALUE=\"90\"/>\n",
            "<Segment NAME=\"Hips\"><JointFree/><Segment NAME=\"Hips\"><JointBall/></Segment>"
            "</Segment>\n"),
       "bad.vsk: line 7: Segment \"Hips\" is defined twice (also line 7)"},
      {wrap("<Parameter NAME=\"HipWidth\" VALUE=\"90\"/>\n", kLegSkeleton,
            "<Marker NAME=\"LKNE\" SEGMENT=\"LeftUpLeg\" POSITION=\"0 0 0\"/>\n"
            "<Marker NAME=\"lkne\" SEGMENT=\"LeftUpLeg\" POSITION=\"0 0 0\"/>\n"),
       "bad.vsk: line 16: Marker \"lkne\" is defined twice (also line 15)"},
      {wrap("<Parameter NAME=\"HipWidth\" VALUE=\"90\"/>\n", kLegSkeleton,
            "<Marker NAME=\"LKNE\" SEGMENT=\"LeftKnee\" POSITION=\"0 0 0\"/>\n"),
       "bad.vsk: line 15: Marker \"LKNE\" is on unknown segment \"LeftKnee\""},
      {wrap("<Parameter NAME=\"HipWidth\" VALUE=\"90\"/>\n", kLegSkeleton,
            "<Marker NAME=\"LKNE\" SEGMENT=\"LeftUpLeg\" POSITION=\"0 0 HipWidth*1e4\"/>\n"),
       "bad.vsk: line 15: Marker \"LKNE\" POSITION: absurd value 900000"},
      {wrap("<Parameter NAME=\"HipWidth\" VALUE=\"90\"/>\n",
            "<Segment NAME=\"Hips\"><JointFree/><Segment NAME=\"K\"><JointHinge AXIS=\"0 0 0\"/>"
            "</Segment></Segment>\n"),
       "bad.vsk: line 7: AXIS is a zero axis"},
      {wrap("<Parameter NAME=\"HipWidth\" VALUE=\"90\"/>\n",
            "<Segment NAME=\"Hips\"><JointFree/><JointBall/></Segment>\n"),
       "bad.vsk: line 7: Segment \"Hips\" has 2 joint elements; exactly one is needed"},
      // Values that are not numbers, names that are not names, absurd orientations.
      {wrap("<Parameter NAME=\"HipWidth\" VALUE=\"ninety\"/>\n", kLegSkeleton),
       "bad.vsk: line 4: parameter \"HipWidth\": \"ninety\" is not a number"},
      {wrap("<Parameter NAME=\"HipWidth\" VALUE=\"nan\"/>\n", kLegSkeleton),
       "bad.vsk: line 4: parameter \"HipWidth\": \"nan\" is not a number"},
      {wrap("<Parameter NAME=\"Hip Width\" VALUE=\"90\"/>\n", kLegSkeleton),
       "bad.vsk: line 4: Parameter NAME \"Hip Width\" is not a name"},
      {wrap("<Parameter NAME=\"HipWidth\" VALUE=\"90\"/>\n",
            "<Segment NAME=\"Hips\" ORIENTATION=\"0 0 HipWidth\"><JointFree/></Segment>\n"),
       "bad.vsk: line 7: Segment \"Hips\": absurd orientation"},
      {wrap("<Parameter NAME=\"HipWidth\" VALUE=\"90\"/>\n",
            "<Segment NAME=\"Hips\" POSITION=\"0 0 HipWidth / (HipWidth - 90)\"><JointFree/>"
            "</Segment>\n"),
       "bad.vsk: line 7: Segment \"Hips\" POSITION: division by zero"},
      // Joints: a free joint below the root, Euler orders, MEAN sizes, post-joint transforms,
      // two roots.
      {wrap("<Parameter NAME=\"HipWidth\" VALUE=\"90\"/>\n",
            "<Segment NAME=\"Hips\"><JointFree/><Segment NAME=\"K\"><JointFree/></Segment>"
            "</Segment>\n"),
       "bad.vsk: line 7: Segment \"K\": a JointFree is only read on the root segment"},
      {wrap("<Parameter NAME=\"HipWidth\" VALUE=\"90\"/>\n",
            "<Segment NAME=\"Hips\"><JointFree/><Segment NAME=\"K\"><JointBall "
            "EULER-ORDER=\"XYY\"/></Segment></Segment>\n"),
       "bad.vsk: line 7: Segment \"K\": EULER-ORDER \"XYY\" is not a permutation of XYZ"},
      {wrap("<Parameter NAME=\"HipWidth\" VALUE=\"90\"/>\n",
            "<Segment NAME=\"Hips\"><JointFree/><Segment NAME=\"K\"><JointHinge AXIS=\"1 0 0\" "
            "MEAN=\"0 0\"/></Segment></Segment>\n"),
       "bad.vsk: line 7: Segment \"K\": MEAN has 2 numbers for 1 degrees of freedom"},
      {wrap("<Parameter NAME=\"HipWidth\" VALUE=\"90\"/>\n",
            "<Segment NAME=\"Hips\"><JointFree/><Segment NAME=\"K\"><JointBall "
            "INVERSE-POST-POSITION=\"0 HipWidth 0\"/></Segment></Segment>\n"),
       "bad.vsk: line 7: JointBall of Segment \"K\": a INVERSE-POST-POSITION other than zero is "
       "not read"},
      {wrap("<Parameter NAME=\"HipWidth\" VALUE=\"90\"/>\n",
            "<Segment NAME=\"Hips\"><JointFree/></Segment>\n<Segment NAME=\"Other\">"
            "<JointFree/></Segment>\n"),
       "bad.vsk: line 8: the <Skeleton> has more than one root segment"},
      // Markers: STATUS, sticks naming unknown markers, a marker without a segment.
      {wrap("<Parameter NAME=\"HipWidth\" VALUE=\"90\"/>\n", kLegSkeleton,
            "<Marker NAME=\"LKNE\" SEGMENT=\"LeftUpLeg\" STATUS=\"maybe\"/>\n"),
       "bad.vsk: line 15: Marker \"LKNE\": STATUS \"maybe\" is neither required nor optional"},
      {wrap("<Parameter NAME=\"HipWidth\" VALUE=\"90\"/>\n", kLegSkeleton,
            "<Marker NAME=\"LKNE\" SEGMENT=\"LeftUpLeg\"/>\n</Markers><Sticks>\n"
            "<Stick MARKER1=\"LKNE\" MARKER2=\"LANK\"/>\n</Sticks><Markers>"),
       "bad.vsk: line 17: Stick names unknown marker \"LANK\""},
      {wrap("<Parameter NAME=\"HipWidth\" VALUE=\"90\"/>\n", kLegSkeleton,
            "<Marker NAME=\"LKNE\"/>\n"),
       "bad.vsk: line 15: Marker \"LKNE\" has no SEGMENT and no target in the TargetSet"},
  };
  for (const Case& c : cases) {
    const std::string message = errorOf([&] { parseViconSubject(c.text, "bad.vsk"); });
    EXPECT_EQ(message.substr(0, c.expected.size()), c.expected) << c.text;
  }
}

TEST(ViconHostile, HugeNestingIsRefusedWithoutRecursion) {
  std::string skeleton;
  const int depth = 100000;
  skeleton.reserve(depth * 40);
  for (int i = 0; i < depth; ++i) skeleton += "<Segment NAME=\"S" + std::to_string(i) + "\">";
  for (int i = 0; i < depth; ++i) skeleton += "</Segment>";
  const std::string message =
      errorOf([&] { parseViconSubject(wrap("", skeleton + "\n"), "deep.vsk"); });
  EXPECT_EQ(message, "deep.vsk: line 6: elements nested deeper than 128 levels");
}

TEST(ViconHostile, LargeFilesAreRefused) {
  const std::string big(kMaxViconFileBytes + 1, ' ');
  EXPECT_EQ(errorOf([&] { parseViconSubject(big, "big.vsk"); }).substr(0, 33),
            "big.vsk: the file is too large (1");
}

TEST(ViconHostile, MutatedSubjectsNeverCrash) {
  // Random byte changes, cuts and insertions of the real files: each either reads or is refused
  // with an InputError naming the file.
  std::mt19937 random(2024);
  for (const char* name : {"vicon/Nick01.vsk", "vicon/Test.vsk"}) {
    const std::string original = readFileBytes(testDataFile(name));
    const char alphabet[] = "<>/\"= -+*()0123456789.eE_ABCxyz\n&;!?";
    for (int trial = 0; trial < 150; ++trial) {
      std::string text = original;
      std::uniform_int_distribution<size_t> where(0, text.size() - 1);
      const int edits = 1 + trial % 4;
      for (int e = 0; e < edits; ++e) {
        const size_t at = where(random);
        switch (random() % 3) {
          case 0:
            text[at] = alphabet[random() % (sizeof(alphabet) - 1)];
            break;
          case 1:
            text.erase(at, std::min<size_t>(text.size() - at, 1 + random() % 40));
            break;
          default:
            text.insert(at, 1, alphabet[random() % (sizeof(alphabet) - 1)]);
            break;
        }
        if (text.empty()) text.push_back('x');
        where = std::uniform_int_distribution<size_t>(0, text.size() - 1);
      }
      try {
        const ViconSubject subject = parseViconSubject(text, "mutated.vsk");
        const SkeletonTemplate skeleton = viconTemplate(subject);
        std::string why;
        EXPECT_TRUE(skeleton.isValid(&why)) << why;
        try {
          viconMarkerSet(subject, loadTemplate("humanoid"));
        } catch (const InputError& error) {
          EXPECT_EQ(error.file(), "mutated.vsk");
        }
      } catch (const InputError& error) {
        EXPECT_EQ(error.file(), "mutated.vsk") << error.what();
      }
    }
  }
}

TEST(ViconHostile, TooManySegmentsAreRefused) {
  std::string skeleton = "<Segment NAME=\"Hips\"><JointFree/>";
  for (size_t i = 0; i < kMaxViconSegments; ++i) {
    skeleton += "<Segment NAME=\"S" + std::to_string(i) + "\"><JointDummy/></Segment>";
  }
  skeleton += "</Segment>\n";
  EXPECT_EQ(errorOf([&] { parseViconSubject(wrap("", skeleton), "many.vsk"); }),
            "many.vsk: line 6: more than 10000 segments");
}

TEST(ViconSubjectFile, FoundBesideTheTrialUnderItsSubjectsName) {
  const std::filesystem::path directory = scratchDirectory("vicon-beside");
  const std::filesystem::path trial = directory / "walk.c3d";
  { std::ofstream(directory / "Nick01.vsk") << "<KinematicModel/>"; }
  std::filesystem::create_directories(directory / "Folder.vsk");
  const std::optional<std::filesystem::path> found = viconSubjectFileBeside(trial, "Nick01");
  ASSERT_TRUE(found.has_value());
  EXPECT_EQ(*found, directory / "Nick01.vsk");
  EXPECT_FALSE(viconSubjectFileBeside(trial, "Other").has_value());
  EXPECT_FALSE(viconSubjectFileBeside(trial, "").has_value());        // unprefixed labels
  EXPECT_FALSE(viconSubjectFileBeside(trial, "..").has_value());      // not a file name
  EXPECT_FALSE(viconSubjectFileBeside(trial, "a/Nick01").has_value());
  EXPECT_FALSE(viconSubjectFileBeside(trial, "Folder").has_value());  // a folder, not a file
}
