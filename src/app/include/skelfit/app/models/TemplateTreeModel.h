#pragma once
// The skeleton template as a tree: one item per articulation under its parent.

#include <QAbstractItemModel>
#include <QStringList>

namespace skelfit::app {

class Document;

/// A tree over the document's skeleton template. Items are identified by articulation index
/// (internalId); the model resets whenever the template changes, since an edit may renumber the
/// articulations.
///
/// Columns: name (editable: renames), DOFs (their names), markers (how many trial markers the
/// document assigns to the segment; their labels as tooltip). Articulations other than the root can
/// be dragged onto another articulation to reparent them (MIME type kMimeType: the dragged
/// articulation's name); drops that would make a cycle are refused. Every edit goes through the
/// document's undo stack; a refused edit is reported by editRefused.
class TemplateTreeModel : public QAbstractItemModel {
  Q_OBJECT

 public:
  enum Column { kNameColumn = 0, kDofColumn, kMarkerColumn, kColumnCount };
  enum Role {
    /// Articulation index in the template (int).
    kArticulationIndexRole = Qt::UserRole + 1,
  };
  static constexpr const char* kMimeType = "application/x-skelfit-articulation";

  explicit TemplateTreeModel(QObject* parent = nullptr);
  ~TemplateTreeModel() override;

  /// The document to show (not owned; may be null).
  void setDocument(Document* document);

  /// Index of an articulation's item in a column (invalid for an unknown articulation).
  QModelIndex indexOfArticulation(int articulation, int column = 0) const;
  /// Articulation index of an item, or -1.
  static int articulationOf(const QModelIndex& index);

  QModelIndex index(int row, int column, const QModelIndex& parent = {}) const override;
  QModelIndex parent(const QModelIndex& child) const override;
  int rowCount(const QModelIndex& parent = {}) const override;
  int columnCount(const QModelIndex& parent = {}) const override;
  QVariant data(const QModelIndex& index, int role = Qt::DisplayRole) const override;
  bool setData(const QModelIndex& index, const QVariant& value, int role = Qt::EditRole) override;
  QVariant headerData(int section, Qt::Orientation orientation,
                      int role = Qt::DisplayRole) const override;
  Qt::ItemFlags flags(const QModelIndex& index) const override;

  Qt::DropActions supportedDropActions() const override;
  QStringList mimeTypes() const override;
  QMimeData* mimeData(const QModelIndexList& indexes) const override;
  bool canDropMimeData(const QMimeData* data, Qt::DropAction action, int row, int column,
                       const QModelIndex& parent) const override;
  bool dropMimeData(const QMimeData* data, Qt::DropAction action, int row, int column,
                    const QModelIndex& parent) override;

 signals:
  /// An edit was refused: why.
  void editRefused(const QString& why);

 private:
  /// The articulation and new parent a drop means, or false.
  bool dropTarget(const QMimeData* data, const QModelIndex& parent, int* moved, int* newParent,
                  QString* why) const;
  /// Row of an articulation among its siblings.
  int rowOf(int articulation) const;
  std::vector<int> childrenOf(int articulation) const;
  /// Labels of the trial markers the document assigns to an articulation's segment.
  QStringList markersOn(int articulation) const;

  Document* document_ = nullptr;
};

}  // namespace skelfit::app
