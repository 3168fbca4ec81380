#pragma once
// The per-actor project file (`.skelfit`, docs/file-formats.md "Project files"): one actor
// session. It references the gym trial and further session trials by path (relative to the
// project file's directory) with their SHA-256 and size, embeds the skeleton template and marker
// set it was set up with, and keeps the partition, manual associations, the solver settings of
// both stages (as JSON objects written by the solver), the fit results and free-form notes.
//
// Typical use by the CLI and the studio:
//
//   Project project = loadProject(path);             // InputError naming the file and field
//   for (const TrialCheck& check : checkTrials(project)) {
//     if (check.status != TrialStatus::kOk) warn(check);  // candidates: where it may have gone
//   }
//   relinkTrial(&project, "gym", newPath);           // after the user picked a file
//   ... edit ...
//   saveRecovery(project);                            // autosave, beside the project
//   saveProject(project, path);                       // atomic; then discardRecovery(path)
//
// In memory every trial and resource path is absolute (resolved on load); the file stores them
// relative to the directory of the file being written, so a project moved together with its
// trials keeps working.

#include <cstdint>
#include <filesystem>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "skelfit/core/MarkerSet.h"
#include "skelfit/core/SkeletonTemplate.h"

namespace skelfit {

/// Version of the project format this program writes and the newest it reads.
inline constexpr int kProjectVersion = 1;
/// Project files larger than this are refused.
inline constexpr std::size_t kMaxProjectBytes = std::size_t{64} << 20;
/// Identifier of the gym trial in checkTrials() and relinkTrial().
inline constexpr const char* kGymTrialId = "gym";

/// A trial file referenced by a project.
struct TrialReference {
  std::filesystem::path path;  ///< absolute in memory; relative to the project in the file
  std::string sha256;          ///< lower-case hex digest of the content; empty when unknown
  std::uint64_t size = 0;      ///< bytes; meaningful when sha256 is known
};

/// References a trial file as it is now: absolute path, SHA-256 and size. InputError (kIo)
/// naming the file when it cannot be read.
TrialReference referenceTrialFile(const std::filesystem::path& file);

/// Whether a session trial has been solved with the project's skeleton.
enum class SolveStatus { kNotSolved, kSolved, kFailed };

/// What the last solve of a session trial gave.
struct TrialSolveState {
  SolveStatus status = SolveStatus::kNotSolved;
  std::string message;         ///< why it failed (kFailed)
  std::string skeletonSha256;  ///< skeletonSha256() of the skeleton it was solved with
};

/// A further trial of the session (walks, dances... solved with the fitted skeleton).
struct SessionTrial {
  std::string id;    ///< unique within the project, not "gym"; stable across renames
  std::string name;  ///< shown to the user
  TrialReference file;
  TrialSolveState solve;
};

/// Where a template or marker set came from. The document itself is always embedded, so the
/// project stays the same when the source file changes; the origin is kept to show it and to
/// offer a reload.
enum class ResourceOrigin { kBundled, kFile, kEmbedded };

/// A template or marker set as a project holds it.
template <class Resource>
struct ProjectResource {
  ResourceOrigin origin = ResourceOrigin::kEmbedded;
  std::string bundledName;     ///< kBundled: the name ("humanoid", "cmu41")
  std::filesystem::path file;  ///< kFile: absolute path of the source file
  Resource value;              ///< the document in use
};

/// Loads a template by bundled name or path (as loadTemplate) and records its origin.
ProjectResource<SkeletonTemplate> templateResource(const std::string& nameOrPath);
/// Loads a marker set by bundled name or path (as loadMarkerSet) and records its origin.
ProjectResource<MarkerSet> markerSetResource(const std::string& nameOrPath);

/// A rigid marker set found by the partition, optionally associated with a segment.
struct RigidSetRecord {
  std::vector<std::string> labels;  ///< marker labels of the set
  std::string segment;              ///< associated articulation; empty when none
};

/// The partition the user accepted: its settings and the sets it gave.
struct PartitionRecord {
  double threshold = 15.0;           ///< theta of eq. 4, mm; finite and > 0
  bool robustSpread = true;          ///< percentile spreads rather than max - min
  int expectedSetCount = 0;          ///< when positive, theta was searched for this many sets
  std::vector<RigidSetRecord> sets;  ///< empty when not computed yet
};

/// A manual marker association, overriding the marker set.
struct MarkerAssociation {
  std::string label;
  std::string segment;           ///< articulation name; empty detaches the marker
  std::optional<double> weight;  ///< attachment weight >= 0; none keeps the marker set's
  std::optional<bool> noisy;     ///< none keeps the marker set's flag
};

/// The solver settings of both stages (and the studio's quality thresholds) as JSON object texts, written by localSettingsToJson and
/// globalSettingsToJson (read back with localSettingsFromJson / globalSettingsFromJson). Empty
/// means the defaults. Loading normalises the text (compact, as nlohmann::json::dump()).
struct SolverSettingsRecord {
  std::string local;
  std::string global;
  /// The studio's thresholds of a fit's quality (good / check / bad), a JSON object text
  /// written by the studio; empty means its defaults.
  std::string quality;
};

/// Length of one bone ("<Parent>-<Child>"). NaN where unknown (written as null).
struct BoneLengthRecord {
  double length = std::numeric_limits<double>::quiet_NaN();             ///< mm
  double standardDeviation = std::numeric_limits<double>::quiet_NaN();  ///< mm
};

/// Figures of one joint from the fit. NaN where unknown (written as null).
struct JointRecord {
  /// mm: the local stage's eq. 11, or after the global stage the whole fit's (its centre in the
  /// parent's frame; NaN where the prior places it)
  double precision = std::numeric_limits<double>::quiet_NaN();
  double coverage = std::numeric_limits<double>::quiet_NaN();    ///< share of frames, 0..1
  double rmsSpread = std::numeric_limits<double>::quiet_NaN();   ///< mm
  double arcDegrees = std::numeric_limits<double>::quiet_NaN();  ///< widest arc of its fits
  bool hinge = false;
};

/// What the fit of the gym gave.
struct ProjectResults {
  std::string stage;  ///< the last stage run: "local" or "global"
  /// The fitted skeleton: lengthScale set, markers attached at their fitted local positions.
  std::optional<SkeletonTemplate> skeleton;
  std::map<std::string, BoneLengthRecord> bones;  ///< by "<Parent>-<Child>"
  std::map<std::string, JointRecord> joints;      ///< by articulation name
  std::map<std::string, double> markerRms;        ///< by marker label, mm (NaN: unknown)
  double residualRms = std::numeric_limits<double>::quiet_NaN();  ///< mm
};

/// One actor session.
struct Project {
  /// Where the project was loaded from or last saved to; empty while untitled. Not stored.
  std::filesystem::path file;
  std::string actor;  ///< the performer's name or code
  std::optional<TrialReference> gym;
  std::vector<SessionTrial> trials;
  std::optional<ProjectResource<SkeletonTemplate>> skeletonTemplate;
  std::optional<ProjectResource<MarkerSet>> markerSet;
  PartitionRecord partition;
  std::vector<MarkerAssociation> associations;  ///< unique labels
  SolverSettingsRecord solver;
  std::optional<ProjectResults> results;
  std::string notes;

  /// Session trial by id, or nullptr.
  const SessionTrial* findTrial(const std::string& id) const;
  SessionTrial* findTrial(const std::string& id);

  /// Checks what saving needs: non-empty unique trial ids (not "gym"), non-empty paths, digests
  /// of 64 hex digits or empty, a finite positive threshold, expectedSetCount >= 0, unique
  /// non-empty association labels with finite weights >= 0, solver texts empty or JSON
  /// objects. Returns false and says why (`why` may be null).
  bool isValid(std::string* why) const;
};

/// Reads a project. Relative paths are resolved against the file's directory; `file` is set.
/// Older format versions are migrated; a reference without a digest gets the digest of the file
/// found at its path. Throws InputError naming the file and the JSON location: kIo (unreadable),
/// kInvalid (larger than kMaxProjectBytes, wrong type or value), kTruncated (ends mid-document),
/// kCorrupt (not JSON, duplicate keys, nested too deep), kVersion (a newer version).
Project loadProject(const std::filesystem::path& file);
/// Parses project text as if read from `file` (relative paths resolve against its directory).
Project parseProject(const std::string& json, const std::filesystem::path& file);

/// Writes a project atomically (a failed save leaves the previous file as it was). Paths are
/// stored relative to the target's directory. InputError kInvalid when !project.isValid(), kIo
/// when the file cannot be written. Does not change project.file: the caller sets it.
void saveProject(const Project& project, const std::filesystem::path& file);
/// The project's JSON text with paths relative to project.file's directory (absolute when
/// untitled).
std::string projectToJson(const Project& project);
/// The project's JSON text with paths relative to the directory of `file`.
std::string projectToJson(const Project& project, const std::filesystem::path& file);

/// Absolute, normalised path of a stored trial path; relative ones against the directory of
/// `projectFile` (the current directory when it is empty).
std::filesystem::path resolveTrialPath(const std::filesystem::path& projectFile,
                                       const std::filesystem::path& stored);
/// The form stored in the file: relative to the directory of `projectFile` with '/' separators,
/// or the absolute path when there is no relative one (untitled, another root).
std::string storedTrialPath(const std::filesystem::path& projectFile,
                            const std::filesystem::path& absolute);

/// State of a referenced trial file.
enum class TrialStatus {
  kOk,       ///< at its path, same digest (or no digest recorded)
  kMissing,  ///< not at its path, nothing found by its name
  kMoved,    ///< not at its path; files of the same name were found (see candidates)
  kChanged,  ///< at its path, but its size or digest differs
};

/// The result of checking one referenced trial.
struct TrialCheck {
  std::string id;  ///< kGymTrialId or the session trial's id
  std::filesystem::path path;
  TrialStatus status = TrialStatus::kOk;
  /// For kMoved: files of the same name, those with the recorded digest first.
  std::vector<std::filesystem::path> candidates;
  /// One line for the user: `trial "walk1" (/data/walk1.c3d): missing`.
  std::string message;
};

/// Checks a reference: kOk / kChanged at its path; when missing, searches `searchDirectory`
/// (when not empty) for files of the same name: kMoved with candidates, else kMissing.
TrialCheck checkTrial(const std::string& id, const TrialReference& reference,
                      const std::filesystem::path& searchDirectory);
/// Checks the gym and every session trial, searching the project's directory for missing ones.
std::vector<TrialCheck> checkTrials(const Project& project);
/// Files named like `reference.path` under `directory` (at most 8 levels deep, 20000 entries
/// visited), those whose digest matches first.
std::vector<std::filesystem::path> findTrialCandidates(const TrialReference& reference,
                                                       const std::filesystem::path& directory);
/// Points the gym (id kGymTrialId) or a session trial at another file, recomputing its digest
/// and size. InputError kInvalid for an unknown id, kIo when the file cannot be read.
void relinkTrial(Project* project, const std::string& id, const std::filesystem::path& file);

/// An id for a new session trial from its file name: the stem with characters other than
/// letters, digits, '-' and '_' made '-' ("trial" when nothing is left, "trial-gym" for "gym"),
/// then "-2", "-3"... until no trial of the project has it.
std::string newSessionTrialId(const Project& project, const std::filesystem::path& file);

/// Identifies a skeleton for stale detection: SHA-256 of templateToJson(skeleton).
std::string skeletonSha256(const SkeletonTemplate& skeleton);

/// What the studio shows for a session trial.
enum class TrialState { kNotSolved, kSolved, kFailed, kStale };
/// A trial's state, kStale when it was solved with another skeleton than the current results'
/// (or there are none now).
TrialState trialState(const Project& project, const SessionTrial& trial);

/// Directory of recovery files of untitled projects: $XDG_STATE_HOME/skelfit/recovery, else
/// ~/.local/state/skelfit/recovery, else <temp>/skelfit-recovery.
std::filesystem::path userRecoveryDirectory();
/// Recovery (autosave) file of a project: `.<name>.recovery` beside it
/// (`.actor.skelfit.recovery`), or `untitled.skelfit.recovery` in userRecoveryDirectory() for an
/// empty path.
std::filesystem::path recoveryPathFor(const std::filesystem::path& projectFile);
/// Writes the project's recovery file (atomically, for project.file). InputError as saveProject.
void saveRecovery(const Project& project);
/// The recovery file of a project when it exists and is newer than the project file (or the
/// project file does not exist).
std::optional<std::filesystem::path> findRecovery(const std::filesystem::path& projectFile);
/// Reads the recovery file of a project; `file` of the result is projectFile. Errors as
/// loadProject, naming the recovery file.
Project loadRecovery(const std::filesystem::path& projectFile);
/// Removes the recovery file of a project, if any.
void discardRecovery(const std::filesystem::path& projectFile);

}  // namespace skelfit
