#pragma once
// The solver panel: runs the local stage, the global stage or both on the open trial in the
// background with the document's solver settings, with a progress bar, Cancel, the log, and the
// results of the document's last fit (bone lengths with their uncertainty, per-joint precision
// and warnings, per-marker residuals).

#include <QElapsedTimer>
#include <QString>
#include <QWidget>
#include <optional>

#include "skelfit/app/document/FitQuality.h"
#include "skelfit/app/jobs/FitSolution.h"

class QComboBox;
class QLabel;
class QPlainTextEdit;
class QProgressBar;
class QPushButton;
class QTableWidget;

namespace skelfit::app {

class Document;
class FitRunner;
struct FitOutcome;

/// A view over a Document's fit (or, without a fit run in the studio, over the results an opened
/// project stores: its bones, joints and marker residuals). Running needs a trial, a template and a
/// marker set; the global stage alone needs a previous fit's local result. A finished fit goes to
/// the document (Document::setFitSolution) unless another trial was opened meanwhile; a cancelled
/// or failed one leaves the document as it was.
class SolverPanel : public QWidget {
  Q_OBJECT

 public:
  /// Columns of the results tables.
  enum BoneColumn { kBoneName, kBoneLength, kBoneDeviation, kBoneColumnCount };
  enum JointColumn {
    kJointName,
    kJointCoverage,
    kJointPrecision,
    kJointSpread,
    kJointArc,
    kJointHinge,
    kJointWarning,
    kJointColumnCount
  };
  enum MarkerColumn { kMarkerLabel, kMarkerSegment, kMarkerResidual, kMarkerColumnCount };

  explicit SolverPanel(QWidget* parent = nullptr);
  ~SolverPanel() override;

  /// The document to fit and show (not owned; may be null).
  void setDocument(Document* document);

  /// The stages Run starts.
  void setStages(FitStages stages);
  FitStages stages() const;
  /// Starts a fit of the document's trial; false and why (also in the log) when it cannot start.
  bool run(QString* why = nullptr);
  /// Asks the running fit to stop.
  void cancel();
  bool isRunning() const;
  /// Blocks until the running fit has finished and its result is shown.
  void waitForFinished();

  QTableWidget* bonesTable() const { return bones_; }
  QTableWidget* jointsTable() const { return joints_; }
  QTableWidget* markersTable() const { return markers_; }
  QProgressBar* progressBar() const { return progress_; }
  QPushButton* runButton() const { return runButton_; }
  QPushButton* cancelButton() const { return cancelButton_; }
  /// The log's text.
  QString logText() const;
  /// The quality of the document's results (a fit run here, or a project's saved fit) against
  /// the settings' thresholds, shown by the progress bar's colour and text (tool tip: the
  /// reasons) and, for a bad fit, what to do in the summary; nothing without results.
  const std::optional<QualityAssessment>& quality() const { return quality_; }

 signals:
  /// A fit ended: ok, or why not ("cancelled" or the error naming the file).
  void fitFinished(bool ok, const QString& message);

 private:
  void onFinished(const FitOutcome& outcome);
  void onProgress(const QString& stage, double fraction);
  void updateResults();
  void updateActions();
  void log(const QString& line);
  /// Judges the results again and shows the state (after a fit, a reopened project, or an edit
  /// of the thresholds); `done` is the text before the state ("Done in 2.1 s").
  void updateQuality();
  void showState(const QString& text, const std::optional<QualityAssessment>& quality);

  Document* document_ = nullptr;
  FitRunner* runner_ = nullptr;
  QComboBox* stagesCombo_ = nullptr;
  QPushButton* runButton_ = nullptr;
  QPushButton* cancelButton_ = nullptr;
  QProgressBar* progress_ = nullptr;
  QLabel* summary_ = nullptr;
  QTableWidget* bones_ = nullptr;
  QTableWidget* joints_ = nullptr;
  QTableWidget* markers_ = nullptr;
  QPlainTextEdit* log_ = nullptr;
  std::optional<QualityAssessment> quality_;
  QString doneText_;
  QString loggedGym_;  // the gym trial the log is about
  QElapsedTimer clock_;
  /// The trial of the running fit: its result is dropped if the document's trial changed.
  std::shared_ptr<const MarkerTrial> fittedTrial_;
};

}  // namespace skelfit::app
