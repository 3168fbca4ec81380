#pragma once
// A table of the project's session trials: name, solve state and file, following the Document.

#include <QAbstractTableModel>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "skelfit/app/document/FitQuality.h"
#include "skelfit/core/Project.h"

namespace skelfit::app {

class Document;

/// One row per session trial (Document::sessionTrials(), in order).
///
/// Columns: name (the id as tool tip), state ("not solved", "solved", "failed", "stale" when it
/// was solved with another skeleton than the current results'; the failure as tool tip; a trial
/// solved in this session adds its quality, "solved \u2014 bad", in the quality's colour with the
/// reasons as tool tip), marker RMS (mm, of a trial solved in this session), file (its path, with
/// "missing", "moved" or "changed" when checkTrial() says so). The files are checked when the
/// list changes or refresh() is called.
class TrialsModel : public QAbstractTableModel {
  Q_OBJECT

 public:
  enum Column { kNameColumn = 0, kStateColumn, kRmsColumn, kFileColumn, kColumnCount };
  enum Role {
    /// The trial's id (QString).
    kIdRole = Qt::UserRole + 1,
    /// Its TrialState (int).
    kStateRole,
    /// Its file's TrialStatus (int).
    kFileStatusRole,
    /// Its Quality (int) when it was solved in this session and is not stale; invalid otherwise.
    kQualityRole,
  };

  explicit TrialsModel(QObject* parent = nullptr);
  ~TrialsModel() override;

  /// The document to list (not owned; may be null).
  void setDocument(Document* document);

  int rowCount(const QModelIndex& parent = {}) const override;
  int columnCount(const QModelIndex& parent = {}) const override;
  QVariant data(const QModelIndex& index, int role = Qt::DisplayRole) const override;
  QVariant headerData(int section, Qt::Orientation orientation,
                      int role = Qt::DisplayRole) const override;

  /// Row of a trial id, or -1.
  int rowOf(const std::string& id) const;
  /// The id of a row (empty out of range).
  std::string idOf(int row) const;
  /// The file check of a row, as of the last refresh.
  const TrialCheck* checkOf(int row) const;
  /// Text shown for a state ("not solved", "solved", "failed", "stale").
  static QString stateText(TrialState state);

  /// Checks the files again and updates every row.
  void refresh();

  /// What a solve of a trial in this session gave: its marker RMS (mm) and the frames it could
  /// not pose of its frames; judged with the document's quality thresholds.
  void setSolveFigures(const std::string& id, double rmsMm, int flaggedFrames, int frames);
  /// The quality of a row's solve in this session, when it has one and is not stale.
  std::optional<QualityAssessment> qualityOf(int row) const;

 private:
  void onTrialsChanged();
  void onStatesChanged();

  Document* document_ = nullptr;
  std::vector<SessionTrial> trials_;
  std::vector<TrialState> states_;
  std::vector<TrialCheck> checks_;
  struct SolveFigures {
    double rmsMm = 0.0;
    int flaggedFrames = 0;
    int frames = 0;
  };
  std::map<std::string, SolveFigures> figures_;
  QString figuresGym_;  // the gym the figures were solved with
};

}  // namespace skelfit::app
