#pragma once
// The rotational DOFs of one articulation of the document's template, as an editable table.

#include <QAbstractTableModel>
#include <string>

namespace skelfit::app {

class Document;

/// One row per DOF of the articulation named by setArticulation() (kept by name, so it follows
/// the articulation when edits renumber the template).
///
/// Columns: name, axis x, y, z (in the articulation's frame; normalised when stored), lower and
/// upper limit and rest value in degrees (an empty limit is unlimited). Every edit goes through the
/// document's undo stack; a refused edit (zero axis, lower above upper, duplicate name) is reported
/// by editRefused and changes nothing.
class DofTableModel : public QAbstractTableModel {
  Q_OBJECT

 public:
  enum Column {
    kNameColumn = 0,
    kAxisXColumn,
    kAxisYColumn,
    kAxisZColumn,
    kLowerColumn,
    kUpperColumn,
    kRestColumn,
    kColumnCount
  };

  explicit DofTableModel(QObject* parent = nullptr);
  ~DofTableModel() override;

  void setDocument(Document* document);
  /// The articulation whose DOFs are listed (empty or unknown: none).
  void setArticulation(const std::string& name);
  const std::string& articulation() const { return articulation_; }

  /// Appends a DOF named "dof<N>" about X, unlimited (through the undo stack).
  bool addDof();
  /// Removes a DOF (through the undo stack).
  bool removeDof(int row);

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
  int articulationIndex() const;
  void reset();

  Document* document_ = nullptr;
  std::string articulation_;
};

}  // namespace skelfit::app
