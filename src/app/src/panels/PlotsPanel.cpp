#include "skelfit/app/panels/PlotsPanel.h"

#include <QVTKOpenGLNativeWidget.h>
#include <vtkAxis.h>
#include <vtkBrush.h>
#include <vtkChartLegend.h>
#include <vtkChartXY.h>
#include <vtkContextScene.h>
#include <vtkContextView.h>
#include <vtkDoubleArray.h>
#include <vtkGenericOpenGLRenderWindow.h>
#include <vtkNew.h>
#include <vtkPen.h>
#include <vtkPlot.h>
#include <vtkRenderer.h>
#include <vtkSmartPointer.h>
#include <vtkTable.h>
#include <vtkTextProperty.h>

#include <QComboBox>
#include <QEvent>
#include <QHBoxLayout>
#include <QLabel>
#include <QVBoxLayout>
#include <algorithm>
#include <cmath>
#include <limits>

#include "detail/ViewSupport.h"
#include "skelfit/app/document/Document.h"
#include "skelfit/app/jobs/FitSolution.h"
#include "skelfit/app/view/LabelDisplay.h"
#include "skelfit/viz/Color.h"

namespace skelfit::app {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kDegreesPerRadian = 180.0 / 3.14159265358979323846;
// A click moves to a frame only if the mouse moved less than this (pixels); more is a pan.
constexpr int kClickSlop = 4;

vtkSmartPointer<vtkDoubleArray> column(const char* name, const std::vector<double>& values) {
  vtkNew<vtkDoubleArray> array;
  array->SetName(name);
  array->SetNumberOfValues(static_cast<vtkIdType>(values.size()));
  for (size_t i = 0; i < values.size(); ++i) array->SetValue(static_cast<vtkIdType>(i), values[i]);
  return array;
}

}  // namespace

struct PlotsPanel::Impl {
  QVTKOpenGLNativeWidget* widget = nullptr;
  vtkNew<vtkGenericOpenGLRenderWindow> window;
  vtkNew<vtkContextView> view;
  vtkNew<vtkChartXY> chart;
  vtkNew<vtkTable> table;
  vtkNew<vtkTable> cursorTable;
  detail::ClickTracker clicks{kClickSlop};
  std::unique_ptr<detail::RenderScheduler> render;
};

PlotsPanel::PlotsPanel(QWidget* parent) : QWidget(parent), impl_(std::make_unique<Impl>()) {
  auto* layout = new QVBoxLayout(this);
  auto* controls = new QHBoxLayout;
  kindCombo_ = new QComboBox(this);
  kindCombo_->setObjectName("plotKindCombo");
  kindCombo_->addItem(tr("Residual per frame"), static_cast<int>(PlotKind::kResidual));
  kindCombo_->addItem(tr("Joint angles"), static_cast<int>(PlotKind::kJointAngles));
  kindCombo_->addItem(tr("Marker distance"), static_cast<int>(PlotKind::kMarkerDistance));
  kindCombo_->addItem(tr("Selected marker X/Y/Z"), static_cast<int>(PlotKind::kMarkerTrajectory));
  jointCombo_ = new QComboBox(this);
  jointCombo_->setToolTip(tr("The joint whose DOFs are plotted"));
  firstMarkerCombo_ = new QComboBox(this);
  secondMarkerCombo_ = new QComboBox(this);
  firstMarkerCombo_->setObjectName(QStringLiteral("firstMarkerCombo"));
  secondMarkerCombo_->setObjectName(QStringLiteral("secondMarkerCombo"));
  firstMarkerCombo_->setToolTip(tr("First marker of the pair"));
  secondMarkerCombo_->setToolTip(tr("Second marker of the pair"));
  controls->addWidget(kindCombo_);
  controls->addWidget(jointCombo_);
  controls->addWidget(firstMarkerCombo_);
  controls->addWidget(secondMarkerCombo_);
  controls->addStretch(1);
  layout->addLayout(controls);
  readout_ = new QLabel(this);
  layout->addWidget(readout_);

  impl_->widget = new QVTKOpenGLNativeWidget(this);
  impl_->widget->setObjectName("plotRenderWidget");
  impl_->widget->setRenderWindow(impl_->window);
  impl_->view->SetRenderWindow(impl_->window);
  impl_->view->GetRenderer()->SetBackground(0.11, 0.12, 0.14);
  impl_->view->GetScene()->AddItem(impl_->chart);
  impl_->chart->SetShowLegend(true);
  impl_->chart->GetLegend()->GetLabelProperties()->SetColor(0.85, 0.87, 0.90);
  impl_->chart->GetLegend()->GetBrush()->SetColorF(0.15, 0.16, 0.19, 0.8);
  for (int axis : {vtkAxis::BOTTOM, vtkAxis::LEFT}) {
    vtkAxis* a = impl_->chart->GetAxis(axis);
    a->GetLabelProperties()->SetColor(0.85, 0.87, 0.90);
    a->GetTitleProperties()->SetColor(0.85, 0.87, 0.90);
    a->GetGridPen()->SetColorF(0.3, 0.32, 0.36);
  }
  impl_->chart->GetAxis(vtkAxis::BOTTOM)->SetTitle("Frame");
  impl_->widget->setMinimumHeight(160);
  impl_->render = std::make_unique<detail::RenderScheduler>(this, [this] { renderNow(); });
  impl_->widget->installEventFilter(this);
  layout->addWidget(impl_->widget, 1);

  connect(kindCombo_, qOverload<int>(&QComboBox::currentIndexChanged), this, [this] {
    updateChoices();
    updateData();
  });
  for (QComboBox* combo : {jointCombo_, firstMarkerCombo_, secondMarkerCombo_}) {
    connect(combo, qOverload<int>(&QComboBox::currentIndexChanged), this, [this] { updateData(); });
  }
  connect(LabelDisplay::instance(), &LabelDisplay::changed, this, [this] { updateChoices(); });
  updateChoices();
  updateData();
}

PlotsPanel::~PlotsPanel() = default;

void PlotsPanel::setDocument(Document* document) {
  if (document_) disconnect(document_, nullptr, this, nullptr);
  document_ = document;
  if (document_) {
    connect(document_, &Document::trialChanged, this, [this] {
      updateChoices();
      updateData();
    });
    connect(document_, &Document::fitSolutionChanged, this, [this] {
      updateChoices();
      updateData();
    });
    connect(document_, &Document::currentFrameChanged, this, &PlotsPanel::updateCursor);
    connect(document_, &Document::selectedMarkerChanged, this, [this] {
      if (kind() == PlotKind::kMarkerTrajectory) updateData();
    });
    connect(document_, &QObject::destroyed, this, [this] { document_ = nullptr; });
  }
  updateChoices();
  updateData();
}

void PlotsPanel::setKind(PlotKind kind) {
  kindCombo_->setCurrentIndex(kindCombo_->findData(static_cast<int>(kind)));
}

PlotKind PlotsPanel::kind() const {
  return static_cast<PlotKind>(kindCombo_->currentData().toInt());
}

void PlotsPanel::setJoint(int articulation) {
  const int index = jointCombo_->findData(articulation);
  if (index >= 0) jointCombo_->setCurrentIndex(index);
}

int PlotsPanel::joint() const {
  return jointCombo_->currentIndex() >= 0 ? jointCombo_->currentData().toInt() : -1;
}

void PlotsPanel::setMarkerPair(int first, int second) {
  const QSignalBlocker block(firstMarkerCombo_);
  if (first >= 0 && first < firstMarkerCombo_->count()) firstMarkerCombo_->setCurrentIndex(first);
  if (second >= 0 && second < secondMarkerCombo_->count()) {
    secondMarkerCombo_->setCurrentIndex(second);
  }
  updateData();
}

void PlotsPanel::updateChoices() {
  const PlotKind current = kind();
  jointCombo_->setVisible(current == PlotKind::kJointAngles);
  firstMarkerCombo_->setVisible(current == PlotKind::kMarkerDistance);
  secondMarkerCombo_->setVisible(current == PlotKind::kMarkerDistance);

  // Joints of the fitted skeleton that have DOFs.
  const std::shared_ptr<const FitSolution> fit = document_ ? document_->fitSolution() : nullptr;
  {
    const QSignalBlocker block(jointCombo_);
    const int previous = joint();
    jointCombo_->clear();
    if (fit) {
      const SkeletonTemplate& skeleton = fit->skeleton();
      for (int a = 0; a < skeleton.articulationCount(); ++a) {
        if (skeleton.articulation(a).dofs.empty()) continue;
        jointCombo_->addItem(QString::fromStdString(skeleton.articulation(a).name), a);
      }
      const int index = jointCombo_->findData(previous);
      jointCombo_->setCurrentIndex(index >= 0 ? index : 0);
    }
  }
  // Markers of the trial.
  const std::shared_ptr<const MarkerTrial> trial = document_ ? document_->trial() : nullptr;
  const int markers = trial ? trial->markerCount() : 0;
  // The labels as the lists show them (View > Hide Subject Prefixes).
  const LabelDisplay* display = LabelDisplay::instance();
  const bool sameMarkers = firstMarkerCombo_->count() == markers;
  bool sameLabels = sameMarkers;
  for (int m = 0; sameLabels && m < markers; ++m) {
    sameLabels = firstMarkerCombo_->itemText(m) == display->label(trial->labels()[m]);
  }
  if (!sameLabels) {
    const int first = firstMarkerCombo_->currentIndex();
    const int second = secondMarkerCombo_->currentIndex();
    const QSignalBlocker blockFirst(firstMarkerCombo_);
    const QSignalBlocker blockSecond(secondMarkerCombo_);
    firstMarkerCombo_->clear();
    secondMarkerCombo_->clear();
    for (int m = 0; m < markers; ++m) {
      const QString label = display->label(trial->labels()[m]);
      firstMarkerCombo_->addItem(label);
      secondMarkerCombo_->addItem(label);
      firstMarkerCombo_->setItemData(m, QString::fromStdString(trial->labels()[m]),
                                     Qt::ToolTipRole);
      secondMarkerCombo_->setItemData(m, QString::fromStdString(trial->labels()[m]),
                                      Qt::ToolTipRole);
    }
    if (sameMarkers) {
      // Only the labels' display changed: the same pair stays chosen.
      firstMarkerCombo_->setCurrentIndex(first);
      secondMarkerCombo_->setCurrentIndex(second);
    } else if (markers > 1) {
      secondMarkerCombo_->setCurrentIndex(1);
    }
  }
}

void PlotsPanel::updateData() {
  data_ = PlotData();
  const std::shared_ptr<const MarkerTrial> trial = document_ ? document_->trial() : nullptr;
  const std::shared_ptr<const FitSolution> fit = document_ ? document_->fitSolution() : nullptr;
  switch (kind()) {
    case PlotKind::kResidual:
      data_.title = tr("Residual per frame");
      if (fit) {
        data_.names.push_back(fit->global ? tr("marker RMS") : tr("joint RMS"));
        data_.values.push_back(frameResiduals(*fit));
        data_.yLabel = tr("mm");
      }
      break;
    case PlotKind::kJointAngles:
      data_.title = tr("Joint angles");
      if (fit && joint() >= 0) {
        const Articulation& articulation = fit->skeleton().articulation(joint());
        std::vector<std::vector<double>> series = dofSeries(*fit, joint());
        for (size_t d = 0; d < series.size(); ++d) {
          for (double& value : series[d]) value *= kDegreesPerRadian;
          const std::string& name = articulation.dofs[d].name;
          data_.names.push_back(QString::fromStdString(articulation.name + "." +
                                                       (name.empty() ? std::to_string(d) : name)));
          data_.values.push_back(std::move(series[d]));
        }
        data_.yLabel = tr("degrees");
      }
      break;
    case PlotKind::kMarkerTrajectory:
      data_.title = tr("Selected marker");
      if (trial && document_->selectedMarker() >= 0 &&
          document_->selectedMarker() < trial->markerCount()) {
        const int marker = document_->selectedMarker();
        const QString label = QString::fromStdString(trial->labels()[marker]);
        for (int axis = 0; axis < 3; ++axis) {
          std::vector<double> values(static_cast<size_t>(trial->frameCount()), kNaN);
          for (int f = 0; f < trial->frameCount(); ++f) {
            if (!trial->isMissing(f, marker)) values[f] = trial->position(f, marker)[axis];
          }
          data_.names.push_back(label + QStringLiteral(".") + QLatin1Char("XYZ"[axis]));
          data_.values.push_back(std::move(values));
        }
        data_.yLabel = tr("mm");
      }
      break;
    case PlotKind::kMarkerDistance:
      data_.title = tr("Marker distance");
      if (trial && firstMarkerCombo_->currentIndex() >= 0 &&
          secondMarkerCombo_->currentIndex() >= 0) {
        const int first = firstMarkerCombo_->currentIndex();
        const int second = secondMarkerCombo_->currentIndex();
        data_.names.push_back(
            QString::fromStdString(trial->labels()[first] + " - " + trial->labels()[second]));
        data_.values.push_back(markerDistances(*trial, first, second));
        data_.yLabel = tr("mm");
      }
      break;
  }
  if (!data_.values.empty() && trial) {
    const size_t frames = data_.values.front().size();
    for (size_t f = 0; f < frames; ++f) {
      data_.frames.push_back(static_cast<double>(trial->firstFrame()) + static_cast<double>(f));
    }
  }
  data_.minimum = kNaN;
  data_.maximum = kNaN;
  for (const std::vector<double>& series : data_.values) {
    for (double value : series) {
      if (!std::isfinite(value)) continue;
      if (!std::isfinite(data_.minimum) || value < data_.minimum) data_.minimum = value;
      if (!std::isfinite(data_.maximum) || value > data_.maximum) data_.maximum = value;
    }
  }

  QString readout;
  if (data_.values.empty()) {
    readout = kind() == PlotKind::kMarkerDistance    ? tr("Open a trial to plot marker distances.")
              : kind() == PlotKind::kMarkerTrajectory ? tr("Select a marker to plot its X, Y and Z.")
                                                      : tr("Run a fit to plot its results.");
  } else if (!std::isfinite(data_.minimum)) {
    readout = tr("No value in any frame.");
  } else if (kind() == PlotKind::kMarkerDistance) {
    readout = tr("Minimum %1 mm, maximum %2 mm, spread %3 mm")
                  .arg(data_.minimum, 0, 'f', 2)
                  .arg(data_.maximum, 0, 'f', 2)
                  .arg(data_.maximum - data_.minimum, 0, 'f', 2);
  } else {
    readout = tr("From %1 to %2 %3")
                  .arg(data_.minimum, 0, 'f', 2)
                  .arg(data_.maximum, 0, 'f', 2)
                  .arg(data_.yLabel);
  }
  readout_->setText(readout);
  updateChart();
}

void PlotsPanel::updateChart() {
  vtkChartXY* chart = impl_->chart;
  chart->ClearPlots();
  vtkTable* table = impl_->table;
  table->Initialize();
  table->AddColumn(column("frame", data_.frames));
  const bool haveData = !data_.values.empty() && !data_.frames.empty();
  if (haveData) {
    for (size_t s = 0; s < data_.values.size(); ++s) {
      const std::string name = data_.names[s].toStdString();
      table->AddColumn(column(name.c_str(), data_.values[s]));
      vtkPlot* line = chart->AddPlot(vtkChart::LINE);
      line->SetInputData(table, 0, static_cast<vtkIdType>(s + 1));
      const viz::Color color = viz::segmentColor(static_cast<int>(s));
      line->SetColor(color.red, color.green, color.blue);
      line->SetWidth(1.5);
    }
    if (kind() == PlotKind::kMarkerDistance && std::isfinite(data_.minimum)) {
      // The minimum and maximum as dashed horizontal lines.
      const std::vector<double> minimum(data_.frames.size(), data_.minimum);
      const std::vector<double> maximum(data_.frames.size(), data_.maximum);
      table->AddColumn(column("minimum", minimum));
      table->AddColumn(column("maximum", maximum));
      for (vtkIdType c : {table->GetNumberOfColumns() - 2, table->GetNumberOfColumns() - 1}) {
        vtkPlot* line = chart->AddPlot(vtkChart::LINE);
        line->SetInputData(table, 0, c);
        line->SetColor(0.7, 0.7, 0.7);
        line->SetWidth(1.0);
        line->GetPen()->SetLineType(vtkPen::DASH_LINE);
      }
    }
    // The cursor: a vertical line at the current frame over the value range.
    vtkTable* cursor = impl_->cursorTable;
    cursor->Initialize();
    cursor->AddColumn(column("cursor frame", {0.0, 0.0}));
    cursor->AddColumn(column("cursor", {0.0, 0.0}));
    vtkPlot* line = chart->AddPlot(vtkChart::LINE);
    line->SetInputData(cursor, 0, 1);
    line->SetColor(1.0, 1.0, 1.0);
    line->SetWidth(1.0);
    line->SetLabel("frame");
    chart->GetAxis(vtkAxis::LEFT)->SetTitle(data_.yLabel.toStdString());
  }
  chart->SetTitle(data_.title.toStdString());
  chart->GetTitleProperties()->SetColor(0.85, 0.87, 0.90);
  updateCursor();
}

void PlotsPanel::updateCursor() {
  cursorFrame_ = document_ ? document_->currentFrame() : 0;
  vtkTable* cursor = impl_->cursorTable;
  if (cursor->GetNumberOfColumns() == 2 && !data_.frames.empty()) {
    const double x = data_.frames.front() + cursorFrame_;
    double low = std::isfinite(data_.minimum) ? data_.minimum : 0.0;
    double high = std::isfinite(data_.maximum) ? data_.maximum : 1.0;
    if (high - low < 1e-9) {
      low -= 0.5;
      high += 0.5;
    }
    auto* xs = vtkDoubleArray::SafeDownCast(cursor->GetColumn(0));
    auto* ys = vtkDoubleArray::SafeDownCast(cursor->GetColumn(1));
    xs->SetValue(0, x);
    xs->SetValue(1, x);
    ys->SetValue(0, low);
    ys->SetValue(1, high);
    cursor->Modified();
  }
  scheduleRender();
}

int PlotsPanel::chartPlotCount() const {
  return static_cast<int>(impl_->chart->GetNumberOfPlots());
}

int PlotsPanel::frameAtWidgetX(double x) const {
  if (data_.frames.empty()) return -1;
  vtkAxis* axis = impl_->chart->GetAxis(vtkAxis::BOTTOM);
  const double left = axis->GetPoint1()[0];
  const double right = axis->GetPoint2()[0];
  if (right - left < 1.0) return -1;
  const double sceneX = x * impl_->widget->devicePixelRatioF();
  const double value = axis->GetMinimum() +
                       (sceneX - left) / (right - left) * (axis->GetMaximum() - axis->GetMinimum());
  const int frame = static_cast<int>(std::lround(value - data_.frames.front()));
  return std::clamp(frame, 0, static_cast<int>(data_.frames.size()) - 1);
}

double PlotsPanel::widgetXOfFrame(int frame) const {
  if (data_.frames.empty()) return 0.0;
  vtkAxis* axis = impl_->chart->GetAxis(vtkAxis::BOTTOM);
  const double left = axis->GetPoint1()[0];
  const double right = axis->GetPoint2()[0];
  const double span = axis->GetMaximum() - axis->GetMinimum();
  if (span <= 0.0) return left / impl_->widget->devicePixelRatioF();
  const double value = data_.frames.front() + frame;
  const double sceneX = left + (value - axis->GetMinimum()) / span * (right - left);
  return sceneX / impl_->widget->devicePixelRatioF();
}

void PlotsPanel::scheduleRender() { impl_->render->schedule(); }

void PlotsPanel::renderNow() { detail::renderVtkWidget(impl_->widget, impl_->window); }

QWidget* PlotsPanel::renderWidget() const { return impl_->widget; }

bool PlotsPanel::eventFilter(QObject* watched, QEvent* event) {
  QPoint click;
  if (watched == impl_->widget && impl_->clicks.isClick(event, &click) && document_) {
    const int frame = frameAtWidgetX(click.x());
    if (frame >= 0) document_->setCurrentFrame(frame);
  }
  return QWidget::eventFilter(watched, event);
}

}  // namespace skelfit::app
