#include "skelfit/solver/Faults.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>

#include "skelfit/core/Statistics.h"

namespace skelfit {

namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
// Median absolute deviation to standard deviation of a normal distribution.
constexpr double kMadToSd = 1.4826;
// Half-width of the shortest half of a normal distribution, in standard deviations.
constexpr double kShorthToSd = 0.6745;
// Half-window of the median filter of the ghost test, frames.
constexpr int kMedianHalfWindow = 3;
// Furthest a prediction of the swap test reaches over missing samples, frames.
constexpr int kPredictionReach = 3;
// A marker taken over by another segment: its distances to that segment's markers change by less
// than this from frame to frame, and span less than kRigidRangeMm over the stretch.
constexpr double kRigidStepMm = 5.0;
constexpr double kRigidRangeMm = 20.0;
// A label exchanged over a whole stretch: the markers whose distance to a marker keeps a robust
// spread within kNearRigidSd tell it from another, by a match within the larger of 3 spreads and
// kMatchMm.
constexpr double kNearRigidSd = 8.0;
constexpr double kMatchMm = 10.0;
// ... and its stretches of visibility continue over gaps of up to this, seconds.
constexpr double kBridgedSeconds = 0.1;
// ... and the usual distances are measured over at most about this many frames.
constexpr int kUsualFrames = 1000;
// A detached stretch's start moves back over runs of at most this many frames where the
// marker's distances to its mates are back at their level before it came off (and over gaps),
// frames.
constexpr int kOnsetBridge = 3;

double quantileOf(std::vector<double> values, double q) {
  if (values.empty()) return kNan;
  const size_t k = std::min(values.size() - 1, static_cast<size_t>(q * (values.size() - 1) + 0.5));
  std::nth_element(values.begin(), values.begin() + k, values.end());
  return values[k];
}

// A distribution's reference and robust spread: the middle of the shortest interval holding half
// of the values and its half-width / 0.6745 (the standard deviation for normal values). Unlike
// the median it stays in the densest part when up to half of the values are wild (a marker that
// came off for the second half of the trial).
struct Spread {
  double reference = kNan;
  double sd = kNan;
};

Spread shorth(std::vector<double> values) {
  Spread s;
  if (values.size() < 4) return s;
  std::sort(values.begin(), values.end());
  const size_t h = values.size() / 2 + 1;
  size_t best = 0;
  double width = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i + h - 1 < values.size(); ++i) {
    const double w = values[i + h - 1] - values[i];
    if (w < width) {
      width = w;
      best = i;
    }
  }
  s.reference = 0.5 * (values[best] + values[best + h - 1]);
  s.sd = 0.5 * width / kShorthToSd;
  return s;
}

// Samples of the trial that detection may use: seen and not yet explained by a fault.
class Usable {
 public:
  explicit Usable(const MarkerTrial& trial)
      : markers_(trial.markerCount()),
        usable_(static_cast<size_t>(trial.frameCount()) * trial.markerCount(), 0) {
    for (int f = 0; f < trial.frameCount(); ++f) {
      for (int m = 0; m < markers_; ++m) usable_[index(f, m)] = !trial.isMissing(f, m);
    }
  }
  bool operator()(int f, int m) const { return usable_[index(f, m)] != 0; }
  void exclude(int f, int m) { usable_[index(f, m)] = 0; }

 private:
  size_t index(int f, int m) const { return static_cast<size_t>(f) * markers_ + m; }
  int markers_;
  std::vector<std::uint8_t> usable_;
};

// Ascending frame indices as ranges of consecutive frames.
std::vector<FrameRange> rangesOf(const std::vector<int>& frames) {
  std::vector<FrameRange> ranges;
  for (int f : frames) {
    if (!ranges.empty() && ranges.back().last + 1 == f) {
      ranges.back().last = f;
    } else if (ranges.empty() || ranges.back().last < f) {
      ranges.push_back({f, f});
    }
  }
  return ranges;
}

// The union of frame ranges, as ascending ranges of consecutive frames.
std::vector<FrameRange> mergedRanges(const std::vector<FrameRange>& ranges) {
  std::vector<int> frames;
  for (const FrameRange& r : ranges) {
    for (int f = r.first; f <= r.last; ++f) frames.push_back(f);
  }
  std::sort(frames.begin(), frames.end());
  frames.erase(std::unique(frames.begin(), frames.end()), frames.end());
  return rangesOf(frames);
}

// The reference and spread (shorth) of the distance between markers a and b over the frames
// where both are usable, every `stride`-th frame.
Spread distanceSpread(const MarkerTrial& trial, const Usable& usable, int a, int b,
                      int stride = 1) {
  std::vector<double> distances;
  for (int f = 0; f < trial.frameCount(); f += stride) {
    if (usable(f, a) && usable(f, b)) {
      distances.push_back((trial.position(f, a) - trial.position(f, b)).norm());
    }
  }
  return shorth(distances);
}

// Ghosts of one marker: runs of at most `ghostMaxFrames` consecutive samples far from the median
// of the marker's samples in a window symmetric about them (up to +-3 frames), confirmed against
// the cubic through the run's neighbours, the marker's pace and its segment mates (`mates`).
std::vector<int> ghostFrames(const MarkerTrial& trial, const Usable& usable, int m,
                             const std::vector<int>& mates, const FaultSettings& settings) {
  const int frames = trial.frameCount();
  std::vector<double> deviation(frames, kNan);
  std::vector<std::uint8_t> edge(frames, 0);  // deviation from a one-sided window
  std::vector<double> window[3];
  for (int f = 0; f < frames; ++f) {
    if (!usable(f, m)) continue;
    // A window symmetric about f over consecutive usable samples: the per-coordinate median of
    // a monotonic stretch is then its middle sample, however fast the marker moves.
    int half = 0;
    while (half < kMedianHalfWindow && f - half - 1 >= 0 && f + half + 1 < frames &&
           usable(f - half - 1, m) && usable(f + half + 1, m)) {
      ++half;
    }
    for (auto& w : window) w.clear();
    if (half >= 1) {
      for (int g = f - half; g <= f + half; ++g) {
        for (int c = 0; c < 3; ++c) window[c].push_back(trial.position(g, m)[c]);
      }
    } else {
      // At an end of a stretch of samples (the trajectory's last frame before a gap): the
      // median of the consecutive samples on the side that has at least two of them.
      for (int direction : {-1, 1}) {
        for (auto& w : window) w.clear();
        for (int g = f + direction; std::abs(g - f) <= kMedianHalfWindow && g >= 0 &&
                                    g < frames && usable(g, m);
             g += direction) {
          for (int c = 0; c < 3; ++c) window[c].push_back(trial.position(g, m)[c]);
        }
        if (window[0].size() >= 2) break;
      }
      if (window[0].size() < 2) continue;
      edge[f] = 1;
    }
    Eigen::Vector3d median;
    for (int c = 0; c < 3; ++c) median[c] = skelfit::median(window[c]);
    deviation[f] = (trial.position(f, m) - median).norm();
  }
  // The spread from the symmetric windows alone: an end's one-sided median lags a moving marker.
  std::vector<double> finite;
  for (int f = 0; f < frames; ++f) {
    if (std::isfinite(deviation[f]) && !edge[f]) finite.push_back(deviation[f]);
  }
  if (finite.size() < 10) return {};
  const double sd = std::max(kMadToSd * skelfit::median(finite), 0.05);
  const double threshold = std::max(settings.jumpSpread * sd, settings.jumpFloorMm);
  std::vector<int> flagged;
  for (int f = 0; f < frames; ++f) {
    if (std::isfinite(deviation[f]) && deviation[f] > threshold) flagged.push_back(f);
  }
  // A sample with too few neighbours for any window (a fragment seen for a frame or two between
  // gaps) is judged by its segment mates alone: a ghost when its distance to every mate seen then
  // leaves that distance's usual value by more than the threshold and four of its spreads (at
  // least two mates, or one by three times that).
  std::vector<int> isolated;
  std::vector<std::optional<Spread>> usual(mates.size());
  for (int f = 0; f < frames; ++f) {
    if (!usable(f, m) || std::isfinite(deviation[f])) continue;
    int tested = 0, broken = 0;
    double worst = std::numeric_limits<double>::infinity();
    for (size_t i = 0; i < mates.size(); ++i) {
      const int k = mates[i];
      if (!usable(f, k)) continue;
      if (!usual[i]) {
        usual[i] = distanceSpread(trial, usable, m, k, std::max(1, frames / kUsualFrames));
      }
      if (!std::isfinite(usual[i]->reference)) continue;
      const double margin = std::max(threshold, 4.0 * usual[i]->sd);
      const double off =
          std::abs((trial.position(f, m) - trial.position(f, k)).norm() - usual[i]->reference);
      ++tested;
      if (off > margin) ++broken;
      worst = std::min(worst, off / margin);
    }
    if (tested > 0 && broken == tested && (tested >= 2 || worst > 3.0)) isolated.push_back(f);
  }
  // Confirmed where the sample is also far from the cubic through the two nearest samples on
  // either side of its run (a line through one on either side when that is all there is): fast
  // smooth motion at a turning point moves the median, not the cubic.
  std::vector<FrameRange> runs;
  for (const FrameRange& run : rangesOf(flagged)) {
    if (run.last - run.first + 1 <= settings.ghostMaxFrames) runs.push_back(run);
  }
  constexpr int kReach = 6;
  // Knots are usable samples that are not far from their median themselves: two ghosts a frame
  // apart must not serve as each other's knots.
  std::vector<std::uint8_t> far(frames, 0);
  for (int f : flagged) far[f] = 1;
  const auto knot = [&](int g) { return usable(g, m) && !far[g]; };
  std::vector<int> ghosts;
  for (const FrameRange& run : runs) {
    // The knots: the two nearest usable samples before the run and after it.
    std::vector<int> before, after;
    for (int g = run.first - 1; g >= std::max(0, run.first - kReach) && before.size() < 2; --g) {
      if (knot(g)) before.push_back(g);
    }
    for (int g = run.last + 1; g <= std::min(frames - 1, run.last + kReach) && after.size() < 2;
         ++g) {
      if (knot(g)) after.push_back(g);
    }
    // At an end of the marker's trajectory the run is judged from one side: extrapolated from
    // that side's two knots, and only when its segment mates confirm it.
    const bool oneSided = before.empty() || after.empty();
    const std::vector<int>& side = before.empty() ? after : before;
    if (side.size() < (oneSided ? 2u : 1u)) continue;
    // Far also against the marker's own pace there: interpolating across frames of a limb
    // moving 100 mm per frame errs by more than a pelvis marker's ghost threshold.
    // The marker's pace: its fastest step per frame between the knots, on either side and across.
    auto step = [&](int g1, int g2) {
      return (trial.position(g1, m) - trial.position(g2, m)).norm() / std::abs(g1 - g2);
    };
    double pace = oneSided ? step(side[0], side[1]) : step(after[0], before[0]);
    if (!oneSided && before.size() == 2) pace = std::max(pace, step(before[0], before[1]));
    if (!oneSided && after.size() == 2) pace = std::max(pace, step(after[1], after[0]));
    const double paced = std::max(threshold, 0.5 * pace * (run.last - run.first + 2));
    for (int f = run.first; f <= run.last; ++f) {
      // Either side's line must reach the other's at f: a step (the trajectory going on
      // elsewhere) is no ghost.
      if (before.size() == 2 && after.size() == 2) {
        auto line = [&](int g1, int g2) {
          return trial.position(g1, m) +
                 (trial.position(g1, m) - trial.position(g2, m)) * double(f - g1) / double(g1 - g2);
        };
        if ((line(before[0], before[1]) - line(after[0], after[1])).norm() > paced) continue;
      }
      std::vector<int> knots;
      if (oneSided) {
        knots = {side[1], side[0]};
      } else if (before.size() == 2 && after.size() == 2) {
        knots = {before[1], before[0], after[0], after[1]};
      } else {
        knots = {before[0], after[0]};
      }
      auto interpolate = [&](const std::function<Eigen::Vector3d(int)>& value) {
        Eigen::Vector3d sum = Eigen::Vector3d::Zero();
        for (size_t i = 0; i < knots.size(); ++i) {
          double weight = 1.0;
          for (size_t j = 0; j < knots.size(); ++j) {
            if (j != i) weight *= double(f - knots[j]) / double(knots[i] - knots[j]);
          }
          sum += weight * value(knots[i]);
        }
        return sum;
      };
      const double away =
          (trial.position(f, m) - interpolate([&](int g) { return trial.position(g, m); })).norm();
      if (away <= paced) continue;
      // A ghost moves the marker away from its segment: its position relative to a mate seen
      // around f leaves its own course by half the jump at least (a fast limb moves its markers
      // together, so relative to each other they stay on course).
      bool tested = false, broken = false;
      for (int k : mates) {
        if (!usable(f, k)) continue;
        if (std::any_of(knots.begin(), knots.end(), [&](int g) { return !usable(g, k); })) continue;
        auto relative = [&](int g) -> Eigen::Vector3d {
          return trial.position(g, m) - trial.position(g, k);
        };
        tested = true;
        broken = broken || (relative(f) - interpolate(relative)).norm() > 0.5 * away;
      }
      if (oneSided ? tested && broken : !tested || broken) ghosts.push_back(f);
    }
  }
  ghosts.insert(ghosts.end(), isolated.begin(), isolated.end());
  std::sort(ghosts.begin(), ghosts.end());
  return ghosts;
}

// A marker's position predicted at frame f from its last two usable samples (within reach).
std::optional<Eigen::Vector3d> predicted(const MarkerTrial& trial, const Usable& usable, int m,
                                         int f) {
  int g1 = -1, g2 = -1;
  for (int g = f - 1; g >= 0 && g >= f - kPredictionReach; --g) {
    if (usable(g, m)) {
      g1 = g;
      break;
    }
  }
  if (g1 < 0) return std::nullopt;
  for (int g = g1 - 1; g >= 0 && g >= g1 - kPredictionReach; --g) {
    if (usable(g, m)) {
      g2 = g;
      break;
    }
  }
  if (g2 < 0) return std::nullopt;
  const Eigen::Vector3d velocity = (trial.position(g1, m) - trial.position(g2, m)) / (g1 - g2);
  return trial.position(g1, m) + velocity * (f - g1);
}

struct SwapEvent {
  int frame;
  int a, b;  // a < b
};

// Frames where two markers exchange labels: both jump beyond their prediction threshold and each
// lands near where the other was heading.
std::vector<SwapEvent> swapEvents(const MarkerTrial& trial, const Usable& usable,
                                  const std::vector<int>& examined,
                                  const FaultSettings& settings) {
  const int frames = trial.frameCount();
  struct Jump {
    int marker;
    Eigen::Vector3d prediction;
    double error, threshold;
  };
  std::vector<std::vector<Jump>> jumps(frames);
  for (int m : examined) {
    std::vector<double> errors(frames, kNan);
    std::vector<Eigen::Vector3d> predictions(frames);
    for (int f = 0; f < frames; ++f) {
      if (!usable(f, m)) continue;
      const auto p = predicted(trial, usable, m, f);
      if (!p) continue;
      predictions[f] = *p;
      errors[f] = (trial.position(f, m) - *p).norm();
    }
    std::vector<double> finite;
    for (double e : errors) {
      if (std::isfinite(e)) finite.push_back(e);
    }
    if (finite.size() < 10) continue;
    const double sd = std::max(kMadToSd * skelfit::median(finite), 0.05);
    const double threshold = std::max(settings.jumpSpread * sd, settings.jumpFloorMm);
    for (int f = 0; f < frames; ++f) {
      if (std::isfinite(errors[f]) && errors[f] > threshold) {
        jumps[f].push_back({m, predictions[f], errors[f], threshold});
      }
    }
  }
  std::vector<SwapEvent> events;
  for (int f = 0; f < frames; ++f) {
    std::vector<Jump>& here = jumps[f];
    std::vector<bool> used(here.size(), false);
    // Candidate pairs, best match first.
    std::vector<std::tuple<double, size_t, size_t>> candidates;
    for (size_t i = 0; i < here.size(); ++i) {
      for (size_t j = i + 1; j < here.size(); ++j) {
        const double ca = (trial.position(f, here[i].marker) - here[j].prediction).norm();
        const double cb = (trial.position(f, here[j].marker) - here[i].prediction).norm();
        if (ca < here[j].threshold && cb < here[i].threshold &&
            ca + cb < 0.3 * (here[i].error + here[j].error)) {
          candidates.emplace_back(ca + cb, i, j);
        }
      }
    }
    std::sort(candidates.begin(), candidates.end());
    for (const auto& [cost, i, j] : candidates) {
      if (used[i] || used[j]) continue;
      used[i] = used[j] = true;
      events.push_back({f, std::min(here[i].marker, here[j].marker),
                        std::max(here[i].marker, here[j].marker)});
    }
  }
  return events;
}

struct PairStats {
  int a, b;
  Spread spread;
  double breakAt, driftAt;
};

// The pair's distance in frame f (both samples seen).
double pairDistance(const MarkerTrial& trial, const PairStats& pair, int f) {
  return (trial.position(f, pair.a) - trial.position(f, pair.b)).norm();
}

// 0 unusable, 1 intact, 2 drifting, 3 broken.
int pairState(const MarkerTrial& trial, const Usable& usable, const PairStats& pair, int f) {
  if (!usable(f, pair.a) || !usable(f, pair.b)) return 0;
  const double d = std::abs(pairDistance(trial, pair, f) - pair.spread.reference);
  return d > pair.breakAt ? 3 : d > pair.driftAt ? 2 : 1;
}

// Whether `at` of a marker's `total` distances are most of them (all of one or two).
bool mostOf(int at, int total) { return 2 * at > total || (total <= 2 && at == total); }

// Runs of frames where `core(f)` holds, continued through frames where `neutral(f)` holds, with
// at least `minimum` core frames; each widened while `wide(f)` (or neutral) holds.
template <typename Core, typename Neutral, typename Wide>
std::vector<FrameRange> coreRuns(int frames, int minimum, Core core, Neutral neutral, Wide wide) {
  std::vector<FrameRange> runs;
  int start = -1, last = -1, count = 0;
  auto close = [&] {
    if (start >= 0 && count >= minimum) {
      int first = start, end = last;
      while (first > 0 && (wide(first - 1) || neutral(first - 1))) --first;
      while (end + 1 < frames && (wide(end + 1) || neutral(end + 1))) ++end;
      // Trim neutral frames (missing samples) at the ends.
      while (first < end && neutral(first) && !wide(first)) ++first;
      while (end > first && neutral(end) && !wide(end)) --end;
      if (!runs.empty() && first <= runs.back().last + 1) {
        runs.back().last = std::max(runs.back().last, end);
      } else {
        runs.push_back({first, end});
      }
    }
    start = -1;
    count = 0;
  };
  for (int f = 0; f < frames; ++f) {
    if (core(f)) {
      if (start < 0) start = f;
      last = f;
      ++count;
    } else if (!neutral(f)) {
      close();
    }
  }
  close();
  return runs;
}

// 90th percentile of a marker's distance from its median position over the frames of `run`.
double stillness(const MarkerTrial& trial, const Usable& usable, int m, const FrameRange& run) {
  std::vector<double> c[3];
  for (int f = run.first; f <= run.last; ++f) {
    if (!usable(f, m)) continue;
    for (int k = 0; k < 3; ++k) c[k].push_back(trial.position(f, m)[k]);
  }
  if (c[0].size() < 4) return kNan;
  Eigen::Vector3d median(skelfit::median(c[0]), skelfit::median(c[1]), skelfit::median(c[2]));
  std::vector<double> d;
  for (int f = run.first; f <= run.last; ++f) {
    if (usable(f, m)) d.push_back((trial.position(f, m) - median).norm());
  }
  return quantileOf(d, 0.9);
}

// How much a marker's distances to the markers of other segments leave, within `run`, the range
// (2nd to 98th percentile) they keep outside it: the mean share of the run's frames outside.
double strangeness(const MarkerTrial& trial, const Usable& usable, int m, const FrameRange& run,
                   const std::vector<int>& others) {
  double sum = 0.0;
  int counted = 0;
  for (int k : others) {
    std::vector<double> outside, inside;
    for (int f = 0; f < trial.frameCount(); ++f) {
      if (!usable(f, m) || !usable(f, k)) continue;
      const double d = (trial.position(f, m) - trial.position(f, k)).norm();
      (f >= run.first && f <= run.last ? inside : outside).push_back(d);
    }
    if (outside.size() < 20 || inside.size() < 10) continue;
    const double low = quantileOf(outside, 0.02), high = quantileOf(outside, 0.98);
    int away = 0;
    for (double d : inside) away += d < low || d > high;
    sum += double(away) / inside.size();
    ++counted;
  }
  return counted ? sum / counted : kNan;
}

std::string framesText(const std::vector<FrameRange>& ranges, int firstFrame) {
  std::string text;
  const size_t shown = std::min<size_t>(ranges.size(), 4);
  for (size_t i = 0; i < shown; ++i) {
    if (i) text += ", ";
    const FrameRange& r = ranges[i];
    text += std::to_string(r.first + firstFrame);
    if (r.last != r.first) text += "-" + std::to_string(r.last + firstFrame);
  }
  if (ranges.size() > shown) text += ", ... (" + std::to_string(ranges.size()) + " stretches)";
  return text;
}

}  // namespace

const char* faultKindName(FaultKind kind) {
  switch (kind) {
    case FaultKind::kSwap: return "swap";
    case FaultKind::kGhost: return "ghost";
    case FaultKind::kDetached: return "detached";
    case FaultKind::kGap: return "gap";
  }
  return "unknown";
}

int MarkerFault::frameCount() const {
  int count = 0;
  for (const FrameRange& r : frames) count += r.last - r.first + 1;
  return count;
}

bool FaultSettings::isValid(std::string* why) const {
  auto fail = [&](const char* text) {
    if (why) *why = text;
    return false;
  };
  if (!(jumpSpread > 0.0) || !std::isfinite(jumpSpread)) return fail("jumpSpread must be > 0");
  if (!(jumpFloorMm >= 0.0) || !std::isfinite(jumpFloorMm)) return fail("jumpFloorMm must be >= 0");
  if (ghostMaxFrames < 1 || ghostMaxFrames > kMedianHalfWindow) {
    return fail("ghostMaxFrames must be 1 to 3");
  }
  if (!(breakSpread > 0.0) || !std::isfinite(breakSpread)) return fail("breakSpread must be > 0");
  if (!(breakFloorMm >= 0.0) || !std::isfinite(breakFloorMm)) {
    return fail("breakFloorMm must be >= 0");
  }
  if (!(detachedMinSeconds > 0.0) || !std::isfinite(detachedMinSeconds)) {
    return fail("detachedMinSeconds must be > 0");
  }
  if (!(gapMinSeconds > 0.0) || !std::isfinite(gapMinSeconds)) {
    return fail("gapMinSeconds must be > 0");
  }
  return true;
}

int FaultReport::excludedSamples() const {
  int count = 0;
  for (const MarkerFault& fault : faults) {
    if (fault.kind != FaultKind::kGap && fault.kind != FaultKind::kSwap) {
      count += fault.frameCount();
    }
  }
  return count;
}

int FaultReport::relabelledSamples() const {
  int count = 0;
  for (const MarkerFault& fault : faults) {
    if (fault.kind == FaultKind::kSwap) count += fault.frameCount();
  }
  return count;
}

std::vector<std::vector<int>> markerSetGroups(const MarkerTrial& trial,
                                              const MarkerSet& markerSet) {
  const MarkerMatch match = markerSet.match(trial.labels());
  std::map<std::string, size_t> groupOfSegment;
  std::vector<std::vector<int>> groups;
  for (int m = 0; m < trial.markerCount(); ++m) {
    const int entry = match.entryOfMarker[m];
    if (entry < 0) continue;
    const std::string& segment = markerSet.entries()[entry].segment;
    auto [it, added] = groupOfSegment.emplace(segment, groups.size());
    if (added) groups.emplace_back();
    groups[it->second].push_back(m);
  }
  return groups;
}

std::vector<std::vector<int>> skeletonGroups(const MarkerTrial& trial,
                                             const SkeletonTemplate& fitted) {
  std::map<int, size_t> groupOfSegment;
  std::vector<std::vector<int>> groups;
  std::set<std::string> used;
  for (int m = 0; m < trial.markerCount(); ++m) {
    const std::string& label = trial.labels()[m];
    for (const std::string& name : {label, MarkerSet::stripSubject(label)}) {
      const int segment = fitted.segmentOfMarker(name);
      if (segment < 0) continue;
      if (!used.insert(name).second) break;
      auto [it, added] = groupOfSegment.emplace(segment, groups.size());
      if (added) groups.emplace_back();
      groups[it->second].push_back(m);
      break;
    }
  }
  return groups;
}

namespace {

// The search for one trial's faults (detectFaults): the trial and its segments' marker groups,
// the markers examined, which of their samples are still usable and the faults found so far. Each
// kind of fault is a method, run in detectFaults' order: a fault's samples (a gap's excepted) are
// not usable to the searches that follow it.
struct FaultSearch {
  FaultSearch(const MarkerTrial& trial, const std::vector<std::vector<int>>& groups,
              const FaultSettings& settings);
  FaultSearch(const FaultSearch&) = delete;
  FaultSearch& operator=(const FaultSearch&) = delete;

  // Records a fault of marker m over `ranges` and excludes its samples (unless it is a gap).
  void add(int m, FaultKind kind, std::vector<FrameRange> ranges, std::string partner = {});
  void findSwaps();
  void findExchangedStretches();
  void findGhosts();
  void findDetached();
  void findTakenOver();
  void findLongGaps();
  // The faults found, by marker and then by kind.
  std::vector<MarkerFault> sortedFaults();

  const MarkerTrial& trial;
  const FaultSettings& settings;
  int frames = 0;
  int markerCount = 0;
  std::vector<int> groupOf;                   // per trial marker: its group, or -1
  std::vector<std::vector<int>> cleanGroups;  // the groups, each marker in its first one only
  std::vector<int> examined;                  // the markers of a group that are ever seen
  Usable usable;
  int minimum = 2;  // shortest stretch of a detached or exchanged marker, frames
  std::vector<MarkerFault> found;
};

FaultSearch::FaultSearch(const MarkerTrial& trial, const std::vector<std::vector<int>>& groups,
                         const FaultSettings& settings)
    : trial(trial), settings(settings), usable(trial) {
  frames = trial.frameCount();
  markerCount = trial.markerCount();
  groupOf.assign(markerCount, -1);
  for (const std::vector<int>& group : groups) {
    std::vector<int> members;
    for (int m : group) {
      if (m >= 0 && m < markerCount && groupOf[m] < 0) {
        groupOf[m] = static_cast<int>(cleanGroups.size());
        members.push_back(m);
      }
    }
    if (!members.empty()) cleanGroups.push_back(members);
  }
  for (int m = 0; m < markerCount; ++m) {
    if (groupOf[m] >= 0 && trial.seenCount(m) > 0) examined.push_back(m);
  }
  minimum = std::max(2, static_cast<int>(std::ceil(settings.detachedMinSeconds * trial.rate())));
}

void FaultSearch::add(int m, FaultKind kind, std::vector<FrameRange> ranges, std::string partner) {
  if (ranges.empty()) return;
  MarkerFault fault;
  fault.marker = m;
  fault.label = trial.labels()[m];
  fault.kind = kind;
  fault.partner = std::move(partner);
  fault.frames = std::move(ranges);
  if (kind != FaultKind::kGap) {
    for (const FrameRange& r : fault.frames) {
      for (int f = r.first; f <= r.last; ++f) usable.exclude(f, m);
    }
  }
  found.push_back(std::move(fault));
}

void FaultSearch::findSwaps() {
  // 1. Swaps: pairs of simultaneous jumps that exchange the trajectories, toggled on and off.
  const std::vector<SwapEvent> events = swapEvents(trial, usable, examined, settings);
  std::map<std::pair<int, int>, std::vector<int>> togglesOfPair;
  for (const SwapEvent& e : events) togglesOfPair[{e.a, e.b}].push_back(e.frame);
  for (const auto& [pair, toggles] : togglesOfPair) {
    std::vector<FrameRange> stretches;
    for (size_t i = 0; i < toggles.size(); i += 2) {
      const int last = i + 1 < toggles.size() ? toggles[i + 1] - 1 : frames - 1;
      stretches.push_back({toggles[i], last});
    }
    add(pair.first, FaultKind::kSwap, stretches, trial.labels()[pair.second]);
    add(pair.second, FaultKind::kSwap, stretches, trial.labels()[pair.first]);
  }
}

void FaultSearch::findExchangedStretches() {
  // 1b. Labels exchanged over a whole stretch of visibility, from the trial's first frame or a gap
  // to its last frame or a gap, so that no jump shows it (Vicon's Nick01 trial starts with LIWR's
  // and LOHAND's labels exchanged, until both are hidden in frame 198): over such a stretch a
  // label's distances to the markers near-rigid with another marker B are B's usual ones, and none
  // is its own.
  const int e = static_cast<int>(examined.size());
  // Per pair of examined markers: the reference and spread of their distance over the trial
  // (over at most kUsualFrames evenly spaced frames, which bounds the work on long trials).
  std::vector<Spread> usual(static_cast<size_t>(e) * e);
  const int stride = std::max(1, frames / kUsualFrames);
  for (int i = 0; i < e; ++i) {
    for (int j = i + 1; j < e; ++j) {
      usual[i * e + j] = usual[j * e + i] =
          distanceSpread(trial, usable, examined[i], examined[j], stride);
    }
  }
  // Per other marker x: the median distance of `m`'s samples in `run` to x (NaN when fewer
  // than `least` frames see both).
  auto medians = [&](int m, const FrameRange& run, size_t least,
                     const std::vector<int>* only = nullptr) {
    std::vector<double> out(e, kNan);
    for (int x = 0; x < e; ++x) {
      if (examined[x] == m || (only && !std::binary_search(only->begin(), only->end(), x))) {
        continue;
      }
      std::vector<double> distances;
      for (int f = run.first; f <= run.last; ++f) {
        if (usable(f, m) && usable(f, examined[x])) {
          distances.push_back((trial.position(f, m) - trial.position(f, examined[x])).norm());
        }
      }
      if (distances.size() >= least) out[x] = skelfit::median(distances);
    }
    return out;
  };
  // How many of the markers x near-rigid with a or b whose usual distances to a and b differ
  // see the distances `d` as a's usual ones (*likeA) and as b's (*likeB).
  auto likeness = [&](int a, int b, const std::vector<double>& d, int* likeA, int* likeB) {
    *likeA = *likeB = 0;
    for (int x = 0; x < e; ++x) {
      if (x == a || x == b || !std::isfinite(d[x])) continue;
      const Spread& ua = usual[a * e + x];
      const Spread& ub = usual[b * e + x];
      if (!std::isfinite(ua.sd) || !std::isfinite(ub.sd)) continue;
      if (!(std::min(ua.sd, ub.sd) <= kNearRigidSd)) continue;
      const double tolA = std::max(3.0 * ua.sd, kMatchMm);
      const double tolB = std::max(3.0 * ub.sd, kMatchMm);
      if (std::abs(ua.reference - ub.reference) <= tolA + tolB) continue;  // tells nothing
      const bool nearA = std::abs(d[x] - ua.reference) <= tolA;
      const bool nearB = std::abs(d[x] - ub.reference) <= tolB;
      *likeA += nearA && !nearB;
      *likeB += nearB && !nearA;
    }
  };
  const int bridged =
      std::max(kPredictionReach, static_cast<int>(std::lround(kBridgedSeconds * trial.rate())));
  std::map<std::pair<int, int>, std::vector<FrameRange>> exchanged;
  for (int a = 0; a < e; ++a) {
    const int m = examined[a];
    // Its stretches of visibility, gaps of up to kBridgedSeconds bridged (an occlusion that
    // short does not end a labelling).
    std::vector<FrameRange> runs;
    for (int f = 0; f < frames; ++f) {
      if (!usable(f, m)) continue;
      if (!runs.empty() && f - runs.back().last <= bridged + 1) {
        runs.back().last = f;
      } else {
        runs.push_back({f, f});
      }
    }
    int seen = 0;
    for (int f = 0; f < frames; ++f) seen += usable(f, m);
    // The markers near-rigid with it.
    std::vector<int> rigid;
    for (int x = 0; x < e; ++x) {
      if (x != a && usual[a * e + x].sd <= kNearRigidSd) rigid.push_back(x);
    }
    const size_t least = static_cast<size_t>(minimum) / 2;
    for (const FrameRange& run : runs) {
      // A stretch holding most of the label's samples sets its usual distances itself.
      if (run.last - run.first + 1 < minimum || 2 * (run.last - run.first + 1) > seen) continue;
      // A label that keeps its usual distance to every near-rigid mate seen there is its own.
      const std::vector<double> own = medians(m, run, least, &rigid);
      int compared = 0, kept = 0;
      for (int x : rigid) {
        if (!std::isfinite(own[x])) continue;
        ++compared;
        const Spread& u = usual[a * e + x];
        kept += std::abs(own[x] - u.reference) <= std::max(3.0 * u.sd, kMatchMm);
      }
      if (compared > 0 && kept == compared) continue;
      const std::vector<double> d = medians(m, run, least);
      int best = -1, bestLike = 1;
      for (int b = 0; b < e; ++b) {
        if (b == a) continue;
        int likeA = 0, likeB = 0;
        likeness(a, b, d, &likeA, &likeB);
        if (likeA == 0 && likeB > bestLike) {
          best = b;
          bestLike = likeB;
        }
      }
      if (best < 0) continue;
      const int partner = examined[best];
      // An exchange leaves the partner's label hidden in the stretch (at most a fifth of its
      // frames seen), or carrying m's marker there; a partner seen as itself means m's label
      // merely lies where it would (a marker fallen to the floor beside a foot's).
      int partnerSeen = 0;
      for (int f = run.first; f <= run.last; ++f) partnerSeen += usable(f, partner);
      const std::vector<double> dPartner = medians(partner, run, 1);
      int partnerOwn = 0, partnerLikeM = 0;
      likeness(best, a, dPartner, &partnerOwn, &partnerLikeM);
      const bool carriesM = partnerLikeM > 0 && partnerOwn == 0;
      if (!carriesM && 5 * partnerSeen > run.last - run.first + 1) continue;
      exchanged[{m, partner}].push_back(run);
      if (carriesM) exchanged[{partner, m}].push_back(run);
    }
  }
  // One fault per marker and partner, its stretches merged (each label's own stretches and its
  // partner's can overlap).
  for (const auto& [pair, ranges] : exchanged) {
    add(pair.first, FaultKind::kSwap, mergedRanges(ranges), trial.labels()[pair.second]);
  }
}

void FaultSearch::findGhosts() {
  // 2. Ghosts: short excursions from the median-filtered trajectory that leave the segment.
  for (int m : examined) {
    std::vector<int> mates;
    for (int k : cleanGroups[groupOf[m]]) {
      if (k != m) mates.push_back(k);
    }
    add(m, FaultKind::kGhost, rangesOf(ghostFrames(trial, usable, m, mates, settings)));
  }
}

void FaultSearch::findDetached() {
  // 3. Detached markers: every distance to the segment mates broken.
  for (const std::vector<int>& group : cleanGroups) {
    if (group.size() < 2) continue;
    std::vector<PairStats> pairs;
    for (size_t i = 0; i < group.size(); ++i) {
      for (size_t j = i + 1; j < group.size(); ++j) {
        PairStats pair{group[i], group[j], distanceSpread(trial, usable, group[i], group[j]), 0.0,
                       0.0};
        if (!std::isfinite(pair.spread.sd)) continue;
        pair.breakAt = std::max(settings.breakSpread * pair.spread.sd, settings.breakFloorMm);
        pair.driftAt = std::max(4.0 * pair.spread.sd, settings.breakFloorMm / 3.0);
        pairs.push_back(pair);
      }
    }
    if (pairs.empty()) continue;
    // Per frame and pair: its state.
    std::vector<std::vector<int>> state(pairs.size(), std::vector<int>(frames, 0));
    for (size_t p = 0; p < pairs.size(); ++p) {
      for (int f = 0; f < frames; ++f) state[p][f] = pairState(trial, usable, pairs[p], f);
    }
    auto involves = [&](size_t p, int m) { return pairs[p].a == m || pairs[p].b == m; };
    // Whether
    // some pair without m is usable and not broken.
    // For marker m at frame f: how many of its pairs are usable, and how many are at least at
    // `level` (2 drifting, 3 broken).
    auto count = [&](int m, int f, int level, int* usablePairs) {
      int at = 0, total = 0;
      for (size_t p = 0; p < pairs.size(); ++p) {
        if (!involves(p, m) || state[p][f] == 0) continue;
        ++total;
        at += state[p][f] >= level;
      }
      *usablePairs = total;
      return at;
    };
    // Most of m's distances (all of one or two) at `level` or beyond; 0 pairs usable: -1.
    auto most = [&](int m, int f, int level) {
      int total = 0;
      const int at = count(m, f, level, &total);
      if (total == 0) return -1;
      return mostOf(at, total) ? 1 : 0;
    };
    auto othersHold = [&](int m, int f) {
      for (size_t p = 0; p < pairs.size(); ++p) {
        if (!involves(p, m) && state[p][f] > 0 && state[p][f] < 3) return true;
      }
      return false;
    };
    std::vector<std::pair<int, std::vector<FrameRange>>> detached;
    for (int m : group) {
      const auto runs = coreRuns(
          frames, minimum, [&](int f) { return most(m, f, 3) == 1 && othersHold(m, f); },
          [&](int f) { return most(m, f, 3) < 0; },
          [&](int f) {
            int total = 0;
            return count(m, f, 2, &total) > 0;
          });
      if (!runs.empty()) detached.emplace_back(m, runs);
    }
    // Two markers alone (a two-marker segment, or the others hidden): their pair broken; which
    // one came off is told by stillness, else by its distances to the other segments' markers.
    for (size_t p = 0; p < pairs.size(); ++p) {
      const int a = pairs[p].a, b = pairs[p].b;
      auto alone = [&](int f) {
        if (state[p][f] != 3) return false;
        for (size_t q = 0; q < pairs.size(); ++q) {
          if (q != p && state[q][f] > 0) return false;
        }
        return true;
      };
      const auto runs = coreRuns(
          frames, minimum, alone, [&](int f) { return state[p][f] == 0; },
          [&](int f) { return state[p][f] >= 2; });
      for (const FrameRange& run : runs) {
        const double stillA = stillness(trial, usable, a, run);
        const double stillB = stillness(trial, usable, b, run);
        std::vector<int> culprits;
        if (std::isfinite(stillA) && std::isfinite(stillB) &&
            std::min(stillA, stillB) < 0.25 * std::max(stillA, stillB)) {
          culprits.push_back(stillA < stillB ? a : b);
        } else {
          std::vector<int> others;
          for (int m : examined) {
            if (groupOf[m] != groupOf[a]) others.push_back(m);
          }
          const double strangeA = strangeness(trial, usable, a, run, others);
          const double strangeB = strangeness(trial, usable, b, run, others);
          if (std::isfinite(strangeA) && std::isfinite(strangeB) &&
              std::max(strangeA, strangeB) > 2.0 * std::min(strangeA, strangeB)) {
            culprits.push_back(strangeA > strangeB ? a : b);
          } else {
            culprits = {a, b};
          }
        }
        for (int m : culprits) detached.emplace_back(m, std::vector<FrameRange>{run});
      }
    }
    // A marker's distances to its mates show its coming off later than it happens when its way
    // passes them at their usual distances (a marker falling past the elbow's level keeps its
    // distance to the elbow marker for a few frames), and a marker off for much of the trial
    // widens its distances' spreads and so their drift thresholds: back from a stretch's first
    // frame, by at most `minimum` frames, the stretch starts at the earliest frame that, within
    // kOnsetBridge frames of the next, has most of the marker's distances (all of one or two)
    // off their level before: each one's median over the `minimum` frames before the earliest
    // possible start, by more than 4 of its robust spreads there and breakFloorMm / 3, and at
    // most its drift threshold. Frames where none of those distances is seen are passed over.
    struct Level {
      size_t pair;
      double distance, tolerance;
    };
    auto onset = [&](int m, int first) {
      const int earliest = std::max(0, first - minimum);
      const int window = std::max(0, earliest - minimum);
      std::vector<Level> levels;
      for (size_t p = 0; p < pairs.size(); ++p) {
        if (!involves(p, m)) continue;
        std::vector<double> distances;
        for (int f = window; f < earliest; ++f) {
          if (state[p][f] == 0) continue;
          distances.push_back(pairDistance(trial, pairs[p], f));
        }
        if (4 * distances.size() < static_cast<size_t>(minimum)) continue;
        const double level = skelfit::median(distances);
        for (double& d : distances) d = std::abs(d - level);
        const double spread = kMadToSd * skelfit::median(distances);
        levels.push_back({p, level,
                          std::min(pairs[p].driftAt,
                                   std::max(4.0 * spread, settings.breakFloorMm / 3.0))});
      }
      if (levels.empty()) return first;
      // 1 off its level, 0 at it, -1 no distance usable.
      auto off = [&](int f) {
        int usablePairs = 0, beyond = 0;
        for (const Level& l : levels) {
          if (state[l.pair][f] == 0) continue;
          ++usablePairs;
          beyond += std::abs(pairDistance(trial, pairs[l.pair], f) - l.distance) > l.tolerance;
        }
        if (usablePairs == 0) return -1;
        return mostOf(beyond, usablePairs) ? 1 : 0;
      };
      // Back over frames at the level (at most kOnsetBridge in a row) and frames where no
      // distance is seen (any number: a gap tells nothing).
      int start = first, atLevel = 0;
      for (int f = first - 1; f >= earliest && atLevel <= kOnsetBridge; --f) {
        const int where = off(f);
        if (where == 1) {
          start = f;
          atLevel = 0;
        } else if (where == 0) {
          ++atLevel;
        }
      }
      return start;
    };
    for (auto& [m, runs] : detached) {
      for (FrameRange& run : runs) run.first = onset(m, run.first);
    }
    // One fault per marker, its stretches merged.
    std::map<int, std::vector<FrameRange>> rangesOfMarker;
    for (const auto& [m, runs] : detached) {
      rangesOfMarker[m].insert(rangesOfMarker[m].end(), runs.begin(), runs.end());
    }
    for (const auto& [m, ranges] : rangesOfMarker) {
      // Only the samples that are seen are left out; the ranges keep the whole stretch.
      add(m, FaultKind::kDetached, mergedRanges(ranges));
    }
  }
}

void FaultSearch::findTakenOver() {
  // 3b. Markers taken over by another segment: a label that carries another segment's marker for a
  // stretch (a relabelled trajectory, as a toe label taking a wrist marker's while that marker
  // and the foot are hidden) keeps rigid distances to two or more markers of that segment, at
  // values it never has outside the stretch and that are the hidden marker's usual distances to
  // them, while its own mates are hidden or broken from it.
  for (int m : examined) {
    const std::vector<int>& own = cleanGroups[groupOf[m]];
    std::vector<int> adopted;
    for (size_t gi = 0; gi < cleanGroups.size(); ++gi) {
      const std::vector<int>& other = cleanGroups[gi];
      if (static_cast<int>(gi) == groupOf[m] || other.size() < 2) continue;
      // Per partner, the distance per frame (NaN where either sample is not usable).
      std::vector<std::vector<double>> d(other.size(), std::vector<double>(frames, kNan));
      for (size_t i = 0; i < other.size(); ++i) {
        for (int f = 0; f < frames; ++f) {
          if (usable(f, m) && usable(f, other[i])) {
            d[i][f] = (trial.position(f, m) - trial.position(f, other[i])).norm();
          }
        }
      }
      // Frames where the distances to at least two partners change by less than kRigidStepMm
      // from the previous frame; frames where fewer than two can be compared do not end a run.
      auto comparable = [&](int f, bool steadyOnly) {
        if (f == 0) return 0;
        int count = 0;
        for (size_t i = 0; i < other.size(); ++i) {
          count += std::isfinite(d[i][f]) && std::isfinite(d[i][f - 1]) &&
                   (!steadyOnly || std::abs(d[i][f] - d[i][f - 1]) < kRigidStepMm);
        }
        return count;
      };
      std::vector<FrameRange> runs = coreRuns(
          frames, minimum, [&](int f) { return comparable(f, true) >= 2; },
          [&](int f) { return comparable(f, false) < 2; }, [](int) { return false; });
      // A steady frame is the second of its pair: the stretch begins a frame earlier.
      for (FrameRange& run : runs) run.first = std::max(0, run.first - 1);
      for (const FrameRange& run : runs) {
        // Rigid over the whole stretch, at values outside the range kept elsewhere, and where a
        // marker of that segment hidden in the stretch would be: its usual distances to the
        // partners (a held pose at an extreme angle is rigid and unusual too, but is nobody's).
        std::vector<int> hidden;
        for (int x : other) {
          int seen = 0;
          for (int f = run.first; f <= run.last; ++f) seen += usable(f, x);
          if (5 * seen <= run.last - run.first + 1) hidden.push_back(x);
        }
        if (hidden.empty()) continue;
        std::vector<int> rigidStrangeOf(hidden.size(), 0);
        int rigidStrange = 0;
        for (size_t i = 0; i < other.size(); ++i) {
          std::vector<double> inside, outside;
          for (int f = 0; f < frames; ++f) {
            if (!std::isfinite(d[i][f])) continue;
            (f >= run.first && f <= run.last ? inside : outside).push_back(d[i][f]);
          }
          if (inside.size() < static_cast<size_t>(minimum) || outside.size() < 20) continue;
          const double range = *std::max_element(inside.begin(), inside.end()) -
                               *std::min_element(inside.begin(), inside.end());
          const double median = skelfit::median(inside);
          const double low = quantileOf(outside, 0.02), high = quantileOf(outside, 0.98);
          if (!(range < kRigidRangeMm &&
                (median < low - settings.breakFloorMm || median > high + settings.breakFloorMm))) {
            continue;
          }
          for (size_t h = 0; h < hidden.size(); ++h) {
            if (hidden[h] == other[i]) continue;
            const Spread spread = distanceSpread(trial, usable, hidden[h], other[i]);
            if (std::isfinite(spread.reference) &&
                std::abs(median - spread.reference) < kRigidRangeMm) {
              ++rigidStrangeOf[h];
            }
          }
        }
        for (int count : rigidStrangeOf) rigidStrange = std::max(rigidStrange, count);
        if (rigidStrange < 2) continue;
        // Its own mates: each one seen in the stretch is broken from it there.
        bool mateHolds = false;
        for (int k : own) {
          if (k == m) continue;
          std::vector<double> all;
          for (int f = 0; f < frames; ++f) {
            if ((f < run.first || f > run.last) && usable(f, m) && usable(f, k)) {
              all.push_back((trial.position(f, m) - trial.position(f, k)).norm());
            }
          }
          const Spread spread = shorth(all);
          if (!std::isfinite(spread.sd)) continue;
          const double breakAt = std::max(settings.breakSpread * spread.sd, settings.breakFloorMm);
          int seen = 0, broken = 0;
          for (int f = run.first; f <= run.last; ++f) {
            if (!usable(f, m) || !usable(f, k)) continue;
            ++seen;
            broken += std::abs((trial.position(f, m) - trial.position(f, k)).norm() -
                               spread.reference) > breakAt;
          }
          if (seen >= minimum && 2 * broken <= seen) mateHolds = true;
        }
        if (mateHolds) continue;
        for (int f = run.first; f <= run.last; ++f) adopted.push_back(f);
      }
    }
    if (adopted.empty()) continue;
    // Merged with the marker's detached stretches found from its own mates, if any.
    for (auto it = found.begin(); it != found.end(); ++it) {
      if (it->marker != m || it->kind != FaultKind::kDetached) continue;
      for (const FrameRange& r : it->frames) {
        for (int f = r.first; f <= r.last; ++f) adopted.push_back(f);
      }
      found.erase(it);
      break;
    }
    std::sort(adopted.begin(), adopted.end());
    adopted.erase(std::unique(adopted.begin(), adopted.end()), adopted.end());
    add(m, FaultKind::kDetached, rangesOf(adopted));
  }
}

void FaultSearch::findLongGaps() {
  // 4. Long gaps.
  const int gapFrames =
      std::max(1, static_cast<int>(std::ceil(settings.gapMinSeconds * trial.rate())));
  for (int m : examined) {
    std::vector<FrameRange> gaps;
    int start = -1;
    for (int f = 0; f <= frames; ++f) {
      const bool missing = f < frames && trial.isMissing(f, m);
      if (missing && start < 0) start = f;
      if (!missing && start >= 0) {
        if (f - start >= gapFrames) gaps.push_back({start, f - 1});
        start = -1;
      }
    }
    add(m, FaultKind::kGap, gaps);
  }
}

std::vector<MarkerFault> FaultSearch::sortedFaults() {
  std::stable_sort(found.begin(), found.end(), [](const MarkerFault& x, const MarkerFault& y) {
    if (x.marker != y.marker) return x.marker < y.marker;
    return static_cast<int>(x.kind) < static_cast<int>(y.kind);
  });
  return std::move(found);
}

}  // namespace

FaultReport detectFaults(const MarkerTrial& trial, const std::vector<std::vector<int>>& groups,
                         const FaultSettings& settings) {
  FaultReport report;
  if (!settings.enabled || trial.frameCount() == 0 || trial.markerCount() == 0) return report;
  FaultSearch search(trial, groups, settings);
  search.findSwaps();
  search.findExchangedStretches();
  search.findGhosts();
  search.findDetached();
  search.findTakenOver();
  search.findLongGaps();
  report.faults = search.sortedFaults();
  return report;
}

MarkerTrial withoutFaults(const MarkerTrial& trial, const FaultReport& report) {
  MarkerTrial out = trial;
  auto forFrames = [&](const MarkerFault& fault, auto&& apply) {
    if (fault.kind == FaultKind::kGap || fault.marker < 0 || fault.marker >= trial.markerCount()) {
      return;
    }
    for (const FrameRange& r : fault.frames) {
      for (int f = std::max(0, r.first); f <= std::min(r.last, trial.frameCount() - 1); ++f) {
        apply(f);
      }
    }
  };
  for (const MarkerFault& fault : report.faults) {
    forFrames(fault, [&](int f) { out.setMissing(f, fault.marker); });
  }
  // A swapped label's samples belong to its partner: given to it where it has none left (both
  // labels of a pair cleared above, so a pair's samples are exchanged back).
  for (const MarkerFault& fault : report.faults) {
    if (fault.kind != FaultKind::kSwap) continue;
    const int partner = trial.markerIndex(fault.partner);
    if (partner < 0 || partner == fault.marker) continue;
    forFrames(fault, [&](int f) {
      if (!trial.isMissing(f, fault.marker) && out.isMissing(f, partner)) {
        out.setPosition(f, partner, trial.position(f, fault.marker));
      }
    });
  }
  return out;
}

std::string faultWarning(const MarkerFault& fault, const MarkerTrial& trial) {
  const std::string where = "in frames " + framesText(fault.frames, trial.firstFrame()) + " (" +
                            std::to_string(fault.frameCount()) + " frames)";
  std::string what;
  switch (fault.kind) {
    case FaultKind::kSwap: what = "label swapped with " + fault.partner + " " + where; break;
    case FaultKind::kGhost: what = "ghost (jumps away and back) " + where; break;
    case FaultKind::kDetached: what = "came off its segment " + where; break;
    case FaultKind::kGap: what = "long gap " + where; break;
  }
  const std::string treatment =
      fault.kind == FaultKind::kGap    ? std::string()
      : fault.kind == FaultKind::kSwap ? "; samples given to " + fault.partner
                                       : "; left out of the fit";
  return "marker " + fault.label + ": " + what + treatment;
}

std::string faultsJson(const FaultReport& report, const MarkerTrial& trial) {
  nlohmann::ordered_json faults = nlohmann::ordered_json::array();
  for (const MarkerFault& fault : report.faults) {
    nlohmann::ordered_json entry;
    entry["marker"] = fault.label;
    entry["kind"] = faultKindName(fault.kind);
    if (!fault.partner.empty()) entry["partner"] = fault.partner;
    nlohmann::ordered_json ranges = nlohmann::ordered_json::array();
    for (const FrameRange& r : fault.frames) {
      ranges.push_back({r.first + trial.firstFrame(), r.last + trial.firstFrame()});
    }
    entry["frames"] = ranges;
    entry["frame_count"] = fault.frameCount();
    faults.push_back(entry);
  }
  return faults.dump();
}

}  // namespace skelfit
