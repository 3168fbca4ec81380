#pragma once
// A table of the trial's markers: label, segment, how much of the trial each one is seen, and
// its attachment weight and noisy flag; the segment, weight and flag are edited here (as manual
// associations, each edit undoable).

#include <QAbstractTableModel>
#include <QStringList>
#include <vector>

namespace skelfit::app {

class Document;

/// One row per trial marker (row = trial marker index), following the Document.
///
/// Columns: label (with the marker's colour as decoration; without its subject prefix when
/// LabelDisplay says so), segment (editable: a segment of the template, or "" to detach), seen
/// share (percent), weight (editable, >= 0), noisy (checkable). Every edit is one
/// AssociationsEditCommand on the document's undo stack: what the list shows is what the next
/// fit's manual associations say. A marker only the last fit's rigid sets put on a segment shows
/// that segment in italics, "(rigid set)".
class MarkerListModel : public QAbstractTableModel {
  Q_OBJECT

 public:
  enum Column {
    kLabelColumn = 0,
    kSegmentColumn,
    kSeenColumn,
    kWeightColumn,
    kNoisyColumn,
    kColumnCount
  };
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
  Qt::ItemFlags flags(const QModelIndex& index) const override;
  /// Segment (a name, or "" to detach), weight or noisy flag (Qt::CheckStateRole) of one marker.
  bool setData(const QModelIndex& index, const QVariant& value, int role = Qt::EditRole) override;

  /// The segments a marker can be put on: the template's articulations, else the marker set's
  /// segments in order of first appearance.
  QStringList segmentChoices() const;
  /// The segment the next fit puts a marker on through its rigid sets (neither the marker set nor
  /// a manual association assigns it; the list shows it as "LeftArm (rigid set)"), or "" (see
  /// Document::segmentByRigidSetOfMarker).
  QString segmentByRigidSet(int marker) const;
  /// Puts several markers on a segment ("" detaches them) as one undoable edit. False (nothing
  /// changed) for an unknown segment or when nothing would change.
  bool assignSegment(const std::vector<int>& markers, const QString& segment);

 signals:
  /// What an edit did ("LWRA, LWRB on LeftHand"), for the status bar.
  void message(const QString& text);

 private:
  void reset();
  void onFrameChanged();

  Document* document_ = nullptr;
  std::vector<double> seenFraction_;
};

}  // namespace skelfit::app
