#pragma once
// Per-marker attachment weights and noisy-class flags, as an editable table.

#include <QAbstractTableModel>

namespace skelfit::app {

class Document;

/// One row per trial marker (row = trial marker index).
///
/// Columns: label, segment, attachment weight (editable, >= 0; bold when it overrides the
/// marker set) and noisy flag (a check box). Edits are stored as the document's manual
/// associations through its undo stack; a refused edit (negative or non-numeric weight) is
/// reported by editRefused.
class MarkerWeightsModel : public QAbstractTableModel {
  Q_OBJECT

 public:
  enum Column { kLabelColumn = 0, kSegmentColumn, kWeightColumn, kNoisyColumn, kColumnCount };
  enum Role {
    /// Trial marker index (int).
    kMarkerIndexRole = Qt::UserRole + 1,
    /// True when the marker's weight or flag comes from a manual association (bool).
    kOverriddenRole,
  };

  explicit MarkerWeightsModel(QObject* parent = nullptr);
  ~MarkerWeightsModel() override;

  void setDocument(Document* document);

  int rowCount(const QModelIndex& parent = {}) const override;
  int columnCount(const QModelIndex& parent = {}) const override;
  QVariant data(const QModelIndex& index, int role = Qt::DisplayRole) const override;
  bool setData(const QModelIndex& index, const QVariant& value, int role = Qt::EditRole) override;
  QVariant headerData(int section, Qt::Orientation orientation,
                      int role = Qt::DisplayRole) const override;
  Qt::ItemFlags flags(const QModelIndex& index) const override;

 signals:
  void editRefused(const QString& why);

 private:
  void reset();
  void refresh();

  Document* document_ = nullptr;
  int rows_ = 0;
};

}  // namespace skelfit::app
