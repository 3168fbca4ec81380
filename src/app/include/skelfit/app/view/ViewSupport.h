#pragma once
// Small helpers shared by the studio's item views.

class QAbstractItemView;
class QModelIndex;

namespace skelfit::app {

/// Lets a view's items be dragged onto its other items as moves (the model decides what a drop
/// means and refuses the ones it cannot take).
void enableDragMoves(QAbstractItemView* view);

/// Makes `index` the view's current item with its row selected, and scrolls to it; an invalid
/// index clears the selection.
void showCurrentRow(QAbstractItemView* view, const QModelIndex& index);

}  // namespace skelfit::app
