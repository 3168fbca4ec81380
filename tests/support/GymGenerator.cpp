#include "GymGenerator.h"

#include "TestSupport.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <random>
#include <stdexcept>

#include "skelfit/core/Resources.h"
#include "skelfit/core/TrialIO.h"

// How a gym trial is made.
//
// Actor. Every articulation i gets a length scale p_i = scale * (1 + v_i), v_i uniform in +-4 %;
// the two articulations of a lateral pair share v, and when the bone joins two lateral joints
// (arm, forearm, hand, thigh, shank, foot) one side is lengthened and the other shortened by half
// of `asymmetry` (times a factor in [0.7, 1.3], random side). Pelvis and shoulder-girdle widths
// stay symmetric so the root remains midway between the hip centres. Scaling t_i keeps its
// direction, so the knee offset stays perpendicular to the flexion axis: the knee centre remains
// the point of the axis nearest the hip centre. A marker's true local position is its nominal one
// times the scale of its segment (the mean scale of the segment's child bones, its own for a leaf)
// plus a seeded offset of 2-5 mm.
//
// Motion. DOF trajectories are keyframes joined by the quintic smoothstep
// s(u) = 6u^5 - 15u^4 + 10u^3, whose first and second derivatives vanish at both ends, so every
// trajectory is C2 and never leaves the interval spanned by its keys (all keys are inside the
// template limits). The walk is analytic (harmonics of the gait phase). The template frame (Y up,
// Z forward, X left) is carried to the Z-up lab by a fixed rotation (template X -> lab Y,
// Y -> Z, Z -> X) after the pelvis tilt and obliquity and before the heading about the lab Z; the
// root height is chosen per frame so that a smooth minimum, -tau log sum exp(-z/tau) with
// tau = 12 mm, of the heights of the sole points of both feet is zero: the actor stands on the
// floor z = 0.
//
// Skin artefact. Marker m on segment s moves in the segment frame by
//   d_m(q) = A_m * sum_j w_j * (c_j sin(pi/2 x_j) + e_j (1 - cos(pi/2 x_j)))
// where j runs over the DOFs of the segment's own joint and of its child joints,
// x_j = (q_j - neutral_j) / range_j is the DOF's excursion normalised by its exercise range,
// c_j, e_j are seeded directions and the weights w_j are scaled so that the largest |sum| a
// single DOF causes at an extreme of its exercise is 1; the sum s is then softly saturated,
// d_m = A_m s / (1 + |s|^8)^(1/8), so |d_m| < A_m, a single DOF at its extreme gives 0.92 A_m
// and several joints at their extremes together approach A_m. A_m is `skinArtefactMm` on thigh and
// upper-arm segments, half of it on shank and forearm, a fifth elsewhere.
//
// Zoo actors (GymActor::kZoo). After the bone lengths above, the joint placement is moved off
// the template's, in mm in the parent segment's frame: each hip centre by a uniform +-15 mm per
// axis, the lumbar (Spine) and neck pivots by +-20 mm, each sternoclavicular (Shoulder) and
// gleno-humeral (Arm) joint by +-25 mm. The pelvis frame is then re-centred midway between the
// hip centres (its markers and the lumbar pivot shifted with it), so the root stays the hips'
// midpoint as the solver reports it. Each knee's flexion axis is tilted by 1-5 degrees about a
// random direction perpendicular to it; to keep the knee centre the point of its axis midway
// between the hip and ankle centres along it (the convention of the solver and of the truth
// here), the knee joint is moved along the tilted axis to that point and the shank's content
// (ankle, markers) moved back, so the shank is physically unchanged. Each forearm gets a carrying angle of 5-15 degrees: the forearm's
// content (its twist axis, the wrist and hand, its markers) is turned about the elbow so the
// forearm leaves the humerus's line toward the template's up (lateral in the anatomical
// position) while the flexion axis stays the template's. A marker's true position is its nominal
// one scaled as above, carried with these changes, plus an offset of uniform direction and length
// 0-20 mm whose component toward the segment's bones (the nearest point of the segments from its
// joint to its child joints or end site) is reflected outward, so no marker sinks into the body.
// The motion of a zoo actor is varied per take: each DOF's exercise amplitude by a factor in
// [0.75, 1], the gym's pace by [0.85, 1.2], the neutral posture (arm abduction, elbow and knee
// flexion); its heading is seeded unless given.
//
// Lab. The trial is generated in the Z-up lab, then (when asked) turned about Z by the heading
// and, for a Y-up lab, by (x, y, z) -> (x, z, -y); the truth's poses, joints and markers alike.
//
// Random streams. Each aspect (actor, motion, artefact directions, noise, gaps) draws from its own
// std::mt19937 seeded through std::seed_seq with (seed, aspect) (motion, noise and gaps offset by
// the take), with its own conversion to uniform and Gaussian numbers (Box-Muller), so the actor of
// a seed is the same whatever the motion, take, duration or noise, and the numbers do not depend
// on the standard library.

namespace skelfit::test {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDegree = kPi / 180.0;
const double kNeutral = std::numeric_limits<double>::quiet_NaN();

enum Stream : unsigned {
  kActorStream = 1,
  kMotionStream,
  kArtefactStream,
  kNoiseStream,
  kGapStream,
  kZooActorStream,   // the zoo's joint and marker placement
  kZooMotionStream,  // the zoo's motion variation and heading (offset by the take)
};
// Streams of take t (t > 0) are offset by t times this: another motion, noise and gaps of the
// same actor.
constexpr unsigned kTakeStride = 256u;

/// Deterministic random numbers from a seeded Mersenne twister.
class Random {
 public:
  Random(unsigned seed, unsigned stream) {
    std::seed_seq sequence{seed, stream, 0x9e3779b9u};
    engine_.seed(sequence);
  }
  /// Uniform in [0, 1) with 53 random bits.
  double uniform() {
    const std::uint64_t high = engine_() >> 5;
    const std::uint64_t low = engine_() >> 6;
    return (static_cast<double>(high) * 67108864.0 + static_cast<double>(low)) / 9007199254740992.0;
  }
  double uniform(double lower, double upper) { return lower + (upper - lower) * uniform(); }
  /// Uniform integer in [lower, upper].
  int uniformInt(int lower, int upper) {
    const int value = lower + static_cast<int>(uniform() * (upper - lower + 1));
    return std::min(value, upper);
  }
  /// Standard normal (Box-Muller, both values used).
  double gaussian() {
    if (hasSpare_) {
      hasSpare_ = false;
      return spare_;
    }
    double u = 0.0;
    while (u <= 0.0) u = uniform();
    const double v = uniform();
    const double radius = std::sqrt(-2.0 * std::log(u));
    spare_ = radius * std::sin(2.0 * kPi * v);
    hasSpare_ = true;
    return radius * std::cos(2.0 * kPi * v);
  }
  Eigen::Vector3d unitVector() {
    Eigen::Vector3d v;
    do {
      v = Eigen::Vector3d(gaussian(), gaussian(), gaussian());
    } while (v.norm() < 1e-6);
    return v.normalized();
  }

 private:
  std::mt19937 engine_;
  bool hasSpare_ = false;
  double spare_ = 0.0;
};

double smoothstep(double u) {
  if (u <= 0.0) return 0.0;
  if (u >= 1.0) return 1.0;
  return u * u * u * (10.0 + u * (-15.0 + 6.0 * u));
}

/// Integral of smoothstep from 0 to u.
double smoothstepIntegral(double u) {
  if (u <= 0.0) return 0.0;
  if (u >= 1.0) return u - 0.5;
  const double u4 = u * u * u * u;
  return u4 * (2.5 + u * (-3.0 + u));
}

/// A scalar trajectory through keyframes, joined by the C2 quintic smoothstep.
class Channel {
 public:
  void addKey(double time, double value) {
    if (!keys_.empty() && time <= keys_.back().first) {
      if (time < keys_.back().first - 1e-12) throw std::logic_error("keys out of order");
      keys_.back().second = value;
      return;
    }
    keys_.emplace_back(time, value);
  }
  bool empty() const { return keys_.empty(); }
  double lastTime() const { return keys_.empty() ? 0.0 : keys_.back().first; }
  double lastValue() const { return keys_.back().second; }
  double evaluate(double time) const {
    if (keys_.empty()) return 0.0;
    if (time <= keys_.front().first) return keys_.front().second;
    if (time >= keys_.back().first) return keys_.back().second;
    const auto next = std::upper_bound(
        keys_.begin(), keys_.end(), time,
        [](double t, const std::pair<double, double>& key) { return t < key.first; });
    const auto previous = next - 1;
    const double u = (time - previous->first) / (next->first - previous->first);
    return previous->second + (next->second - previous->second) * smoothstep(u);
  }

 private:
  std::vector<std::pair<double, double>> keys_;
};

/// Pelvis placement before the floor constraint: lab XY (mm), heading about the lab Z, forward
/// tilt about the template X and obliquity about the template Z (radians).
struct RootState {
  Eigen::Vector2d position = Eigen::Vector2d::Zero();
  double heading = 0.0;
  double tilt = 0.0;
  double obliquity = 0.0;
};

/// Per DOF: its flat index, limits, neutral posture and exercise range (radians).
struct DofInfo {
  std::string name;  // "Articulation.dof"
  double lower = 0.0;
  double upper = 0.0;
  double neutral = 0.0;
  double exerciseLow = 0.0;   // lowest value the exercise asks for
  double exerciseHigh = 0.0;  // highest value the exercise asks for
};

/// One row of an exercise: a DOF and its successive targets in degrees (NaN: back to neutral).
struct Row {
  std::string dof;
  std::vector<double> degrees;
};
using Exercise = std::vector<Row>;

std::string mirrorName(const std::string& name) {
  if (name.rfind("Left", 0) == 0) return "Right" + name.substr(4);
  if (name.rfind("Right", 0) == 0) return "Left" + name.substr(5);
  return name;
}

Exercise mirrored(const Exercise& exercise) {
  Exercise out = exercise;
  for (Row& row : out) row.dof = mirrorName(row.dof);
  return out;
}

const double N = kNeutral;

// The calibration gym, in three concurrent tracks on disjoint DOFs. Values are for the left side;
// the template's right-side axes mirror the left ones, so the same values mirror the motion.
std::vector<Exercise> legExercises() {
  return {
      // Hip circle: flexion, abduction, extension, adduction (slightly flexed to clear the
      // standing leg).
      {{"LeftUpLeg.flex", {90, 0, -20, 15, N}}, {"LeftUpLeg.abduct", {0, 40, 0, -20, N}}},
      // Foot lifted: knee straight to 100 degrees, then hip twist, ankle and toes.
      {{"LeftUpLeg.flex", {30, 30, 30, 30, 30, 30, 30, 30, N}},
       {"LeftLeg.flex", {0, 100, 45, 45, 45, 45, 45, 45, N}},
       {"LeftUpLeg.twist", {N, N, 35, -35, N, N, N, N, N}},
       {"LeftFoot.dorsiflex", {N, N, N, N, 20, -35, N, N, N}},
       {"LeftFoot.invert", {N, N, N, N, N, N, 20, -20, N}},
       {"LeftToeBase.flex", {N, N, N, N, 40, -20, N, N, N}}},
  };
}

std::vector<Exercise> armExercises() {
  return {
      {{"LeftArm.abduct", {0, 0, 0, 0, 0, N}}, {"LeftArm.flex", {N, 110, N, -30, N, N}}},
      {{"LeftArm.abduct", {80, N, -85, N}}},
      {{"LeftArm.abduct", {-30, -30, -30, -30, N}},
       {"LeftForeArm.flex", {90, 90, 90, 90, N}},
       {"LeftArm.twist", {N, 70, -70, N, N}}},
      {{"LeftForeArm.flex", {0, 130, 0, 130, N}}},
      {{"LeftForeArm.flex", {90, 90, 90, 90, 90, 90, N}},
       {"LeftForeArm.twist", {N, 80, -80, N, N, N, N}},
       {"LeftHand.flex", {N, N, N, 60, -60, N, N}}},
      {{"LeftShoulder.elevate", {30, N, -10, N, N, N}},
       {"LeftShoulder.protract", {N, N, N, 20, -20, N}},
       {"LeftHand.deviate", {25, N, -25, N, N, N}}},
  };
}

Exercise axialExercise(const std::string& joint, double flexHigh, double flexLow, double bend,
                       double twist) {
  return {{joint + ".flex", {flexHigh, 0, flexLow, 0, N, N, N, N}},
          {joint + ".bend", {0, bend, 0, -bend, N, N, N, N}},
          {joint + ".twist", {N, N, N, N, N, twist, -twist, N}}};
}

std::vector<Exercise> axialExercises() {
  return {axialExercise("Neck", 45, -35, 30, 50), axialExercise("Spine", 35, -20, 20, 25),
          axialExercise("Head", 30, -30, 20, 35), axialExercise("Spine1", 30, -15, 15, 20)};
}

/// Neutral standing posture (degrees): arms lowered, elbows and knees slightly bent.
std::map<std::string, double> neutralPosture() {
  return {{"LeftArm.abduct", -65},   {"RightArm.abduct", -65}, {"LeftForeArm.flex", 15},
          {"RightForeArm.flex", 15}, {"LeftLeg.flex", 3},      {"RightLeg.flex", 3}};
}

/// Everything the motion and the artefact need to know about the actor's DOFs.
class DofTable {
 public:
  /// `neutral` overrides the neutral posture's degrees (the zoo's), `amplitude` (when not empty)
  /// scales each DOF's exercise about its neutral value (the zoo's; 1 otherwise).
  explicit DofTable(const SkeletonTemplate& skeleton,
                    const std::map<std::string, double>& neutral = neutralPosture(),
                    std::vector<double> amplitude = {}) {
    for (int a = 0; a < skeleton.articulationCount(); ++a) {
      for (const Dof& dof : skeleton.articulation(a).dofs) {
        DofInfo info;
        info.name = skeleton.articulation(a).name + "." + dof.name;
        info.lower = dof.lowerLimit;
        info.upper = dof.upperLimit;
        info.neutral = clamp(dof.restValue, info);
        index_[info.name] = static_cast<int>(dofs_.size());
        dofs_.push_back(info);
      }
    }
    for (const auto& [name, degrees] : neutral) {
      const int i = find(name);
      if (i >= 0) dofs_[i].neutral = clamp(degrees * kDegree, dofs_[i]);
    }
    for (DofInfo& info : dofs_) info.exerciseLow = info.exerciseHigh = info.neutral;
    // The exercise range of a DOF: everything the gym asks of it (both sides).
    auto cover = [&](const std::vector<Exercise>& list) {
      for (const Exercise& exercise : list) {
        for (const Exercise& e : {exercise, mirrored(exercise)}) {
          for (const Row& row : e) {
            const int i = find(row.dof);
            if (i < 0) continue;
            for (double d : row.degrees) {
              const double v = std::isnan(d) ? dofs_[i].neutral : clamp(d * kDegree, dofs_[i]);
              dofs_[i].exerciseLow = std::min(dofs_[i].exerciseLow, v);
              dofs_[i].exerciseHigh = std::max(dofs_[i].exerciseHigh, v);
            }
          }
        }
      }
    };
    cover(legExercises());
    cover(armExercises());
    cover(axialExercises());
    amplitude_ = amplitude.empty() ? std::vector<double>(dofs_.size(), 1.0) : std::move(amplitude);
    if (amplitude_.size() != dofs_.size()) throw std::logic_error("amplitude per DOF");
  }

  int size() const { return static_cast<int>(dofs_.size()); }
  const DofInfo& operator[](int i) const { return dofs_[i]; }
  int find(const std::string& name) const {
    const auto it = index_.find(name);
    return it == index_.end() ? -1 : it->second;
  }

  /// Keeps a value strictly inside the limits (by 1 degree, or a tenth of a narrow range).
  static double clamp(double value, const DofInfo& info) {
    if (!std::isfinite(info.lower) && !std::isfinite(info.upper)) return value;
    const double range = info.upper - info.lower;
    const double margin = std::isfinite(range) ? std::min(kDegree, 0.1 * range) : kDegree;
    return std::clamp(value, info.lower + margin, info.upper - margin);
  }

  /// The gym's target for a DOF: neutral + fraction * amplitude * (value - neutral), inside the
  /// limits.
  double target(int i, double degrees, double fraction) const {
    const DofInfo& info = dofs_[i];
    if (std::isnan(degrees)) return info.neutral;
    return clamp(info.neutral + fraction * amplitude_[i] * (degrees * kDegree - info.neutral),
                 info);
  }
  /// Factor on the exercise of DOF i (1 but for a zoo actor).
  double amplitude(int i) const { return amplitude_[i]; }

 private:
  std::vector<DofInfo> dofs_;
  std::map<std::string, int> index_;
  std::vector<double> amplitude_;
};

/// A motion: DOF values and pelvis placement as functions of time.
struct Motion {
  std::function<void(double time, std::vector<double>* dofs, RootState* root)> evaluate;
};

/// Keyframed motion: one channel per DOF plus the pelvis channels.
struct KeyframedMotion {
  std::vector<Channel> dofs;
  Channel x, y, heading, tilt, obliquity;

  Motion motion() const {
    return Motion{[this](double time, std::vector<double>* values, RootState* root) {
      values->resize(dofs.size());
      for (size_t i = 0; i < dofs.size(); ++i) (*values)[i] = dofs[i].evaluate(time);
      root->position = Eigen::Vector2d(x.evaluate(time), y.evaluate(time));
      root->heading = heading.evaluate(time);
      root->tilt = tilt.evaluate(time);
      root->obliquity = obliquity.evaluate(time);
    }};
  }
};

/// Schedules a track of exercises over [start, end): one move per column, all columns of a
/// track equally long. Every exercise starts and ends at the neutral posture.
void scheduleTrack(const std::vector<Exercise>& exercises, const DofTable& table, double fraction,
                   double start, double end, KeyframedMotion* motion) {
  int moves = 0;
  for (const Exercise& exercise : exercises)
    moves += static_cast<int>(exercise.front().degrees.size());
  const double move = (end - start) / std::max(moves, 1);
  double time = start;
  for (const Exercise& exercise : exercises) {
    const size_t columns = exercise.front().degrees.size();
    for (const Row& row : exercise) {
      if (row.degrees.size() != columns) throw std::logic_error("ragged exercise " + row.dof);
      const int i = table.find(row.dof);
      if (i < 0) continue;
      Channel& channel = motion->dofs[i];
      channel.addKey(time, table[i].neutral);
      for (size_t k = 0; k < columns; ++k) {
        channel.addKey(time + (k + 1) * move, table.target(i, row.degrees[k], fraction));
      }
    }
    time += columns * move;
  }
}

/// The next key time after `time`, a random step in [shortest, longest) later; the last step
/// lands on `end` and is never shorter than `shortest` (unless the whole span is).
double nextKeyTime(Random& random, double time, double end, double shortest, double longest) {
  const double next = time + random.uniform(shortest, longest);
  return next > end - shortest ? end : next;
}

/// Seeded smooth wandering of the pelvis between keys, over [start, end).
void wanderRoot(Random& random, double start, double end, double reachMm, double headingRadians,
                double tiltRadians, KeyframedMotion* motion) {
  for (Channel* channel :
       {&motion->x, &motion->y, &motion->heading, &motion->tilt, &motion->obliquity}) {
    channel->addKey(0.0, 0.0);
  }
  double time = start;
  while (time < end) {
    time = nextKeyTime(random, time, end, 1.2, 2.4);
    motion->x.addKey(time, random.uniform(-reachMm, reachMm));
    motion->y.addKey(time, random.uniform(-reachMm, reachMm));
    motion->heading.addKey(time, random.uniform(-headingRadians, headingRadians));
    motion->tilt.addKey(time, random.uniform(-tiltRadians, tiltRadians));
    motion->obliquity.addKey(time, random.uniform(-0.6 * tiltRadians, 0.6 * tiltRadians));
  }
}

/// Random keys for every DOF over [start, end): smooth combined motion within `share` of each
/// DOF's exercise range (legs less, so the actor stays on its feet).
void combinedPhase(Random& random, const DofTable& table, double fraction, double start, double end,
                   KeyframedMotion* motion) {
  for (int i = 0; i < table.size(); ++i) {
    const DofInfo& info = table[i];
    const bool leg =
        info.name.find("Leg") != std::string::npos || info.name.find("Foot") != std::string::npos;
    const double share = leg ? 0.45 : 0.75;
    Channel& channel = motion->dofs[i];
    channel.addKey(start, channel.empty() ? info.neutral : channel.evaluate(start));
    double time = start;
    while (time < end) {
      time = nextKeyTime(random, time, end, 0.7, 1.4);
      const double reach = fraction * table.amplitude(i) * share;
      const double low = info.neutral + reach * (info.exerciseLow - info.neutral);
      const double high = info.neutral + reach * (info.exerciseHigh - info.neutral);
      channel.addKey(time, DofTable::clamp(random.uniform(low, high), info));
    }
  }
}

KeyframedMotion rangeOfMotion(const DofTable& table, const GymOptions& options, double pace,
                              Random& random) {
  KeyframedMotion motion;
  motion.dofs.resize(table.size());
  const double duration = options.durationSeconds;
  // Natural pace: 0.8 s from the T-pose to neutral, 0.7 s per move of the leg track (the
  // longest). Shorter trials are compressed, keeping a fifth of the trial for the combined phase.
  std::vector<Exercise> legs = legExercises();
  for (const Exercise& e : legExercises()) legs.push_back(mirrored(e));
  std::vector<Exercise> arms;
  for (const Exercise& e : armExercises()) {
    Exercise both = e;
    for (const Row& row : mirrored(e)) both.push_back(row);
    arms.push_back(both);
  }
  int legMoves = 0;
  for (const Exercise& e : legs) legMoves += static_cast<int>(e.front().degrees.size());
  const double natural = (0.8 + 0.7 * legMoves) * pace;
  const double sequence = std::min(natural, 0.8 * duration);
  const double compression = sequence / natural;
  const double start = 0.8 * compression;
  for (int i = 0; i < table.size(); ++i) {
    motion.dofs[i].addKey(0.0, DofTable::clamp(0.0, table[i]));  // T-pose
    motion.dofs[i].addKey(start, table[i].neutral);
  }
  scheduleTrack(legs, table, options.rangeOfMotion, start, sequence, &motion);
  scheduleTrack(arms, table, options.rangeOfMotion, start, sequence, &motion);
  scheduleTrack(axialExercises(), table, options.rangeOfMotion, start, sequence, &motion);
  if (duration - sequence > 0.3) {
    combinedPhase(random, table, options.rangeOfMotion, sequence, duration, &motion);
  }
  wanderRoot(random, start, duration, 120.0, 30.0 * kDegree, 6.0 * kDegree, &motion);
  return motion;
}

/// Reaching, squatting and turning: a seeded sequence of actions from the neutral posture.
KeyframedMotion reachAndSquat(const DofTable& table, const GymOptions& options, Random& random) {
  KeyframedMotion motion;
  motion.dofs.resize(table.size());
  for (Channel* channel :
       {&motion.x, &motion.y, &motion.heading, &motion.tilt, &motion.obliquity}) {
    channel->addKey(0.0, 0.0);
  }
  for (int i = 0; i < table.size(); ++i) motion.dofs[i].addKey(0.0, table[i].neutral);
  // Each action is a list of poses (DOF -> degrees, pelvis tilt in degrees) held in turn.
  struct Action {
    std::vector<std::map<std::string, double>> poses;
  };
  auto squat = [](double depth) {
    return Action{{{{"LeftUpLeg.flex", 95 * depth},
                    {"RightUpLeg.flex", 95 * depth},
                    {"LeftLeg.flex", 105 * depth},
                    {"RightLeg.flex", 105 * depth},
                    {"LeftFoot.dorsiflex", 22 * depth},
                    {"RightFoot.dorsiflex", 22 * depth},
                    {"Spine.flex", 15 * depth},
                    {"Spine1.flex", 10 * depth},
                    {"tilt", 25 * depth},
                    {"LeftArm.abduct", -5},
                    {"RightArm.abduct", -5},
                    {"LeftArm.flex", 85},
                    {"RightArm.flex", 85},
                    {"LeftForeArm.flex", 10},
                    {"RightForeArm.flex", 10},
                    {"Neck.flex", -15 * depth}}}};
  };
  auto reachUp = [](const std::string& side, double height) {
    return Action{{{{side + "Arm.abduct", 60 * height},
                    {side + "Arm.flex", 30},
                    {side + "ForeArm.flex", 10},
                    {side + "Shoulder.elevate", 25 * height},
                    {"Spine.bend", (side == "Left" ? -12.0 : 12.0) * height},
                    {"Spine1.bend", (side == "Left" ? -8.0 : 8.0) * height},
                    {"Neck.flex", -30 * height},
                    {side + "Hand.flex", -30}},
                   {{side + "Arm.abduct", 75 * height},
                    {side + "Arm.flex", 10},
                    {side + "ForeArm.flex", 5},
                    {side + "Shoulder.elevate", 30 * height},
                    {side + "Arm.twist", 30},
                    {"Neck.flex", -35 * height},
                    {side + "Hand.flex", 20}}}};
  };
  auto reachForwardLow = [](const std::string& side, double depth) {
    const std::string other = side == "Left" ? "Right" : "Left";
    return Action{{{{"Spine.flex", 35 * depth},
                    {"Spine1.flex", 25 * depth},
                    {"tilt", 20 * depth},
                    {"LeftUpLeg.flex", 30 * depth},
                    {"RightUpLeg.flex", 30 * depth},
                    {"LeftLeg.flex", 25 * depth},
                    {"RightLeg.flex", 25 * depth},
                    {side + "Arm.abduct", -20},
                    {side + "Arm.flex", 80},
                    {side + "ForeArm.flex", 20},
                    {side + "ForeArm.twist", 60},
                    {side + "Shoulder.protract", 20},
                    {other + "Arm.abduct", -60},
                    {"Spine1.twist", (side == "Left" ? 15.0 : -15.0)},
                    {"Neck.flex", 20}}}};
  };
  auto turn = [](double degrees) {
    return Action{{{{"heading", degrees},
                    {"Spine.twist", -0.15 * degrees},
                    {"Neck.twist", -0.3 * degrees},
                    {"LeftArm.abduct", -50},
                    {"RightArm.abduct", -50},
                    {"LeftForeArm.flex", 60},
                    {"RightForeArm.flex", 60}}}};
  };
  auto sideReach = [](const std::string& side) {
    return Action{{{{side + "Arm.abduct", 10},
                    {side + "ForeArm.flex", 5},
                    {side + "UpLeg.abduct", 25},
                    {"Spine.bend", side == "Left" ? 18.0 : -18.0},
                    {"Spine1.bend", side == "Left" ? 12.0 : -12.0},
                    {"obliquity", side == "Left" ? -6.0 : 6.0},
                    {"Head.bend", side == "Left" ? 10.0 : -10.0}}}};
  };

  const double fraction = options.rangeOfMotion;
  double heading = 0.0;
  double time = 0.5;
  int action = 0;
  while (time < options.durationSeconds - 0.5) {
    Action chosen;
    const std::string side = random.uniform() < 0.5 ? "Left" : "Right";
    switch (action % 5) {
      case 0:
        chosen = squat(random.uniform(0.6, 1.0));
        break;
      case 1:
        chosen = reachUp(side, random.uniform(0.7, 1.0));
        break;
      case 2:
        chosen = reachForwardLow(side, random.uniform(0.6, 1.0));
        break;
      case 3:
        chosen = turn(random.uniform(40, 90) * (random.uniform() < 0.5 ? -1 : 1));
        break;
      default:
        chosen = sideReach(side);
        break;
    }
    ++action;
    const double move = random.uniform(0.8, 1.3);
    std::vector<std::map<std::string, double>> poses = chosen.poses;
    poses.push_back({});  // back to neutral
    double turnTo = heading;
    for (const auto& pose : poses) {
      time += move;
      for (int i = 0; i < table.size(); ++i) {
        const auto it = pose.find(table[i].name);
        motion.dofs[i].addKey(
            time, it == pose.end() ? table[i].neutral : table.target(i, it->second, fraction));
      }
      auto value = [&](const char* key) {
        const auto it = pose.find(key);
        return it == pose.end() ? 0.0 : it->second * kDegree * fraction;
      };
      motion.tilt.addKey(time, value("tilt"));
      motion.obliquity.addKey(time, value("obliquity"));
      if (pose.count("heading")) turnTo = heading + value("heading");
      motion.heading.addKey(time, turnTo);
      motion.x.addKey(time, motion.x.lastValue());
      motion.y.addKey(time, motion.y.lastValue());
    }
    heading = turnTo;
    // A step to a new place now and then.
    if (action % 3 == 0) {
      time += move;
      motion.x.addKey(time, random.uniform(-300, 300));
      motion.y.addKey(time, random.uniform(-300, 300));
      motion.heading.addKey(time, heading);
    }
    time += random.uniform(0.1, 0.4);
  }
  return motion;
}

/// Walking on a circle of 2 m radius at about 1.1 m/s with arm swing; starts and ends at rest.
Motion walk(const DofTable& table, const GymOptions& options, Random& random) {
  const double frequency = random.uniform(0.85, 0.95);                     // strides per second
  const double speed = random.uniform(1.0, 1.2) * 1000.0 * options.scale;  // mm/s
  const double radius = 2000.0;
  const double ramp = std::min(1.2, 0.25 * options.durationSeconds);
  const double duration = options.durationSeconds;
  const double fraction = options.rangeOfMotion;
  const double direction = random.uniform() < 0.5 ? 1.0 : -1.0;
  const double startAngle = random.uniform(-kPi, kPi);
  struct Term {
    int dof;
    double offset, amplitude, phase, second;  // degrees; second harmonic amplitude
  };
  std::vector<Term> terms;
  auto add = [&](const std::string& name, double offset, double amplitude, double phase,
                 double second = 0.0) {
    const int i = table.find(name);
    if (i >= 0) terms.push_back({i, offset, amplitude, phase, second});
  };
  for (const auto& [side, phase] : {std::pair<std::string, double>{"Left", 0.0}, {"Right", kPi}}) {
    add(side + "UpLeg.flex", 10, 20, phase);
    add(side + "UpLeg.abduct", 0, 3, phase + kPi / 2);
    add(side + "UpLeg.twist", 0, 4, phase);
    add(side + "Leg.flex", 32, 25, phase + 1.7, 5);
    add(side + "Foot.dorsiflex", -3, 12, phase - 0.6, 3);
    add(side + "ToeBase.flex", 10, 10, phase + 2.0);
    add(side + "Arm.flex", 85, 0, 0);
    add(side + "Arm.abduct", -82, 14, phase + kPi);
    add(side + "ForeArm.flex", 25, 10, phase + kPi - 0.3);
    add(side + "Shoulder.protract", 0, 4, phase + kPi);
  }
  add("Spine.twist", 0, 5, kPi);
  add("Spine1.twist", 0, 4, kPi);
  add("Spine.flex", 5, 2, 0, 1);
  add("Neck.flex", 5, 0, 0);
  add("Head.twist", 0, 2, 0);
  return Motion{[=, &table](double time, std::vector<double>* values, RootState* root) {
    values->assign(table.size(), 0.0);
    for (int i = 0; i < table.size(); ++i) (*values)[i] = table[i].neutral;
    // Envelope: 0 at the start and end, 1 in between (C2).
    const double envelope = smoothstep(time / ramp) * smoothstep((duration - time) / ramp);
    // Distance travelled: speed times the integral of the envelope.
    double travelled = ramp * smoothstepIntegral(time / ramp);
    if (time > duration - ramp) {
      const double u = (duration - time) / ramp;
      travelled = ramp * smoothstepIntegral((duration - ramp) / ramp) +
                  ramp * (smoothstepIntegral(1.0) - smoothstepIntegral(u));
    }
    // The gait phase advances with the distance, so the feet stop when the actor does.
    const double phase = 2.0 * kPi * frequency * travelled;
    for (const Term& term : terms) {
      const double degrees =
          term.offset + envelope * (term.amplitude * std::sin(phase + term.phase) +
                                    term.second * std::sin(2.0 * (phase + term.phase)));
      const DofInfo& info = table[term.dof];
      (*values)[term.dof] = DofTable::clamp(
          info.neutral + fraction * table.amplitude(term.dof) * (degrees * kDegree - info.neutral),
          info);
    }
    // On a circle about the capture volume centre, facing along the tangent.
    const double angle = startAngle + direction * speed * travelled / radius;
    root->position = radius * Eigen::Vector2d(std::cos(angle), std::sin(angle));
    root->heading = angle + direction * 0.5 * kPi;
    root->tilt = (4.0 + envelope * 2.0 * std::sin(2.0 * phase)) * kDegree * fraction;
    root->obliquity = envelope * 4.0 * std::sin(phase) * kDegree * fraction;
  }};
}

/// The fixed rotation from the template frame (X left, Y up, Z forward) to the Z-up lab
/// (X forward, Y left, Z up).
Eigen::Matrix3d labFromTemplate() {
  Eigen::Matrix3d rotation;
  rotation << 0, 0, 1,  //
      1, 0, 0,          //
      0, 1, 0;
  return rotation;
}

/// Scale of each segment: the mean of its child bones, its own for a leaf.
std::vector<double> segmentScales(const SkeletonTemplate& skeleton) {
  const int n = skeleton.articulationCount();
  std::vector<double> segmentScale(n);
  for (int i = 0; i < n; ++i) {
    const std::vector<int> children = skeleton.children(i);
    double sum = 0.0;
    for (int c : children) sum += skeleton.articulation(c).lengthScale;
    segmentScale[i] = children.empty() ? skeleton.articulation(i).lengthScale
                                       : sum / static_cast<double>(children.size());
  }
  return segmentScale;
}

/// The actor: template scaled and made slightly asymmetric, markers at their true positions.
void makeActor(const GymOptions& options, SkeletonTemplate* skeleton, MarkerSet* markerSet) {
  Random random(options.seed, kActorStream);
  const int n = skeleton->articulationCount();
  std::vector<double> variation(n, 0.0), side(n, 0.0);
  std::vector<bool> done(n, false);
  for (int i = 0; i < n; ++i) {
    if (done[i]) continue;
    const Articulation& a = skeleton->articulation(i);
    const int mirror = a.symmetricWith.empty() ? -1 : skeleton->find(a.symmetricWith);
    variation[i] = random.uniform(-0.04, 0.04);
    double lateral = 0.0;
    const bool parentLateral =
        a.parent >= 0 && !skeleton->articulation(a.parent).symmetricWith.empty();
    if (mirror >= 0 && parentLateral) {
      lateral = 0.5 * options.asymmetry * random.uniform(0.7, 1.3) *
                (random.uniform() < 0.5 ? -1.0 : 1.0);
    }
    done[i] = true;
    side[i] = lateral;
    if (mirror >= 0) {
      variation[mirror] = variation[i];
      side[mirror] = -lateral;
      done[mirror] = true;
    }
  }
  for (int i = 0; i < n; ++i) {
    skeleton->articulation(i).lengthScale = options.scale * (1.0 + variation[i]) * (1.0 + side[i]);
  }
  const std::vector<double> segmentScale = segmentScales(*skeleton);
  MarkerSet truth;
  truth.setName(markerSet->name());
  for (MarkerSetEntry entry : markerSet->entries()) {
    const int segment = skeleton->find(entry.segment);
    if (segment < 0) {
      throw std::invalid_argument("gym: marker " + entry.label + " rides on unknown segment " +
                                  entry.segment);
    }
    if (!entry.localPosition) {
      throw std::invalid_argument("gym: marker " + entry.label + " has no nominal position");
    }
    const Eigen::Vector3d offset = random.unitVector() * random.uniform(2.0, 5.0);
    entry.localPosition = *entry.localPosition * segmentScale[segment] + offset;
    truth.addEntry(entry);
  }
  *markerSet = truth;
  attachMarkerSet(*markerSet, skeleton);
}

Eigen::Vector3d uniformBox(Random& random, double half) {
  const double x = random.uniform(-half, half);
  const double y = random.uniform(-half, half);
  const double z = random.uniform(-half, half);
  return Eigen::Vector3d(x, y, z);
}

/// Point nearest `p` on the segment [a, b].
Eigen::Vector3d nearestOnSegment(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                 const Eigen::Vector3d& b) {
  const Eigen::Vector3d d = b - a;
  const double length2 = d.squaredNorm();
  if (length2 < 1e-12) return a;
  return a + std::clamp((p - a).dot(d) / length2, 0.0, 1.0) * d;
}

}  // namespace

Eigen::Vector3d nearestBonePoint(const SkeletonTemplate& skeleton, int segment,
                                 const Eigen::Vector3d& local) {
  const Articulation& a = skeleton.articulation(segment);
  std::vector<Eigen::Vector3d> ends;
  for (int c : skeleton.children(segment)) {
    const Articulation& child = skeleton.articulation(c);
    ends.push_back(child.lengthScale * child.restTranslation);
  }
  if (a.endSite) ends.push_back(a.lengthScale * *a.endSite);
  Eigen::Vector3d best = Eigen::Vector3d::Zero();
  double bestDistance = local.norm();
  for (const Eigen::Vector3d& end : ends) {
    const Eigen::Vector3d q = nearestOnSegment(local, Eigen::Vector3d::Zero(), end);
    if ((local - q).norm() < bestDistance) {
      bestDistance = (local - q).norm();
      best = q;
    }
  }
  return best;
}

namespace {

/// Moves a makeActor actor's joints and markers as a zoo actor (see the top of the file).
void makeZooActor(const GymOptions& options, const MarkerSet& nominal, SkeletonTemplate* skeleton,
                  MarkerSet* markerSet) {
  Random random(options.seed, kZooActorStream);
  const int n = skeleton->articulationCount();
  auto index = [&](const std::string& name) {
    const int i = skeleton->find(name);
    if (i < 0) throw std::invalid_argument("gym: the zoo needs the humanoid's " + name);
    return i;
  };
  // Bone vector of articulation i in its parent's frame (mm) and its setter.
  auto bone = [&](int i) {
    return Eigen::Vector3d(skeleton->articulation(i).lengthScale *
                           skeleton->articulation(i).restTranslation);
  };
  auto setBone = [&](int i, const Eigen::Vector3d& v) {
    skeleton->articulation(i).restTranslation = v / skeleton->articulation(i).lengthScale;
  };
  // How each segment's content moves, applied to the markers on it.
  std::vector<Eigen::Isometry3d> carry(n, Eigen::Isometry3d::Identity());

  const int hips = index("Hips");
  const int leftHip = index("LeftUpLeg"), rightHip = index("RightUpLeg");
  const int spine = index("Spine"), neck = index("Neck");
  const Eigen::Vector3d left = bone(leftHip) + uniformBox(random, 15.0);
  const Eigen::Vector3d right = bone(rightHip) + uniformBox(random, 15.0);
  const Eigen::Vector3d middle = 0.5 * (left + right);
  setBone(leftHip, left - middle);
  setBone(rightHip, right - middle);
  setBone(spine, bone(spine) + uniformBox(random, 20.0) - middle);
  carry[hips].translation() = -middle;
  setBone(neck, bone(neck) + uniformBox(random, 20.0));
  for (const std::string side : {"Left", "Right"}) {
    const int shoulder = index(side + "Shoulder"), arm = index(side + "Arm");
    setBone(shoulder, bone(shoulder) + uniformBox(random, 25.0));
    setBone(arm, bone(arm) + uniformBox(random, 25.0));
  }
  for (const std::string side : {"Left", "Right"}) {
    // Knee: tilt the flexion axis, put the joint on it midway between the hip and the ankle,
    // keep the shank in place.
    const int knee = index(side + "Leg"), ankle = index(side + "Foot");
    Articulation& k = skeleton->articulation(knee);
    if (k.dofs.size() != 1) throw std::invalid_argument("gym: the zoo needs a hinge knee");
    const Eigen::Vector3d axis = k.restRotation * k.dofs[0].axis;  // in the thigh frame
    const Eigen::Vector3d r = random.unitVector();
    const Eigen::Vector3d perpendicular = (r - axis * axis.dot(r)).normalized();
    const double tilt = random.uniform(1.0, 5.0) * kDegree;
    const Eigen::Vector3d tilted = Eigen::AngleAxisd(tilt, perpendicular) * axis;
    k.dofs[0].axis = (k.restRotation.inverse() * tilted).normalized();
    const Eigen::Vector3d thigh = bone(knee);
    const Eigen::Vector3d ankleAt = thigh + k.restRotation * bone(ankle);  // thigh frame
    // The knee K + s u (u the tilted axis) with (K' - 0) . u = (ankle - K') . u.
    const Eigen::Vector3d shift = tilted * (0.5 * tilted.dot(ankleAt) - tilted.dot(thigh));
    setBone(knee, thigh + shift);
    const Eigen::Vector3d shiftInShank = k.restRotation.inverse() * shift;
    setBone(ankle, bone(ankle) - shiftInShank);
    carry[knee].translation() = -shiftInShank;
  }
  for (const std::string side : {"Left", "Right"}) {
    // Elbow: the carrying angle turns the forearm's content about the elbow.
    const int forearm = index(side + "ForeArm"), wrist = index(side + "Hand");
    Articulation& f = skeleton->articulation(forearm);
    const Eigen::Vector3d along = bone(wrist).normalized();  // forearm frame
    const Eigen::Vector3d up = Eigen::Vector3d::UnitY();
    const Eigen::Vector3d pivot = along.cross(f.restRotation.inverse() * up).normalized();
    const double angle = random.uniform(5.0, 15.0) * kDegree;
    const Eigen::Quaterniond turn(Eigen::AngleAxisd(angle, pivot));
    for (Dof& dof : f.dofs) {
      if (dof.name == "twist") dof.axis = (turn * dof.axis).normalized();
    }
    setBone(wrist, turn * bone(wrist));
    Articulation& w = skeleton->articulation(wrist);
    w.restRotation = (turn * w.restRotation).normalized();
    carry[forearm].linear() = turn.toRotationMatrix();
  }

  // Markers: nominal, scaled, carried, then off by up to 20 mm, never toward the bone.
  const std::vector<double> segmentScale = segmentScales(*skeleton);
  MarkerSet truth;
  truth.setName(markerSet->name());
  for (MarkerSetEntry entry : nominal.entries()) {
    const int segment = skeleton->find(entry.segment);
    const Eigen::Vector3d placed = carry[segment] * (*entry.localPosition * segmentScale[segment]);
    Eigen::Vector3d offset = random.unitVector() * random.uniform(0.0, 20.0);
    // Reflect the component toward the nearest bone point, again while the marker would still
    // come nearer the bones (near two bones, as the sternum between the clavicles); straight
    // outward from the first nearest point if that does not settle it.
    const Eigen::Vector3d outward = placed - nearestBonePoint(*skeleton, segment, placed);
    const double distance = outward.norm();
    if (distance > 1e-6) {
      auto distanceWith = [&](const Eigen::Vector3d& o) {
        return (placed + o - nearestBonePoint(*skeleton, segment, placed + o)).norm();
      };
      Eigen::Vector3d normal = outward / distance;
      for (int round = 0; round < 4; ++round) {
        const double inward = offset.dot(normal);
        if (inward < 0.0) offset -= 2.0 * inward * normal;
        const Eigen::Vector3d x = placed + offset;
        const Eigen::Vector3d away = x - nearestBonePoint(*skeleton, segment, x);
        if (away.norm() >= distance || away.norm() < 1e-6) break;
        normal = away.normalized();
      }
      if (distanceWith(offset) < distance) offset = outward / distance * offset.norm();
    }
    entry.localPosition = placed + offset;
    truth.addEntry(entry);
  }
  *markerSet = truth;
  attachMarkerSet(*markerSet, skeleton);
}

/// Peak artefact of a segment relative to options.skinArtefactMm.
double artefactShare(const std::string& segment) {
  if (segment.find("UpLeg") != std::string::npos) return 1.0;
  if (segment.find("ForeArm") != std::string::npos) return 0.5;
  if (segment.find("Arm") != std::string::npos) return 1.0;
  if (segment.find("Leg") != std::string::npos) return 0.5;
  return 0.2;
}

/// Excursion of a DOF from neutral relative to its exercise range: within [-1, 1] in the gym,
/// not clamped (so the artefact stays smooth) when another motion goes further.
double normalisedExcursion(const DofInfo& info, double value) {
  const double range =
      std::max({info.exerciseHigh - info.neutral, info.neutral - info.exerciseLow, kDegree});
  return (value - info.neutral) / range;
}

/// Soft-tissue artefact model of one marker (see the top of the file).
struct ArtefactModel {
  struct Term {
    int dof;
    double weight;
    Eigen::Vector3d sine, versine;
  };
  double amplitude = 0.0;
  std::vector<Term> terms;
};

std::vector<ArtefactModel> makeArtefact(const GymOptions& options, const SkeletonTemplate& skeleton,
                                        const DofTable& table,
                                        const std::vector<int>& segmentOfMarker) {
  Random random(options.seed, kArtefactStream);
  std::vector<ArtefactModel> models(segmentOfMarker.size());
  for (size_t m = 0; m < segmentOfMarker.size(); ++m) {
    const int segment = segmentOfMarker[m];
    ArtefactModel& model = models[m];
    model.amplitude = options.skinArtefactMm * artefactShare(skeleton.articulation(segment).name);
    std::vector<int> joints = {segment};
    for (int c : skeleton.children(segment)) joints.push_back(c);
    double total = 0.0;
    for (int j : joints) {
      const int offset = skeleton.dofOffset(j);
      for (size_t k = 0; k < skeleton.articulation(j).dofs.size(); ++k) {
        ArtefactModel::Term term;
        term.dof = offset + static_cast<int>(k);
        term.weight = random.uniform(0.3, 1.0);
        const double split = random.uniform(0.3, 0.7);
        term.sine = split * random.unitVector();
        term.versine = (1.0 - split) * random.unitVector();
        total += term.weight;
        model.terms.push_back(term);
      }
    }
    // Normalise so that the largest displacement one DOF alone causes at the extremes of its
    // exercise is the segment's amplitude.
    double largest = 0.0;
    for (auto& term : model.terms) {
      term.weight /= total;
      const DofInfo& info = table[term.dof];
      for (double extreme : {info.exerciseLow, info.exerciseHigh}) {
        const double x = normalisedExcursion(info, extreme);
        const Eigen::Vector3d d =
            term.sine * std::sin(0.5 * kPi * x) + term.versine * (1.0 - std::cos(0.5 * kPi * x));
        largest = std::max(largest, term.weight * d.norm());
      }
    }
    if (largest > 0.0) {
      for (auto& term : model.terms) term.weight /= largest;
    }
  }
  return models;
}

Eigen::Vector3d artefactDisplacement(const ArtefactModel& model, const DofTable& table,
                                     const std::vector<double>& dofs) {
  Eigen::Vector3d d = Eigen::Vector3d::Zero();
  if (model.amplitude == 0.0) return d;
  for (const auto& term : model.terms) {
    const double x = normalisedExcursion(table[term.dof], dofs[term.dof]);
    d += term.weight *
         (term.sine * std::sin(0.5 * kPi * x) + term.versine * (1.0 - std::cos(0.5 * kPi * x)));
  }
  // Soft saturation r / (1 + r^8)^(1/8): |d| stays below the amplitude, a single DOF at its
  // extreme (r = 1) gives 0.92 of it, and the map is smooth.
  const double r2 = d.squaredNorm();
  return model.amplitude * d / std::pow(1.0 + r2 * r2 * r2 * r2, 0.125);
}

/// Sole points of a foot in the frames of the foot and the toes (scaled).
struct SolePoints {
  int foot = -1, toes = -1;
  std::vector<Eigen::Vector3d> onFoot, onToes;
};

std::vector<SolePoints> solePoints(const SkeletonTemplate& skeleton) {
  std::vector<SolePoints> out;
  for (const char* side : {"Left", "Right"}) {
    SolePoints points;
    points.foot = skeleton.find(std::string(side) + "Foot");
    points.toes = skeleton.find(std::string(side) + "ToeBase");
    if (points.foot < 0) continue;
    const std::vector<int> children = skeleton.children(points.foot);
    const double s = children.empty() ? skeleton.articulation(points.foot).lengthScale
                                      : skeleton.articulation(children.front()).lengthScale;
    points.onFoot = {s * Eigen::Vector3d(0, -72, -45), s * Eigen::Vector3d(20, -72, 140),
                     s * Eigen::Vector3d(-20, -72, 140)};
    if (points.toes >= 0) {
      const Articulation& toes = skeleton.articulation(points.toes);
      const Eigen::Vector3d tip = toes.endSite.value_or(Eigen::Vector3d(0, 0, 50));
      points.onToes = {toes.lengthScale * tip + Eigen::Vector3d(0, -22, 0) * s};
    }
    out.push_back(points);
  }
  return out;
}

}  // namespace

GymTrial generateGym(const GymOptions& options) {
  if (!(options.durationSeconds > 0.0) || !(options.rate > 0.0)) {
    throw std::invalid_argument("gym: duration and rate must be positive");
  }
  if (options.noiseMm < 0.0 || options.skinArtefactMm < 0.0 || options.gapFraction < 0.0 ||
      options.gapFraction > 0.9 || options.rangeOfMotion < 0.0 || !(options.scale > 0.0)) {
    throw std::invalid_argument("gym: invalid options");
  }
  if (options.headingDegrees && !std::isfinite(*options.headingDegrees)) {
    throw std::invalid_argument("gym: the heading must be finite");
  }
  const bool zoo = options.actor == GymActor::kZoo;
  GymTrial out;
  GymTruth& truth = out.truth;
  truth.skeleton = loadTemplate("humanoid");
  truth.markerSet = loadMarkerSet(options.markerSet);
  const MarkerSet nominal = truth.markerSet;
  makeActor(options, &truth.skeleton, &truth.markerSet);
  if (zoo) makeZooActor(options, nominal, &truth.skeleton, &truth.markerSet);
  const SkeletonTemplate& skeleton = truth.skeleton;

  // The zoo's motion variation and heading, per take.
  std::map<std::string, double> neutral = neutralPosture();
  std::vector<double> amplitude;
  double pace = 1.0;
  double heading = options.headingDegrees.value_or(0.0);
  if (zoo) {
    Random variation(options.seed, kZooMotionStream + kTakeStride * options.take);
    for (const std::string side : {"Left", "Right"}) {
      neutral[side + "Arm.abduct"] = -65.0 + variation.uniform(-10.0, 10.0);
      neutral[side + "ForeArm.flex"] = 15.0 + variation.uniform(-5.0, 10.0);
      neutral[side + "Leg.flex"] = 3.0 + variation.uniform(0.0, 4.0);
    }
    for (int i = 0; i < skeleton.dofCount(); ++i) amplitude.push_back(variation.uniform(0.75, 1.0));
    pace = variation.uniform(0.85, 1.2);
    const double seeded = variation.uniform(0.0, 360.0);
    if (!options.headingDegrees) heading = seeded;
  }
  const DofTable table(skeleton, neutral, amplitude);

  // Motion.
  Random motionRandom(options.seed, kMotionStream + 16u * static_cast<unsigned>(options.motion) +
                                        kTakeStride * options.take);
  KeyframedMotion keyframed;
  Motion motion;
  switch (options.motion) {
    case GymMotion::kRangeOfMotion:
      keyframed = rangeOfMotion(table, options, pace, motionRandom);
      motion = keyframed.motion();
      break;
    case GymMotion::kReachAndSquat:
      keyframed = reachAndSquat(table, options, motionRandom);
      motion = keyframed.motion();
      break;
    case GymMotion::kWalk:
      motion = walk(table, options, motionRandom);
      break;
  }

  const int frames =
      std::max(1, static_cast<int>(std::lround(options.durationSeconds * options.rate)));
  const int n = skeleton.articulationCount();
  std::vector<std::string> labels;
  std::vector<int> segmentOfMarker;
  std::vector<Eigen::Vector3d> localPosition;
  for (const MarkerSetEntry& entry : truth.markerSet.entries()) {
    labels.push_back(entry.label);
    segmentOfMarker.push_back(skeleton.find(entry.segment));
    localPosition.push_back(*entry.localPosition);
  }
  const int markers = static_cast<int>(labels.size());
  const std::vector<ArtefactModel> artefact =
      makeArtefact(options, skeleton, table, segmentOfMarker);
  // Sliding markers: the unit axis of the single bone below their segment (zero: fixed).
  std::vector<Eigen::Vector3d> slideAxis(markers, Eigen::Vector3d::Zero());
  if (options.slideDegrees > 0.0) {
    for (int m = 0; m < markers; ++m) {
      if (!truth.markerSet.entries()[m].noisy || segmentOfMarker[m] < 0) continue;
      int bones = 0;
      for (int child : skeleton.children(segmentOfMarker[m])) {
        const Eigen::Vector3d t = skeleton.articulation(child).restTranslation;
        if (t.norm() < 1e-9) continue;
        ++bones;
        slideAxis[m] = t.normalized();
      }
      if (bones != 1) slideAxis[m] = Eigen::Vector3d::Zero();
    }
  }
  const std::vector<SolePoints> soles = solePoints(skeleton);
  const Eigen::Matrix3d labRotation = labFromTemplate();
  const double tau = 12.0;  // mm, softness of the floor contact

  truth.poses.resize(frames);
  truth.joints.resize(frames);
  truth.cleanMarkers = MarkerTrial(labels, frames, options.rate);
  truth.cleanMarkers.setFirstFrame(1);
  truth.cleanMarkers.setSourceUnits("mm");
  std::vector<Eigen::Isometry3d> transforms;
  std::vector<double> dofs;
  for (int f = 0; f < frames; ++f) {
    const double time = f / options.rate;
    RootState root;
    motion.evaluate(time, &dofs, &root);
    Pose& pose = truth.poses[f];
    pose.dofValues = dofs;
    const Eigen::Matrix3d orientation =
        Eigen::AngleAxisd(root.heading, Eigen::Vector3d::UnitZ()).toRotationMatrix() * labRotation *
        Eigen::AngleAxisd(root.tilt, Eigen::Vector3d::UnitX()).toRotationMatrix() *
        Eigen::AngleAxisd(root.obliquity, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    pose.rootOrientation = Eigen::Quaterniond(orientation).normalized();
    // Keep the quaternion's sign continuous from frame to frame.
    if (f > 0 && pose.rootOrientation.dot(truth.poses[f - 1].rootOrientation) < 0.0) {
      pose.rootOrientation.coeffs() = -pose.rootOrientation.coeffs();
    }
    pose.rootPosition = Eigen::Vector3d(root.position.x(), root.position.y(), 0.0);
    forwardKinematics(skeleton, pose, &transforms);
    // Stand on the floor: smooth minimum of the sole heights is zero.
    double sum = 0.0, lowest = std::numeric_limits<double>::infinity();
    std::vector<double> heights;
    for (const SolePoints& sole : soles) {
      for (const auto& p : sole.onFoot) heights.push_back((transforms[sole.foot] * p).z());
      if (sole.toes >= 0) {
        for (const auto& p : sole.onToes) heights.push_back((transforms[sole.toes] * p).z());
      }
    }
    for (double h : heights) lowest = std::min(lowest, h);
    for (double h : heights) sum += std::exp(-(h - lowest) / tau);
    const double softMinimum = heights.empty() ? 0.0 : lowest - tau * std::log(sum);
    const double lift = heights.empty() ? 1000.0 * options.scale : -softMinimum;
    pose.rootPosition.z() = lift;
    for (int i = 0; i < n; ++i) transforms[i].translation().z() += lift;
    truth.joints[f].resize(n);
    for (int i = 0; i < n; ++i) truth.joints[f][i] = transforms[i].translation();
    for (int m = 0; m < markers; ++m) {
      Eigen::Vector3d local = localPosition[m] + artefactDisplacement(artefact[m], table, dofs);
      if (slideAxis[m].squaredNorm() > 0.0) {
        const double angle = options.slideDegrees * kPi / 180.0 *
                             std::sin(2.0 * kPi * 0.3 * f / options.rate + m);
        local = Eigen::AngleAxisd(angle, slideAxis[m]) * local;
      }
      truth.cleanMarkers.setPosition(f, m, transforms[segmentOfMarker[m]] * local);
    }
  }
  for (int i = 0; i < n; ++i) {
    const Articulation& a = skeleton.articulation(i);
    if (a.parent < 0) continue;
    truth.boneLengths[skeleton.articulation(a.parent).name + "-" + a.name] =
        (a.lengthScale * a.restTranslation).norm();
  }

  // The lab: turned by the heading about Z, then Y up when asked.
  truth.headingDegrees = heading;
  truth.lab = options.lab == GymLab::kYUp ? "Y up" : "Z up";
  if (heading != 0.0 || options.lab != GymLab::kZUp) {
    Eigen::Matrix3d turn =
        Eigen::AngleAxisd(heading * kDegree, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    if (options.lab == GymLab::kYUp) {
      Eigen::Matrix3d yUp;
      yUp << 1, 0, 0,  //
          0, 0, 1,     //
          0, -1, 0;
      turn = yUp * turn;
    }
    const Eigen::Quaterniond rotation(turn);
    for (int f = 0; f < frames; ++f) {
      Pose& pose = truth.poses[f];
      pose.rootOrientation = (rotation * pose.rootOrientation).normalized();
      pose.rootPosition = turn * pose.rootPosition;
      for (Eigen::Vector3d& joint : truth.joints[f]) joint = turn * joint;
      for (int m = 0; m < markers; ++m) {
        truth.cleanMarkers.setPosition(f, m, turn * truth.cleanMarkers.position(f, m));
      }
    }
  }

  // Measurement noise.
  MarkerTrial& trial = out.trial;
  trial = truth.cleanMarkers;
  if (options.noiseMm > 0.0) {
    Random noise(options.seed, kNoiseStream + kTakeStride * options.take);
    for (int f = 0; f < frames; ++f) {
      for (int m = 0; m < markers; ++m) {
        const Eigen::Vector3d e(noise.gaussian(), noise.gaussian(), noise.gaussian());
        trial.setPosition(f, m, trial.position(f, m) + options.noiseMm * e);
      }
    }
  }

  // Occlusion gaps of 5-60 frames; a segment with several markers always keeps one in sight.
  if (options.gapFraction > 0.0 && markers > 0) {
    Random gaps(options.seed, kGapStream + kTakeStride * options.take);
    std::vector<std::vector<int>> markersOfSegment(n);
    for (int m = 0; m < markers; ++m) markersOfSegment[segmentOfMarker[m]].push_back(m);
    const long long target =
        std::llround(options.gapFraction * static_cast<double>(frames) * markers);
    long long hidden = 0;
    const long long attempts = 1000 + 200 * (target / 5 + 1);
    for (long long attempt = 0; attempt < attempts && hidden < target; ++attempt) {
      const int m = gaps.uniformInt(0, markers - 1);
      int length = gaps.uniformInt(5, 60);
      length =
          static_cast<int>(std::min<long long>(length, std::max<long long>(5, target - hidden)));
      const int begin = gaps.uniformInt(0, frames - 1);
      const int end = std::min(frames, begin + length);
      const std::vector<int>& mates = markersOfSegment[segmentOfMarker[m]];
      bool allowed = true;
      if (mates.size() > 1) {
        for (int f = begin; f < end && allowed; ++f) {
          bool othersSeen = false;
          for (int other : mates) {
            if (other != m && !trial.isMissing(f, other)) othersSeen = true;
          }
          allowed = othersSeen;
        }
      }
      if (!allowed) continue;
      for (int f = begin; f < end; ++f) {
        if (!trial.isMissing(f, m)) {
          trial.setMissing(f, m);
          ++hidden;
        }
      }
    }
  }
  return out;
}

bool applyGymOption(const std::string& option, const std::string& value, GymOptions* options) {
  double* target = option == "--seconds"    ? &options->durationSeconds
                   : option == "--noise"    ? &options->noiseMm
                   : option == "--artefact" ? &options->skinArtefactMm
                   : option == "--gaps"     ? &options->gapFraction
                   : option == "--range"    ? &options->rangeOfMotion
                                            : nullptr;
  if (!target) return false;
  *target = parseNumberOption(option, value);
  return true;
}

void parseToolArguments(int argc, char** argv, GymOptions* options,
                        const std::function<bool(const std::string&, const std::string&)>& other) {
  const std::vector<std::string> args(argv + 1, argv + argc);
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& option = args[i];
    if (i + 1 >= args.size()) throw std::invalid_argument(option + ": missing value");
    const std::string& value = args[++i];
    if (applyGymOption(option, value, options)) continue;
    if (!other(option, value)) throw std::invalid_argument("unknown option " + option);
  }
}

MarkerTrial throughC3dFile(const MarkerTrial& trial, const std::string& scratch) {
  const std::filesystem::path file = scratchDirectory(scratch) / "gym.c3d";
  writeC3d(trial, file);
  return readC3d(file);
}

GymOptions zooGymOptions(unsigned seed, double seconds) {
  GymOptions options = realisticGymOptions(seed, seconds);
  options.actor = GymActor::kZoo;
  options.lab = seed % 2 == 1 ? GymLab::kYUp : GymLab::kZUp;
  return options;
}

void makeNoiseOnly(GymOptions* options) {
  options->noiseMm = 0.2;
  options->skinArtefactMm = 0.0;
  options->gapFraction = 0.0;
}

GymOptions realisticGymOptions(unsigned seed, double seconds) {
  GymOptions options;
  options.seed = seed;
  options.durationSeconds = seconds;
  options.noiseMm = 0.5;
  options.skinArtefactMm = 12.0;
  options.gapFraction = 0.03;
  return options;
}

std::string firstDofOutsideLimits(const GymTruth& truth) {
  const SkeletonTemplate& skeleton = truth.skeleton;
  for (size_t f = 0; f < truth.poses.size(); ++f) {
    const Pose& pose = truth.poses[f];
    if (pose.dofValues.size() != static_cast<size_t>(skeleton.dofCount())) {
      return "frame " + std::to_string(f) + ": " + std::to_string(pose.dofValues.size()) +
             " DOF values for " + std::to_string(skeleton.dofCount()) + " DOFs";
    }
    int k = 0;
    for (const Articulation& a : skeleton.articulations()) {
      for (const Dof& dof : a.dofs) {
        const double q = pose.dofValues[k++];
        if (!(q >= dof.lowerLimit && q <= dof.upperLimit)) {
          return "frame " + std::to_string(f) + ": " + a.name + "." + dof.name + " = " +
                 std::to_string(q) + " beyond [" + std::to_string(dof.lowerLimit) + ", " +
                 std::to_string(dof.upperLimit) + "]";
        }
      }
    }
  }
  return "";
}

}  // namespace skelfit::test
