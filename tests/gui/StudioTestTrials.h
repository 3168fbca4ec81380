#pragma once
// Small trials for the studio's tests, made in code: an actor wearing the cmu41 marker set,
// swaying and stepping forward, in a Z-up lab.

#include <filesystem>
#include <string>
#include <vector>

#include "GymGenerator.h"
#include "skelfit/core/MarkerTrial.h"

namespace skelfit::test {

struct StudioTrialOptions {
  int frames = 120;
  double rate = 100.0;
  /// Marker (index into the trial) hidden over frames [gapBegin, gapEnd); -1 for none.
  int gapMarker = 3;
  int gapBegin = 30;
  int gapEnd = 50;
  /// Labels get this prefix ("Actor:" makes "Actor:LFHD"); empty for none.
  std::string labelPrefix;
};

/// The cmu41 markers on the humanoid template, its joints swinging within their limits while the
/// body drifts forward, expressed in a Z-up lab (X forward, Y to the actor's left), mm.
MarkerTrial makeStudioTrial(const StudioTrialOptions& options = {});

/// A rigid set of markers and the segment it moves with.
struct StudioRigidSet {
  std::string segment;
  std::vector<std::string> labels;
};

/// The maximal rigid sets of makeStudioTrial() (every joint moves): the labels (with
/// options.labelPrefix) of the markers of each segment of the humanoid that carries markers, in
/// the marker set's order of first mention; a marker on the axis of a hinge below its segment
/// (the knee markers) is in the child's set too.
std::vector<StudioRigidSet> studioTrialRigidSets(const StudioTrialOptions& options = {});

/// Writes makeStudioTrial(options) as a C3D file.
void writeStudioTrial(const std::filesystem::path& file, const StudioTrialOptions& options = {});

/// A short calibration gym for fitting in the studio's tests (GymGenerator: range of motion,
/// cmu41 markers, light noise, no gaps): small enough to fit in seconds.
GymOptions studioGymOptions();

/// Generates a gym and writes its trial as a C3D file; returns the gym with its truth.
GymTrial writeStudioGym(const std::filesystem::path& file,
                        const GymOptions& options = studioGymOptions());

}  // namespace skelfit::test
