#include "skelfit/app/models/MarkerListModel.h"

#include <QBrush>
#include <QFont>
#include <QUndoStack>
#include <cmath>

#include "skelfit/app/document/Document.h"
#include "skelfit/app/document/DocumentCommands.h"
#include "skelfit/app/jobs/FitSolution.h"
#include "skelfit/app/view/LabelDisplay.h"
#include "skelfit/app/view/SceneColors.h"

namespace skelfit::app {

MarkerListModel::MarkerListModel(QObject* parent) : QAbstractTableModel(parent) {
  connect(LabelDisplay::instance(), &LabelDisplay::changed, this, [this] {
    if (rowCount() > 0) emit dataChanged(index(0, kLabelColumn), index(rowCount() - 1, kLabelColumn));
  });
}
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
    connect(document_, &Document::associationsChanged, this, [this] {
      if (rowCount() > 0) {
        emit dataChanged(index(0, 0), index(rowCount() - 1, kColumnCount - 1));
      }
    });
    auto segmentsChanged = [this] {
      if (rowCount() > 0) {
        emit dataChanged(index(0, kSegmentColumn), index(rowCount() - 1, kSegmentColumn));
      }
    };
    connect(document_, &Document::fitSolutionChanged, this, segmentsChanged);
    connect(document_, &Document::partitionChanged, this, segmentsChanged);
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
          return LabelDisplay::instance()->label(trial.labels()[marker]);
        case kSegmentColumn: {
          const QString segment = document_->segmentNameOfMarker(marker);
          if (!segment.isEmpty()) return segment;
          if (trial.isModelOutput(marker)) {
            return tr("model output (%1)").arg(QString::fromStdString(trial.pointGroup(marker)));
          }
          if (document_->isDerivedPoint(marker)) return tr("derived point");
          const QString fitted = segmentByRigidSet(marker);
          return fitted.isEmpty() ? tr("unassigned") : tr("%1 (rigid set)").arg(fitted);
        }
        case kSeenColumn:
          return QStringLiteral("%1%").arg(100.0 * seenFraction_[marker], 0, 'f', 1);
        case kWeightColumn:
          return QString::number(document_->weightOfMarker(marker), 'g', 4);
      }
      break;
    case Qt::EditRole:
      if (index.column() == kSegmentColumn) return document_->segmentNameOfMarker(marker);
      if (index.column() == kWeightColumn) return document_->weightOfMarker(marker);
      break;
    case Qt::CheckStateRole:
      if (index.column() == kNoisyColumn) {
        return document_->isMarkerNoisy(marker) ? Qt::Checked : Qt::Unchecked;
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
      if (index.column() == kSeenColumn || index.column() == kWeightColumn) {
        return int(Qt::AlignRight | Qt::AlignVCenter);
      }
      break;
    case Qt::FontRole:
      if (index.column() == kSegmentColumn && document_->segmentOfMarker(marker) < 0 &&
          !segmentByRigidSet(marker).isEmpty()) {
        QFont font;
        font.setItalic(true);
        return font;
      }
      break;
    case Qt::ToolTipRole: {
      if (index.column() == kSegmentColumn && document_->segmentOfMarker(marker) < 0 &&
          trial.isModelOutput(marker)) {
        return tr("The file lists %1 in POINT:%2, as another program's output (an angle, a force, "
                  "a modelled point), not a marker: the fit leaves it out. Choose a segment here "
                  "to fit it as a marker all the same.")
            .arg(QString::fromStdString(trial.labels()[marker]),
                 QString::fromStdString(trial.pointGroup(marker)));
      }
      if (index.column() == kSegmentColumn && document_->segmentOfMarker(marker) < 0 &&
          document_->isDerivedPoint(marker)) {
        return tr("Marker set %1 lists %2 as a point its protocol's software computes (a segment "
                  "axis, a joint centre), not a marker: the fit leaves it out. Choose a segment "
                  "here to fit it as a marker all the same.")
            .arg(QString::fromStdString(document_->markerSet()->name()),
                 QString::fromStdString(trial.labels()[marker]));
      }
      if (index.column() == kSegmentColumn && document_->segmentOfMarker(marker) < 0 &&
          !segmentByRigidSet(marker).isEmpty()) {
        return tr("Neither the marker set nor a manual association puts %1 on a segment; the "
                  "next fit puts it on %2 through its rigid set (the segment of the partition's "
                  "sets it is in). Choose its segment here to keep it, or \"unassigned\" to "
                  "leave it out of the fit.")
            .arg(QString::fromStdString(trial.labels()[marker]), segmentByRigidSet(marker));
      }
      QString tip = tr("%1: seen in %2 of %3 frames")
                        .arg(QString::fromStdString(trial.labels()[marker]))
                        .arg(trial.seenCount(marker))
                        .arg(trial.frameCount());
      const MarkerAssociation* association = document_->associationOfMarker(marker);
      if (association && (!association->segment.empty() || association->weight ||
                          association->noisy)) {
        tip += tr("; set by hand");
      }
      return tip;
    }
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
    case kWeightColumn:
      return tr("Weight");
    case kNoisyColumn:
      return tr("Noisy");
  }
  return {};
}

Qt::ItemFlags MarkerListModel::flags(const QModelIndex& index) const {
  Qt::ItemFlags flags = QAbstractTableModel::flags(index);
  if (!index.isValid() || !document_ || !document_->hasTrial()) return flags;
  switch (index.column()) {
    case kSegmentColumn:
      if (!segmentChoices().isEmpty()) flags |= Qt::ItemIsEditable;
      break;
    case kWeightColumn:
      flags |= Qt::ItemIsEditable;
      break;
    case kNoisyColumn:
      flags |= Qt::ItemIsUserCheckable;
      break;
  }
  return flags;
}

QString MarkerListModel::segmentByRigidSet(int marker) const {
  return document_ ? document_->segmentByRigidSetOfMarker(marker) : QString();
}

QStringList MarkerListModel::segmentChoices() const {
  QStringList segments;
  // Without a marker set there is nothing an association could override.
  if (!document_ || !document_->markerSet()) return segments;
  if (document_->skeletonTemplate()) {
    for (const Articulation& a : document_->skeletonTemplate()->articulations()) {
      segments << QString::fromStdString(a.name);
    }
  } else if (document_->markerSet()) {
    for (const MarkerSetEntry& entry : document_->markerSet()->entries()) {
      const QString name = QString::fromStdString(entry.segment);
      if (!segments.contains(name)) segments << name;
    }
  }
  return segments;
}

bool MarkerListModel::assignSegment(const std::vector<int>& markers, const QString& segment) {
  if (!document_ || !document_->hasTrial() || markers.empty()) return false;
  if (!segment.isEmpty() && !segmentChoices().contains(segment)) {
    emit message(tr("There is no segment %1 in the template").arg(segment));
    return false;
  }
  const MarkerTrial& trial = *document_->trial();
  std::vector<MarkerAssociation> associations = document_->associations();
  QStringList labels;
  for (int marker : markers) {
    if (marker < 0 || marker >= trial.markerCount()) continue;
    if (document_->segmentNameOfMarker(marker) == segment) continue;
    const std::string label = MarkerSet::stripSubject(trial.labels()[static_cast<size_t>(marker)]);
    MarkerAssociation* association = nullptr;
    for (MarkerAssociation& a : associations) {
      if (a.label == label) association = &a;
    }
    if (!association) {
      associations.push_back(MarkerAssociation{label, {}, std::nullopt, std::nullopt});
      association = &associations.back();
    }
    association->segment = segment.toStdString();
    labels << LabelDisplay::instance()->label(trial.labels()[static_cast<size_t>(marker)]);
  }
  if (labels.isEmpty()) return false;
  const QString text = segment.isEmpty()
                           ? tr("Detach %1").arg(labels.join(QStringLiteral(", ")))
                           : tr("Put %1 on %2").arg(labels.join(QStringLiteral(", ")), segment);
  document_->undoStack()->push(
      new AssociationsEditCommand(document_, std::move(associations), text));
  emit message(text);
  return true;
}

bool MarkerListModel::setData(const QModelIndex& index, const QVariant& value, int role) {
  if (!index.isValid() || !document_ || !document_->hasTrial() || index.row() >= rowCount()) {
    return false;
  }
  const int marker = index.row();
  const QString label =
      LabelDisplay::instance()->label(document_->trial()->labels()[static_cast<size_t>(marker)]);
  if (index.column() == kSegmentColumn && role == Qt::EditRole) {
    return assignSegment({marker}, value.toString());
  }
  if (index.column() == kWeightColumn && role == Qt::EditRole) {
    bool ok = false;
    const double weight = value.toDouble(&ok);
    if (!ok || !std::isfinite(weight) || weight < 0) {
      emit message(tr("The weight of %1 must be a number >= 0").arg(label));
      return false;
    }
    if (weight == document_->weightOfMarker(marker)) return false;
    document_->undoStack()->push(new AssociationsEditCommand(
        document_,
        associationsWith(*document_, marker, [&](MarkerAssociation* a) { a->weight = weight; }),
        tr("Set the weight of %1 to %2").arg(label).arg(weight)));
    return true;
  }
  if (index.column() == kNoisyColumn && role == Qt::CheckStateRole) {
    const bool noisy = value.toInt() == Qt::Checked;
    if (noisy == document_->isMarkerNoisy(marker)) return false;
    document_->undoStack()->push(new AssociationsEditCommand(
        document_,
        associationsWith(*document_, marker, [&](MarkerAssociation* a) { a->noisy = noisy; }),
        noisy ? tr("Mark %1 noisy").arg(label) : tr("Mark %1 not noisy").arg(label)));
    return true;
  }
  return false;
}

}  // namespace skelfit::app
