#include "skelfit/app/models/RigidSetModel.h"

#include <QBrush>
#include <algorithm>
#include <QColor>
#include <QFont>
#include <QMimeData>
#include <QUndoStack>

#include "skelfit/app/document/Document.h"
#include "skelfit/app/view/LabelDisplay.h"
#include "skelfit/app/document/DocumentCommands.h"
#include "skelfit/app/document/PartitionEditing.h"
#include "skelfit/app/view/SceneColors.h"

namespace skelfit::app {

RigidSetModel::RigidSetModel(QObject* parent) : QAbstractItemModel(parent) {
  // Labels shown with or without their subject prefix: the rows are the same.
  connect(LabelDisplay::instance(), &LabelDisplay::changed, this, [this] {
    emit layoutAboutToBeChanged();
    emit layoutChanged();
  });
}
RigidSetModel::~RigidSetModel() = default;

void RigidSetModel::setDocument(Document* document) {
  if (document_) disconnect(document_, nullptr, this, nullptr);
  document_ = document;
  if (document_) {
    connect(document_, &Document::partitionChanged, this, &RigidSetModel::reset);
    connect(document_, &Document::assignmentChanged, this, &RigidSetModel::reset);
  }
  reset();
}

void RigidSetModel::reset() {
  beginResetModel();
  conflicts_.clear();
  if (document_) {
    conflicts_ = partitionConflicts(document_->partition(),
                                    document_->markerSet() ? &*document_->markerSet() : nullptr);
  }
  endResetModel();
}

QModelIndex RigidSetModel::indexOfSet(int set, int column) const { return index(set, column); }

int RigidSetModel::targetSet(const QModelIndex& parent) {
  if (!parent.isValid()) return -1;
  return parent.internalId() == 0 ? parent.row() : static_cast<int>(parent.internalId()) - 1;
}

QModelIndex RigidSetModel::index(int row, int column, const QModelIndex& parent) const {
  if (!document_ || row < 0 || column < 0 || column >= kColumnCount) return {};
  const auto& sets = document_->partition().sets;
  if (!parent.isValid()) {
    return row < static_cast<int>(sets.size()) ? createIndex(row, column, quintptr{0})
                                               : QModelIndex();
  }
  if (parent.internalId() != 0 || parent.column() != 0) return {};
  const int set = parent.row();
  if (set >= static_cast<int>(sets.size()) ||
      row >= static_cast<int>(sets[static_cast<size_t>(set)].labels.size())) {
    return {};
  }
  return createIndex(row, column, static_cast<quintptr>(set + 1));
}

QModelIndex RigidSetModel::parent(const QModelIndex& child) const {
  if (!child.isValid() || child.internalId() == 0) return {};
  return createIndex(static_cast<int>(child.internalId()) - 1, 0, quintptr{0});
}

int RigidSetModel::rowCount(const QModelIndex& parent) const {
  if (!document_) return 0;
  const auto& sets = document_->partition().sets;
  if (!parent.isValid()) return static_cast<int>(sets.size());
  if (parent.internalId() != 0 || parent.column() != 0) return 0;
  return static_cast<int>(sets[static_cast<size_t>(parent.row())].labels.size());
}

int RigidSetModel::columnCount(const QModelIndex& /*parent*/) const { return kColumnCount; }

QVariant RigidSetModel::data(const QModelIndex& index, int role) const {
  if (!index.isValid() || !document_) return {};
  const auto& sets = document_->partition().sets;
  const bool isSet = index.internalId() == 0;
  const int set = targetSet(index);
  const RigidSetRecord& record = sets[static_cast<size_t>(set)];
  const auto& conflicts = conflicts_[static_cast<size_t>(set)];
  if (role == kSetIndexRole) return set;

  if (isSet) {
    switch (role) {
      case kMarkerIndexRole:
        return -1;
      case kConflictRole: {
        QStringList list;
        for (const std::string& c : conflicts) list << QString::fromStdString(c);
        return list;
      }
      case Qt::DisplayRole:
      case Qt::EditRole:
        if (index.column() == kNameColumn) return tr("Set %1").arg(set + 1);
        if (index.column() == kSegmentColumn) return QString::fromStdString(record.segment);
        if (index.column() == kNotesColumn) {
          QString notes = tr("%n marker(s)", nullptr, static_cast<int>(record.labels.size()));
          if (!conflicts.empty())
            notes += QStringLiteral("; ") +
                     tr("%n conflict(s)", nullptr, static_cast<int>(conflicts.size()));
          return notes;
        }
        return {};
      case Qt::DecorationRole:
        if (index.column() != kNameColumn) return {};
        return toQColor(viz::segmentColor(set));
      case Qt::BackgroundRole:
        if (conflicts.empty()) return {};
        return QBrush(QColor(255, 200, 190));
      case Qt::ToolTipRole: {
        if (conflicts.empty()) return {};
        QStringList list;
        for (const std::string& c : conflicts) list << QString::fromStdString(c);
        return list.join(QLatin1Char('\n'));
      }
      default:
        return {};
    }
  }

  const std::string& label = record.labels[static_cast<size_t>(index.row())];
  const int marker = document_->markerOfLabel(label);
  const std::vector<int> memberships = document_->rigidSetsOfMarker(marker);
  switch (role) {
    case kMarkerIndexRole:
      return marker;
    case kMembershipRole:
      return static_cast<int>(memberships.size());
    case kConflictRole:
      return QStringList();
    case Qt::DisplayRole:
      if (index.column() == kNameColumn) return LabelDisplay::instance()->label(label);
      if (index.column() == kSegmentColumn) return document_->segmentNameOfMarker(marker);
      if (index.column() == kNotesColumn && memberships.size() > 1) {
        QStringList others;
        for (int other : memberships) {
          if (other != set) others << QString::number(other + 1);
        }
        return tr("also in set %1").arg(others.join(QStringLiteral(", ")));
      }
      return {};
    case Qt::FontRole: {
      if (memberships.size() <= 1) return {};
      QFont font;
      font.setItalic(true);
      return font;
    }
    default:
      return {};
  }
}

namespace {

// A partition edit together with what it means for the markers: each marker of the sets in
// `sets` that belongs to no other set (markers over a joint, in two sets, keep their assignment)
// is attached to its set's segment by a manual association, so the display and the next fit
// follow the set. A set without a segment changes no marker.
QUndoCommand* partitionEditWithMarkers(Document* document, PartitionRecord partition,
                                       const std::vector<int>& sets, const QString& text) {
  std::vector<MarkerAssociation> associations = document->associations();
  bool changed = false;
  for (int set : sets) {
    if (set < 0 || set >= static_cast<int>(partition.sets.size())) continue;
    const RigidSetRecord& record = partition.sets[static_cast<size_t>(set)];
    if (record.segment.empty() || !document->hasTrial()) continue;
    for (const std::string& label : record.labels) {
      int memberships = 0;
      for (const RigidSetRecord& other : partition.sets) {
        memberships += static_cast<int>(std::count(other.labels.begin(), other.labels.end(), label));
      }
      const int marker = document->trial()->markerIndex(label);
      if (memberships != 1 || marker < 0 ||
          document->segmentNameOfMarker(marker).toStdString() == record.segment) {
        continue;
      }
      const std::string name = MarkerSet::stripSubject(label);
      auto found = std::find_if(associations.begin(), associations.end(),
                                [&name](const MarkerAssociation& a) { return a.label == name; });
      if (found == associations.end()) {
        associations.push_back(MarkerAssociation{name, record.segment, std::nullopt, std::nullopt});
      } else {
        found->segment = record.segment;
      }
      changed = true;
    }
  }
  if (!changed) return new PartitionEditCommand(document, std::move(partition), text);
  auto* command = new QUndoCommand(text);
  new PartitionEditCommand(document, std::move(partition), text, 0, command);
  new AssociationsEditCommand(document, std::move(associations), text, command);
  return command;
}

}  // namespace

bool RigidSetModel::setData(const QModelIndex& index, const QVariant& value, int role) {
  if (!index.isValid() || !document_ || role != Qt::EditRole || index.internalId() != 0 ||
      index.column() != kSegmentColumn) {
    return false;
  }
  const std::string segment = value.toString().toStdString();
  const int set = index.row();
  if (document_->partition().sets[static_cast<size_t>(set)].segment == segment) return false;
  const QString text = segment.empty()
                           ? tr("Detach set %1").arg(set + 1)
                           : tr("Associate set %1 with %2").arg(set + 1).arg(value.toString());
  document_->undoStack()->push(partitionEditWithMarkers(
      document_, withSetSegment(document_->partition(), set, segment), {set}, text));
  return true;
}

bool RigidSetModel::moveMarker(const std::string& label, int from, int to) {
  if (!document_) return false;
  PartitionRecord moved = withMarkerMoved(document_->partition(), label, from, to);
  if (moved.sets.size() == document_->partition().sets.size()) {
    bool same = true;
    for (size_t s = 0; s < moved.sets.size() && same; ++s) {
      same = moved.sets[s].labels == document_->partition().sets[s].labels;
    }
    if (same) return false;
  }
  // The marker's new set, found by its members (emptied sets are dropped, indices shift).
  std::vector<int> target;
  const auto& wanted = document_->partition().sets[static_cast<size_t>(to)].labels;
  for (size_t s = 0; s < moved.sets.size(); ++s) {
    const auto& labels = moved.sets[s].labels;
    if (std::find(labels.begin(), labels.end(), label) != labels.end() &&
        std::all_of(wanted.begin(), wanted.end(), [&labels](const std::string& l) {
          return std::find(labels.begin(), labels.end(), l) != labels.end();
        })) {
      target.push_back(static_cast<int>(s));
    }
  }
  document_->undoStack()->push(partitionEditWithMarkers(document_, std::move(moved), target,
                                                        tr("Move %1 from set %2 to set %3")
                                                            .arg(QString::fromStdString(label))
                                                            .arg(from + 1)
                                                            .arg(to + 1)));
  return true;
}

QVariant RigidSetModel::headerData(int section, Qt::Orientation orientation, int role) const {
  if (orientation != Qt::Horizontal || role != Qt::DisplayRole) return {};
  switch (section) {
    case kNameColumn:
      return tr("Set");
    case kSegmentColumn:
      return tr("Segment");
    case kNotesColumn:
      return tr("Notes");
    default:
      return {};
  }
}

Qt::ItemFlags RigidSetModel::flags(const QModelIndex& index) const {
  if (!index.isValid()) return Qt::NoItemFlags;
  Qt::ItemFlags flags = Qt::ItemIsEnabled | Qt::ItemIsSelectable;
  if (index.internalId() == 0) {
    flags |= Qt::ItemIsDropEnabled;
    if (index.column() == kSegmentColumn) flags |= Qt::ItemIsEditable;
  } else {
    flags |= Qt::ItemIsDragEnabled;
  }
  return flags;
}

Qt::DropActions RigidSetModel::supportedDropActions() const { return Qt::MoveAction; }

QStringList RigidSetModel::mimeTypes() const { return {QString::fromLatin1(kMimeType)}; }

QMimeData* RigidSetModel::mimeData(const QModelIndexList& indexes) const {
  for (const QModelIndex& index : indexes) {
    if (!index.isValid() || index.internalId() == 0) continue;
    const int set = targetSet(index);
    const std::string& label = document_->partition()
                                   .sets[static_cast<size_t>(set)]
                                   .labels[static_cast<size_t>(index.row())];
    auto* data = new QMimeData;
    data->setData(QString::fromLatin1(kMimeType),
                  QByteArray::fromStdString(label + "\n" + std::to_string(set)));
    return data;
  }
  return nullptr;
}

namespace {

bool decodeMarker(const QMimeData* data, std::string* label, int* set) {
  if (!data || !data->hasFormat(QString::fromLatin1(RigidSetModel::kMimeType))) return false;
  const QList<QByteArray> parts =
      data->data(QString::fromLatin1(RigidSetModel::kMimeType)).split('\n');
  if (parts.size() != 2) return false;
  bool ok = false;
  *set = parts[1].toInt(&ok);
  *label = parts[0].toStdString();
  return ok && !label->empty();
}

}  // namespace

bool RigidSetModel::canDropMimeData(const QMimeData* data, Qt::DropAction action, int, int,
                                    const QModelIndex& parent) const {
  std::string label;
  int from = -1;
  const int to = targetSet(parent);
  return action == Qt::MoveAction && decodeMarker(data, &label, &from) && to >= 0 && to != from;
}

bool RigidSetModel::dropMimeData(const QMimeData* data, Qt::DropAction action, int row, int column,
                                 const QModelIndex& parent) {
  if (!canDropMimeData(data, action, row, column, parent)) return false;
  std::string label;
  int from = -1;
  decodeMarker(data, &label, &from);
  return moveMarker(label, from, targetSet(parent));
}

}  // namespace skelfit::app
