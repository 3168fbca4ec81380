#include "skelfit/app/models/DofTableModel.h"

#include <QUndoStack>
#include <cmath>
#include <limits>

#include "skelfit/app/document/Document.h"
#include "skelfit/app/document/DocumentCommands.h"
#include "skelfit/app/document/TemplateEditing.h"
#include "skelfit/core/Error.h"

namespace skelfit::app {

namespace {

constexpr double kDegreesPerRadian = 180.0 / 3.14159265358979323846;

}  // namespace

DofTableModel::DofTableModel(QObject* parent) : QAbstractTableModel(parent) {}
DofTableModel::~DofTableModel() = default;

void DofTableModel::setDocument(Document* document) {
  beginResetModel();
  if (document_) disconnect(document_, nullptr, this, nullptr);
  document_ = document;
  if (document_) {
    connect(document_, &Document::assignmentChanged, this, &DofTableModel::reset);
    connect(document_, &Document::trialChanged, this, &DofTableModel::reset);
  }
  endResetModel();
}

void DofTableModel::setArticulation(const std::string& name) {
  beginResetModel();
  articulation_ = name;
  endResetModel();
}

void DofTableModel::reset() {
  beginResetModel();
  endResetModel();
}

int DofTableModel::articulationIndex() const {
  if (!document_ || !document_->skeletonTemplate() || articulation_.empty()) return -1;
  return document_->skeletonTemplate()->find(articulation_);
}

int DofTableModel::rowCount(const QModelIndex& parent) const {
  const int i = articulationIndex();
  if (parent.isValid() || i < 0) return 0;
  return static_cast<int>(document_->skeletonTemplate()->articulation(i).dofs.size());
}

int DofTableModel::columnCount(const QModelIndex& parent) const {
  return parent.isValid() ? 0 : kColumnCount;
}

QVariant DofTableModel::data(const QModelIndex& index, int role) const {
  const int i = articulationIndex();
  if (i < 0 || !checkIndex(index, CheckIndexOption::IndexIsValid)) return {};
  if (role != Qt::DisplayRole && role != Qt::EditRole) return {};
  const Dof& dof = document_->skeletonTemplate()->articulation(i).dofs[index.row()];
  auto angle = [role](double radians) -> QVariant {
    if (!std::isfinite(radians)) return role == Qt::EditRole ? QVariant(QString()) : QVariant();
    return radians * kDegreesPerRadian;
  };
  switch (index.column()) {
    case kNameColumn:
      return QString::fromStdString(dof.name);
    case kAxisXColumn:
    case kAxisYColumn:
    case kAxisZColumn:
      return dof.axis[index.column() - kAxisXColumn];
    case kLowerColumn:
      return angle(dof.lowerLimit);
    case kUpperColumn:
      return angle(dof.upperLimit);
    case kRestColumn:
      return dof.restValue * kDegreesPerRadian;
    default:
      return {};
  }
}

bool DofTableModel::setData(const QModelIndex& index, const QVariant& value, int role) {
  const int i = articulationIndex();
  if (role != Qt::EditRole || i < 0 || !checkIndex(index, CheckIndexOption::IndexIsValid)) {
    return false;
  }
  const SkeletonTemplate& skeleton = *document_->skeletonTemplate();
  Dof dof = skeleton.articulation(i).dofs[index.row()];
  bool numeric = true;
  const QString text = value.toString().trimmed();
  const double number = value.toDouble(&numeric);
  const bool unlimited = text.isEmpty();
  const double infinity = std::numeric_limits<double>::infinity();
  if (index.column() != kNameColumn && !(numeric && std::isfinite(number)) &&
      !(unlimited && (index.column() == kLowerColumn || index.column() == kUpperColumn))) {
    emit editRefused(tr("'%1' is not a number").arg(text));
    return false;
  }
  switch (index.column()) {
    case kNameColumn:
      dof.name = text.toStdString();
      break;
    case kAxisXColumn:
    case kAxisYColumn:
    case kAxisZColumn:
      dof.axis[index.column() - kAxisXColumn] = number;
      break;
    case kLowerColumn:
      dof.lowerLimit = unlimited ? -infinity : number / kDegreesPerRadian;
      break;
    case kUpperColumn:
      dof.upperLimit = unlimited ? infinity : number / kDegreesPerRadian;
      break;
    case kRestColumn:
      dof.restValue = number / kDegreesPerRadian;
      break;
    default:
      return false;
  }
  try {
    SkeletonTemplate edited = withDof(skeleton, i, index.row(), dof);
    const QString what = QString::fromStdString(articulation_ + "." + dof.name);
    document_->undoStack()->push(
        new TemplateEditCommand(document_, std::move(edited), tr("Edit DOF %1").arg(what)));
    return true;
  } catch (const InputError& error) {
    emit editRefused(QString::fromStdString(error.problem()));
    return false;
  }
}

bool DofTableModel::addDof() {
  const int i = articulationIndex();
  if (i < 0) return false;
  const SkeletonTemplate& skeleton = *document_->skeletonTemplate();
  Dof dof;
  const auto& dofs = skeleton.articulation(i).dofs;
  for (int n = static_cast<int>(dofs.size()) + 1;; ++n) {
    dof.name = "dof" + std::to_string(n);
    bool taken = false;
    for (const Dof& other : dofs) taken = taken || other.name == dof.name;
    if (!taken) break;
  }
  document_->undoStack()->push(new TemplateEditCommand(
      document_, withAddedDof(skeleton, i, dof),
      tr("Add DOF %1").arg(QString::fromStdString(articulation_ + "." + dof.name))));
  return true;
}

bool DofTableModel::removeDof(int row) {
  const int i = articulationIndex();
  if (i < 0 || row < 0 || row >= rowCount()) return false;
  const SkeletonTemplate& skeleton = *document_->skeletonTemplate();
  const std::string name = skeleton.articulation(i).dofs[static_cast<size_t>(row)].name;
  document_->undoStack()->push(new TemplateEditCommand(
      document_, withoutDof(skeleton, i, row),
      tr("Remove DOF %1").arg(QString::fromStdString(articulation_ + "." + name))));
  return true;
}

QVariant DofTableModel::headerData(int section, Qt::Orientation orientation, int role) const {
  if (role != Qt::DisplayRole) return {};
  if (orientation == Qt::Vertical) return section + 1;
  switch (section) {
    case kNameColumn:
      return tr("DOF");
    case kAxisXColumn:
      return tr("Axis x");
    case kAxisYColumn:
      return tr("Axis y");
    case kAxisZColumn:
      return tr("Axis z");
    case kLowerColumn:
      return tr("Lower (\u00b0)");
    case kUpperColumn:
      return tr("Upper (\u00b0)");
    case kRestColumn:
      return tr("Rest (\u00b0)");
    default:
      return {};
  }
}

Qt::ItemFlags DofTableModel::flags(const QModelIndex& index) const {
  if (!index.isValid()) return Qt::NoItemFlags;
  return Qt::ItemIsEnabled | Qt::ItemIsSelectable | Qt::ItemIsEditable;
}

}  // namespace skelfit::app
