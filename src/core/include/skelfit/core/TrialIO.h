#pragma once
// Readers and writers of marker trial files: C3D (point data) and TRC.
//
// All readers raise InputError naming the file and the problem for anything they cannot read:
// truncated files, bad offsets, absurd counts, non-finite values, duplicate labels... Memory use
// is bounded by the size of the file.

#include <filesystem>
#include <string>

#include "skelfit/core/MarkerTrial.h"

namespace skelfit {

/// Byte order and float format of a C3D file (parameter section, processor type 84/85/86).
enum class C3dProcessor { kIntel = 84, kDec = 85, kMips = 86 };

/// How writeC3d encodes a trial.
struct C3dWriteOptions {
  C3dProcessor processor = C3dProcessor::kIntel;
  /// Float storage (POINT:SCALE < 0) when true, 16-bit integers when false.
  bool floatStorage = true;
  /// Scale of integer storage in mm per unit; 0 chooses one that covers the data.
  double integerScale = 0.0;
  /// Units written in POINT:UNITS; positions are converted from mm.
  std::string units = "mm";
  /// Number of analog samples per point frame and analog channels to interleave (zeros), to
  /// exercise readers that must skip them.
  int analogChannels = 0;
  int analogSamplesPerFrame = 1;
  /// Extra point labels are split over POINT:LABELS2... when more than this many (C3D: 255).
  int labelsPerGroup = 255;
  /// Write frame counts above 65535 in TRIAL:ACTUAL_END_FIELD (and POINT:FRAMES = 65535).
  bool useTrialFieldsForLongTrials = true;
  /// Per-sample flag: samples marked here get a residual of 0 ("interpolated/filled") rather than
  /// a positive one. Empty means none; size frames * markers otherwise.
  std::vector<bool> filledMask;
};

/// Reads the point data of a C3D file.
MarkerTrial readC3d(const std::filesystem::path& file);
/// Writes a trial as C3D (point data, optional zero analog channels).
void writeC3d(const MarkerTrial& trial, const std::filesystem::path& file,
              const C3dWriteOptions& options = {});

/// Reads an OpenSim TRC marker file.
MarkerTrial readTrc(const std::filesystem::path& file);
/// Writes an OpenSim TRC marker file (mm).
void writeTrc(const MarkerTrial& trial, const std::filesystem::path& file);

/// Reads a trial by its extension (.c3d or .trc, case-insensitive); for other extensions the
/// content is sniffed.
MarkerTrial readTrial(const std::filesystem::path& file);

/// Writes bytes to a file atomically: a temporary file beside it is written, flushed and renamed
/// over the target, so a failed write never destroys the previous file.
void writeFileAtomically(const std::filesystem::path& file, const std::string& bytes);

}  // namespace skelfit
