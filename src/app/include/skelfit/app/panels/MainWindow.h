#pragma once
// The studio's main window: the 3D view, the marker list, the timeline, menus and toolbar.
// Its layout is ui/MainWindow.ui.

#include <QMainWindow>
#include <QString>
#include <memory>
#include <optional>

#include "skelfit/core/MarkerSet.h"

class QComboBox;
class QTimer;

namespace Ui {
class MainWindow;
}

namespace skelfit::app {

class Document;
class EnvelopeToolBar;
class Exporter;
class MarkerListModel;
class PlotsPanel;
class SolverPanel;
class MarkerWeightsPanel;
class PartitionPanel;
class TemplatePanel;
class SolverSettingsPanel;
class JointPreview;
class SceneView;
class TimelineWidget;
class TrialLoader;
class TrialsPanel;
struct LoadedTrial;

/// The main window over one Document.
///
/// Trials and projects are read (and a project's fitted skeleton posed) off the GUI thread. A file
/// that cannot be read is reported in a message box naming the file and the problem (or only
/// through loadFinished when the window is not interactive); the previous trial stays open.
class MainWindow : public QMainWindow {
  Q_OBJECT

 public:
  explicit MainWindow(QWidget* parent = nullptr);
  ~MainWindow() override;

  Document* document() const { return document_; }
  SceneView* sceneView() const;
  TimelineWidget* timeline() const;
  MarkerListModel* markerListModel() const { return markerModel_; }

  /// Starts reading a trial file (.c3d or .trc) or a project (.skelfit) in the background. When
  /// interactive and the document has unsaved changes, first asks to save them (Cancel opens
  /// nothing).
  void openFile(const QString& path);
  /// True while a file is being read.
  bool isLoading() const;
  /// Blocks until the file being read (if any) has been read and shown.
  void waitForLoad();

  /// When false, errors are not shown in message boxes (batch runs, tests); they are still
  /// reported by loadFinished and in the status bar. True by default.
  void setInteractive(bool interactive);
  bool isInteractive() const { return interactive_; }
  /// When false, opened files are not added to the recent files (batch runs). True by default.
  void setRecordsRecentFiles(bool records) { recordsRecentFiles_ = records; }

  /// Sees the trial through another marker set (a file; an empty path for none), with the
  /// template it names when that is bundled. False and why when the file cannot be used.
  bool applyMarkerSetFile(const QString& path, QString* why = nullptr);

  /// File > Export Marker Set: the marker set as the document uses it (the marker set's entries
  /// with the manual associations applied: segments, weights, noisy flags; markers put on a
  /// segment by hand added, detached ones left out), as the JSON of docs/file-formats.md, written
  /// atomically. False and why ("FILE: problem") when it cannot be written.
  bool exportMarkerSet(const QString& path, QString* why = nullptr);
  /// The marker set exportMarkerSet() writes; nothing without a trial and a marker set.
  std::optional<MarkerSet> effectiveMarkerSet() const;
  /// "37 of 53 markers assigned (30 by marker set cmu41, 7 by hand)".
  QString assignmentSummary() const;

  /// Restores the window geometry and dock layout saved when the window last closed.
  void restoreLayout();
  /// View > Reset Layout: every dock back where it starts (the editing panels tabbed with the
  /// markers above, the solver, trials, settings and plots below, at the default width) and
  /// shown, every toolbar shown.
  void resetLayout();
  /// The default width of the dock column for a window this wide: 30 % of it, 260 to 420 px.
  static int defaultDockWidth(int windowWidth);

  /// Help > Keyboard Shortcuts: one line per action with a shortcut ("Ctrl+O\tOpen Trial or
  /// Project…"), in menu order.
  QStringList keyboardShortcuts() const;

  // Fitting: the solver and plots panels, File > Export and the envelope controls.
  SolverPanel* solverPanel() const { return solverPanel_; }
  /// The Trials panel (the session trials solved with the fitted skeleton).
  TrialsPanel* trialsPanel() const { return trialsPanel_; }
  PlotsPanel* plotsPanel() const { return plotsPanel_; }
  Exporter* exporter() const { return exporter_; }
  EnvelopeToolBar* envelopeToolBar() const { return envelopeToolBar_; }
  // --- Editing and saving ---

  TemplatePanel* templatePanel() const { return templatePanel_; }
  PartitionPanel* partitionPanel() const { return partitionPanel_; }
  MarkerWeightsPanel* markerWeightsPanel() const { return markerWeightsPanel_; }

  // --- Analysis: solver settings, trajectories in a segment's referential, live joints ---

  SolverSettingsPanel* solverSettingsPanel() const { return solverSettingsPanel_; }
  /// The "Trajectory in" choice of the view toolbar: World (-1) or a template segment (its
  /// articulation index as item data).
  QComboBox* trajectoryReferentialCombo() const { return referentialCombo_; }
  /// Re-estimates the joints when a marker weight or noisy flag is edited.
  JointPreview* jointPreview() const { return jointPreview_; }

  /// What to do with a project's autosaved recovery file (newer than the project) when the
  /// project is opened, or with the autosave of an untitled document when its trial is opened.
  enum class RecoveryChoice {
    kRestore,  ///< apply the autosaved edits (one undoable edit; the document is then modified)
    kKeep,     ///< open the saved project and keep the recovery file for later
    kDiscard,  ///< open the saved project and delete the recovery file
  };
  /// The choice taken without asking when the window is not interactive. The default, kKeep,
  /// loses nothing: the saved project is opened and the autosave stays offered.
  void setRecoveryDefault(RecoveryChoice choice) { recoveryDefault_ = choice; }

  /// File > Save: to the project file, or Save As when untitled (not interactive: false).
  bool save();
  /// Saves the document as a project file (atomically; the previous file survives a failure),
  /// makes it the document's project, marks the document unmodified and removes the recovery
  /// file. False and why when it cannot be saved.
  bool saveAs(const QString& path, QString* why = nullptr);
  /// Writes the recovery file when the document is modified (what the autosave timer does). False
  /// and why when it fails; true without writing when there is nothing to save.
  bool autosaveNow(QString* why = nullptr);
  /// Autosave period in milliseconds (default 60000; 0 stops autosaving).
  void setAutosaveInterval(int milliseconds);

  /// Opens a project whose gym trial is now at `trial` (as after locating a moved trial): the
  /// gym is relinked (digest recorded anew) and the document marked modified until saved.
  void openProjectWithTrial(const QString& project, const QString& trial);

 signals:
  /// A file finished loading: ok, or the message naming the file and the problem.
  void loadFinished(bool ok, const QString& message);

 protected:
  void closeEvent(QCloseEvent* event) override;
  /// The docks give way to the 3D view: the dock column never takes more than 45 % of the width.
  void resizeEvent(QResizeEvent* event) override;
  /// Single-key shortcuts (F, L, T, G, E, 1-4, Space...) do not fire while typing in an editor or
  /// choosing in a combo box: the key goes to that widget.
  bool eventFilter(QObject* watched, QEvent* event) override;
  /// Trial files dropped on the window are opened.
  void dragEnterEvent(QDragEnterEvent* event) override;
  void dropEvent(QDropEvent* event) override;

 private:
  void setUpActions();
  void setUpMarkerList();
  void chooseAndOpenFile();
  void onLoadFinished(const LoadedTrial& result);
  void updateTitle();
  void updateRecentMenu();
  void updateUpAxisActions();
  void updateMarkerSetMenu();
  void showAbout();
  void showKeyboardShortcuts();
  void fitDocksToWidth();
  void finishMenus();
  void syncListSelection(int marker);

  // Editing and saving.
  void setUpEditing();
  void chooseAndSaveAs();
  /// Applies a loaded project's record, partition, associations and solver settings to the
  /// document. Returns what could not be applied ("FILE: problem"), or an empty string.
  QString applyProjectRecord(const LoadedTrial& result);
  /// A project whose gym is missing, moved or changed: asks whether to locate it, and reopens the
  /// project with the file chosen. Never relinks when not interactive. True when another load
  /// was started.
  bool offerToLocateTrial(const LoadedTrial& result);
  /// A project with a newer recovery file, or a trial opened alone whose untitled autosave was
  /// made on it: restore, keep or discard the autosave.
  void offerRecovery(const QString& projectPath);
  /// Asks whether to save unsaved changes (when interactive); false when the user cancels (or
  /// saving failed). `discarded` tells whether the user chose to discard them.
  bool maybeSave(bool* discarded = nullptr);

  std::unique_ptr<Ui::MainWindow> ui_;
  Document* document_ = nullptr;
  TrialLoader* loader_ = nullptr;
  MarkerListModel* markerModel_ = nullptr;
  bool interactive_ = true;
  bool recordsRecentFiles_ = true;

  // Fitting.
  void setUpFitting();
  SolverPanel* solverPanel_ = nullptr;

  // The session trials.
  void setUpTrials();
  TrialsPanel* trialsPanel_ = nullptr;
  PlotsPanel* plotsPanel_ = nullptr;
  Exporter* exporter_ = nullptr;
  EnvelopeToolBar* envelopeToolBar_ = nullptr;
  TemplatePanel* templatePanel_ = nullptr;
  PartitionPanel* partitionPanel_ = nullptr;
  MarkerWeightsPanel* markerWeightsPanel_ = nullptr;
  QTimer* autosaveTimer_ = nullptr;
  RecoveryChoice recoveryDefault_ = RecoveryChoice::kKeep;

  // Analysis: solver settings, trajectories in a segment's referential, live joints.
  void setUpAnalysis();
  void updateReferentialChoices();
  SolverSettingsPanel* solverSettingsPanel_ = nullptr;
  QComboBox* referentialCombo_ = nullptr;
  JointPreview* jointPreview_ = nullptr;
  QByteArray defaultState_;  // the dock layout as built, for resetLayout()
};

}  // namespace skelfit::app
