#pragma once
// The studio's document: the open trial, the skeleton template and marker set it is seen
// through, and the navigation state (current frame, selected marker). No widgets here.

#include <Eigen/Core>
#include <QObject>
#include <QString>
#include <filesystem>
#include <memory>
#include <optional>
#include <vector>

#include "skelfit/app/document/SolverSettings.h"
#include "skelfit/core/MarkerSet.h"
#include "skelfit/core/MarkerTrial.h"
#include "skelfit/core/Project.h"
#include "skelfit/core/SkeletonTemplate.h"

namespace skelfit::envelope {
struct Envelope;
}
class QUndoStack;

namespace skelfit::app {

struct FitSolution;

/// A skeleton posed in every frame of a trial: joint positions per frame (lab mm, NaN where a
/// frame could not be posed), joints indexed and parented as the template's articulations.
struct SkeletonMotion {
  std::vector<int> parents;
  std::vector<std::vector<Eigen::Vector3d>> joints;  ///< [frame][joint]
  int posedFrames = 0;                               ///< frames with a pose
};

/// Holds what the studio works on and tells its views when it changes.
///
/// The trial is shared read-only (views keep a reference while they draw it). Every marker of the
/// trial is assigned to a segment through the marker set when one is set: segmentOfMarker() gives
/// the articulation index in the template (or, without a template, the index of the segment among
/// the set's segments in order of first appearance), -1 for markers the set does not know.
class Document : public QObject {
  Q_OBJECT

 public:
  explicit Document(QObject* parent = nullptr);
  ~Document() override;

  bool hasTrial() const { return trial_ != nullptr; }
  /// The open trial, or null.
  const std::shared_ptr<const MarkerTrial>& trial() const { return trial_; }
  /// The file the trial was read from (empty for a trial made in memory).
  const QString& trialPath() const { return trialPath_; }
  /// Replaces the trial (null closes it). Goes to frame 0, clears the selection and the
  /// modified flag; emits trialChanged, then currentFrameChanged and selectedMarkerChanged when
  /// they changed.
  void setTrial(std::shared_ptr<const MarkerTrial> trial, const QString& path = {});
  /// Closes the trial, the template and the marker set.
  void clear();

  /// The project file the trial was opened through (empty when a trial was opened alone).
  const QString& projectPath() const { return projectPath_; }
  /// Sets the project file (empty for none); the title shows its name instead of the trial's.
  void setProjectPath(const QString& path);

  /// The posed skeleton, or null. setTrial() removes it.
  const std::shared_ptr<const SkeletonMotion>& skeletonMotion() const { return motion_; }
  /// Sets the posed skeleton of the open trial (null removes it); emits skeletonChanged.
  void setSkeletonMotion(std::shared_ptr<const SkeletonMotion> motion);
  /// Joint positions of the posed skeleton in a frame; empty without one.
  std::vector<Eigen::Vector3d> skeletonJoints(int frame) const;

  /// The skeleton template, when one is chosen.
  const std::optional<SkeletonTemplate>& skeletonTemplate() const { return template_; }
  void setSkeletonTemplate(std::optional<SkeletonTemplate> skeleton);
  /// The marker set the trial's labels are matched against, when one is chosen.
  const std::optional<MarkerSet>& markerSet() const { return markerSet_; }
  void setMarkerSet(std::optional<MarkerSet> markerSet);

  /// Segment index of a trial marker (see the class comment), or -1 when unassigned.
  int segmentOfMarker(int marker) const;
  /// Name of the segment a trial marker rides on, or an empty string.
  QString segmentNameOfMarker(int marker) const;
  /// Number of trial markers assigned to a segment.
  int assignedMarkerCount() const;
  /// The segment the next fit puts a marker on through its rigid sets, when neither the marker
  /// set nor a manual association assigns it: the solver's rule (assignMarkers: the segment of
  /// the sets it is in, each set on the segment most of its assigned markers are on, when they
  /// agree) applied to the partition's sets and the manual associations as they are now (the
  /// last fit's assignment while the partition has no sets); empty otherwise.
  QString segmentByRigidSetOfMarker(int marker) const;
  /// True when the marker set lists the marker's label as one of its protocol's derived points
  /// (MarkerSet::derivedPoints), which the fit leaves out unless an association places it.
  bool isDerivedPoint(int marker) const;
  /// Number of distinct segment indices segmentOfMarker() can return (for colour palettes).
  int segmentCount() const;

  /// Number of frames of the trial (0 without one).
  int frameCount() const { return trial_ ? trial_->frameCount() : 0; }
  /// Current frame index, 0-based (0 without a trial).
  int currentFrame() const { return currentFrame_; }
  /// Time of the current frame in seconds from the start of the trial.
  double currentTime() const;
  /// Moves to a frame, clamped to the trial; emits currentFrameChanged when it changes.
  void setCurrentFrame(int frame);

  /// Selected marker index, or -1.
  int selectedMarker() const { return selectedMarker_; }
  /// Selects a marker (-1 or an out-of-range index clears the selection).
  void setSelectedMarker(int marker);

  /// True when the document has changes not saved to a file (shown as "*" in the title): the
  /// undo stack is away from its clean state, or setModified(true) was called (a relinked trial).
  bool isModified() const;
  /// setModified(false) also marks the undo stack's current state as the saved one.
  void setModified(bool modified);

  // --- Editing: the undo stack, the partition, manual associations, the project record ---

  /// Every edit of the document goes through this stack (see DocumentCommands.h). setTrial()
  /// clears it.
  QUndoStack* undoStack() const { return undoStack_; }

  /// The accepted partition (its settings and sets, by marker label).
  const PartitionRecord& partition() const { return partition_; }
  /// Replaces the partition; emits partitionChanged. Use a PartitionEditCommand to edit.
  void setPartition(PartitionRecord partition);
  /// Rigid sets (indices into partition().sets) a trial marker belongs to.
  std::vector<int> rigidSetsOfMarker(int marker) const;
  /// Trial marker with this label (subject prefix ignored), or -1.
  int markerOfLabel(const std::string& label) const;

  /// Manual associations overriding the marker set (segment, weight, noisy flag), unique labels
  /// without subject prefix. A non-empty segment that the template (or marker set) knows
  /// reassigns the marker; an empty one detaches it.
  const std::vector<MarkerAssociation>& associations() const { return associations_; }
  /// Replaces the associations; emits associationsChanged (and assignmentChanged). Use an
  /// AssociationsEditCommand to edit.
  void setAssociations(std::vector<MarkerAssociation> associations);
  /// The marker-set entry a trial marker matched, or null.
  const MarkerSetEntry* markerSetEntryOfMarker(int marker) const;
  /// The association of a trial marker, or null.
  const MarkerAssociation* associationOfMarker(int marker) const;
  /// Attachment weight of a trial marker: its association's, else its marker-set entry's, else 1.
  double weightOfMarker(int marker) const;
  /// Noisy-class flag of a trial marker: its association's, else its marker-set entry's.
  bool isMarkerNoisy(int marker) const;

  /// What the open project holds besides the edited parts (gym reference, session trials,
  /// solver settings, results, notes, where the template and marker set came from). A trial
  /// opened alone gets a record with only its gym reference.
  const Project& projectRecord() const { return project_; }
  void setProjectRecord(Project project);
  /// Points the project's gym at another file (kept until saved; marks the document modified).
  void setGymReference(TrialReference reference);
  /// Records that the marker set in use was read from `file` (File > Import Marker Set): the
  /// record keeps that origin while the document uses a marker set of that name, so that the
  /// calibrated Vicon subject is written with the structure of the VSK/VST it came from.
  void recordMarkerSetFile(const std::filesystem::path& file);
  /// The project to save: the record with the document's template, marker set, partition and
  /// associations; `file` is projectPath().
  Project projectForSaving() const;

  /// The project's file name when a project is open, else the trial's file name, or "Untitled"
  /// when there is no file.
  QString displayName() const;

  // Fit results ----------------------------------------------------------------------------

  /// The last fit of the open trial run in the studio, or null. setTrial() removes it.
  const std::shared_ptr<const FitSolution>& fitSolution() const { return fit_; }
  /// Takes a finished fit of the open trial: its results become the document's, its fitted
  /// skeleton the posed skeleton, the envelope of the previous fit is dropped, and the document
  /// is modified. Emits fitSolutionChanged, skeletonChanged and envelopeChanged. Null removes
  /// the fit (and its skeleton and envelope) without touching the results.
  void setFitSolution(std::shared_ptr<const FitSolution> solution);
  /// Takes the fit rebuilt from an opened project's results (restoredFitSolution) as the last
  /// fit, so that exports, plots and the envelope work as after a fit: its motion becomes the
  /// posed skeleton; the results and the modified flag are left as they are. Emits
  /// fitSolutionChanged, skeletonChanged and envelopeChanged.
  void restoreFitSolution(std::shared_ptr<const FitSolution> solution);
  /// The results the project stores (from the last fit), when there are any.
  const std::optional<ProjectResults>& results() const { return results_; }
  void setResults(std::optional<ProjectResults> results);

  // Session trials ---------------------------------------------------------------------------

  /// The project's further trials (walks, dances...) solved with the fitted skeleton, in the
  /// order the project lists them. Use the commands of TrialsEditing.h to edit them.
  const std::vector<SessionTrial>& sessionTrials() const { return project_.trials; }
  /// Replaces the session trials; emits sessionTrialsChanged.
  void setSessionTrials(std::vector<SessionTrial> trials);
  /// Records what a solve of a session trial gave (not an undoable edit: the solve happened);
  /// marks the document modified and emits sessionTrialsChanged. False for an unknown id.
  bool setSessionTrialSolve(const std::string& id, TrialSolveState state);
  /// The current results' fitted skeleton, or null when there is none.
  const SkeletonTemplate* fittedSkeleton() const;
  /// A session trial's state against the current results (trialState()).
  TrialState sessionTrialState(const SessionTrial& trial) const;

  /// Shows a solved session trial in place of the document's own trial (the gym): trial(),
  /// trialPath() and skeletonMotion() become its markers, file and solved motion; fitSolution()
  /// and envelope() are null while it is shown (they belong to the gym). The edits, results,
  /// undo stack and modified flag stay. Emits trialChanged, skeletonChanged, fitSolutionChanged,
  /// envelopeChanged and viewedTrialChanged (and currentFrameChanged when the frame changed).
  void viewSessionTrial(const std::string& id, std::shared_ptr<const MarkerTrial> trial,
                        std::shared_ptr<const SkeletonMotion> motion, const QString& path);
  /// Shows the gym again as it was (same frame and selection). Nothing when it is shown.
  void viewGym();
  /// The file of the document's own trial (the gym), also while a session trial is shown.
  const QString& gymTrialPath() const { return gymView_ ? gymView_->path : trialPath_; }
  /// The id of the session trial shown, or an empty string while the gym is shown.
  const std::string& viewedSessionTrial() const { return viewedTrial_; }

  /// The envelope over the fitted skeleton, or null. Replaced by setFitSolution().
  const std::shared_ptr<const envelope::Envelope>& envelope() const { return envelope_; }
  /// Sets the envelope built over fitSolution()'s skeleton (null removes it); emits
  /// envelopeChanged.
  void setEnvelope(std::shared_ptr<const envelope::Envelope> envelope);

  // Solver settings --------------------------------------------------------------------------

  /// The settings the next fit runs with (the partition's threshold, spread kind and expected
  /// count and the manual associations are added to the local ones: see fitRequestOf()). A new
  /// trial starts from the defaults; an opened project's come from loadSolverSettings().
  const SolverSettings& solverSettings() const { return solverSettings_; }
  /// Replaces the settings; emits solverSettingsChanged. Use a SolverSettingsEditCommand to edit.
  void setSolverSettings(SolverSettings settings);
  /// Takes a project's settings (solverSettingsOf). Throws InputError naming the project's file
  /// when they are not valid settings; the document's settings are then left as they were.
  void loadSolverSettings(const Project& project);

 signals:
  /// A different trial was set (or the trial was closed).
  void trialChanged();
  /// The template or the marker set changed, and so did the segments of the markers.
  void assignmentChanged();
  /// The posed skeleton was set or removed.
  void skeletonChanged();
  /// The project file changed.
  void projectChanged();
  void currentFrameChanged(int frame);
  void selectedMarkerChanged(int marker);
  void modifiedChanged(bool modified);
  /// A fit was set or removed.
  void fitSolutionChanged();
  /// The results changed.
  void resultsChanged();
  /// The envelope was set or removed.
  void envelopeChanged();
  /// The partition (settings or sets) changed.
  void partitionChanged();
  /// The manual associations changed (weights, noisy flags, segments).
  void associationsChanged();
  /// The session trials (their list, files or solve states) changed.
  void sessionTrialsChanged();
  /// viewSessionTrial() or viewGym() switched the trial shown.
  void viewedTrialChanged();
  /// The solver settings changed.
  void solverSettingsChanged();

 private:
  void updateAssignment();

  std::shared_ptr<const MarkerTrial> trial_;
  QString trialPath_;
  QString projectPath_;
  std::shared_ptr<const SkeletonMotion> motion_;
  std::optional<SkeletonTemplate> template_;
  std::optional<MarkerSet> markerSet_;
  std::vector<int> segmentOfMarker_;
  // segmentByRigidSetOfMarker() of every trial marker; computed when first asked after a change.
  mutable std::optional<std::vector<QString>> rigidSetSegments_;
  std::vector<QString> segmentNames_;  // indexed by segment index
  std::vector<int> entryOfMarker_;     // marker-set entry of each trial marker, or -1
  int currentFrame_ = 0;
  int selectedMarker_ = -1;
  bool modified_ = false;

  // Fit results.
  std::shared_ptr<const FitSolution> fit_;
  std::optional<ProjectResults> results_;
  std::shared_ptr<const envelope::Envelope> envelope_;
  bool wasModified_ = false;  // last state reported by modifiedChanged

  void reportModified();

  QUndoStack* undoStack_ = nullptr;
  PartitionRecord partition_;
  std::vector<MarkerAssociation> associations_;
  Project project_;

  // The gym's view while a session trial is shown in its place.
  struct GymView {
    std::shared_ptr<const MarkerTrial> trial;
    QString path;
    std::shared_ptr<const SkeletonMotion> motion;
    std::shared_ptr<const FitSolution> fit;
    std::shared_ptr<const envelope::Envelope> envelope;
    int frame = 0;
    int selectedMarker = -1;
  };
  std::optional<GymView> gymView_;
  std::string viewedTrial_;
  void showView(GymView view);
  SolverSettings solverSettings_;
};

}  // namespace skelfit::app
