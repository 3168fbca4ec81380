#include "skelfit/app/models/MarkerWeightsModel.h"

#include <QFont>
#include <QUndoStack>
#include <cmath>

#include "skelfit/app/document/Document.h"
#include "skelfit/app/view/LabelDisplay.h"
#include "skelfit/app/document/DocumentCommands.h"
#include "skelfit/app/view/SceneColors.h"

namespace skelfit::app {

MarkerWeightsModel::MarkerWeightsModel(QObject* parent) : QAbstractTableModel(parent) {
  connect(LabelDisplay::instance(), &LabelDisplay::changed, this, [this] {
    if (rowCount() > 0) emit dataChanged(index(0, 0), index(rowCount() - 1, 0));
  });
}
MarkerWeightsModel::~MarkerWeightsModel() = default;

void MarkerWeightsModel::setDocument(Document* document) {
  if (document_) disconnect(document_, nullptr, this, nullptr);
  document_ = document;
  if (document_) {
    connect(document_, &Document::trialChanged, this, &MarkerWeightsModel::reset);
    connect(document_, &Document::assignmentChanged, this, &MarkerWeightsModel::refresh);
    // The segment a marker gets through its rigid sets follows the partition and the fit.
    connect(document_, &Document::partitionChanged, this, &MarkerWeightsModel::refresh);
    connect(document_, &Document::fitSolutionChanged, this, &MarkerWeightsModel::refresh);
  }
  reset();
}

void MarkerWeightsModel::reset() {
  beginResetModel();
  rows_ = document_ && document_->hasTrial() ? document_->trial()->markerCount() : 0;
  endResetModel();
}

void MarkerWeightsModel::refresh() {
  // The rows stay (one per trial marker); their segments, weights and flags may have changed.
  if (rows_ > 0) emit dataChanged(index(0, 0), index(rows_ - 1, kColumnCount - 1));
}

int MarkerWeightsModel::rowCount(const QModelIndex& parent) const {
  return parent.isValid() ? 0 : rows_;
}

int MarkerWeightsModel::columnCount(const QModelIndex& parent) const {
  return parent.isValid() ? 0 : kColumnCount;
}

QVariant MarkerWeightsModel::data(const QModelIndex& index, int role) const {
  if (!checkIndex(index, CheckIndexOption::IndexIsValid) || !document_) return {};
  const int marker = index.row();
  const MarkerAssociation* association = document_->associationOfMarker(marker);
  switch (role) {
    case kMarkerIndexRole:
      return marker;
    case kOverriddenRole:
      return association && (association->weight || association->noisy);
    case Qt::DisplayRole:
    case Qt::EditRole:
      switch (index.column()) {
        case kLabelColumn:
          return LabelDisplay::instance()->label(document_->trial()->labels()[marker]);
        case kSegmentColumn: {
          // As the Markers list shows it: what the next fit uses.
          const QString segment = document_->segmentNameOfMarker(marker);
          const QString bySet = document_->segmentByRigidSetOfMarker(marker);
          if (!segment.isEmpty() || bySet.isEmpty() || role == Qt::EditRole) return segment;
          return tr("%1 (rigid set)").arg(bySet);
        }
        case kWeightColumn:
          return document_->weightOfMarker(marker);
        default:
          return {};
      }
    case Qt::CheckStateRole:
      if (index.column() != kNoisyColumn) return {};
      return document_->isMarkerNoisy(marker) ? Qt::Checked : Qt::Unchecked;
    case Qt::DecorationRole:
      if (index.column() != kLabelColumn) return {};
      return toQColor(markerColor(*document_, marker));
    case Qt::FontRole: {
      if (index.column() == kSegmentColumn && document_->segmentOfMarker(marker) < 0 &&
          !document_->segmentByRigidSetOfMarker(marker).isEmpty()) {
        QFont font;
        font.setItalic(true);
        return font;
      }
      const bool overridden =
          association && ((index.column() == kWeightColumn && association->weight) ||
                          (index.column() == kNoisyColumn && association->noisy));
      if (!overridden) return {};
      QFont font;
      font.setBold(true);
      return font;
    }
    default:
      return {};
  }
}

bool MarkerWeightsModel::setData(const QModelIndex& index, const QVariant& value, int role) {
  if (!checkIndex(index, CheckIndexOption::IndexIsValid) || !document_) return false;
  const int marker = index.row();
  const QString label = QString::fromStdString(document_->trial()->labels()[marker]);
  if (index.column() == kWeightColumn && role == Qt::EditRole) {
    bool numeric = false;
    const double weight = value.toDouble(&numeric);
    if (!numeric || !std::isfinite(weight) || weight < 0.0) {
      emit editRefused(tr("The weight of %1 must be a number of at least 0, not '%2'")
                           .arg(label, value.toString()));
      return false;
    }
    if (weight == document_->weightOfMarker(marker)) return false;
    document_->undoStack()->push(new AssociationsEditCommand(
        document_,
        associationsWith(*document_, marker,
                         [weight](MarkerAssociation* a) { a->weight = weight; }),
        tr("Set the weight of %1 to %2").arg(label).arg(weight)));
    return true;
  }
  if (index.column() == kNoisyColumn && role == Qt::CheckStateRole) {
    const bool noisy = value.toInt() == Qt::Checked;
    if (noisy == document_->isMarkerNoisy(marker)) return false;
    document_->undoStack()->push(new AssociationsEditCommand(
        document_,
        associationsWith(*document_, marker, [noisy](MarkerAssociation* a) { a->noisy = noisy; }),
        noisy ? tr("Mark %1 noisy").arg(label) : tr("Mark %1 not noisy").arg(label)));
    return true;
  }
  return false;
}

QVariant MarkerWeightsModel::headerData(int section, Qt::Orientation orientation, int role) const {
  if (role != Qt::DisplayRole) return {};
  if (orientation == Qt::Vertical) return section + 1;
  switch (section) {
    case kLabelColumn:
      return tr("Marker");
    case kSegmentColumn:
      return tr("Segment");
    case kWeightColumn:
      return tr("Weight");
    case kNoisyColumn:
      return tr("Noisy");
    default:
      return {};
  }
}

Qt::ItemFlags MarkerWeightsModel::flags(const QModelIndex& index) const {
  if (!index.isValid()) return Qt::NoItemFlags;
  Qt::ItemFlags flags = Qt::ItemIsEnabled | Qt::ItemIsSelectable;
  if (index.column() == kWeightColumn) flags |= Qt::ItemIsEditable;
  if (index.column() == kNoisyColumn) flags |= Qt::ItemIsUserCheckable;
  return flags;
}

}  // namespace skelfit::app
