#include "skelfit/app/panels/PartitionPanel.h"

#include <QCheckBox>
#include <QComboBox>
#include <QCoreApplication>
#include <QDoubleSpinBox>
#include <QElapsedTimer>
#include <QFormLayout>
#include <QFutureWatcher>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QLabel>
#include <QPushButton>
#include <QSignalBlocker>
#include <QSlider>
#include <QSpinBox>
#include <QStyledItemDelegate>
#include <QTreeView>
#include <QUndoStack>
#include <QVBoxLayout>
#include <QtConcurrent/QtConcurrentRun>
#include <algorithm>
#include <cmath>

#include "skelfit/app/document/Document.h"
#include "skelfit/app/document/DocumentCommands.h"
#include "skelfit/app/document/PartitionEditing.h"
#include "skelfit/app/models/RigidSetModel.h"
#include "skelfit/app/view/SceneView.h"
#include "skelfit/app/view/ViewSupport.h"

namespace skelfit::app {

namespace {

// A combo box of the segments a set can be associated with: none, then the template's
// articulations (or, without a template, the marker set's segments).
class SegmentDelegate : public QStyledItemDelegate {
 public:
  SegmentDelegate(Document* document, QObject* parent)
      : QStyledItemDelegate(parent), document_(document) {}

  QWidget* createEditor(QWidget* parent, const QStyleOptionViewItem&,
                        const QModelIndex&) const override {
    auto* combo = new QComboBox(parent);
    combo->addItem(QString());
    if (document_->skeletonTemplate()) {
      for (const Articulation& a : document_->skeletonTemplate()->articulations()) {
        combo->addItem(QString::fromStdString(a.name));
      }
    } else if (document_->markerSet()) {
      for (const MarkerSetEntry& entry : document_->markerSet()->entries()) {
        const QString name = QString::fromStdString(entry.segment);
        if (combo->findText(name) < 0) combo->addItem(name);
      }
    }
    return combo;
  }
  void setEditorData(QWidget* editor, const QModelIndex& index) const override {
    auto* combo = static_cast<QComboBox*>(editor);
    combo->setCurrentIndex(std::max(0, combo->findText(index.data(Qt::EditRole).toString())));
  }
  void setModelData(QWidget* editor, QAbstractItemModel* model,
                    const QModelIndex& index) const override {
    model->setData(index, static_cast<QComboBox*>(editor)->currentText(), Qt::EditRole);
  }

 private:
  Document* document_;
};

const MarkerSet* markerSetOf(const Document& document) {
  return document.markerSet() ? &*document.markerSet() : nullptr;
}

const SkeletonTemplate* templateOf(const Document& document) {
  return document.skeletonTemplate() ? &*document.skeletonTemplate() : nullptr;
}

std::shared_ptr<const SpreadMatrix> spreadsOf(std::shared_ptr<const MarkerTrial> trial) {
  return std::make_shared<const SpreadMatrix>(computeSpreadMatrix(*trial));
}

}  // namespace

PartitionPanel::PartitionPanel(QWidget* parent)
    : QWidget(parent),
      model_(new RigidSetModel(this)),
      slider_(new QSlider(Qt::Horizontal, this)),
      thresholdBox_(new QDoubleSpinBox(this)),
      robust_(new QCheckBox(tr("Robust spreads (1st-99th percentile)"), this)),
      expectedMode_(new QCheckBox(tr("Expected number of sets:"), this)),
      expectedCount_(new QSpinBox(this)),
      colourBySet_(new QCheckBox(tr("Colour markers by rigid set"), this)),
      status_(new QLabel(this)),
      view_(new QTreeView(this)),
      moveTarget_(new QComboBox(this)),
      moveButton_(new QPushButton(tr("Move to"), this)),
      watcher_(new QFutureWatcher<std::shared_ptr<const SpreadMatrix>>(this)) {
  slider_->setRange(0, kSliderSteps);
  slider_->setToolTip(tr("Threshold \u03b8 on the pair spreads (log scale)"));
  thresholdBox_->setRange(kMinimumThreshold, kMaximumThreshold);
  thresholdBox_->setDecimals(2);
  thresholdBox_->setSuffix(tr(" mm"));
  thresholdBox_->setKeyboardTracking(false);
  expectedCount_->setRange(1, 999);
  expectedCount_->setValue(17);
  status_->setWordWrap(true);

  auto* layout = new QVBoxLayout(this);
  layout->setContentsMargins(4, 4, 4, 4);
  auto* thetaRow = new QHBoxLayout;
  thetaRow->addWidget(new QLabel(tr("\u03b8"), this));
  thetaRow->addWidget(slider_, 1);
  thetaRow->addWidget(thresholdBox_);
  layout->addLayout(thetaRow);
  auto* expectedRow = new QHBoxLayout;
  expectedRow->addWidget(expectedMode_);
  expectedRow->addWidget(expectedCount_);
  expectedRow->addStretch(1);
  layout->addLayout(expectedRow);
  layout->addWidget(robust_);
  layout->addWidget(colourBySet_);
  layout->addWidget(status_);
  layout->addWidget(view_, 1);
  auto* moveRow = new QHBoxLayout;
  moveRow->addWidget(moveButton_);
  moveRow->addWidget(moveTarget_, 1);
  layout->addLayout(moveRow);

  view_->setModel(model_);
  enableDragMoves(view_);
  // An edit resets the model: the sets that were open stay open. A set is known again by its
  // markers: it opens when more than half of them were in one open set (so moving a marker out
  // of an open set keeps it open, and a marker shared with an open set does not open another).
  connect(model_, &QAbstractItemModel::modelAboutToBeReset, this, [this] {
    expandedSets_.clear();
    if (!document_) return;
    const auto& sets = document_->partition().sets;
    for (int s = 0; s < model_->rowCount() && s < static_cast<int>(sets.size()); ++s) {
      if (!view_->isExpanded(model_->index(s, 0))) continue;
      const auto& labels = sets[static_cast<size_t>(s)].labels;
      expandedSets_.emplace_back(labels.begin(), labels.end());
    }
  });
  connect(model_, &QAbstractItemModel::modelReset, this, [this] {
    if (!document_ || expandedSets_.empty()) return;
    const auto& sets = document_->partition().sets;
    for (int s = 0; s < model_->rowCount() && s < static_cast<int>(sets.size()); ++s) {
      const auto& labels = sets[static_cast<size_t>(s)].labels;
      for (const std::set<std::string>& open : expandedSets_) {
        const auto shared = std::count_if(labels.begin(), labels.end(),
                                          [&](const std::string& l) { return open.count(l) > 0; });
        if (2 * shared > static_cast<long>(labels.size())) {
          view_->expand(model_->index(s, 0));
          break;
        }
      }
    }
  });
  view_->setEditTriggers(QAbstractItemView::DoubleClicked | QAbstractItemView::SelectedClicked |
                         QAbstractItemView::EditKeyPressed);
  view_->header()->setSectionResizeMode(RigidSetModel::kNotesColumn, QHeaderView::Stretch);

  connect(slider_, &QSlider::sliderPressed, this, [this] { ++gesture_; });
  connect(slider_, &QSlider::valueChanged, this, [this](int position) {
    if (gesture_ == 0) ++gesture_;
    applyThreshold(sliderThreshold(position), gesture_);
  });
  connect(thresholdBox_, qOverload<double>(&QDoubleSpinBox::valueChanged), this,
          [this](double threshold) { applyThreshold(threshold); });
  connect(robust_, &QCheckBox::toggled, this, &PartitionPanel::applyRobustSpread);
  connect(expectedMode_, &QCheckBox::toggled, this,
          [this](bool on) { applyExpectedSetCount(on ? expectedCount_->value() : 0); });
  connect(expectedCount_, qOverload<int>(&QSpinBox::valueChanged), this, [this](int count) {
    if (expectedMode_->isChecked()) applyExpectedSetCount(count);
  });
  connect(colourBySet_, &QCheckBox::toggled, this, [this](bool on) {
    if (sceneView_) {
      sceneView_->setMarkerColouring(on ? MarkerColouring::kByRigidSet
                                        : MarkerColouring::kBySegment);
    }
  });
  connect(view_->selectionModel(), &QItemSelectionModel::currentChanged, this,
          [this](const QModelIndex& current) {
            updateMoveTargets();
            const int marker = current.data(RigidSetModel::kMarkerIndexRole).toInt();
            if (document_ && current.isValid() && current.parent().isValid() && marker >= 0) {
              document_->setSelectedMarker(marker);
            }
          });
  connect(moveButton_, &QPushButton::clicked, this, &PartitionPanel::moveSelectedMarker);
  connect(watcher_, &QFutureWatcher<std::shared_ptr<const SpreadMatrix>>::finished, this,
          &PartitionPanel::onSpreadsComputed);
  updateControls();
}

PartitionPanel::~PartitionPanel() { watcher_->waitForFinished(); }

void PartitionPanel::setDocument(Document* document) {
  if (document_) disconnect(document_, nullptr, this, nullptr);
  document_ = document;
  model_->setDocument(document);
  view_->setItemDelegateForColumn(RigidSetModel::kSegmentColumn,
                                  new SegmentDelegate(document, view_));
  if (document_) {
    connect(document_, &Document::trialChanged, this, &PartitionPanel::onTrialChanged);
    connect(document_, &Document::partitionChanged, this, &PartitionPanel::updateControls);
  }
  onTrialChanged();
}

void PartitionPanel::setSceneView(SceneView* view) { sceneView_ = view; }

int PartitionPanel::sliderPosition(double threshold) {
  const double t =
      std::log(std::clamp(threshold, kMinimumThreshold, kMaximumThreshold) / kMinimumThreshold) /
      std::log(kMaximumThreshold / kMinimumThreshold);
  return static_cast<int>(std::lround(t * kSliderSteps));
}

double PartitionPanel::sliderThreshold(int position) {
  const double t = std::clamp(position, 0, kSliderSteps) / static_cast<double>(kSliderSteps);
  return kMinimumThreshold * std::pow(kMaximumThreshold / kMinimumThreshold, t);
}

void PartitionPanel::onTrialChanged() {
  spreads_.reset();
  const std::shared_ptr<const MarkerTrial> trial = document_ ? document_->trial() : nullptr;
  // A job still running for the previous trial is followed by one for this trial when it ends.
  if (trial && !watcher_->isRunning()) {
    jobTrial_ = trial;
    watcher_->setFuture(QtConcurrent::run(spreadsOf, trial));
  }
  updateControls();
}

void PartitionPanel::onSpreadsComputed() {
  const std::shared_ptr<const MarkerTrial> current = document_ ? document_->trial() : nullptr;
  if (!current || spreads_) return;
  if (jobTrial_ != current) {
    jobTrial_ = current;
    watcher_->setFuture(QtConcurrent::run(spreadsOf, current));
    return;
  }
  std::shared_ptr<const SpreadMatrix> spreads = watcher_->result();
  spreads_ = std::move(spreads);
  if (document_->partition().sets.empty()) {
    const PartitionRecord& record = document_->partition();
    const MarkerSet* markerSet = markerSetOf(*document_);
    const SkeletonTemplate* skeleton = templateOf(*document_);
    const PartitionResult result =
        record.expectedSetCount > 0
            ? searchThreshold(*spreads_, record.expectedSetCount, record.robustSpread)
            : partitionMarkers(*spreads_, record.threshold, record.robustSpread);
    document_->setPartition(partitionRecord(*current, result, record.robustSpread,
                                            record.expectedSetCount, markerSet, skeleton));
  }
  updateControls();
  emit spreadsReady();
}

void PartitionPanel::waitForSpreads() {
  while (document_ && document_->hasTrial() && !spreads_) {
    watcher_->waitForFinished();
    QCoreApplication::processEvents(QEventLoop::AllEvents, 50);
  }
}

bool PartitionPanel::store(PartitionRecord record, const QString& text, int gesture) {
  document_->undoStack()->push(
      new PartitionEditCommand(document_, std::move(record), text, gesture));
  return true;
}

bool PartitionPanel::applyThreshold(double threshold, int gesture) {
  if (!document_ || !spreads_ || !(threshold > 0.0) || !std::isfinite(threshold)) return false;
  const PartitionRecord& current = document_->partition();
  if (threshold == current.threshold && current.expectedSetCount == 0 && !current.sets.empty()) {
    return false;
  }
  QElapsedTimer timer;
  timer.start();
  PartitionRecord record =
      recomputePartition(*document_->trial(), *spreads_, threshold, current.robustSpread,
                         document_->markerSet() ? &*document_->markerSet() : nullptr,
                         document_->skeletonTemplate() ? &*document_->skeletonTemplate() : nullptr);
  lastMilliseconds_ = static_cast<double>(timer.nsecsElapsed()) * 1e-6;
  return store(std::move(record), tr("Set \u03b8 to %1 mm").arg(threshold, 0, 'f', 2), gesture);
}

bool PartitionPanel::applyExpectedSetCount(int count) {
  if (!document_ || !spreads_ || count < 0) return false;
  const PartitionRecord& current = document_->partition();
  if (count == 0) {
    if (current.expectedSetCount == 0) return false;
    PartitionRecord record = current;
    record.expectedSetCount = 0;
    return store(std::move(record), tr("Choose \u03b8 by hand"), 0);
  }
  QElapsedTimer timer;
  timer.start();
  const PartitionResult result = searchThreshold(*spreads_, count, current.robustSpread);
  PartitionRecord record =
      partitionRecord(*document_->trial(), result, current.robustSpread, count,
                      document_->markerSet() ? &*document_->markerSet() : nullptr,
                      document_->skeletonTemplate() ? &*document_->skeletonTemplate() : nullptr);
  lastMilliseconds_ = static_cast<double>(timer.nsecsElapsed()) * 1e-6;
  return store(std::move(record), tr("Search \u03b8 for %n set(s)", nullptr, count), 0);
}

bool PartitionPanel::applyRobustSpread(bool robust) {
  if (!document_ || !spreads_) return false;
  const PartitionRecord& current = document_->partition();
  if (robust == current.robustSpread) return false;
  const MarkerSet* markerSet = markerSetOf(*document_);
  const SkeletonTemplate* skeleton = templateOf(*document_);
  const PartitionResult result = current.expectedSetCount > 0
                                     ? searchThreshold(*spreads_, current.expectedSetCount, robust)
                                     : partitionMarkers(*spreads_, current.threshold, robust);
  return store(partitionRecord(*document_->trial(), result, robust, current.expectedSetCount,
                               markerSet, skeleton),
               robust ? tr("Use robust spreads") : tr("Use max-min spreads"), 0);
}

void PartitionPanel::updateControls() {
  const bool ready = document_ && document_->hasTrial() && spreads_;
  for (QWidget* control : std::initializer_list<QWidget*>{slider_, thresholdBox_, robust_,
                                                          expectedMode_, expectedCount_}) {
    control->setEnabled(ready);
  }
  if (!document_ || !document_->hasTrial()) {
    status_->setText(tr("Open a trial to partition its markers."));
    updateMoveTargets();
    return;
  }
  const PartitionRecord& record = document_->partition();
  {
    const QSignalBlocker blockSlider(slider_);
    const QSignalBlocker blockBox(thresholdBox_);
    const QSignalBlocker blockRobust(robust_);
    const QSignalBlocker blockMode(expectedMode_);
    const QSignalBlocker blockCount(expectedCount_);
    slider_->setValue(sliderPosition(record.threshold));
    thresholdBox_->setValue(record.threshold);
    robust_->setChecked(record.robustSpread);
    expectedMode_->setChecked(record.expectedSetCount > 0);
    if (record.expectedSetCount > 0) expectedCount_->setValue(record.expectedSetCount);
  }
  slider_->setEnabled(ready && record.expectedSetCount == 0);
  thresholdBox_->setEnabled(ready && record.expectedSetCount == 0);
  if (!spreads_) {
    status_->setText(tr("Computing the pair spreads\u2026"));
  } else {
    int shared = 0;
    int conflicted = 0;
    for (int m = 0; m < document_->trial()->markerCount(); ++m) {
      shared += document_->rigidSetsOfMarker(m).size() > 1 ? 1 : 0;
    }
    for (int s = 0; s < model_->rowCount(); ++s) {
      conflicted +=
          model_->index(s, 0).data(RigidSetModel::kConflictRole).toStringList().isEmpty() ? 0 : 1;
    }
    status_->setText(tr("%1 sets at \u03b8 = %2 mm; %3 markers in several sets; %4 sets with "
                        "conflicts (recomputed in %5 ms)")
                         .arg(record.sets.size())
                         .arg(record.threshold, 0, 'f', 2)
                         .arg(shared)
                         .arg(conflicted)
                         .arg(lastMilliseconds_, 0, 'f', 3));
  }
  updateMoveTargets();
}

void PartitionPanel::updateMoveTargets() {
  moveTarget_->clear();
  const QModelIndex current = view_->selectionModel()->currentIndex();
  const bool marker = current.isValid() && current.parent().isValid();
  if (marker && document_) {
    const int from = current.data(RigidSetModel::kSetIndexRole).toInt();
    for (int s = 0; s < static_cast<int>(document_->partition().sets.size()); ++s) {
      if (s == from) continue;
      const std::string& segment = document_->partition().sets[static_cast<size_t>(s)].segment;
      moveTarget_->addItem(segment.empty() ? tr("Set %1 (no segment)").arg(s + 1)
                                           : tr("Set %1 \u2014 %2")
                                                 .arg(s + 1)
                                                 .arg(QString::fromStdString(segment)),
                           s);
    }
  }
  moveTarget_->setEnabled(marker && moveTarget_->count() > 0);
  moveButton_->setEnabled(marker && moveTarget_->count() > 0);
}

void PartitionPanel::moveSelectedMarker() {
  const QModelIndex current = view_->selectionModel()->currentIndex();
  if (!current.isValid() || !current.parent().isValid() || moveTarget_->currentIndex() < 0) return;
  const int from = current.data(RigidSetModel::kSetIndexRole).toInt();
  // The label as the partition records it (the list may show it without its subject prefix).
  const auto& sets = document_->partition().sets;
  if (from < 0 || from >= static_cast<int>(sets.size()) ||
      current.row() >= static_cast<int>(sets[static_cast<size_t>(from)].labels.size())) {
    return;
  }
  const std::string label =
      sets[static_cast<size_t>(from)].labels[static_cast<size_t>(current.row())];
  model_->moveMarker(label, from, moveTarget_->currentData().toInt());
}

}  // namespace skelfit::app
