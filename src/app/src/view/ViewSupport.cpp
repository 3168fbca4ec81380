#include "skelfit/app/view/ViewSupport.h"

#include <QAbstractItemView>
#include <QItemSelectionModel>

namespace skelfit::app {

void enableDragMoves(QAbstractItemView* view) {
  view->setDragEnabled(true);
  view->setAcceptDrops(true);
  view->setDropIndicatorShown(true);
  view->setDragDropMode(QAbstractItemView::DragDrop);
  view->setDefaultDropAction(Qt::MoveAction);
}

void showCurrentRow(QAbstractItemView* view, const QModelIndex& index) {
  if (!index.isValid()) {
    view->selectionModel()->clear();
    return;
  }
  view->selectionModel()->setCurrentIndex(
      index, QItemSelectionModel::ClearAndSelect | QItemSelectionModel::Rows);
  view->scrollTo(index);
}

}  // namespace skelfit::app
