// Skeleton template files: the bundled humanoid, validation errors, round trips, resource lookup.
#include <gtest/gtest.h>
#include <stdlib.h>

#include <cmath>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <numbers>
#include <optional>
#include <random>
#include <set>

#include "TestSupport.h"
#include "skelfit/core/Error.h"
#include "skelfit/core/Resources.h"
#include "skelfit/core/SkeletonTemplate.h"

using namespace skelfit;
using Json = nlohmann::ordered_json;

namespace {

constexpr double kDegree = std::numbers::pi / 180.0;

/// A small valid template: a root, a chain of two and a mirrored pair.
Json smallTemplate() {
  return Json::parse(R"({
    "format": "skelfit-template", "version": 1, "name": "small", "units": "mm",
    "articulations": [
      {"name": "Root", "parent": null, "offset": [0, 0, 0], "dofs": []},
      {"name": "LeftUpLeg", "parent": "Root", "offset": [90, 0, 0], "symmetric": "RightUpLeg",
       "dofs": [{"name": "flex", "axis": [-1, 0, 0], "limits": [-30, 120], "rest": 0}]},
      {"name": "RightUpLeg", "parent": "Root", "offset": [-90, 0, 0], "symmetric": "LeftUpLeg",
       "dofs": [{"name": "flex", "axis": [-1, 0, 0], "limits": [-30, 120], "rest": 0}]},
      {"name": "LeftLeg", "parent": "LeftUpLeg", "offset": [0, -420, 0],
       "dofs": [{"name": "flex", "axis": [1, 0, 0], "limits": [-5, 150], "rest": 10}],
       "end": [0, -400, 0]}
    ]})");
}

/// Parses a document and returns the error it raises; fails the test when it raises none.
InputError parseError(const Json& document, const std::string& source = "small.json") {
  try {
    parseTemplate(document.dump(), source);
  } catch (const InputError& error) {
    return error;
  }
  ADD_FAILURE() << "no error for " << document.dump();
  return InputError(ErrorKind::kIo, "", "");
}

InputError parseTextError(const std::string& text) {
  try {
    parseTemplate(text, "small.json");
  } catch (const InputError& error) {
    return error;
  }
  ADD_FAILURE() << "no error for " << text;
  return InputError(ErrorKind::kIo, "", "");
}

/// A change to a valid document and the problem it must raise.
struct ErrorCase {
  std::string what;
  std::function<void(Json&)> change;
  std::string message;
};

/// Applies each case to a copy of `base` and checks the error it raises: invalid, naming
/// small.json, its problem holding the case's message (equal to it when `exact`).
void expectErrors(const Json& base, const std::vector<ErrorCase>& cases, bool exact = false) {
  for (const ErrorCase& c : cases) {
    Json document = base;
    c.change(document);
    const InputError error = parseError(document);
    EXPECT_EQ(error.kind(), ErrorKind::kInvalid) << c.what;
    EXPECT_EQ(error.file(), "small.json") << c.what;
    if (exact) {
      EXPECT_EQ(error.problem(), c.message) << c.what;
    } else {
      EXPECT_NE(error.problem().find(c.message), std::string::npos)
          << c.what << ": got \"" << error.problem() << "\"";
    }
  }
}

std::string humanoidText() {
  return readTextFile(std::filesystem::path(SKELFIT_SOURCE_DIR) / "resources" / "templates" /
                      "humanoid.json");
}

/// Sets or clears an environment variable for the lifetime of the object.
class ScopedEnvironment {
 public:
  ScopedEnvironment(const char* name, const std::string& value) : name_(name) {
    if (const char* old = getenv(name)) previous_ = old;
    setenv(name, value.c_str(), 1);
  }
  ~ScopedEnvironment() {
    if (previous_) {
      setenv(name_, previous_->c_str(), 1);
    } else {
      unsetenv(name_);
    }
  }

 private:
  const char* name_;
  std::optional<std::string> previous_;
};

/// Mirror in the sagittal plane (X is the actor's left).
const Eigen::Matrix3d kMirror = Eigen::Vector3d(-1, 1, 1).asDiagonal();

}  // namespace

TEST(TemplateIo, BundledHumanoidHasTheBvhJointsAndDofCounts) {
  const SkeletonTemplate humanoid = loadTemplate("humanoid");
  std::string why;
  EXPECT_TRUE(humanoid.isValid(&why)) << why;
  EXPECT_EQ(humanoid.name(), "humanoid");
  const std::map<std::string, int> expectedDofs = {
      {"Hips", 0},         {"Spine", 3},         {"Spine1", 3},       {"Neck", 3},
      {"Head", 3},         {"LeftShoulder", 2},  {"LeftArm", 3},      {"LeftForeArm", 2},
      {"LeftHand", 2},     {"RightShoulder", 2}, {"RightArm", 3},     {"RightForeArm", 2},
      {"RightHand", 2},    {"LeftUpLeg", 3},     {"LeftLeg", 1},      {"LeftFoot", 2},
      {"LeftToeBase", 1},  {"RightUpLeg", 3},    {"RightLeg", 1},     {"RightFoot", 2},
      {"RightToeBase", 1}};
  std::map<std::string, int> actual;
  for (const Articulation& a : humanoid.articulations()) {
    actual[a.name] = static_cast<int>(a.dofs.size());
  }
  EXPECT_EQ(actual, expectedDofs);
  EXPECT_EQ(humanoid.articulation(0).name, "Hips");
  EXPECT_EQ(humanoid.articulation(0).parent, -1);
  EXPECT_EQ(humanoid.dofCount(), 44);
  // The elbow is flexion then twist (pronation-supination), in that order.
  const Articulation& elbow = humanoid.articulation(humanoid.find("LeftForeArm"));
  EXPECT_EQ(elbow.dofs[0].name, "flex");
  EXPECT_EQ(elbow.dofs[1].name, "twist");
  // Parents of the legs and arms.
  auto parentName = [&](const std::string& name) {
    const int parent = humanoid.articulation(humanoid.find(name)).parent;
    return parent < 0 ? std::string() : humanoid.articulation(parent).name;
  };
  EXPECT_EQ(parentName("LeftUpLeg"), "Hips");
  EXPECT_EQ(parentName("LeftToeBase"), "LeftFoot");
  EXPECT_EQ(parentName("RightShoulder"), "Spine1");
  EXPECT_EQ(parentName("RightHand"), "RightForeArm");
  EXPECT_EQ(parentName("Head"), "Neck");
  // Degrees in the file, radians in memory: knee flexion [-5, 150] degrees.
  const Dof& knee = humanoid.articulation(humanoid.find("LeftLeg")).dofs[0];
  EXPECT_NEAR(knee.lowerLimit, -5 * kDegree, 1e-12);
  EXPECT_NEAR(knee.upperLimit, 150 * kDegree, 1e-12);
  for (const Articulation& a : humanoid.articulations()) {
    for (const Dof& d : a.dofs) EXPECT_NEAR(d.axis.norm(), 1.0, 1e-12) << a.name << " " << d.name;
  }
}

TEST(TemplateIo, HumanoidIsMirrorSymmetric) {
  const SkeletonTemplate humanoid = loadTemplate("humanoid");
  const int n = humanoid.articulationCount();
  // Mirror of each articulation, and for each DOF the sign its value takes in the mirrored pose.
  std::vector<int> mirrorOf(n);
  std::vector<double> sign(humanoid.dofCount(), 0.0);
  for (int i = 0; i < n; ++i) {
    const Articulation& a = humanoid.articulation(i);
    mirrorOf[i] = a.symmetricWith.empty() ? i : humanoid.find(a.symmetricWith);
    ASSERT_GE(mirrorOf[i], 0) << a.name;
    const Articulation& m = humanoid.articulation(mirrorOf[i]);
    ASSERT_EQ(a.dofs.size(), m.dofs.size()) << a.name;
    EXPECT_LT((kMirror * a.restTranslation - m.restTranslation).norm(), 1e-9) << a.name;
    for (size_t k = 0; k < a.dofs.size(); ++k) {
      // Reflecting a rotation about axis u gives a rotation about -M u by the same angle.
      const Eigen::Vector3d mirroredAxis = -(kMirror * a.dofs[k].axis);
      const int d = humanoid.dofOffset(i) + static_cast<int>(k);
      if ((mirroredAxis - m.dofs[k].axis).norm() < 1e-9) {
        sign[d] = 1.0;
      } else if ((mirroredAxis + m.dofs[k].axis).norm() < 1e-9 && mirrorOf[i] == i) {
        sign[d] = -1.0;
      }
      EXPECT_NE(sign[d], 0.0) << a.name << " " << a.dofs[k].name << " has no mirror axis";
      // Limits mirror too: the same range, or the negated range when the axis flips.
      const double lower = sign[d] > 0 ? m.dofs[k].lowerLimit : -m.dofs[k].upperLimit;
      const double upper = sign[d] > 0 ? m.dofs[k].upperLimit : -m.dofs[k].lowerLimit;
      EXPECT_NEAR(a.dofs[k].lowerLimit, lower, 1e-12) << a.name << " " << a.dofs[k].name;
      EXPECT_NEAR(a.dofs[k].upperLimit, upper, 1e-12) << a.name << " " << a.dofs[k].name;
    }
  }
  std::mt19937 random(7);
  for (int trial = 0; trial < 5; ++trial) {
    Pose pose;
    std::uniform_real_distribution<double> unit(-1.0, 1.0);
    pose.rootPosition = Eigen::Vector3d(unit(random), unit(random) + 1, unit(random)) * 1000;
    pose.rootOrientation =
        Eigen::Quaterniond(Eigen::AngleAxisd(unit(random) * 3, Eigen::Vector3d(unit(random),
                                                                               unit(random),
                                                                               unit(random))
                                                                   .normalized()));
    pose.dofValues.resize(humanoid.dofCount());
    for (auto& q : pose.dofValues) q = unit(random);
    Pose mirrored;
    mirrored.rootPosition = kMirror * pose.rootPosition;
    mirrored.rootOrientation =
        Eigen::Quaterniond(Eigen::Matrix3d(kMirror * pose.rootOrientation.toRotationMatrix() *
                                           kMirror));
    mirrored.dofValues.resize(humanoid.dofCount());
    for (int i = 0; i < n; ++i) {
      const int m = mirrorOf[i];
      for (size_t k = 0; k < humanoid.articulation(i).dofs.size(); ++k) {
        const int from = humanoid.dofOffset(i) + static_cast<int>(k);
        const int to = humanoid.dofOffset(m) + static_cast<int>(k);
        mirrored.dofValues[to] = sign[from] * pose.dofValues[from];
      }
    }
    const auto joints = jointPositions(humanoid, pose);
    const auto mirroredJoints = jointPositions(humanoid, mirrored);
    for (int i = 0; i < n; ++i) {
      EXPECT_LT((kMirror * joints[i] - mirroredJoints[mirrorOf[i]]).norm(), 1e-6)
          << humanoid.articulation(i).name;
    }
  }
}

TEST(TemplateIo, RoundTripKeepsEverything) {
  SkeletonTemplate original = loadTemplate("humanoid");
  // Exercise the optional fields the bundled file does not use.
  Articulation& arm = original.articulation(original.find("LeftArm"));
  arm.restRotation =
      Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()));
  arm.lengthScale = 1.07;
  arm.dofs[2].lowerLimit = -std::numeric_limits<double>::infinity();
  arm.markers.push_back(MarkerAttachment{"LUPA", Eigen::Vector3d(150, 40, -5), 0.8, true});
  arm.markers.push_back(MarkerAttachment{"LELB", std::nullopt, 0.5, false});
  original.articulation(original.find("Spine")).dofs[0].restValue = 12.5 * kDegree;

  const std::string text = templateToJson(original);
  const SkeletonTemplate copy = parseTemplate(text, "copy.json");
  ASSERT_EQ(copy.articulationCount(), original.articulationCount());
  EXPECT_EQ(copy.name(), original.name());
  for (int i = 0; i < original.articulationCount(); ++i) {
    const Articulation& a = original.articulation(i);
    const Articulation& b = copy.articulation(i);
    EXPECT_EQ(a.name, b.name);
    EXPECT_EQ(a.parent, b.parent);
    EXPECT_EQ(a.restTranslation, b.restTranslation);
    EXPECT_LT(a.restRotation.angularDistance(b.restRotation), 1e-12);
    EXPECT_EQ(a.lengthScale, b.lengthScale);
    EXPECT_EQ(a.symmetricWith, b.symmetricWith);
    EXPECT_TRUE(a.endSite == b.endSite) << a.name;
    EXPECT_EQ(a.description, b.description);
    ASSERT_EQ(a.dofs.size(), b.dofs.size());
    for (size_t k = 0; k < a.dofs.size(); ++k) {
      EXPECT_EQ(a.dofs[k].name, b.dofs[k].name);
      EXPECT_LT((a.dofs[k].axis - b.dofs[k].axis).norm(), 1e-15);
      EXPECT_NEAR(a.dofs[k].restValue, b.dofs[k].restValue, 1e-14);
      if (std::isfinite(a.dofs[k].lowerLimit)) {
        EXPECT_NEAR(a.dofs[k].lowerLimit, b.dofs[k].lowerLimit, 1e-14);
      } else {
        EXPECT_EQ(a.dofs[k].lowerLimit, b.dofs[k].lowerLimit);
      }
      EXPECT_NEAR(a.dofs[k].upperLimit, b.dofs[k].upperLimit, 1e-14);
    }
    ASSERT_EQ(a.markers.size(), b.markers.size());
    for (size_t k = 0; k < a.markers.size(); ++k) {
      EXPECT_EQ(a.markers[k].label, b.markers[k].label);
      EXPECT_TRUE(a.markers[k].localPosition == b.markers[k].localPosition);
      EXPECT_EQ(a.markers[k].weight, b.markers[k].weight);
      EXPECT_EQ(a.markers[k].noisy, b.markers[k].noisy);
    }
  }
  // Degrees in the file.
  const Json document = Json::parse(text);
  EXPECT_EQ(document["articulations"][1]["name"], "Spine");
  EXPECT_DOUBLE_EQ(document["articulations"][1]["dofs"][0]["rest"].get<double>(), 12.5);
  EXPECT_DOUBLE_EQ(document["articulations"][1]["dofs"][0]["limits"][1].get<double>(), 45.0);
  // Writing is stable: a copy of the copy writes the same text.
  const std::string again = templateToJson(copy);
  EXPECT_EQ(templateToJson(parseTemplate(again, "again.json")), again);
}

// A fitted skeleton's axes and rotations are unit to rounding but not always fixed points of
// normalisation: read back, they were normalised again and changed in their last bits, so a
// project's skeleton read back had another digest than the one it was solved with, and `skelfit
// solve --project` wrote another report than the studio's export of the same trial.
TEST(TemplateIo, FittedAxesAndRotationsReadBackBitForBit) {
  SkeletonTemplate original = loadTemplate("humanoid");
  // Unit vectors that normalising once more changes (found by search, so the test holds
  // whichever rounding the platform's square root does).
  std::vector<Eigen::Vector3d> moved;
  std::vector<Eigen::Quaterniond> turned;
  for (int i = 1; i < 2000 && (moved.size() < 2 || turned.empty()); ++i) {
    const Eigen::Vector3d v = Eigen::Vector3d(1.0, 0.01 * i, 0.003 * i * i).normalized();
    if (moved.size() < 2 && (v / v.norm()) != v) moved.push_back(v);
    const Eigen::Quaterniond q(
        Eigen::AngleAxisd(0.001 * i, Eigen::Vector3d(1, 2, 3 + i).normalized()));
    if (turned.empty() && q.coeffs() != q.normalized().coeffs()) turned.push_back(q);
  }
  ASSERT_EQ(moved.size(), 2u);
  ASSERT_EQ(turned.size(), 1u);
  original.articulation(original.find("LeftLeg")).dofs[0].axis = moved[0];
  original.articulation(original.find("RightLeg")).dofs[0].axis = moved[1];
  original.articulation(original.find("LeftArm")).restRotation = turned[0];
  const SkeletonTemplate copy = parseTemplate(templateToJson(original), "copy.json");
  EXPECT_EQ(copy.articulation(copy.find("LeftLeg")).dofs[0].axis, moved[0]);
  EXPECT_EQ(copy.articulation(copy.find("RightLeg")).dofs[0].axis, moved[1]);
  EXPECT_EQ(copy.articulation(copy.find("LeftArm")).restRotation.coeffs(), turned[0].coeffs());
  EXPECT_EQ(templateToJson(copy), templateToJson(original));
  // (Axes and rotations that are not unit are still made so:
  // RotationAsQuaternionOrAxisAngleAndNonUnitAxes.)
}

TEST(TemplateIo, ArticulationsInAnyOrderAreSortedParentsFirst) {
  Json document = smallTemplate();
  Json& list = document["articulations"];
  // LeftLeg, RightUpLeg, LeftUpLeg, Root.
  list = Json::array({list[3], list[2], list[1], list[0]});
  const SkeletonTemplate skeleton = parseTemplate(document.dump(), "small.json");
  ASSERT_EQ(skeleton.articulationCount(), 4);
  std::string why;
  EXPECT_TRUE(skeleton.isValid(&why)) << why;
  EXPECT_EQ(skeleton.articulation(0).name, "Root");
  for (int i = 1; i < 4; ++i) EXPECT_LT(skeleton.articulation(i).parent, i);
  const int leg = skeleton.find("LeftLeg");
  EXPECT_EQ(skeleton.articulation(skeleton.articulation(leg).parent).name, "LeftUpLeg");
  EXPECT_NEAR(skeleton.articulation(leg).dofs[0].restValue, 10 * kDegree, 1e-12);
  // A file already in order keeps its order.
  const SkeletonTemplate ordered = parseTemplate(smallTemplate().dump(), "small.json");
  EXPECT_EQ(ordered.articulation(1).name, "LeftUpLeg");
  EXPECT_EQ(ordered.articulation(2).name, "RightUpLeg");
  EXPECT_EQ(ordered.articulation(3).name, "LeftLeg");
}

TEST(TemplateIo, RotationAsQuaternionOrAxisAngleAndNonUnitAxes) {
  Json document = smallTemplate();
  document["articulations"][1]["rotation"] = Json::array({std::cos(0.25), 0, 0, std::sin(0.25)});
  document["articulations"][2]["rotation"] = {{"axis", {0, 0, 2}}, {"angle", 0.5 / kDegree}};
  document["articulations"][3]["dofs"][0]["axis"] = {3, 0, 4};
  document["articulations"][3]["scale"] = 1.25;
  const SkeletonTemplate skeleton = parseTemplate(document.dump(), "small.json");
  const Eigen::Quaterniond expected(Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitZ()));
  EXPECT_LT(skeleton.articulation(1).restRotation.angularDistance(expected), 1e-12);
  EXPECT_LT(skeleton.articulation(2).restRotation.angularDistance(expected), 1e-12);
  EXPECT_LT((skeleton.articulation(3).dofs[0].axis - Eigen::Vector3d(0.6, 0, 0.8)).norm(), 1e-15);
  EXPECT_EQ(skeleton.articulation(3).lengthScale, 1.25);
  // Defaults: scale 1, no limits, rest 0.
  document = smallTemplate();
  document["articulations"][3]["dofs"][0].erase("limits");
  document["articulations"][3]["dofs"][0].erase("rest");
  const SkeletonTemplate defaults = parseTemplate(document.dump(), "small.json");
  EXPECT_EQ(defaults.articulation(3).lengthScale, 1.0);
  EXPECT_EQ(defaults.articulation(3).dofs[0].restValue, 0.0);
  EXPECT_TRUE(std::isinf(defaults.articulation(3).dofs[0].lowerLimit));
  // One-sided limits.
  document["articulations"][3]["dofs"][0]["limits"] = Json::array({nullptr, 150});
  const SkeletonTemplate oneSided = parseTemplate(document.dump(), "small.json");
  EXPECT_TRUE(std::isinf(oneSided.articulation(3).dofs[0].lowerLimit));
  EXPECT_NEAR(oneSided.articulation(3).dofs[0].upperLimit, 150 * kDegree, 1e-12);
}

TEST(TemplateIo, UnknownParentIsReportedWithFileIndexAndName) {
  Json document = smallTemplate();
  document["articulations"][3]["name"] = "LeftLeg";
  document["articulations"][3]["parent"] = "LeftUpLegg";
  const InputError error = parseError(document, "humanoid.json");
  EXPECT_EQ(error.kind(), ErrorKind::kInvalid);
  EXPECT_EQ(error.file(), "humanoid.json");
  EXPECT_STREQ(error.what(),
               "humanoid.json: articulations[3] \"LeftLeg\": parent \"LeftUpLegg\" is unknown");
}

TEST(TemplateIo, MisspeltParentInTheBundledFileNamesItsIndex) {
  std::string text = humanoidText();
  const std::string from = "\"parent\": \"LeftUpLeg\"";
  const size_t at = text.find(from);
  ASSERT_NE(at, std::string::npos);
  text.replace(at, from.size(), "\"parent\": \"LeftUpLegg\"");
  try {
    parseTemplate(text, "humanoid.json");
    FAIL() << "no error";
  } catch (const InputError& error) {
    EXPECT_STREQ(error.what(),
                 "humanoid.json: articulations[14] \"LeftLeg\": parent \"LeftUpLegg\" is unknown");
  }
}

TEST(TemplateIo, StructuralErrors) {
  const std::vector<ErrorCase> cases = {
      {"cycle",
       [](Json& d) {
         d["articulations"][1]["parent"] = "LeftLeg";
       },
       "articulations[1] \"LeftUpLeg\": the parent links form a cycle (child -> parent): "
       "\"LeftUpLeg\" -> \"LeftLeg\" -> \"LeftUpLeg\""},
      {"two roots", [](Json& d) { d["articulations"][2]["parent"] = nullptr; },
       "articulations[2] \"RightUpLeg\": a second root (parent null); the root is already "
       "articulations[0] \"Root\""},
      {"no root", [](Json& d) { d["articulations"][0]["parent"] = "LeftLeg"; },
       "no root articulation"},
      {"duplicate name", [](Json& d) { d["articulations"][3]["name"] = "RightUpLeg"; },
       "articulations[3] \"RightUpLeg\": duplicate articulation name (also articulations[2])"},
      {"self parent", [](Json& d) { d["articulations"][3]["parent"] = "LeftLeg"; },
       "articulations[3] \"LeftLeg\": \"parent\" is the articulation itself"},
      {"zero axis", [](Json& d) { d["articulations"][3]["dofs"][0]["axis"] = {0, 0, 0}; },
       "articulations[3] \"LeftLeg\": dofs[0] \"flex\": \"axis\" must not be zero"},
      {"limits reversed",
       [](Json& d) { d["articulations"][3]["dofs"][0]["limits"] = {150, -5}; },
       "articulations[3] \"LeftLeg\": dofs[0] \"flex\": \"limits\" lower 150 is above upper -5"},
      {"rest outside limits", [](Json& d) { d["articulations"][3]["dofs"][0]["rest"] = 160; },
       "articulations[3] \"LeftLeg\": dofs[0] \"flex\": \"rest\" 160 is outside the limits "
       "[-5, 150]"},
      {"duplicate dof",
       [](Json& d) {
         d["articulations"][3]["dofs"].push_back(d["articulations"][3]["dofs"][0]);
         d["articulations"][3]["dofs"][1]["axis"] = {0, 1, 0};
       },
       "articulations[3] \"LeftLeg\": dofs[1] \"flex\": duplicate DOF name"},
      {"symmetric not mutual", [](Json& d) { d["articulations"][2].erase("symmetric"); },
       "articulations[1] \"LeftUpLeg\": symmetric pair is not mutual: \"RightUpLeg\" names no "
       "mirror"},
      {"symmetric with a third",
       [](Json& d) { d["articulations"][2]["symmetric"] = "LeftLeg"; },
       "articulations[1] \"LeftUpLeg\": symmetric pair is not mutual: \"RightUpLeg\" is "
       "symmetric with \"LeftLeg\""},
      {"symmetric unknown", [](Json& d) { d["articulations"][3]["symmetric"] = "RightLeg"; },
       "articulations[3] \"LeftLeg\": symmetric articulation \"RightLeg\" is unknown"},
      {"symmetric dof counts differ",
       [](Json& d) { d["articulations"][2]["dofs"] = Json::array(); },
       "articulations[1] \"LeftUpLeg\": symmetric with \"RightUpLeg\" but has 1 DOFs against 0"},
      {"bad scale", [](Json& d) { d["articulations"][3]["scale"] = 0; },
       "articulations[3] \"LeftLeg\": \"scale\" must be positive"},
      {"duplicate marker",
       [](Json& d) {
         d["articulations"][1]["markers"] = Json::parse(R"([{"label": "LKNE"}])");
         d["articulations"][3]["markers"] = Json::parse(R"([{"label": "LKNE"}])");
       },
       "articulations[3] \"LeftLeg\": marker \"LKNE\" is also on articulations[1] "
       "\"LeftUpLeg\""},
      {"negative marker weight",
       [](Json& d) {
         d["articulations"][3]["markers"] = Json::parse(R"([{"label": "LANK", "weight": -1}])");
       },
       "articulations[3] \"LeftLeg\": markers[0] \"LANK\": \"weight\" must not be negative"},
      {"not unit quaternion",
       [](Json& d) { d["articulations"][1]["rotation"] = {1, 1, 0, 0}; },
       "articulations[1] \"LeftUpLeg\": \"rotation\" quaternion is not unit"},
      {"empty list", [](Json& d) { d["articulations"] = Json::array(); },
       "\"articulations\" is empty"},
  };
  expectErrors(smallTemplate(), cases);
}

TEST(TemplateIo, TypeAndMissingFieldErrors) {
  const std::vector<ErrorCase> cases = {
      {"missing name", [](Json& d) { d["articulations"][3].erase("name"); },
       "articulations[3]: missing field \"name\""},
      {"name not a string", [](Json& d) { d["articulations"][3]["name"] = 12; },
       "articulations[3]: \"name\" must be a string, not a number"},
      {"missing parent", [](Json& d) { d["articulations"][3].erase("parent"); },
       "articulations[3] \"LeftLeg\": missing field \"parent\""},
      {"missing offset", [](Json& d) { d["articulations"][3].erase("offset"); },
       "articulations[3] \"LeftLeg\": missing field \"offset\""},
      {"offset of 2", [](Json& d) { d["articulations"][3]["offset"] = {1, 2}; },
       "articulations[3] \"LeftLeg\": \"offset\" must be an array of 3 numbers"},
      {"offset string", [](Json& d) { d["articulations"][3]["offset"] = "0 0 0"; },
       "articulations[3] \"LeftLeg\": \"offset\" must be an array of 3 numbers"},
      {"dofs not array", [](Json& d) { d["articulations"][3]["dofs"] = 1; },
       "articulations[3] \"LeftLeg\": \"dofs\" must be an array, not a number"},
      {"missing axis", [](Json& d) { d["articulations"][3]["dofs"][0].erase("axis"); },
       "articulations[3] \"LeftLeg\": dofs[0] \"flex\": missing field \"axis\""},
      {"limits of 3", [](Json& d) { d["articulations"][3]["dofs"][0]["limits"] = {1, 2, 3}; },
       "\"limits\" must be [lower, upper] in degrees"},
      {"rest as string", [](Json& d) { d["articulations"][3]["dofs"][0]["rest"] = "10"; },
       "\"rest\" must be a number, not a string"},
      {"articulation not an object", [](Json& d) { d["articulations"][2] = "RightUpLeg"; },
       "articulations[2]: must be an object, not a string"},
      {"unknown field", [](Json& d) { d["articulations"][3]["dofs"][0]["limts"] = {0, 1}; },
       "articulations[3] \"LeftLeg\": dofs[0] \"flex\": unknown field \"limts\""},
      {"name with space", [](Json& d) { d["articulations"][3]["name"] = "Left Leg"; },
       "must not contain spaces"},
      {"missing articulations", [](Json& d) { d.erase("articulations"); },
       "missing field \"articulations\""},
      {"symmetric not a string", [](Json& d) { d["articulations"][3]["symmetric"] = true; },
       "\"symmetric\" must be a string, not a boolean"},
      {"noisy not a boolean",
       [](Json& d) {
         d["articulations"][3]["markers"] = Json::parse(R"([{"label": "LANK", "noisy": 1}])");
       },
       "\"noisy\" must be true or false, not a number"},
  };
  expectErrors(smallTemplate(), cases);
}

TEST(TemplateIo, HeaderErrors) {
  Json document = smallTemplate();
  document["version"] = 2;
  InputError error = parseError(document);
  EXPECT_EQ(error.kind(), ErrorKind::kVersion);
  EXPECT_NE(error.problem().find("version 2 was written by a newer SkelFit; this build reads "
                                 "versions up to 1"),
            std::string::npos)
      << error.problem();

  document = smallTemplate();
  document["format"] = "skelfit-markerset";
  error = parseError(document);
  EXPECT_EQ(error.kind(), ErrorKind::kInvalid);
  EXPECT_NE(error.problem().find("\"format\" is \"skelfit-markerset\", expected "
                                 "\"skelfit-template\""),
            std::string::npos)
      << error.problem();

  document = smallTemplate();
  document.erase("format");
  EXPECT_NE(parseError(document).problem().find("missing field \"format\""), std::string::npos);

  document = smallTemplate();
  document["version"] = 0;
  EXPECT_NE(parseError(document).problem().find("at least 1"), std::string::npos);

  document = smallTemplate();
  document["units"] = "m";
  error = parseError(document);
  EXPECT_EQ(error.kind(), ErrorKind::kUnsupported);
  EXPECT_NE(error.problem().find("only \"mm\""), std::string::npos);

  error = parseTextError("[1, 2]");
  EXPECT_EQ(error.kind(), ErrorKind::kCorrupt);
  EXPECT_NE(error.problem().find("must be a JSON object"), std::string::npos);

  error = parseTextError("{\"format\": \"skelfit-template\",\n \"version\": 1,,}");
  EXPECT_EQ(error.kind(), ErrorKind::kCorrupt);
  EXPECT_NE(error.problem().find("not valid JSON"), std::string::npos) << error.problem();
  EXPECT_NE(error.problem().find("line 2"), std::string::npos) << error.problem();

  error = parseTextError(R"({"format": "skelfit-template", "version": 1, "version": 2})");
  EXPECT_EQ(error.kind(), ErrorKind::kCorrupt);
  EXPECT_NE(error.problem().find("duplicate key \"version\""), std::string::npos);

  error = parseTextError(R"({"format": "skelfit-template", "version": 1, "articulations": [
      {"name": "Root", "parent": null, "offset": [1e999, 0, 0]}]})");
  EXPECT_EQ(error.kind(), ErrorKind::kCorrupt);
  EXPECT_NE(error.problem().find("number overflow"), std::string::npos) << error.what();
}

TEST(TemplateIo, LoadByNameOrPath) {
  const auto directory = test::scratchDirectory("template-io-load");
  const auto file = directory / "small.json";
  test::writeFileBytes(file, smallTemplate().dump(2));
  const SkeletonTemplate small = loadTemplate(file.string());
  EXPECT_EQ(small.name(), "small");
  EXPECT_EQ(small.articulationCount(), 4);

  // Anything containing a '/' is a path, and errors name it.
  try {
    loadTemplate((directory / "missing.json").string());
    FAIL() << "no error";
  } catch (const InputError& error) {
    EXPECT_EQ(error.kind(), ErrorKind::kIo);
    EXPECT_EQ(error.file(), (directory / "missing.json").string());
  }
  // A broken file names the file.
  test::writeFileBytes(directory / "broken.json", "{\"format\": \"skelfit-template\"");
  try {
    loadTemplate((directory / "broken.json").string());
    FAIL() << "no error";
  } catch (const InputError& error) {
    EXPECT_EQ(error.file(), (directory / "broken.json").string());
    EXPECT_EQ(error.kind(), ErrorKind::kTruncated);  // the document ends early
  }
  // An unknown bundled name lists the bundled ones.
  try {
    loadTemplate("humanoyd");
    FAIL() << "no error";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("unknown bundled template \"humanoyd\" (bundled: "
                                             "humanoid"),
              std::string::npos)
        << error.what();
  }
}

TEST(TemplateIo, ResourceDirectoryFollowsTheEnvironment) {
  const auto directory = test::scratchDirectory("template-io-resources");
  std::filesystem::create_directories(directory / "templates");
  Json document = smallTemplate();
  document["name"] = "tiny";
  test::writeFileBytes(directory / "templates" / "tiny.json", document.dump());
  {
    ScopedEnvironment environment("SKELFIT_RESOURCES", directory.string());
    EXPECT_EQ(resourceDirectory(), directory);
    EXPECT_EQ(loadTemplate("tiny").name(), "tiny");
    try {
      loadTemplate("humanoid");
      FAIL() << "humanoid is not in the overriding directory";
    } catch (const InputError& error) {
      EXPECT_NE(std::string(error.what()).find("(bundled: tiny)"), std::string::npos)
          << error.what();
    }
  }
  {
    ScopedEnvironment environment("SKELFIT_RESOURCES", "");
    // Without the variable the test binary (build/bin) finds the source tree's resources.
    EXPECT_TRUE(std::filesystem::is_regular_file(resourceDirectory() / "templates" /
                                                 "humanoid.json"))
        << resourceDirectory();
  }
}

TEST(TemplateIo, ReadTextFileLimits) {
  const auto directory = test::scratchDirectory("template-io-read");
  test::writeFileBytes(directory / "ten.txt", "0123456789");
  EXPECT_EQ(readTextFile(directory / "ten.txt"), "0123456789");
  try {
    readTextFile(directory / "ten.txt", 9);
    FAIL() << "no error";
  } catch (const InputError& error) {
    EXPECT_EQ(error.kind(), ErrorKind::kInvalid);
    EXPECT_NE(error.problem().find("too large"), std::string::npos);
  }
  try {
    readTextFile(directory);
    FAIL() << "no error";
  } catch (const InputError& error) {
    EXPECT_EQ(error.kind(), ErrorKind::kIo);
  }
}

namespace {

/// The small template with a sliding marker on LeftUpLeg (its bone along -Y) and a fixed one.
Json templateWithCircle() {
  Json document = smallTemplate();
  document["articulations"][1]["markers"] = Json::parse(R"([
    {"label": "LTHI", "position": [62.5, -210.0, 12.0], "weight": 1, "noisy": true,
     "circle": {"axis": [0, -1, 0], "centre": [0, -210.0, 0], "radius": 63.641574462,
                "reference": [0.9820624415, 0, 0.1885559888]}},
    {"label": "LKNE", "position": [50, -420, 0], "weight": 0.5}])");
  return document;
}

}  // namespace

TEST(TemplateIo, SlidingCircleOfAMarkerRoundTripsExactly) {
  SkeletonTemplate skeleton = parseTemplate(smallTemplate().dump(), "small.json");
  MarkerAttachment sliding{"LTHI", Eigen::Vector3d(56.25, -187.5, 33.0), 0.75, true};
  sliding.circle = SlidingCircle{Eigen::Vector3d(0, -1, 0), Eigen::Vector3d(0, -187.5, 0), 65.0,
                                 Eigen::Vector3d(0.8, 0, 0.6)};
  ASSERT_EQ(sliding.circle->restPoint(), Eigen::Vector3d(52.0, -187.5, 39.0));
  sliding.localPosition = sliding.circle->restPoint();
  skeleton.articulation(skeleton.find("LeftUpLeg")).markers.push_back(sliding);
  skeleton.articulation(skeleton.find("LeftLeg"))
      .markers.push_back(MarkerAttachment{"LANK", Eigen::Vector3d(40, -400, 5), 0.5, false});

  const std::string text = templateToJson(skeleton);
  const Json document = Json::parse(text);
  const Json& marker = document["articulations"][1]["markers"][0];
  EXPECT_EQ(marker.dump(),
            R"({"label":"LTHI","position":[52.0,-187.5,39.0],"weight":0.75,"noisy":true,)"
            R"("circle":{"axis":[0.0,-1.0,0.0],"centre":[0.0,-187.5,0.0],"radius":65.0,)"
            R"("reference":[0.8,0.0,0.6]}})");
  EXPECT_FALSE(document["articulations"][3]["markers"][0].contains("circle"));

  const SkeletonTemplate copy = parseTemplate(text, "copy.json");
  const MarkerAttachment& back = copy.articulation(copy.find("LeftUpLeg")).markers.at(0);
  ASSERT_TRUE(back.circle.has_value());
  EXPECT_EQ(back.circle->axis, Eigen::Vector3d(0, -1, 0));
  EXPECT_EQ(back.circle->centre, Eigen::Vector3d(0, -187.5, 0));
  EXPECT_EQ(back.circle->radius, 65.0);
  EXPECT_EQ(back.circle->reference, Eigen::Vector3d(0.8, 0, 0.6));
  EXPECT_EQ(*back.localPosition, Eigen::Vector3d(52.0, -187.5, 39.0));
  EXPECT_TRUE(back.noisy);
  EXPECT_EQ(back.weight, 0.75);
  EXPECT_FALSE(copy.articulation(copy.find("LeftLeg")).markers.at(0).circle.has_value());
  EXPECT_EQ(templateToJson(copy), text);

  // Unit directions that are not short decimals read back bit for bit too, so a fitted
  // skeleton's digest is the same after a save and a load.
  MarkerAttachment& fitted = skeleton.articulation(skeleton.find("LeftUpLeg")).markers.at(0);
  fitted.circle->axis = Eigen::Vector3d(0.1, -1, 0.05).normalized();
  fitted.circle->reference =
      (Eigen::Vector3d(1, 0, 0.3) -
       fitted.circle->axis * fitted.circle->axis.dot(Eigen::Vector3d(1, 0, 0.3)))
          .normalized();
  fitted.circle->radius = 61.123456789;
  fitted.localPosition = fitted.circle->restPoint();
  const std::string fittedText = templateToJson(skeleton);
  const SkeletonTemplate fittedCopy = parseTemplate(fittedText, "fitted.json");
  const MarkerAttachment& fittedBack =
      fittedCopy.articulation(fittedCopy.find("LeftUpLeg")).markers.at(0);
  EXPECT_EQ(fittedBack.circle->axis, fitted.circle->axis);
  EXPECT_EQ(fittedBack.circle->reference, fitted.circle->reference);
  EXPECT_EQ(templateToJson(fittedCopy), fittedText);
}

TEST(TemplateIo, SlidingCircleIsNormalisedAndGivesThePositionWhenItIsLeftOut) {
  // The example of docs/file-formats.md.
  const SkeletonTemplate documented = parseTemplate(templateWithCircle().dump(), "small.json");
  const MarkerAttachment& thigh = documented.articulation(1).markers.at(0);
  ASSERT_TRUE(thigh.circle.has_value());
  EXPECT_NEAR((*thigh.localPosition - Eigen::Vector3d(62.5, -210, 12)).norm(), 0.0, 1e-12);
  EXPECT_NEAR(thigh.circle->reference.norm(), 1.0, 1e-15);
  EXPECT_NEAR((thigh.circle->restPoint() - Eigen::Vector3d(62.5, -210, 12)).norm(), 0.0, 1e-6);
  EXPECT_FALSE(documented.articulation(1).markers.at(1).circle.has_value());

  // Axis and reference of any length, the reference a little off perpendicular, no position.
  Json document = templateWithCircle();
  Json& marker = document["articulations"][1]["markers"][0];
  marker.erase("position");
  marker["circle"] = Json::parse(
      R"({"axis": [0, -2, 0], "centre": [0, -200, 0], "radius": 50, "reference": [3, 0.1, 4]})");
  const SkeletonTemplate skeleton = parseTemplate(document.dump(), "small.json");
  const SlidingCircle& circle = *skeleton.articulation(1).markers.at(0).circle;
  EXPECT_EQ(circle.axis, Eigen::Vector3d(0, -1, 0));
  EXPECT_NEAR((circle.reference - Eigen::Vector3d(0.6, 0, 0.8)).norm(), 0.0, 1e-15);
  EXPECT_NEAR(
      (*skeleton.articulation(1).markers.at(0).localPosition - Eigen::Vector3d(30, -200, 40))
          .norm(),
      0.0, 1e-12);
}

TEST(TemplateIo, SlidingCircleErrorsNameTheMarkerAndTheField) {
  const std::string at = "articulations[1] \"LeftUpLeg\": markers[0] \"LTHI\": \"circle\": ";
  auto circle = [](Json& d) -> Json& { return d["articulations"][1]["markers"][0]["circle"]; };
  // A change setting one field of the circle.
  auto set = [&](const std::string& key, const Json& value) {
    return [=](Json& d) { circle(d)[key] = value; };
  };
  const std::vector<ErrorCase> cases = {
      {"not an object", [&](Json& d) { circle(d) = 63.6; }, at + "must be an object, not a number"},
      {"missing radius", [&](Json& d) { circle(d).erase("radius"); },
       at + "missing field \"radius\""},
      {"missing axis", [&](Json& d) { circle(d).erase("axis"); }, at + "missing field \"axis\""},
      {"unknown field", set("center", {0, 0, 0}),
       at + "unknown field \"center\" (expected axis, centre, radius, reference)"},
      {"axis of 2", set("axis", {0, 1}), at + "\"axis\" must be an array of 3 numbers"},
      {"centre with null", set("centre", {0, nullptr, 0}),
       at + "\"centre\" must be an array of 3 numbers"},
      {"zero axis", set("axis", {0, 0, 0}), at + "\"axis\" must not be zero"},
      {"zero reference", set("reference", {0, 0, 0}), at + "\"reference\" must not be zero"},
      {"radius a string", set("radius", "63"), at + "\"radius\" must be a number, not a string"},
      {"zero radius", set("radius", 0), at + "\"radius\" must be positive"},
      {"negative radius", set("radius", -5), at + "\"radius\" must be positive"},
      {"absurd radius", set("radius", 2500),
       at + "\"radius\" 2500 mm is above the limit of 1000 mm"},
      {"reference along the axis", set("reference", {0, -1, 1}),
       at + "\"reference\" is 45 degrees from \"axis\"; it must be within 5 degrees of "
            "perpendicular"},
      {"position off the circle",
       [&](Json& d) { d["articulations"][1]["markers"][0]["position"] = {60, -210, 12}; },
       "articulations[1] \"LeftUpLeg\": markers[0] \"LTHI\": \"position\" is 2.5 mm from the "
       "circle's rest point (centre + radius * reference)"},
  };
  expectErrors(templateWithCircle(), cases, /*exact=*/true);
}

TEST(TemplateIo, MarkersWithoutACircleAreFixedAsBefore) {
  // A template written before circles were stored: markers with a position only.
  Json document = smallTemplate();
  document["articulations"][1]["markers"] = Json::parse(
      R"([{"label": "LTHI", "position": [62.5, -210.0, 12.0], "weight": 1, "noisy": true}])");
  const SkeletonTemplate skeleton = parseTemplate(document.dump(), "old.json");
  const MarkerAttachment& marker = skeleton.articulation(1).markers.at(0);
  EXPECT_FALSE(marker.circle.has_value());
  EXPECT_EQ(*marker.localPosition, Eigen::Vector3d(62.5, -210.0, 12.0));
  EXPECT_TRUE(marker.noisy);
  // Written again, it has no circle either: the document is unchanged for old skeletons.
  EXPECT_EQ(templateToJson(skeleton).find("circle"), std::string::npos);
}
