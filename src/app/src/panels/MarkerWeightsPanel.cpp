#include "skelfit/app/panels/MarkerWeightsPanel.h"

#include <QHeaderView>
#include <QTableView>
#include <QVBoxLayout>

#include "skelfit/app/document/Document.h"
#include "skelfit/app/models/MarkerWeightsModel.h"
#include "skelfit/app/view/ViewSupport.h"

namespace skelfit::app {

MarkerWeightsPanel::MarkerWeightsPanel(QWidget* parent)
    : QWidget(parent), model_(new MarkerWeightsModel(this)), view_(new QTableView(this)) {
  auto* layout = new QVBoxLayout(this);
  layout->setContentsMargins(2, 2, 2, 2);
  layout->addWidget(view_);
  view_->setModel(model_);
  view_->setSelectionBehavior(QAbstractItemView::SelectRows);
  view_->setSelectionMode(QAbstractItemView::SingleSelection);
  view_->verticalHeader()->hide();
  view_->horizontalHeader()->setSectionResizeMode(MarkerWeightsModel::kLabelColumn,
                                                  QHeaderView::Stretch);
  view_->setEditTriggers(QAbstractItemView::DoubleClicked | QAbstractItemView::EditKeyPressed |
                         QAbstractItemView::AnyKeyPressed);
  connect(model_, &MarkerWeightsModel::editRefused, this, &MarkerWeightsPanel::message);
  connect(view_->selectionModel(), &QItemSelectionModel::currentRowChanged, this,
          [this](const QModelIndex& current) {
            if (document_) document_->setSelectedMarker(current.isValid() ? current.row() : -1);
          });
}

MarkerWeightsPanel::~MarkerWeightsPanel() = default;

void MarkerWeightsPanel::setDocument(Document* document) {
  if (document_) disconnect(document_, nullptr, this, nullptr);
  document_ = document;
  model_->setDocument(document);
  if (document_) {
    connect(document_, &Document::selectedMarkerChanged, this,
            &MarkerWeightsPanel::followSelection);
  }
}

void MarkerWeightsPanel::followSelection(int marker) {
  const QModelIndex current = view_->selectionModel()->currentIndex();
  if (current.isValid() && current.row() == marker) return;
  showCurrentRow(view_, model_->index(marker, MarkerWeightsModel::kWeightColumn));
}

}  // namespace skelfit::app
