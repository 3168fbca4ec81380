#include "skelfit/app/models/MarkerListModel.h"

#include <QBrush>

#include "skelfit/app/document/Document.h"
#include "skelfit/app/view/SceneColors.h"

namespace skelfit::app {

MarkerListModel::MarkerListModel(QObject* parent) : QAbstractTableModel(parent) {}
MarkerListModel::~MarkerListModel() = default;

void MarkerListModel::setDocument(Document* document) {
  if (document_) disconnect(document_, nullptr, this, nullptr);
  document_ = document;
  if (document_) {
    connect(document_, &Document::trialChanged, this, &MarkerListModel::reset);
    connect(document_, &Document::assignmentChanged, this, [this] {
      if (rowCount() > 0) {
        emit dataChanged(index(0, 0), index(rowCount() - 1, kColumnCount - 1));
      }
    });
    connect(document_, &Document::currentFrameChanged, this, &MarkerListModel::onFrameChanged);
    connect(document_, &QObject::destroyed, this, [this] {
      beginResetModel();
      document_ = nullptr;
      seenFraction_.clear();
      endResetModel();
    });
  }
  reset();
}

void MarkerListModel::reset() {
  beginResetModel();
  seenFraction_.clear();
  if (document_ && document_->hasTrial()) {
    const MarkerTrial& trial = *document_->trial();
    for (int m = 0; m < trial.markerCount(); ++m) {
      seenFraction_.push_back(trial.frameCount() > 0
                                  ? static_cast<double>(trial.seenCount(m)) / trial.frameCount()
                                  : 0.0);
    }
  }
  endResetModel();
}

void MarkerListModel::onFrameChanged() {
  // Markers missing in the current frame are shown dimmed.
  if (rowCount() > 0) {
    emit dataChanged(index(0, kLabelColumn), index(rowCount() - 1, kLabelColumn),
                     {Qt::ForegroundRole, kSeenNowRole});
  }
}

int MarkerListModel::rowCount(const QModelIndex& parent) const {
  if (parent.isValid()) return 0;
  return static_cast<int>(seenFraction_.size());
}

int MarkerListModel::columnCount(const QModelIndex& parent) const {
  return parent.isValid() ? 0 : kColumnCount;
}

QVariant MarkerListModel::data(const QModelIndex& index, int role) const {
  if (!index.isValid() || !document_ || !document_->hasTrial() || index.row() >= rowCount() ||
      index.column() >= kColumnCount) {
    return {};
  }
  const MarkerTrial& trial = *document_->trial();
  const int marker = index.row();
  const bool seenNow = document_->currentFrame() < trial.frameCount() &&
                       !trial.isMissing(document_->currentFrame(), marker);
  switch (role) {
    case Qt::DisplayRole:
      switch (index.column()) {
        case kLabelColumn:
          return QString::fromStdString(trial.labels()[marker]);
        case kSegmentColumn: {
          const QString segment = document_->segmentNameOfMarker(marker);
          return segment.isEmpty() ? tr("unassigned") : segment;
        }
        case kSeenColumn:
          return QStringLiteral("%1%").arg(100.0 * seenFraction_[marker], 0, 'f', 1);
      }
      break;
    case Qt::DecorationRole:
      if (index.column() == kLabelColumn) return toQColor(markerColor(*document_, marker));
      break;
    case Qt::ForegroundRole:
      if (index.column() == kLabelColumn && !seenNow) return QBrush(Qt::gray);
      if (index.column() == kSegmentColumn && document_->segmentOfMarker(marker) < 0) {
        return QBrush(Qt::gray);
      }
      break;
    case Qt::TextAlignmentRole:
      if (index.column() == kSeenColumn) return int(Qt::AlignRight | Qt::AlignVCenter);
      break;
    case Qt::ToolTipRole:
      return tr("%1: seen in %2 of %3 frames")
          .arg(QString::fromStdString(trial.labels()[marker]))
          .arg(trial.seenCount(marker))
          .arg(trial.frameCount());
    case kMarkerIndexRole:
      return marker;
    case kSeenFractionRole:
      return seenFraction_[marker];
    case kSeenNowRole:
      return seenNow;
  }
  return {};
}

QVariant MarkerListModel::headerData(int section, Qt::Orientation orientation, int role) const {
  if (orientation != Qt::Horizontal || role != Qt::DisplayRole) return {};
  switch (section) {
    case kLabelColumn:
      return tr("Marker");
    case kSegmentColumn:
      return tr("Segment");
    case kSeenColumn:
      return tr("Seen");
  }
  return {};
}

}  // namespace skelfit::app
