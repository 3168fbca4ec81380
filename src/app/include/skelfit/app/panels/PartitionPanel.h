#pragma once
// The partition dock (paper section 3.1, Fig. 3-5): the threshold theta and the rigid sets it
// gives, live.

#include <QWidget>
#include <set>
#include <string>
#include <vector>
#include <memory>

class QCheckBox;
class QComboBox;
class QDoubleSpinBox;
class QLabel;
class QPushButton;
class QSlider;
class QSpinBox;
class QTreeView;
template <typename T>
class QFutureWatcher;

namespace skelfit {
class SpreadMatrix;
class MarkerTrial;
struct PartitionRecord;
}  // namespace skelfit

namespace skelfit::app {

class Document;
class RigidSetModel;
class SceneView;

/// Controls of the partition and the list of its sets (RigidSetModel).
///
/// The pair spreads of a trial are computed once, on a worker thread, when the trial changes;
/// after that every move of the theta slider recomputes the maximal sets on the GUI thread
/// (cliques only) and stores them in the document through a PartitionEditCommand (one command per
/// drag). "Expected sets" searches the threshold that gives that many sets instead. A marker
/// selected in the list can be moved to another set; a set's segment is chosen in its Segment
/// cell (a combo box). With a scene view, "Colour by set" colours the markers by rigid set.
///
/// A trial opened without a partition gets the sets of the record's threshold as soon as its
/// spreads are known (not an edit: it is not undoable and does not mark the document modified).
class PartitionPanel : public QWidget {
  Q_OBJECT

 public:
  /// Slider range: theta from kMinimumThreshold to kMaximumThreshold mm, in log scale.
  static constexpr double kMinimumThreshold = 0.5;
  static constexpr double kMaximumThreshold = 200.0;
  static constexpr int kSliderSteps = 1000;

  explicit PartitionPanel(QWidget* parent = nullptr);
  ~PartitionPanel() override;

  void setDocument(Document* document);
  /// The view whose marker colouring the "Colour by set" box switches (not owned; may be null).
  void setSceneView(SceneView* view);

  /// True once the spreads of the open trial are known.
  bool hasSpreads() const { return spreads_ != nullptr; }
  /// Blocks until the spreads of the open trial are computed (and applied).
  void waitForSpreads();

  /// What moving the slider to `threshold` (mm) does: recomputes the sets and stores them, as
  /// part of the drag `gesture` (0: a command of its own). False without spreads.
  bool applyThreshold(double threshold, int gesture = 0);
  /// Searches the threshold giving `count` sets and stores its sets; 0 leaves the mode.
  bool applyExpectedSetCount(int count);
  /// Switches between robust and max-min spreads, recomputing the sets.
  bool applyRobustSpread(bool robust);

  /// Slider position of a threshold and back.
  static int sliderPosition(double threshold);
  static double sliderThreshold(int position);

  RigidSetModel* model() const { return model_; }
  QTreeView* view() const { return view_; }
  /// The "Move to" choice: the other sets, each with its segment.
  QComboBox* moveTargetCombo() const { return moveTarget_; }
  QSlider* thresholdSlider() const { return slider_; }
  QCheckBox* colourBySetBox() const { return colourBySet_; }
  /// Milliseconds the last recomputation of the sets took.
  double lastRecomputeMilliseconds() const { return lastMilliseconds_; }

 signals:
  void message(const QString& text);
  /// The spreads of the open trial are known.
  void spreadsReady();

 private:
  void onTrialChanged();
  void onSpreadsComputed();
  void updateControls();
  void updateMoveTargets();
  void moveSelectedMarker();
  bool store(PartitionRecord record, const QString& text, int gesture);

  Document* document_ = nullptr;
  SceneView* sceneView_ = nullptr;
  RigidSetModel* model_ = nullptr;
  QSlider* slider_ = nullptr;
  QDoubleSpinBox* thresholdBox_ = nullptr;
  QCheckBox* robust_ = nullptr;
  QCheckBox* expectedMode_ = nullptr;
  QSpinBox* expectedCount_ = nullptr;
  QCheckBox* colourBySet_ = nullptr;
  QLabel* status_ = nullptr;
  QTreeView* view_ = nullptr;
  QComboBox* moveTarget_ = nullptr;
  QPushButton* moveButton_ = nullptr;

  QFutureWatcher<std::shared_ptr<const SpreadMatrix>>* watcher_ = nullptr;
  std::shared_ptr<const SpreadMatrix> spreads_;
  std::shared_ptr<const MarkerTrial> jobTrial_;  // the trial of the last spreads job started
  int gesture_ = 0;
  double lastMilliseconds_ = 0.0;
  std::vector<std::set<std::string>> expandedSets_;  // the sets open before a reset
};

}  // namespace skelfit::app
