#pragma once
// The plots panel: the residual per frame, a joint's DOF angles over time, or the distance
// between two markers over time (with its minimum and maximum), drawn as VTK charts and linked
// to the timeline: a cursor follows the current frame and a click on the plot moves to a frame.

#include <QString>
#include <QWidget>
#include <memory>
#include <vector>

class QComboBox;
class QLabel;

namespace skelfit::app {

class Document;

/// What the panel plots.
enum class PlotKind {
  kResidual,        ///< frameResiduals() of the document's fit, mm
  kJointAngles,     ///< dofSeries() of a chosen joint, degrees
  kMarkerDistance,  ///< markerDistances() of a chosen pair, mm, with its minimum and maximum
  kMarkerTrajectory,  ///< X, Y and Z of the selected marker over time, mm (gaps: no value)
};

/// The series on the chart, in the units shown.
struct PlotData {
  QString title;
  QString yLabel;
  /// Trial frame numbers (the first frame's number plus the frame index), one per sample.
  std::vector<double> frames;
  /// One line per series, each with one value per frame (NaN: no value, a gap in the line).
  std::vector<QString> names;
  std::vector<std::vector<double>> values;
  /// Smallest and largest finite value over all series (NaN when there is none).
  double minimum = 0.0;
  double maximum = 0.0;
};

/// A view over a Document. The chart is a vtkChartXY in a vtkContextView drawn by a
/// QVTKOpenGLNativeWidget, like the 3D view.
class PlotsPanel : public QWidget {
  Q_OBJECT

 public:
  explicit PlotsPanel(QWidget* parent = nullptr);
  ~PlotsPanel() override;

  /// The document to plot (not owned; may be null).
  void setDocument(Document* document);

  void setKind(PlotKind kind);
  PlotKind kind() const;
  /// The joint whose DOFs are plotted (articulation index of the fitted skeleton).
  void setJoint(int articulation);
  int joint() const;
  /// The two trial markers whose distance is plotted.
  void setMarkerPair(int first, int second);

  /// The data on the chart now.
  const PlotData& data() const { return data_; }
  /// The frame index (0-based) the cursor stands at.
  int cursorFrame() const { return cursorFrame_; }

  /// The frame index under a horizontal position in renderWidget() (logical pixels), clamped to
  /// the trial; -1 without data. Valid once the chart has been drawn.
  int frameAtWidgetX(double x) const;
  /// Where a frame index appears horizontally in renderWidget() (logical pixels).
  double widgetXOfFrame(int frame) const;

  /// Draws the chart now.
  void renderNow();
  /// The widget VTK draws into.
  QWidget* renderWidget() const;
  /// Number of lines on the chart (series, the cursor and the minimum and maximum lines).
  int chartPlotCount() const;

 protected:
  bool eventFilter(QObject* watched, QEvent* event) override;

 private:
  void updateChoices();
  void updateData();
  void updateChart();
  void updateCursor();
  void scheduleRender();

  struct Impl;
  std::unique_ptr<Impl> impl_;
  Document* document_ = nullptr;
  QComboBox* kindCombo_ = nullptr;
  QComboBox* jointCombo_ = nullptr;
  QComboBox* firstMarkerCombo_ = nullptr;
  QComboBox* secondMarkerCombo_ = nullptr;
  QLabel* readout_ = nullptr;
  PlotData data_;
  int cursorFrame_ = 0;
};

}  // namespace skelfit::app
