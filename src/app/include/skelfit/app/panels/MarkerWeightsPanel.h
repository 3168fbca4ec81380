#pragma once
// The marker weights dock: attachment weights and noisy flags of the trial's markers.

#include <QWidget>

class QTableView;

namespace skelfit::app {

class Document;
class MarkerWeightsModel;

/// A table of the markers' weights and noisy flags (MarkerWeightsModel), whose current row
/// follows the document's selected marker both ways (a marker picked in the 3D view is shown
/// here; a row chosen here selects the marker in the view).
class MarkerWeightsPanel : public QWidget {
  Q_OBJECT

 public:
  explicit MarkerWeightsPanel(QWidget* parent = nullptr);
  ~MarkerWeightsPanel() override;

  void setDocument(Document* document);
  MarkerWeightsModel* model() const { return model_; }
  QTableView* view() const { return view_; }

 signals:
  /// Something to tell the user (a refused edit), for the status bar.
  void message(const QString& text);

 private:
  void followSelection(int marker);

  Document* document_ = nullptr;
  MarkerWeightsModel* model_ = nullptr;
  QTableView* view_ = nullptr;
};

}  // namespace skelfit::app
