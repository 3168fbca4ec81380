#pragma once
// The partition's rigid sets as a tree: one item per set, its markers below it.

#include <QAbstractItemModel>
#include <QStringList>
#include <string>
#include <vector>

namespace skelfit::app {

class Document;

/// A tree over the document's partition. Top-level items are the sets (internalId 0), their
/// children the set's markers (internalId: set index + 1).
///
/// Columns: name ("Set 3" / the marker label), segment (a set's associated segment, editable;
/// a marker's segment in the marker set), and notes (a set's marker count and conflicts; for a
/// marker, the other sets it belongs to). Sets with conflicts (partitionConflicts()) carry
/// kConflictRole and a reddish background; markers in several sets are shown in italics.
/// Markers can be dragged onto another set to move them (MIME type kMimeType: "label\nset").
/// Every edit goes through the document's undo stack.
class RigidSetModel : public QAbstractItemModel {
  Q_OBJECT

 public:
  enum Column { kNameColumn = 0, kSegmentColumn, kNotesColumn, kColumnCount };
  enum Role {
    /// Index of the set (a set item's own, or a marker item's set) (int).
    kSetIndexRole = Qt::UserRole + 1,
    /// Trial marker index of a marker item, -1 for a set or a marker not in the trial (int).
    kMarkerIndexRole,
    /// Conflicts of a set, one sentence each (QStringList; empty when none).
    kConflictRole,
    /// Number of sets a marker item's marker belongs to (int).
    kMembershipRole,
  };
  static constexpr const char* kMimeType = "application/x-skelfit-set-marker";

  explicit RigidSetModel(QObject* parent = nullptr);
  ~RigidSetModel() override;

  void setDocument(Document* document);

  /// Index of a set's item.
  QModelIndex indexOfSet(int set, int column = 0) const;
  /// Moves a marker from one set to another through the undo stack; false when nothing changes.
  bool moveMarker(const std::string& label, int from, int to);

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

 private:
  void reset();
  /// Set targeted by a drop on `parent` (a set or one of its markers), or -1.
  static int targetSet(const QModelIndex& parent);

  Document* document_ = nullptr;
  std::vector<std::vector<std::string>> conflicts_;
};

}  // namespace skelfit::app
