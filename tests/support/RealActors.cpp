#include "RealActors.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <initializer_list>
#include <set>
#include <sstream>
#include <stdexcept>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "TestSupport.h"
#include "skelfit/core/Error.h"

namespace skelfit::test {
namespace {

/// A positive finite number, or an InputError naming the file and what was expected.
double positiveNumber(const std::string& text, const std::string& file, const std::string& what) {
  const std::optional<double> number = parseWholeNumber(text);
  const double value = number.value_or(0.0);
  if (!number || !std::isfinite(value) || !(value > 0.0)) {
    throw InputError(ErrorKind::kInvalid, file,
                     what + " is not a positive number: '" + text + "'");
  }
  return value;
}

/// The index of the point `label` in `trial`, or std::invalid_argument naming it.
int pointIn(const MarkerTrial& trial, const std::string& label) {
  const int m = trial.markerIndex(label);
  if (m < 0) throw std::invalid_argument("the trial has no point " + label);
  return m;
}

/// The index of the joint `name` in `skeleton` (with a DOF when `withDof`), or
/// std::invalid_argument naming it.
int jointIn(const SkeletonTemplate& skeleton, const std::string& name, bool withDof) {
  const int j = skeleton.find(name);
  if (j < 0 || (withDof && skeleton.articulation(j).dofs.empty())) {
    throw std::invalid_argument("the skeleton has no joint " + name + (withDof ? " with a DOF" : ""));
  }
  return j;
}

constexpr double kDegrees = 180.0 / M_PI;

/// The lab direction of articulation j's first DOF axis in a pose whose segment frames are
/// `world` (a hinge's; for the ankle the talocrural).
Eigen::Vector3d firstDofAxis(const SkeletonTemplate& skeleton,
                             const std::vector<Eigen::Isometry3d>& world, int j) {
  const Articulation& a = skeleton.articulation(j);
  return world[a.parent].linear() * (a.restRotation * a.dofs[0].axis);
}

/// The angle between two axes (not directions), degrees in [0, 90].
double axisAngleDegrees(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::min(1.0, std::abs(a.normalized().dot(b.normalized())))) * kDegrees;
}

/// The frames of `trial` that `posed` marks as fitted in `poses` and in which every one of
/// `markers` is seen.
std::vector<int> posedFramesSeeing(const MarkerTrial& trial, const std::vector<Pose>& poses,
                                   const std::vector<std::uint8_t>& posed,
                                   std::initializer_list<int> markers) {
  std::vector<int> frames;
  const int n = std::min({trial.frameCount(), static_cast<int>(poses.size()),
                          static_cast<int>(posed.size())});
  for (int f = 0; f < n; ++f) {
    if (!posed[f]) continue;
    bool seen = true;
    for (int m : markers) seen = seen && !trial.isMissing(f, m);
    if (seen) frames.push_back(f);
  }
  return frames;
}

}  // namespace

std::map<std::string, double> readAsfBoneLengths(const std::filesystem::path& path) {
  const std::string file = path.string();
  std::ifstream in(path);
  if (!in) throw InputError(ErrorKind::kIo, file, "cannot be read");
  enum class Section { kOther, kUnits, kBones };
  Section section = Section::kOther;
  bool sawBones = false, inBlock = false;
  double unit = 1.0;
  std::string name, length;
  int blockLine = 0, lineNumber = 0;
  std::map<std::string, double> raw;
  for (std::string line; std::getline(in, line);) {
    ++lineNumber;
    std::istringstream words(line);
    std::string key;
    if (!(words >> key) || key[0] == '#') continue;
    if (key[0] == ':') {
      if (inBlock) {
        throw InputError(ErrorKind::kInvalid, file,
                         "bone block of line " + std::to_string(blockLine) + " has no 'end'");
      }
      section = key == ":units" ? Section::kUnits : key == ":bonedata" ? Section::kBones
                                                                        : Section::kOther;
      sawBones = sawBones || section == Section::kBones;
      continue;
    }
    if (section == Section::kUnits && key == "length") {
      std::string value;
      words >> value;
      unit = positiveNumber(value, file, ":units length");
    } else if (section == Section::kBones) {
      if (key == "begin") {
        inBlock = true;
        blockLine = lineNumber;
        name.clear();
        length.clear();
      } else if (key == "end") {
        if (!inBlock) {
          throw InputError(ErrorKind::kInvalid, file,
                           "line " + std::to_string(lineNumber) + ": 'end' without 'begin'");
        }
        inBlock = false;
        const std::string where = "bone block of line " + std::to_string(blockLine);
        if (name.empty()) throw InputError(ErrorKind::kInvalid, file, where + " has no name");
        if (length.empty()) {
          throw InputError(ErrorKind::kInvalid, file, "bone " + name + " has no length");
        }
        if (raw.count(name)) throw InputError(ErrorKind::kInvalid, file, "bone " + name + " is named twice");
        raw[name] = positiveNumber(length, file, "the length of bone " + name);
      } else if (inBlock && key == "name") {
        words >> name;
      } else if (inBlock && key == "length") {
        words >> length;
      }
    }
  }
  if (inBlock) {
    throw InputError(ErrorKind::kInvalid, file,
                     "bone block of line " + std::to_string(blockLine) + " has no 'end'");
  }
  if (!sawBones) throw InputError(ErrorKind::kInvalid, file, "no :bonedata section");
  std::map<std::string, double> lengths;
  for (const auto& [bone, value] : raw) lengths[bone] = value * 25.4 / unit;
  return lengths;
}

MarkerTrial cutTrial(const MarkerTrial& trial, int begin, int end, int step,
                     const std::vector<std::string>& labels) {
  if (step < 1) throw std::invalid_argument("cut: the step must be at least 1");
  if (begin < 0 || end > trial.frameCount() || begin >= end) {
    throw std::invalid_argument("cut: frames " + std::to_string(begin) + " to " +
                                std::to_string(end) + " are not inside the trial's " +
                                std::to_string(trial.frameCount()));
  }
  std::vector<int> kept;
  if (labels.empty()) {
    for (int m = 0; m < trial.markerCount(); ++m) kept.push_back(m);
  } else {
    const std::set<std::string> wanted(labels.begin(), labels.end());
    for (const std::string& label : labels) {
      if (trial.markerIndex(label) < 0) throw std::invalid_argument("cut: no marker " + label);
    }
    for (int m = 0; m < trial.markerCount(); ++m) {
      if (wanted.count(trial.labels()[m])) kept.push_back(m);
    }
  }
  std::vector<std::string> keptLabels;
  for (int m : kept) keptLabels.push_back(trial.labels()[m]);
  const int frames = (end - begin + step - 1) / step;
  MarkerTrial out(keptLabels, frames, trial.rate() / step);
  out.setFirstFrame(trial.firstFrame() + begin);
  out.setSourceUnits(trial.sourceUnits());
  for (int f = 0; f < frames; ++f) {
    const int source = begin + f * step;
    for (size_t k = 0; k < kept.size(); ++k) {
      if (!trial.isMissing(source, kept[k])) {
        out.setPosition(f, static_cast<int>(k), trial.position(source, kept[k]));
      }
    }
  }
  return out;
}

MarkerTrial markerSetMarkersOnly(const MarkerTrial& trial, const MarkerSet& markerSet) {
  const MarkerMatch match = markerSet.match(trial.labels());
  std::vector<std::string> labels;
  for (int m = 0; m < trial.markerCount(); ++m) {
    if (match.entryOfMarker[m] >= 0) labels.push_back(trial.labels()[m]);
  }
  if (labels.empty()) {
    throw std::invalid_argument("no marker of the trial is in the marker set " + markerSet.name());
  }
  return cutTrial(trial, 0, trial.frameCount(), 1, labels);
}

const std::vector<NexusJointCentre>& nexusJointCentres() {
  static const std::vector<NexusJointCentre> centres = {
      {"LFEO", "LeftLeg"},      {"RFEO", "RightLeg"},      {"LTIO", "LeftFoot"},
      {"RTIO", "RightFoot"},    {"LHUO", "LeftForeArm"},   {"RHUO", "RightForeArm"},
      {"LRAO", "LeftHand"},     {"RRAO", "RightHand"},     {"LCLO", "LeftArm"},
      {"RCLO", "RightArm"}};
  return centres;
}

Eigen::Vector3d chordJointCentre(const Eigen::Vector3d& proximal, const Eigen::Vector3d& marker,
                                 double distance, const Eigen::Vector3d& axis) {
  const Eigen::Vector3d toProximal = proximal - marker;
  const double span = toProximal.norm();
  if (!(distance > 0.0 && distance < span) || !(axis.norm() > 0.0)) {
    return Eigen::Vector3d::Constant(NAN);
  }
  // X - marker = (distance^2 / span) e + r (cos t u + sin t v): the right angle at X puts X on
  // the sphere over the diameter marker-proximal, and on the sphere of `distance` about marker.
  const Eigen::Vector3d e = toProximal / span;
  const double along = distance * distance / span;
  const double radius = std::sqrt(distance * distance - along * along);
  const Eigen::Vector3d a = axis.normalized();
  Eigen::Vector3d across = a - e * a.dot(e);
  if (!(across.norm() > 1e-9)) return Eigen::Vector3d::Constant(NAN);
  across.normalize();
  // (X - marker).a = along e.a + radius cos(t) |a across e|: largest at t = 0.
  return marker + along * e + radius * across;
}

std::vector<ChordComparison> compareWithChordCentres(const MarkerTrial& trial,
                                                     const SkeletonTemplate& skeleton,
                                                     const std::vector<Pose>& poses,
                                                     const std::vector<std::uint8_t>& posed) {
  const auto point = [&](const std::string& label) { return pointIn(trial, label); };
  const auto joint = [&](const std::string& name) { return jointIn(skeleton, name, true); };
  std::vector<ChordComparison> out;
  for (const std::string side : {"L", "R"}) {
    const std::string name = side == "L" ? "Left" : "Right";
    const int hip = point(side + "FEP"), lateral = point(side + "FEL"), knee = point(side + "FEO"),
              ankle = point(side + "TIO"), kne = point(side + "KNE"), ank = point(side + "ANK");
    const int hipJoint = joint(name + "UpLeg"), kneeJoint = joint(name + "Leg"),
              ankleJoint = joint(name + "Foot");
    ChordComparison sums[3] = {{name + "UpLeg", 0}, {name + "Leg", 0, 0, 0, 0},
                               {name + "Foot", 0, 0, 0}};
    int frames = 0;
    std::vector<Eigen::Isometry3d> world;
    for (int f : posedFramesSeeing(trial, poses, posed, {hip, lateral, knee, ankle, kne, ank})) {
      forwardKinematics(skeleton, poses[f], &world);
      const auto at = [&](int m) { return Eigen::Vector3d(trial.position(f, m)); };
      const auto inward = [&](const Eigen::Vector3d& axis, int marker, int centre) {
        const Eigen::Vector3d unit = axis.normalized();
        return Eigen::Vector3d((at(centre) - at(marker)).dot(unit) < 0.0 ? -unit : unit);
      };
      const Eigen::Vector3d kneeAxis = inward(firstDofAxis(skeleton, world, kneeJoint), kne, knee);
      const Eigen::Vector3d ankleAxis =
          inward(firstDofAxis(skeleton, world, ankleJoint), ank, ankle);
      const Eigen::Vector3d chordKnee =
          chordJointCentre(at(hip), at(kne), (at(knee) - at(kne)).norm(), kneeAxis);
      const Eigen::Vector3d chordAnkle =
          chordJointCentre(chordKnee, at(ank), (at(ankle) - at(ank)).norm(), ankleAxis);
      if (!chordKnee.allFinite() || !chordAnkle.allFinite()) continue;
      const struct {
        int joint;
        Eigen::Vector3d reference, axis, above;
      } rows[3] = {{hipJoint, at(hip), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()},
                   {kneeJoint, chordKnee, kneeAxis, at(hip)},
                   {ankleJoint, chordAnkle, ankleAxis, chordKnee}};
      for (int r = 0; r < 3; ++r) {
        const Eigen::Vector3d d = world[rows[r].joint].translation() - rows[r].reference;
        sums[r].mean += d.norm();
        if (r == 0) continue;
        const Eigen::Vector3d& a = rows[r].axis;
        const Eigen::Vector3d up = rows[r].above - rows[r].reference;
        sums[r].inward += d.dot(a);
        sums[r].proximal += d.dot((up - a * a.dot(up)).normalized());
      }
      const Eigen::Vector3d nexusAxis = (at(lateral) - at(knee)).normalized();
      sums[1].axisAngleDeg += axisAngleDegrees(nexusAxis, kneeAxis);
      ++frames;
    }
    for (ChordComparison& row : sums) {
      row.frames = frames;
      for (double* value : {&row.mean, &row.inward, &row.proximal, &row.axisAngleDeg}) {
        *value = frames > 0 && std::isfinite(*value) ? *value / frames : NAN;
      }
      out.push_back(row);
    }
  }
  return out;
}

std::vector<FlexionComparison> compareFlexionWithNexus(const MarkerTrial& trial,
                                                       const SkeletonTemplate& skeleton,
                                                       const std::vector<Pose>& poses,
                                                       const std::vector<std::uint8_t>& posed) {
  const auto point = [&](const std::string& label) { return pointIn(trial, label); };
  const auto joint = [&](const std::string& name) { return jointIn(skeleton, name, false); };
  const int lasi = point("LASI"), rasi = point("RASI"), lpsi = point("LPSI"), rpsi = point("RPSI");
  std::vector<FlexionComparison> out;
  std::vector<Eigen::Isometry3d> world;
  for (const std::string side : {"L", "R"}) {
    const std::string name = side == "L" ? "Left" : "Right";
    const int hip = point(side + "FEP"), knee = point(side + "FEO"), ankle = point(side + "TIO"),
              shoulder = point(side + "CLO"), elbow = point(side + "HUO"), wrist = point(side + "RAO");
    const int hipJoint = joint(name + "UpLeg"), kneeJoint = joint(name + "Leg"),
              ankleJoint = joint(name + "Foot"), shoulderJoint = joint(name + "Arm"),
              elbowJoint = joint(name + "ForeArm"), wristJoint = joint(name + "Hand");
    // Per row (hip, knee, elbow): the fitted and Nexus's angle of every frame used.
    std::vector<double> fitted[3], nexus[3];
    for (int f : posedFramesSeeing(trial, poses, posed, {lasi, rasi, lpsi, rpsi, hip, knee, ankle,
                                                          shoulder, elbow, wrist})) {
      const auto at = [&](int m) { return Eigen::Vector3d(trial.position(f, m)); };
      const Eigen::Vector3d y = (at(lasi) - at(rasi)).normalized();
      Eigen::Vector3d x = 0.5 * (at(lasi) + at(rasi) - at(lpsi) - at(rpsi));
      x = (x - y * y.dot(x)).normalized();
      const Eigen::Vector3d z = x.cross(y);
      const auto hipFlexion = [&](const Eigen::Vector3d& thigh) {
        return std::atan2(thigh.dot(x), -thigh.dot(z)) * kDegrees;
      };
      const auto between = [&](const Eigen::Vector3d& upper, const Eigen::Vector3d& lower) {
        return std::atan2(upper.cross(lower).norm(), upper.dot(lower)) * kDegrees;
      };
      const auto centre = [&](int j) { return Eigen::Vector3d(world[j].translation()); };
      forwardKinematics(skeleton, poses[f], &world);
      const Eigen::Vector3d fitThigh = centre(kneeJoint) - centre(hipJoint);
      const Eigen::Vector3d nexusThigh = at(knee) - at(hip);
      fitted[0].push_back(hipFlexion(fitThigh));
      nexus[0].push_back(hipFlexion(nexusThigh));
      fitted[1].push_back(between(fitThigh, centre(ankleJoint) - centre(kneeJoint)));
      nexus[1].push_back(between(nexusThigh, at(ankle) - at(knee)));
      fitted[2].push_back(between(centre(elbowJoint) - centre(shoulderJoint),
                                  centre(wristJoint) - centre(elbowJoint)));
      nexus[2].push_back(between(at(elbow) - at(shoulder), at(wrist) - at(elbow)));
    }
    for (int r = 0; r < 3; ++r) {
      FlexionComparison row;
      row.joint = name + (r == 0 ? "UpLeg" : r == 1 ? "Leg" : "ForeArm");
      const int n = static_cast<int>(fitted[r].size());
      row.frames = n;
      if (n >= 2) {
        double meanFit = 0.0, meanNexus = 0.0;
        row.nexusLow = row.nexusHigh = nexus[r][0];
        for (int i = 0; i < n; ++i) {
          meanFit += fitted[r][i] / n;
          meanNexus += nexus[r][i] / n;
          row.nexusLow = std::min(row.nexusLow, nexus[r][i]);
          row.nexusHigh = std::max(row.nexusHigh, nexus[r][i]);
        }
        double fitVar = 0.0, nexusVar = 0.0, covariance = 0.0;
        for (int i = 0; i < n; ++i) {
          const double a = fitted[r][i] - meanFit, b = nexus[r][i] - meanNexus;
          fitVar += a * a;
          nexusVar += b * b;
          covariance += a * b;
        }
        row.offset = meanFit - meanNexus;
        row.sd = std::sqrt(std::max(0.0, fitVar + nexusVar - 2.0 * covariance) / (n - 1));
        row.correlation = covariance / std::sqrt(fitVar * nexusVar);
      }
      out.push_back(row);
    }
  }
  return out;
}

std::vector<KneeAxisComparison> compareKneeAxesWithNexusSegments(
    const MarkerTrial& trial, const SkeletonTemplate& skeleton, const std::vector<Pose>& poses,
    const std::vector<std::uint8_t>& posed) {
  const auto point = [&](const std::string& label) { return pointIn(trial, label); };
  std::vector<KneeAxisComparison> out;
  std::vector<Eigen::Isometry3d> world;
  for (const std::string side : {"L", "R"}) {
    KneeAxisComparison row;
    row.joint = (side == "L" ? "Left" : "Right") + std::string("Leg");
    const int knee = jointIn(skeleton, row.joint, true);
    const int fo = point(side + "FEO"), fl = point(side + "FEL"), fp = point(side + "FEP"),
              to = point(side + "TIO"), tl = point(side + "TIL"), tp = point(side + "TIP");
    // Per usable frame: the femur's and the tibia's rotation (columns forward, lateral, up).
    const std::vector<int> frames =
        posedFramesSeeing(trial, poses, posed, {fo, fl, fp, to, tl, tp});
    std::vector<Eigen::Matrix3d> femur, tibia;
    const auto frameOf = [&](int f, int o, int l, int p) {
      const Eigen::Vector3d origin = trial.position(f, o);
      const Eigen::Vector3d y = (trial.position(f, l) - origin).normalized();
      Eigen::Vector3d z = trial.position(f, p) - origin;
      z = (z - y * y.dot(z)).normalized();
      Eigen::Matrix3d r;
      r << y.cross(z), y, z;
      return r;
    };
    for (int f : frames) {
      femur.push_back(frameOf(f, fo, fl, fp));
      tibia.push_back(frameOf(f, to, tl, tp));
    }
    row.frames = static_cast<int>(frames.size());
    // The tibia in the femur's frame; the rotation from frame i to frame j in femur coordinates.
    Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
    for (size_t i = 0; i < frames.size(); ++i) {
      const Eigen::Matrix3d ri = femur[i].transpose() * tibia[i];
      for (size_t j = i + 1; j < frames.size(); ++j) {
        const Eigen::AngleAxisd turn(femur[j].transpose() * tibia[j] * ri.transpose());
        if (turn.angle() < 20.0 / kDegrees) continue;
        scatter += turn.angle() * turn.axis() * turn.axis().transpose();
      }
    }
    if (!(scatter.trace() > 0.0)) {
      out.push_back(row);
      continue;
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(scatter);
    const Eigen::Vector3d functional = eigen.eigenvectors().col(2);  // in the femur's frame
    row.share = eigen.eigenvalues()(2) / eigen.eigenvalues().sum();
    row.nexusToFunctionalDeg = axisAngleDegrees(functional, Eigen::Vector3d::UnitY());
    double toFunctional = 0.0, toNexus = 0.0;
    for (size_t i = 0; i < frames.size(); ++i) {
      forwardKinematics(skeleton, poses[frames[i]], &world);
      const Eigen::Vector3d fitted = firstDofAxis(skeleton, world, knee);
      toFunctional += axisAngleDegrees(fitted, femur[i] * functional);
      toNexus += axisAngleDegrees(fitted, femur[i].col(1));
    }
    row.fitToFunctionalDeg = toFunctional / frames.size();
    row.fitToNexusDeg = toNexus / frames.size();
    out.push_back(row);
  }
  return out;
}

std::vector<std::vector<Eigen::Vector3d>> posedJoints(const SkeletonTemplate& skeleton,
                                                      const std::vector<Pose>& poses,
                                                      const std::vector<std::uint8_t>& posed) {
  std::vector<std::vector<Eigen::Vector3d>> joints(poses.size());
  for (size_t f = 0; f < poses.size(); ++f) {
    if (posed[f]) joints[f] = jointPositions(skeleton, poses[f]);
  }
  return joints;
}

double meanDistance(const MarkerTrial& trial, const std::string& point, int joint,
                    const std::vector<std::vector<Eigen::Vector3d>>& joints, int* frames) {
  const int m = trial.markerIndex(point);
  double sum = 0.0;
  *frames = 0;
  if (m < 0) return NAN;
  for (int f = 0; f < trial.frameCount() && f < static_cast<int>(joints.size()); ++f) {
    if (trial.isMissing(f, m) || joints[f].empty() || !joints[f][joint].allFinite()) continue;
    sum += (joints[f][joint] - trial.position(f, m)).norm();
    ++*frames;
  }
  return *frames > 0 ? sum / *frames : NAN;
}

std::vector<MidpointComparison> openSimEpicondylesAndMalleoli() {
  std::vector<MidpointComparison> rows;
  for (const std::string side : {"L", "R"}) {
    const std::string name = side == "L" ? "Left" : "Right";
    rows.push_back({name + "Leg", side + ".Knee.Lat", side + ".Knee.Med"});
    rows.push_back({name + "Foot", side + ".Ankle.Lat", side + ".Ankle.Med"});
  }
  return rows;
}

void compareWithMarkerMidpoints(const MarkerTrial& trial, const SkeletonTemplate& skeleton,
                                const std::vector<Pose>& poses,
                                const std::vector<std::uint8_t>& posed,
                                std::vector<MidpointComparison>* rows) {
  std::vector<Eigen::Isometry3d> world;
  for (MidpointComparison& row : *rows) {
    const int j = skeleton.find(row.joint);
    const int a = trial.markerIndex(row.lateral), b = trial.markerIndex(row.medial);
    if (j < 0) throw std::invalid_argument("the skeleton has no joint " + row.joint);
    if (a < 0 || b < 0) {
      throw std::invalid_argument("the trial has no marker " + (a < 0 ? row.lateral : row.medial));
    }
    double sum = 0.0;
    row.frames = 0;
    for (int f : posedFramesSeeing(trial, poses, posed, {a, b})) {
      forwardKinematics(skeleton, poses[f], &world);
      sum += (world[j].translation() - 0.5 * (trial.position(f, a) + trial.position(f, b))).norm();
      ++row.frames;
    }
    row.mean = row.frames > 0 ? sum / row.frames : NAN;
  }
}

const std::vector<std::string>& nexusSegmentOrigins() {
  static const std::vector<std::string> origins = {
      "PELO", "LFEO", "LTIO", "LFOO", "LTOO", "RFEO", "RTIO", "RFOO", "RTOO", "HEDO", "LCLO",
      "RCLO", "TRXO", "LHUO", "LRAO", "LHNO", "RHUO", "RRAO", "RHNO"};
  return origins;
}

const std::vector<std::string>& nexusFemurAxisPoints() {
  static const std::vector<std::string> points = {"LFEP", "LFEL", "RFEP", "RFEL"};
  return points;
}

const std::vector<std::string>& nexusTibiaAxisPoints() {
  static const std::vector<std::string> points = {"LTIL", "LTIP", "RTIL", "RTIP"};
  return points;
}

}  // namespace skelfit::test
