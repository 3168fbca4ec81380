#pragma once
// The Trials panel: the project's session trials with their state; add (several files at
// once), remove and relink them as undoable edits; solve the selected or all trials with the
// fitted skeleton in the background (progress, Cancel); view a solved trial in the 3D view and
// timeline in place of the gym; export its outputs (the files `skelfit solve` writes).

#include <QString>
#include <QStringList>
#include <QWidget>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "skelfit/core/Bvh.h"

class QLabel;
class QProgressBar;
class QPushButton;
class QTableView;

namespace skelfit::app {

class Document;
class TrialsModel;
class TrialSolveRunner;
struct SolvedTrial;
struct TrialSolveRun;

class TrialsPanel : public QWidget {
  Q_OBJECT

 public:
  explicit TrialsPanel(QWidget* parent = nullptr);
  ~TrialsPanel() override;

  void setDocument(Document* document);
  /// When false (tests, headless use), no dialog is shown: the buttons that need a file or
  /// directory do nothing, and problems are only reported through statusMessage.
  void setInteractive(bool interactive) { interactive_ = interactive; }

  TrialsModel* model() const { return model_; }
  TrialSolveRunner* runner() const { return runner_; }
  QTableView* view() const { return view_; }
  QPushButton* addButton() const { return addButton_; }
  QPushButton* removeButton() const { return removeButton_; }
  QPushButton* relinkButton() const { return relinkButton_; }
  QPushButton* solveButton() const { return solveButton_; }
  QPushButton* solveAllButton() const { return solveAllButton_; }
  QPushButton* cancelButton() const { return cancelButton_; }
  QPushButton* viewButton() const { return viewButton_; }
  QPushButton* exportButton() const { return exportButton_; }
  QProgressBar* progressBar() const { return progress_; }
  /// The last message of the panel (what a solve gave, why something was refused).
  QString statusText() const;

  /// Adds trial files as one undoable edit; false and why when a file cannot be added.
  bool addTrials(const QStringList& files, QString* why = nullptr);
  /// Removes a trial (undoable); false for an unknown id.
  bool removeTrial(const std::string& id);
  /// Points a trial at another file (undoable); false and why when refused.
  bool relinkTrial(const std::string& id, const QString& file, QString* why = nullptr);

  /// Solves trials in the background with the document's fitted skeleton; false and why when
  /// nothing was started (no fitted skeleton, a run going on, unknown or no trials).
  bool solve(const std::vector<std::string>& ids, QString* why = nullptr);
  bool solveAll(QString* why = nullptr);
  /// The ids of the selected rows.
  std::vector<std::string> selectedIds() const;
  void cancel();
  bool isRunning() const;
  void waitForFinished();

  /// The solution of a trial solved in this session with the current fitted skeleton and the
  /// trial's current file, or null.
  std::shared_ptr<const SolvedTrial> solvedTrial(const std::string& id) const;
  /// Shows a solved trial in the 3D view and timeline; false and why when it has no solution.
  bool viewTrial(const std::string& id, QString* why = nullptr);
  /// Shows the gym again.
  void viewGym();
  /// Writes skeleton.bvh, joints.csv, report.json and filled.c3d of a solved trial into
  /// `directory` (created when needed), as `skelfit solve` does; false and why on failure.
  bool exportTrial(const std::string& id, const QString& directory, QString* why = nullptr,
                   BvhUnits units = BvhUnits::kCentimetres);

 signals:
  /// A solve run ended: ok when every trial run was solved (false when cancelled or one failed).
  void solveFinished(bool ok, const QString& message);
  void statusMessage(const QString& message);

 private:
  void chooseAndAdd();
  void removeSelected();
  void chooseAndRelink();
  void toggleView();
  void chooseAndExport();
  void onProgress(const QString& stage, double fraction);
  void onFinished(const TrialSolveRun& run);
  void updateActions();
  void report(const QString& message);
  std::string currentId() const;

  Document* document_ = nullptr;
  TrialsModel* model_ = nullptr;
  TrialSolveRunner* runner_ = nullptr;
  bool interactive_ = true;
  std::map<std::string, std::shared_ptr<const SolvedTrial>> solved_;

  QTableView* view_ = nullptr;
  QPushButton* addButton_ = nullptr;
  QPushButton* removeButton_ = nullptr;
  QPushButton* relinkButton_ = nullptr;
  QPushButton* solveButton_ = nullptr;
  QPushButton* solveAllButton_ = nullptr;
  QPushButton* cancelButton_ = nullptr;
  QPushButton* viewButton_ = nullptr;
  QPushButton* exportButton_ = nullptr;
  QProgressBar* progress_ = nullptr;
  QLabel* status_ = nullptr;
};

}  // namespace skelfit::app
