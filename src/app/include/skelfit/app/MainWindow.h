#pragma once
// The studio's main window: the 3D view, the marker list, the timeline, menus and toolbar.
// Its layout is ui/MainWindow.ui.

#include <QMainWindow>
#include <QString>
#include <memory>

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
class SceneView;
class TimelineWidget;
class TrialLoader;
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

  /// Starts reading a trial file (.c3d or .trc) or a project (.skelfit) in the background.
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

  /// Restores the window geometry and dock layout saved when the window last closed.
  void restoreLayout();

  // Fitting: the solver and plots panels, File > Export and the envelope controls.
  SolverPanel* solverPanel() const { return solverPanel_; }
  PlotsPanel* plotsPanel() const { return plotsPanel_; }
  Exporter* exporter() const { return exporter_; }
  EnvelopeToolBar* envelopeToolBar() const { return envelopeToolBar_; }

 signals:
  /// A file finished loading: ok, or the message naming the file and the problem.
  void loadFinished(bool ok, const QString& message);

 protected:
  void closeEvent(QCloseEvent* event) override;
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
  void syncListSelection(int marker);

  std::unique_ptr<Ui::MainWindow> ui_;
  Document* document_ = nullptr;
  TrialLoader* loader_ = nullptr;
  MarkerListModel* markerModel_ = nullptr;
  bool interactive_ = true;
  bool recordsRecentFiles_ = true;

  // Fitting.
  void setUpFitting();
  SolverPanel* solverPanel_ = nullptr;
  PlotsPanel* plotsPanel_ = nullptr;
  Exporter* exporter_ = nullptr;
  EnvelopeToolBar* envelopeToolBar_ = nullptr;
};

}  // namespace skelfit::app
