#include "skelfit/app/panels/TemplatePanel.h"

#include <QComboBox>
#include <QDoubleSpinBox>
#include <QFileDialog>
#include <QFileInfo>
#include <QFormLayout>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QLabel>
#include <QLineEdit>
#include <QPushButton>
#include <QSignalBlocker>
#include <QSplitter>
#include <QTableView>
#include <QTreeView>
#include <QUndoStack>
#include <QVBoxLayout>
#include <cmath>

#include "skelfit/app/document/Document.h"
#include "skelfit/app/document/DocumentCommands.h"
#include "skelfit/app/models/DofTableModel.h"
#include "skelfit/app/document/TemplateEditing.h"
#include "skelfit/app/models/TemplateTreeModel.h"
#include "skelfit/app/view/ViewSupport.h"
#include "skelfit/core/Error.h"
#include "skelfit/core/Resources.h"
#include "skelfit/core/TrialIO.h"

namespace skelfit::app {

TemplatePanel::TemplatePanel(QWidget* parent)
    : QWidget(parent),
      model_(new TemplateTreeModel(this)),
      dofModel_(new DofTableModel(this)),
      view_(new QTreeView(this)),
      dofView_(new QTableView(this)),
      name_(new QLineEdit(this)),
      parentLabel_(new QLabel(this)),
      symmetric_(new QComboBox(this)),
      addButton_(new QPushButton(tr("Add Child"), this)),
      removeButton_(new QPushButton(tr("Remove"), this)),
      addDofButton_(new QPushButton(tr("Add DOF"), this)),
      removeDofButton_(new QPushButton(tr("Remove DOF"), this)) {
  auto* splitter = new QSplitter(Qt::Vertical, this);
  auto* treeSide = new QWidget(splitter);
  auto* treeLayout = new QVBoxLayout(treeSide);
  treeLayout->setContentsMargins(0, 0, 0, 0);
  treeLayout->addWidget(view_, 1);
  auto* treeButtons = new QHBoxLayout;
  auto* loadButton = new QPushButton(tr("Load\u2026"), treeSide);
  auto* saveButton = new QPushButton(tr("Save\u2026"), treeSide);
  for (QPushButton* button : {addButton_, removeButton_, loadButton, saveButton}) {
    treeButtons->addWidget(button);
  }
  treeLayout->addLayout(treeButtons);

  auto* editor = new QWidget(splitter);
  auto* form = new QFormLayout(editor);
  form->addRow(tr("Name:"), name_);
  form->addRow(tr("Parent:"), parentLabel_);
  // Three spin boxes in a row, committed when editing finishes.
  auto spinRow = [this, editor](QDoubleSpinBox*(&boxes)[3], double limit, const QString& suffix,
                                void (TemplatePanel::*commit)()) {
    auto* row = new QHBoxLayout;
    for (QDoubleSpinBox*& box : boxes) {
      box = new QDoubleSpinBox(editor);
      box->setRange(-limit, limit);
      box->setDecimals(2);
      box->setSuffix(suffix);
      box->setKeyboardTracking(false);
      row->addWidget(box);
      connect(box, &QDoubleSpinBox::editingFinished, this, commit);
    }
    return row;
  };
  form->addRow(tr("Rest offset:"),
               spinRow(translation_, 5000.0, tr(" mm"), &TemplatePanel::commitTranslation));
  form->addRow(tr("Rest rotation (X, Y, Z):"),
               spinRow(rotation_, 180.0, tr("\u00b0"), &TemplatePanel::commitRotation));
  form->addRow(tr("Mirror:"), symmetric_);
  form->addRow(dofView_);
  auto* dofButtons = new QHBoxLayout;
  dofButtons->addWidget(addDofButton_);
  dofButtons->addWidget(removeDofButton_);
  form->addRow(dofButtons);
  auto* layout = new QVBoxLayout(this);
  layout->setContentsMargins(2, 2, 2, 2);
  layout->addWidget(splitter);

  view_->setModel(model_);
  enableDragMoves(view_);
  view_->header()->setSectionResizeMode(TemplateTreeModel::kNameColumn,
                                        QHeaderView::ResizeToContents);
  dofView_->setModel(dofModel_);
  dofView_->verticalHeader()->hide();

  connect(view_->selectionModel(), &QItemSelectionModel::currentChanged, this,
          [this](const QModelIndex& current) {
            selectedIndex_ = TemplateTreeModel::articulationOf(current);
            selected_ = selectedIndex_ >= 0 && document_ && document_->skeletonTemplate()
                            ? document_->skeletonTemplate()->articulation(selectedIndex_).name
                            : std::string();
            updateEditor();
          });
  connect(name_, &QLineEdit::editingFinished, this, [this] {
    const QModelIndex index = model_->indexOfArticulation(selectedIndex_);
    if (!index.isValid() || name_->text().toStdString() == selected_) return;
    const std::string wanted = name_->text().trimmed().toStdString();
    if (model_->setData(index, name_->text())) {
      selected_ = wanted;
    } else {
      updateEditor();
    }
  });
  connect(symmetric_, qOverload<int>(&QComboBox::activated), this,
          [this](int item) { setSymmetricPartner(symmetric_->itemData(item).toString()); });
  connect(addButton_, &QPushButton::clicked, this, &TemplatePanel::addChild);
  connect(removeButton_, &QPushButton::clicked, this, &TemplatePanel::removeSelected);
  connect(loadButton, &QPushButton::clicked, this, &TemplatePanel::chooseAndLoad);
  connect(saveButton, &QPushButton::clicked, this, &TemplatePanel::chooseAndSave);
  connect(addDofButton_, &QPushButton::clicked, dofModel_, &DofTableModel::addDof);
  connect(removeDofButton_, &QPushButton::clicked, this,
          [this] { dofModel_->removeDof(dofView_->currentIndex().row()); });
  connect(model_, &TemplateTreeModel::editRefused, this, &TemplatePanel::message);
  connect(dofModel_, &DofTableModel::editRefused, this, &TemplatePanel::message);
  updateEditor();
}

TemplatePanel::~TemplatePanel() = default;

void TemplatePanel::setDocument(Document* document) {
  if (document_) disconnect(document_, nullptr, this, nullptr);
  document_ = document;
  model_->setDocument(document);
  dofModel_->setDocument(document);
  if (document_) {
    // After the models: they reset first, then the selection is restored.
    connect(document_, &Document::assignmentChanged, this, &TemplatePanel::onTemplateChanged);
    connect(document_, &Document::trialChanged, this, &TemplatePanel::onTemplateChanged);
  }
  onTemplateChanged();
}

void TemplatePanel::onTemplateChanged() {
  view_->expandAll();
  const SkeletonTemplate* skeleton =
      document_ && document_->skeletonTemplate() ? &*document_->skeletonTemplate() : nullptr;
  int index = -1;
  if (skeleton) {
    index = skeleton->find(selected_);
    // A renamed articulation (or an undone rename) keeps its place in the template.
    if (index < 0 && selectedIndex_ >= 0 && selectedIndex_ < skeleton->articulationCount()) {
      index = selectedIndex_;
    }
  }
  selectArticulation(index >= 0 ? skeleton->articulation(index).name : std::string());
}

void TemplatePanel::selectArticulation(const std::string& name) {
  const int index =
      document_ && document_->skeletonTemplate() ? document_->skeletonTemplate()->find(name) : -1;
  selected_ = index >= 0 ? name : std::string();
  selectedIndex_ = index;
  const QModelIndex item = model_->indexOfArticulation(index);
  {
    const QSignalBlocker block(view_->selectionModel());
    showCurrentRow(view_, item);
  }
  updateEditor();
}

void TemplatePanel::updateEditor() {
  const SkeletonTemplate* skeleton =
      document_ && document_->skeletonTemplate() ? &*document_->skeletonTemplate() : nullptr;
  const bool has =
      skeleton && selectedIndex_ >= 0 && selectedIndex_ < skeleton->articulationCount();
  dofModel_->setArticulation(has ? selected_ : std::string());
  for (QWidget* widget : std::initializer_list<QWidget*>{
           name_, translation_[0], translation_[1], translation_[2], rotation_[0], rotation_[1],
           rotation_[2], symmetric_, addButton_, addDofButton_, removeDofButton_}) {
    widget->setEnabled(has);
  }
  removeButton_->setEnabled(has && skeleton->articulation(selectedIndex_).parent >= 0);
  const QSignalBlocker blockName(name_);
  const QSignalBlocker blockMirror(symmetric_);
  symmetric_->clear();
  if (!has) {
    name_->clear();
    parentLabel_->clear();
    return;
  }
  const Articulation& articulation = skeleton->articulation(selectedIndex_);
  name_->setText(QString::fromStdString(articulation.name));
  parentLabel_->setText(
      articulation.parent >= 0
          ? QString::fromStdString(skeleton->articulation(articulation.parent).name)
          : tr("(root)"));
  for (int k = 0; k < 3; ++k) {
    const QSignalBlocker block(translation_[k]);
    translation_[k]->setValue(articulation.restTranslation[k]);
  }
  const Eigen::Vector3d angles = restRotationAngles(articulation.restRotation) * 180.0 / M_PI;
  for (int k = 0; k < 3; ++k) {
    const QSignalBlocker block(rotation_[k]);
    rotation_[k]->setValue(angles[k]);
  }
  symmetric_->addItem(tr("(none)"), QString());
  for (const Articulation& other : skeleton->articulations()) {
    if (other.name == articulation.name) continue;
    symmetric_->addItem(QString::fromStdString(other.name), QString::fromStdString(other.name));
  }
  symmetric_->setCurrentIndex(
      std::max(0, symmetric_->findData(QString::fromStdString(articulation.symmetricWith))));
}

template <class Edit>
bool TemplatePanel::pushEdit(const QString& text, Edit edit) {
  if (!document_ || !document_->skeletonTemplate() || selectedIndex_ < 0) return false;
  try {
    SkeletonTemplate edited = edit(*document_->skeletonTemplate());
    document_->undoStack()->push(new TemplateEditCommand(document_, std::move(edited), text));
    return true;
  } catch (const InputError& error) {
    emit message(QString::fromStdString(error.problem()));
    updateEditor();
    return false;
  }
}

bool TemplatePanel::addChild() {
  if (!document_ || !document_->skeletonTemplate() || selectedIndex_ < 0) return false;
  const SkeletonTemplate& skeleton = *document_->skeletonTemplate();
  std::string name;
  for (int n = 1;; ++n) {
    name = selected_ + "_child" + std::to_string(n);
    if (skeleton.find(name) < 0) break;
  }
  const int parent = selectedIndex_;
  if (!pushEdit(tr("Add %1").arg(QString::fromStdString(name)), [&](const SkeletonTemplate& t) {
        return withChildArticulation(t, parent, name);
      })) {
    return false;
  }
  selectArticulation(name);
  return true;
}

bool TemplatePanel::removeSelected() {
  if (!document_ || !document_->skeletonTemplate() || selectedIndex_ < 0) return false;
  const SkeletonTemplate& skeleton = *document_->skeletonTemplate();
  const int index = selectedIndex_;
  try {
    SkeletonTemplate edited = withoutArticulation(skeleton, index);
    std::vector<std::string> removed;
    for (int i : subtreeOf(skeleton, index)) removed.push_back(skeleton.articulation(i).name);
    const std::string parent = skeleton.articulation(skeleton.articulation(index).parent).name;
    const QString text = tr("Remove %1").arg(QString::fromStdString(selected_));
    selected_ = parent;
    document_->undoStack()->push(
        makeSegmentEditCommand(document_, std::move(edited), removed, std::string(), text)
            .release());
    selectArticulation(parent);
    return true;
  } catch (const InputError& error) {
    emit message(QString::fromStdString(error.problem()));
    return false;
  }
}

bool TemplatePanel::setRestTranslation(double x, double y, double z) {
  const int index = selectedIndex_;
  const Eigen::Vector3d translation(x, y, z);
  if (document_ && document_->skeletonTemplate() && index >= 0 &&
      document_->skeletonTemplate()->articulation(index).restTranslation == translation) {
    return false;
  }
  return pushEdit(
      tr("Move the joint of %1").arg(QString::fromStdString(selected_)),
      [&](const SkeletonTemplate& t) { return withRestTranslation(t, index, translation); });
}

bool TemplatePanel::setRestRotation(double xDegrees, double yDegrees, double zDegrees) {
  const int index = selectedIndex_;
  const Eigen::Quaterniond rotation =
      rotationFromAngles(Eigen::Vector3d(xDegrees, yDegrees, zDegrees) * M_PI / 180.0);
  if (document_ && document_->skeletonTemplate() && index >= 0 &&
      document_->skeletonTemplate()->articulation(index).restRotation.angularDistance(rotation) <
          1e-12) {
    return false;
  }
  return pushEdit(tr("Turn the rest of %1").arg(QString::fromStdString(selected_)),
                  [&](const SkeletonTemplate& t) { return withRestRotation(t, index, rotation); });
}

void TemplatePanel::commitRotation() {
  setRestRotation(rotation_[0]->value(), rotation_[1]->value(), rotation_[2]->value());
}

void TemplatePanel::commitTranslation() {
  setRestTranslation(translation_[0]->value(), translation_[1]->value(), translation_[2]->value());
}

bool TemplatePanel::setSymmetricPartner(const QString& partner) {
  const int index = selectedIndex_;
  const std::string name = partner.toStdString();
  if (document_ && document_->skeletonTemplate() && index >= 0 &&
      document_->skeletonTemplate()->articulation(index).symmetricWith == name) {
    return false;
  }
  const QString text = partner.isEmpty()
                           ? tr("Unpair %1").arg(QString::fromStdString(selected_))
                           : tr("Pair %1 with %2").arg(QString::fromStdString(selected_), partner);
  return pushEdit(text,
                  [&](const SkeletonTemplate& t) { return withSymmetricPartner(t, index, name); });
}

bool TemplatePanel::loadTemplateFile(const QString& path, QString* why) {
  if (!document_) return false;
  try {
    SkeletonTemplate skeleton = loadTemplate(path.toStdString());
    document_->undoStack()->push(new TemplateEditCommand(
        document_, std::move(skeleton), tr("Load template %1").arg(QFileInfo(path).fileName())));
    return true;
  } catch (const std::exception& error) {
    if (why) *why = QString::fromLocal8Bit(error.what());
    return false;
  }
}

bool TemplatePanel::saveTemplateFile(const QString& path, QString* why) const {
  if (!document_ || !document_->skeletonTemplate()) {
    if (why) *why = tr("There is no template to save.");
    return false;
  }
  try {
    writeFileAtomically(path.toStdString(), templateToJson(*document_->skeletonTemplate()));
    return true;
  } catch (const std::exception& error) {
    if (why) *why = QString::fromLocal8Bit(error.what());
    return false;
  }
}

void TemplatePanel::chooseAndLoad() {
  const QString path = QFileDialog::getOpenFileName(
      this, tr("Load Template"), QString(), tr("SkelFit templates (*.json);;All files (*)"));
  if (path.isEmpty()) return;
  QString why;
  emit message(loadTemplateFile(path, &why) ? tr("Template %1 loaded").arg(path) : why);
}

void TemplatePanel::chooseAndSave() {
  QString path = QFileDialog::getSaveFileName(this, tr("Save Template"), QString(),
                                              tr("SkelFit templates (*.json)"));
  if (path.isEmpty()) return;
  if (QFileInfo(path).suffix().isEmpty()) path += QStringLiteral(".json");
  QString why;
  emit message(saveTemplateFile(path, &why) ? tr("Template saved to %1").arg(path) : why);
}

}  // namespace skelfit::app
