#pragma once
// A table of the trial's markers: label, segment, and how much of the trial each one is seen.

#include <QAbstractTableModel>
#include <vector>

namespace skelfit::app {

class Document;

/// One row per trial marker (row = trial marker index), following the Document.
///
/// Columns: label (with the marker's colour as decoration), segment, seen share (percent).
class MarkerListModel : public QAbstractTableModel {
  Q_OBJECT

 public:
  enum Column { kLabelColumn = 0, kSegmentColumn, kSeenColumn, kColumnCount };
  enum Role {
    /// Trial marker index (int).
    kMarkerIndexRole = Qt::UserRole + 1,
    /// Share of frames the marker is seen in, 0..1 (double).
    kSeenFractionRole,
    /// True when the marker is seen in the document's current frame (bool).
    kSeenNowRole,
  };

  explicit MarkerListModel(QObject* parent = nullptr);
  ~MarkerListModel() override;

  /// The document to list (not owned; may be null).
  void setDocument(Document* document);

  int rowCount(const QModelIndex& parent = {}) const override;
  int columnCount(const QModelIndex& parent = {}) const override;
  QVariant data(const QModelIndex& index, int role = Qt::DisplayRole) const override;
  QVariant headerData(int section, Qt::Orientation orientation,
                      int role = Qt::DisplayRole) const override;

 private:
  void reset();
  void onFrameChanged();

  Document* document_ = nullptr;
  std::vector<double> seenFraction_;
};

}  // namespace skelfit::app
