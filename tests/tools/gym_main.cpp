// skelfit-gym: writes a seeded synthetic gym trial (C3D) and its truth (JSON).
//
//   skelfit-gym --out FILE.c3d [--seed N] [--take N] [--seconds S] [--rate HZ] [--noise MM]
//               [--artefact MM] [--gaps FRACTION] [--range FRACTION] [--motion gym|walk|reach]
//               [--markerset NAME] [--truth FILE.json] [--bvh FILE.bvh] [--bvh-units mm|cm|m]
//               [--actor template|zoo] [--lab zup|yup] [--heading DEG]
//
// --take N gives another take (motion, noise, gaps) of the seed's actor. --actor zoo makes the
// seed's zoo actor (joint and marker placement off the template's, the motion varied, a seeded
// heading); --lab yup writes a Y-up lab; --heading turns the trial about the lab vertical.
// --bvh writes the true motion of the actor (its skeleton and per-frame poses) as BVH, Y up.

#include <cmath>
#include <cstdlib>
#include <exception>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "GymGenerator.h"
#include "TestSupport.h"
#include "skelfit/core/Bvh.h"
#include "skelfit/core/TrialIO.h"

using skelfit::test::GymMotion;
using skelfit::test::GymOptions;

namespace {

void printUsage(std::ostream& out) {
  out << "usage: skelfit-gym --out FILE.c3d [--seed N] [--take N] [--seconds S] [--rate HZ]\n"
         "                   [--noise MM] [--artefact MM] [--gaps FRACTION] [--range FRACTION]\n"
         "                   [--motion gym|walk|reach] [--markerset NAME] [--truth FILE.json]\n"
         "                   [--bvh FILE.bvh] [--bvh-units mm|cm|m]\n"
         "                   [--actor template|zoo] [--lab zup|yup] [--heading DEG]\n";
}

nlohmann::json vectorJson(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

std::string truthJson(const skelfit::test::GymTrial& gym, const GymOptions& options,
                      const std::string& motionName) {
  const skelfit::test::GymTruth& truth = gym.truth;
  const skelfit::SkeletonTemplate& skeleton = truth.skeleton;
  nlohmann::json document;
  document["format"] = "skelfit-gym-truth";
  document["version"] = 1;
  document["units"] = "mm";
  document["lab"] = truth.lab;
  const bool zoo = options.actor == skelfit::test::GymActor::kZoo;
  // Keys added with the zoo and the labs; a template actor's Z-up truth is as it always was.
  if (zoo) document["actor"] = "zoo";
  if (zoo || truth.headingDegrees != 0.0) document["heading"] = truth.headingDegrees;
  document["seed"] = options.seed;
  document["take"] = options.take;
  document["motion"] = motionName;
  document["rate"] = options.rate;
  document["frames"] = truth.poses.size();
  document["markerSet"] = truth.markerSet.name();
  nlohmann::json articulations = nlohmann::json::array();
  for (const skelfit::Articulation& a : skeleton.articulations()) {
    nlohmann::json item;
    item["name"] = a.name;
    item["parent"] =
        a.parent < 0 ? nlohmann::json() : nlohmann::json(skeleton.articulation(a.parent).name);
    item["lengthScale"] = a.lengthScale;
    nlohmann::json dofs = nlohmann::json::array();
    for (const skelfit::Dof& dof : a.dofs) dofs.push_back(dof.name);
    item["dofs"] = dofs;
    if (zoo) {
      // The zoo's geometry: the bone in the parent's frame (mm), the rest rotation and the DOF
      // axes (in the articulation's frame).
      item["offset"] = vectorJson(a.lengthScale * a.restTranslation);
      const Eigen::Quaterniond& r = a.restRotation;
      item["restRotation"] = {r.w(), r.x(), r.y(), r.z()};
      nlohmann::json axes = nlohmann::json::array();
      for (const skelfit::Dof& dof : a.dofs) axes.push_back(vectorJson(dof.axis));
      item["dofAxes"] = axes;
    }
    articulations.push_back(item);
  }
  document["articulations"] = articulations;
  document["boneLengths"] = truth.boneLengths;
  nlohmann::json markers = nlohmann::json::array();
  for (const skelfit::MarkerSetEntry& entry : truth.markerSet.entries()) {
    markers.push_back({{"label", entry.label},
                       {"segment", entry.segment},
                       {"localPosition", vectorJson(*entry.localPosition)}});
  }
  document["markers"] = markers;
  nlohmann::json joints = nlohmann::json::array();
  for (const auto& frame : truth.joints) {
    nlohmann::json row = nlohmann::json::array();
    for (const Eigen::Vector3d& p : frame) row.push_back(vectorJson(p));
    joints.push_back(row);
  }
  document["joints"] = joints;
  nlohmann::json poses = nlohmann::json::array();
  for (const skelfit::Pose& pose : truth.poses) {
    const Eigen::Quaterniond& q = pose.rootOrientation;
    poses.push_back({{"rootPosition", vectorJson(pose.rootPosition)},
                     {"rootOrientation", {q.w(), q.x(), q.y(), q.z()}},
                     {"dofs", pose.dofValues}});
  }
  document["poses"] = poses;
  return document.dump() + "\n";
}

}  // namespace

int main(int argc, char** argv) {
  GymOptions options;
  options.durationSeconds = 20.0;
  std::string out, truthFile, bvhFile, motionName = "gym";
  skelfit::BvhOptions bvhOptions;
  try {
    std::vector<std::string> args(argv + 1, argv + argc);
    for (size_t i = 0; i < args.size(); ++i) {
      const std::string& option = args[i];
      if (option == "--help" || option == "-h") {
        printUsage(std::cout);
        return 0;
      }
      if (i + 1 >= args.size()) throw std::invalid_argument(option + ": missing value");
      const std::string value = args[++i];
      if (skelfit::test::applyGymOption(option, value, &options)) continue;
      if (option == "--out") {
        out = value;
      } else if (option == "--truth") {
        truthFile = value;
      } else if (option == "--bvh") {
        bvhFile = value;
      } else if (option == "--bvh-units") {
        if (value == "mm") {
          bvhOptions.units = skelfit::BvhUnits::kMillimetres;
        } else if (value == "cm") {
          bvhOptions.units = skelfit::BvhUnits::kCentimetres;
        } else if (value == "m") {
          bvhOptions.units = skelfit::BvhUnits::kMetres;
        } else {
          throw std::invalid_argument("--bvh-units: expected mm, cm or m");
        }
      } else if (option == "--seed" || option == "--take") {
        const double number = skelfit::test::parseNumberOption(option, value);
        if (number < 0 || number > 4294967295.0 ||
            number != static_cast<double>(static_cast<long long>(number))) {
          throw std::invalid_argument(option + ": expected a non-negative integer");
        }
        (option == "--seed" ? options.seed : options.take) = static_cast<unsigned>(number);
      } else if (option == "--rate") {
        options.rate = skelfit::test::parseNumberOption(option, value);
      } else if (option == "--actor") {
        if (value == "template") {
          options.actor = skelfit::test::GymActor::kTemplate;
        } else if (value == "zoo") {
          options.actor = skelfit::test::GymActor::kZoo;
        } else {
          throw std::invalid_argument("--actor: expected template or zoo");
        }
      } else if (option == "--lab") {
        if (value == "zup") {
          options.lab = skelfit::test::GymLab::kZUp;
        } else if (value == "yup") {
          options.lab = skelfit::test::GymLab::kYUp;
        } else {
          throw std::invalid_argument("--lab: expected zup or yup");
        }
      } else if (option == "--heading") {
        const double degrees = skelfit::test::parseNumberOption(option, value);
        if (!std::isfinite(degrees)) throw std::invalid_argument("--heading: expected degrees");
        options.headingDegrees = degrees;
      } else if (option == "--markerset") {
        options.markerSet = value;
      } else if (option == "--motion") {
        motionName = value;
        if (value == "gym") {
          options.motion = GymMotion::kRangeOfMotion;
        } else if (value == "walk") {
          options.motion = GymMotion::kWalk;
        } else if (value == "reach") {
          options.motion = GymMotion::kReachAndSquat;
        } else {
          throw std::invalid_argument("--motion: expected gym, walk or reach");
        }
      } else {
        throw std::invalid_argument("unknown option " + option);
      }
    }
    if (out.empty()) throw std::invalid_argument("--out is required");
    if (!(options.durationSeconds > 0.0 && options.durationSeconds <= 3600.0)) {
      throw std::invalid_argument("--seconds: expected a duration in (0, 3600]");
    }
    if (!(options.rate > 0.0 && options.rate <= 10000.0)) {
      throw std::invalid_argument("--rate: expected a rate in (0, 10000]");
    }
    const skelfit::test::GymTrial gym = skelfit::test::generateGym(options);
    skelfit::writeC3d(gym.trial, out);
    if (!truthFile.empty()) {
      skelfit::writeFileAtomically(truthFile, truthJson(gym, options, motionName));
    }
    if (!bvhFile.empty()) {
      if (options.lab == skelfit::test::GymLab::kYUp) bvhOptions.labUp = skelfit::LabUpAxis::kY;
      skelfit::writeBvh(gym.truth.skeleton, gym.truth.poses, options.rate, bvhOptions, bvhFile);
    }
  } catch (const std::exception& error) {
    std::cerr << "skelfit-gym: " << error.what() << "\n";
    printUsage(std::cerr);
    return 2;
  }
  return 0;
}
