#pragma once
// A table of the project's session trials: name, solve state and file, following the Document.

#include <QAbstractTableModel>
#include <string>
#include <vector>

#include "skelfit/core/Project.h"

namespace skelfit::app {

class Document;

/// One row per session trial (Document::sessionTrials(), in order).
///
/// Columns: name (the id as tool tip), state ("not solved", "solved", "failed", "stale" when it
/// was solved with another skeleton than the current results'; the failure as tool tip), file
/// (its path, with "missing", "moved" or "changed" when checkTrial() says so). The files are
/// checked when the list changes or refresh() is called.
class TrialsModel : public QAbstractTableModel {
  Q_OBJECT

 public:
  enum Column { kNameColumn = 0, kStateColumn, kFileColumn, kColumnCount };
  enum Role {
    /// The trial's id (QString).
    kIdRole = Qt::UserRole + 1,
    /// Its TrialState (int).
    kStateRole,
    /// Its file's TrialStatus (int).
    kFileStatusRole,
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

 private:
  void onTrialsChanged();
  void onStatesChanged();

  Document* document_ = nullptr;
  std::vector<SessionTrial> trials_;
  std::vector<TrialState> states_;
  std::vector<TrialCheck> checks_;
};

}  // namespace skelfit::app
