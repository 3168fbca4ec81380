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
///
/// How the reader decides what the file does not say unambiguously:
/// - Format: processor type (byte 4 of the parameter section) 84 Intel, 85 DEC (VAX F floats,
///   converted exactly), 86 MIPS (big-endian). Float storage when POINT:SCALE < 0, else 16-bit
///   integers times POINT:SCALE. Interleaved analog samples use the same storage.
/// - Missing samples: a negative residual word, or a non-finite coordinate (some exporters write
///   NaN for gaps with residual 0). Residual 0 with finite coordinates is a seen sample, even at
///   the origin: the C3D spec reads it as "filled/interpolated", and none of the c3d.org, ezc3d,
///   CMU, HDM05, Vicon, Qualisys or Plug-in Gait samples uses (0, 0, 0) as a gap marker.
/// - Frames: TRIAL:ACTUAL_START_FIELD / ACTUAL_END_FIELD (32-bit, two unsigned words, low word
///   first) when present; else a float POINT:FRAMES; else the header's first/last frame words,
///   read unsigned. When the header and an integer POINT:FRAMES disagree, the count whose data
///   fits in the file wins (POINT:FRAMES when both do). The first frame is the header's (TRIAL
///   start for long trials), 1-based as written; a header first frame of 0 is reported as 0.
/// - Analog words per frame: the header's count, unless ANALOG:USED x ANALOG:RATE / POINT:RATE
///   differs and describes the data section more closely (the header count is 16-bit).
/// - Data start: the header's pointer; POINT:DATA_START must agree unless it is 0.
/// - Points: POINT:USED (must match the header); labels from POINT:LABELS, LABELS2, ...,
///   trimmed of padding; points without a label get an empty one. Labels that are not UTF-8
///   are read as Latin-1 (stored as UTF-8); a repeated non-empty label gets the first free
///   suffix _2, _3... (`MTTETE`, `MTTETE_2`); each repair is a warning of the trial.
///   POINT:UNITS mm, cm or m (empty: mm); positions are converted to mm.
/// - A data section shorter than announced (an export cut short) is read up to its last whole
///   frame, with a warning naming the frames announced and read.
/// - Errors (InputError naming the file): kTruncated when the file ends before the first whole
///   frame, kCorrupt for contradictions and impossible values, kInvalid for no frames or a
///   non-positive rate, kUnsupported for other units. The data section's announced
///   size is checked against the file size before anything is allocated, and the parameter
///   section is never parsed past the end of the file.
MarkerTrial readC3d(const std::filesystem::path& file);
/// readC3d of bytes in memory; `source` names them in errors and becomes the source file.
MarkerTrial parseC3d(std::string bytes, const std::string& source);
/// Writes a trial as C3D (point data, optional zero analog channels).
void writeC3d(const MarkerTrial& trial, const std::filesystem::path& file,
              const C3dWriteOptions& options = {});

/// Reads an OpenSim TRC marker file.
///
/// Header lines 1-3 (PathFileType, then the DataRate/CameraRate/NumFrames/NumMarkers/Units/...
/// names and values), the marker name row (names at columns 3, 6, 9...), the X1 Y1 Z1 row, then
/// tab-separated rows: Frame#, Time, X Y Z per marker. Blank lines are skipped. A sample is
/// missing when any of its fields is blank (or absent at the end of the row) or not finite
/// (NaN). Units mm, cm or m, converted to mm. The first frame is the first row's Frame#; Time is
/// not used (the rate is DataRate). NumFrames and NumMarkers must match the rows and names.
/// Labels are repaired as readC3d's (Latin-1 read as such, repeats renamed), with warnings.
MarkerTrial readTrc(const std::filesystem::path& file);
/// readTrc of text in memory; `source` names it in errors and becomes the source file.
MarkerTrial parseTrc(std::string text, const std::string& source);
/// Writes an OpenSim TRC marker file (mm), positions in shortest round-trip notation, missing
/// samples as blank fields.
void writeTrc(const MarkerTrial& trial, const std::filesystem::path& file);

/// Reads a trial by its extension (.c3d or .trc, case-insensitive); for other extensions the
/// content is sniffed.
MarkerTrial readTrial(const std::filesystem::path& file);

/// Writes bytes to a file atomically: a temporary file beside it is written, flushed and renamed
/// over the target, so a failed write never destroys the previous file.
void writeFileAtomically(const std::filesystem::path& file, const std::string& bytes);

}  // namespace skelfit
