#include "skelfit/app/models/TemplateTreeModel.h"

#include <QMimeData>
#include <QUndoStack>
#include <algorithm>

#include "skelfit/app/document/Document.h"
#include "skelfit/app/document/DocumentCommands.h"
#include "skelfit/app/document/TemplateEditing.h"
#include "skelfit/core/Error.h"

namespace skelfit::app {

TemplateTreeModel::TemplateTreeModel(QObject* parent) : QAbstractItemModel(parent) {}
TemplateTreeModel::~TemplateTreeModel() = default;

void TemplateTreeModel::setDocument(Document* document) {
  beginResetModel();
  if (document_) disconnect(document_, nullptr, this, nullptr);
  document_ = document;
  if (document_) {
    auto reset = [this] {
      beginResetModel();
      endResetModel();
    };
    connect(document_, &Document::assignmentChanged, this, reset);
    connect(document_, &Document::trialChanged, this, reset);
  }
  endResetModel();
}

std::vector<int> TemplateTreeModel::childrenOf(int articulation) const {
  if (!document_ || !document_->skeletonTemplate()) return {};
  const SkeletonTemplate& skeleton = *document_->skeletonTemplate();
  if (articulation >= 0) return skeleton.children(articulation);
  std::vector<int> roots;
  for (int i = 0; i < skeleton.articulationCount(); ++i) {
    if (skeleton.articulation(i).parent < 0) roots.push_back(i);
  }
  return roots;
}

int TemplateTreeModel::rowOf(int articulation) const {
  const int parent = document_->skeletonTemplate()->articulation(articulation).parent;
  const std::vector<int> siblings = childrenOf(parent);
  return static_cast<int>(std::find(siblings.begin(), siblings.end(), articulation) -
                          siblings.begin());
}

QStringList TemplateTreeModel::markersOn(int articulation) const {
  // With a template, the document's segment indices are articulation indices.
  QStringList labels;
  if (!document_->hasTrial()) return labels;
  for (int m = 0; m < document_->trial()->markerCount(); ++m) {
    if (document_->segmentOfMarker(m) == articulation) {
      labels << QString::fromStdString(document_->trial()->labels()[static_cast<size_t>(m)]);
    }
  }
  return labels;
}

int TemplateTreeModel::articulationOf(const QModelIndex& index) {
  return index.isValid() ? static_cast<int>(index.internalId()) : -1;
}

QModelIndex TemplateTreeModel::indexOfArticulation(int articulation, int column) const {
  if (!document_ || !document_->skeletonTemplate() || articulation < 0 ||
      articulation >= document_->skeletonTemplate()->articulationCount() || column < 0 ||
      column >= kColumnCount) {
    return {};
  }
  return createIndex(rowOf(articulation), column, static_cast<quintptr>(articulation));
}

QModelIndex TemplateTreeModel::index(int row, int column, const QModelIndex& parent) const {
  if (column < 0 || column >= kColumnCount || row < 0) return {};
  if (parent.isValid() && parent.column() != 0) return {};
  const std::vector<int> children = childrenOf(articulationOf(parent));
  if (row >= static_cast<int>(children.size())) return {};
  return createIndex(row, column, static_cast<quintptr>(children[static_cast<size_t>(row)]));
}

QModelIndex TemplateTreeModel::parent(const QModelIndex& child) const {
  const int articulation = articulationOf(child);
  if (articulation < 0 || !document_ || !document_->skeletonTemplate()) return {};
  return indexOfArticulation(document_->skeletonTemplate()->articulation(articulation).parent);
}

int TemplateTreeModel::rowCount(const QModelIndex& parent) const {
  if (parent.isValid() && parent.column() != 0) return 0;
  return static_cast<int>(childrenOf(articulationOf(parent)).size());
}

int TemplateTreeModel::columnCount(const QModelIndex& /*parent*/) const { return kColumnCount; }

QVariant TemplateTreeModel::data(const QModelIndex& index, int role) const {
  const int i = articulationOf(index);
  if (i < 0 || !document_ || !document_->skeletonTemplate()) return {};
  const Articulation& articulation = document_->skeletonTemplate()->articulation(i);
  if (role == kArticulationIndexRole) return i;
  if (role == Qt::DisplayRole || role == Qt::EditRole) {
    switch (index.column()) {
      case kNameColumn:
        return QString::fromStdString(articulation.name);
      case kDofColumn: {
        QStringList names;
        for (const Dof& dof : articulation.dofs) names << QString::fromStdString(dof.name);
        return names.join(QStringLiteral(", "));
      }
      case kMarkerColumn:
        return static_cast<int>(markersOn(i).size());
      default:
        return {};
    }
  }
  if (role == Qt::ToolTipRole && index.column() == kMarkerColumn) {
    return markersOn(i).join(QStringLiteral(", "));
  }
  if (role == Qt::ToolTipRole && index.column() == kNameColumn) {
    QString tip = QString::fromStdString(articulation.name);
    if (!articulation.symmetricWith.empty()) {
      tip += tr(" (mirrors %1)").arg(QString::fromStdString(articulation.symmetricWith));
    }
    if (!articulation.description.empty()) {
      tip += QStringLiteral(": ") + QString::fromStdString(articulation.description);
    }
    return tip;
  }
  return {};
}

bool TemplateTreeModel::setData(const QModelIndex& index, const QVariant& value, int role) {
  const int i = articulationOf(index);
  if (role != Qt::EditRole || index.column() != kNameColumn || i < 0 || !document_ ||
      !document_->skeletonTemplate()) {
    return false;
  }
  const SkeletonTemplate& skeleton = *document_->skeletonTemplate();
  const std::string old = skeleton.articulation(i).name;
  const std::string name = value.toString().trimmed().toStdString();
  if (name == old) return false;
  try {
    SkeletonTemplate renamed = withArticulationName(skeleton, i, name);
    document_->undoStack()->push(
        makeSegmentEditCommand(
            document_, std::move(renamed), {old}, name,
            tr("Rename %1 to %2").arg(QString::fromStdString(old), QString::fromStdString(name)))
            .release());
    return true;
  } catch (const InputError& error) {
    emit editRefused(QString::fromStdString(error.problem()));
    return false;
  }
}

QVariant TemplateTreeModel::headerData(int section, Qt::Orientation orientation, int role) const {
  if (orientation != Qt::Horizontal || role != Qt::DisplayRole) return {};
  switch (section) {
    case kNameColumn:
      return tr("Articulation");
    case kDofColumn:
      return tr("DOFs");
    case kMarkerColumn:
      return tr("Markers");
    default:
      return {};
  }
}

Qt::ItemFlags TemplateTreeModel::flags(const QModelIndex& index) const {
  const int i = articulationOf(index);
  if (i < 0) return Qt::ItemIsDropEnabled;
  Qt::ItemFlags flags = Qt::ItemIsEnabled | Qt::ItemIsSelectable | Qt::ItemIsDropEnabled;
  if (index.column() == kNameColumn) flags |= Qt::ItemIsEditable;
  if (document_->skeletonTemplate()->articulation(i).parent >= 0) flags |= Qt::ItemIsDragEnabled;
  return flags;
}

Qt::DropActions TemplateTreeModel::supportedDropActions() const { return Qt::MoveAction; }

QStringList TemplateTreeModel::mimeTypes() const { return {QString::fromLatin1(kMimeType)}; }

QMimeData* TemplateTreeModel::mimeData(const QModelIndexList& indexes) const {
  const auto dragged = std::find_if(indexes.begin(), indexes.end(),
                                    [](const QModelIndex& i) { return articulationOf(i) >= 0; });
  if (dragged == indexes.end() || !document_ || !document_->skeletonTemplate()) return nullptr;
  auto* data = new QMimeData;
  const std::string& name =
      document_->skeletonTemplate()->articulation(articulationOf(*dragged)).name;
  data->setData(QString::fromLatin1(kMimeType), QByteArray::fromStdString(name));
  return data;
}

bool TemplateTreeModel::dropTarget(const QMimeData* data, const QModelIndex& parent, int* moved,
                                   int* newParent, QString* why) const {
  if (!data || !data->hasFormat(QString::fromLatin1(kMimeType)) || !document_ ||
      !document_->skeletonTemplate()) {
    return false;
  }
  const SkeletonTemplate& skeleton = *document_->skeletonTemplate();
  *moved = skeleton.find(data->data(QString::fromLatin1(kMimeType)).toStdString());
  *newParent = articulationOf(parent);
  if (*moved < 0 || *newParent < 0) return false;
  try {
    withParent(skeleton, *moved, *newParent);
    return true;
  } catch (const InputError& error) {
    if (why) *why = QString::fromStdString(error.problem());
    return false;
  }
}

bool TemplateTreeModel::canDropMimeData(const QMimeData* data, Qt::DropAction action, int, int,
                                        const QModelIndex& parent) const {
  int moved = -1;
  int newParent = -1;
  return action == Qt::MoveAction && dropTarget(data, parent, &moved, &newParent, nullptr);
}

bool TemplateTreeModel::dropMimeData(const QMimeData* data, Qt::DropAction action, int, int,
                                     const QModelIndex& parent) {
  if (action != Qt::MoveAction) return false;
  int moved = -1;
  int newParent = -1;
  QString why;
  if (!dropTarget(data, parent, &moved, &newParent, &why)) {
    if (!why.isEmpty()) emit editRefused(why);
    return false;
  }
  const SkeletonTemplate& skeleton = *document_->skeletonTemplate();
  const QString text = tr("Move %1 under %2")
                           .arg(QString::fromStdString(skeleton.articulation(moved).name),
                                QString::fromStdString(skeleton.articulation(newParent).name));
  document_->undoStack()->push(
      new TemplateEditCommand(document_, withParent(skeleton, moved, newParent), text));
  return true;
}

}  // namespace skelfit::app
