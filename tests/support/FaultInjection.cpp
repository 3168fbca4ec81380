#include "FaultInjection.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>

#include "skelfit/core/MarkerSet.h"

namespace skelfit::test {

int markerByLabel(const MarkerTrial& trial, const std::string& label) {
  if (label.empty()) return -1;
  for (int m = 0; m < trial.markerCount(); ++m) {
    if (trial.labels()[m] == label || MarkerSet::stripSubject(trial.labels()[m]) == label) return m;
  }
  return -1;
}

MarkerTrial injectFaults(const MarkerTrial& trial, const FaultInjection& injection,
                         InjectedFaults* injected) {
  const int frames = trial.frameCount();
  const double rate = trial.rate();
  if (frames < 4 * rate) throw std::invalid_argument("injectFaults: the trial is shorter than 4 s");
  MarkerTrial out = trial;
  InjectedFaults record;
  std::mt19937 random(injection.seed);

  // Swap: exchange the two markers' samples over the stretch.
  const int a = markerByLabel(trial, injection.swapA), b = markerByLabel(trial, injection.swapB);
  if (a >= 0 && b >= 0 && a != b) {
    const int first = static_cast<int>(injection.swapStart * frames);
    const int last =
        std::min(frames - 1, first + static_cast<int>(injection.swapSeconds * rate) - 1);
    record.swap.push_back({first, last});
    for (int f = first; f <= last; ++f) {
      for (const auto& [from, to] : {std::pair{a, b}, std::pair{b, a}}) {
        if (trial.isMissing(f, from)) {
          out.setMissing(f, to);
        } else {
          out.setPosition(f, to, trial.position(f, from));
        }
      }
    }
  }

  // Ghosts: scattered frames, apart from each other and from the swap.
  const int g = markerByLabel(trial, injection.ghost);
  if (g >= 0 && injection.ghostFrames > 0) {
    std::uniform_int_distribution<int> frame(4, frames - 5);
    std::normal_distribution<double> normal;
    std::vector<int> chosen;
    for (int attempt = 0;
         attempt < 100000 && static_cast<int>(chosen.size()) < injection.ghostFrames; ++attempt) {
      const int f = frame(random);
      if (trial.isMissing(f - 1, g) || trial.isMissing(f, g) || trial.isMissing(f + 1, g)) continue;
      if (!record.swap.empty() && f >= record.swap[0].first - 8 && f <= record.swap[0].last + 8) {
        continue;
      }
      if (std::any_of(chosen.begin(), chosen.end(), [&](int c) { return std::abs(c - f) < 8; })) {
        continue;
      }
      chosen.push_back(f);
    }
    std::sort(chosen.begin(), chosen.end());
    for (int f : chosen) {
      Eigen::Vector3d direction(normal(random), normal(random), normal(random));
      direction.normalize();
      out.setPosition(f, g, trial.position(f, g) + injection.ghostMm * direction);
    }
    record.ghostFrames = chosen;
  }

  // Detached: falls to the floor over 0.4 s, then lies still.
  const int d = markerByLabel(trial, injection.detached);
  if (d >= 0) {
    double floor = INFINITY;
    for (int f = 0; f < frames; ++f) {
      for (int m = 0; m < trial.markerCount(); ++m) {
        if (!trial.isMissing(f, m)) floor = std::min(floor, trial.position(f, m)[injection.up]);
      }
    }
    int start = static_cast<int>(injection.detachStart * frames);
    while (start < frames && trial.isMissing(start, d)) ++start;
    if (start < frames) {
      record.detachedFrom = start;
      const Eigen::Vector3d from = trial.position(start, d);
      Eigen::Vector3d to = from;
      to[injection.up] = floor + 10.0;
      const int fall = std::max(1, static_cast<int>(0.4 * rate));
      for (int f = start; f < frames; ++f) {
        const double t = std::min(1.0, double(f - start) / fall);
        const double s = t * t * (3.0 - 2.0 * t);
        if (!trial.isMissing(f, d)) out.setPosition(f, d, from + s * (to - from));
      }
    }
  }

  // Dropped: alternate stretches hidden.
  const int r = markerByLabel(trial, injection.dropped);
  if (r >= 0) {
    const int stretch = std::max(1, static_cast<int>(std::lround(injection.dropSeconds * rate)));
    for (int first = stretch; first < frames; first += 2 * stretch) {
      const int last = std::min(frames - 1, first + stretch - 1);
      record.dropped.push_back({first, last});
      for (int f = first; f <= last; ++f) out.setMissing(f, r);
    }
  }
  if (injected) *injected = record;
  return out;
}

MarkerTrial hideInjectedFaults(const MarkerTrial& trial, const FaultInjection& injection,
                               const InjectedFaults& injected) {
  MarkerTrial out = trial;
  const int frames = trial.frameCount();
  auto hide = [&](const std::string& label, int first, int last) {
    const int m = markerByLabel(trial, label);
    if (m < 0) return;
    for (int f = std::max(0, first); f <= std::min(frames - 1, last); ++f) out.setMissing(f, m);
  };
  for (int f : injected.ghostFrames) hide(injection.ghost, f, f);
  if (injected.detachedFrom >= 0) hide(injection.detached, injected.detachedFrom, frames - 1);
  for (const FrameRange& range : injected.dropped) hide(injection.dropped, range.first, range.last);
  return out;
}

}  // namespace skelfit::test
