#include "skelfit/viz/MarkersActor.h"

#include <vtkActor.h>
#include <vtkActor2D.h>
#include <vtkFloatArray.h>
#include <vtkGlyph3DMapper.h>
#include <vtkIntArray.h>
#include <vtkLabelPlacementMapper.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPointSetToLabelHierarchy.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkProperty.h>
#include <vtkRenderer.h>
#include <vtkSphereSource.h>
#include <vtkStringArray.h>
#include <vtkTextProperty.h>
#include <vtkUnsignedCharArray.h>

namespace skelfit::viz {

namespace {
constexpr double kSelectedScale = 1.5;
}

struct MarkersActor::Impl {
  std::shared_ptr<const MarkerTrial> trial;
  int frame = 0;
  std::vector<Color> colors;
  int selected = -1;
  double radius = 15.0;
  bool visible = true;
  bool labelsVisible = false;
  // Trial marker index of each point of `points`: only seen markers are points.
  std::vector<int> markerOfPoint;

  vtkNew<vtkPolyData> points;
  vtkNew<vtkSphereSource> sphere;
  vtkNew<vtkGlyph3DMapper> mapper;
  vtkNew<vtkActor> actor;
  vtkNew<vtkPointSetToLabelHierarchy> labelHierarchy;
  vtkNew<vtkLabelPlacementMapper> labelMapper;
  vtkNew<vtkActor2D> labels;

  Impl() {
    sphere->SetRadius(1.0);
    sphere->SetThetaResolution(20);
    sphere->SetPhiResolution(14);

    mapper->SetInputData(points);
    mapper->SetSourceConnection(sphere->GetOutputPort());
    mapper->ScalingOn();
    mapper->SetScaleArray("scale");
    mapper->SetScaleModeToScaleByMagnitude();
    mapper->OrientOff();
    mapper->SetScalarModeToUsePointFieldData();
    mapper->SelectColorArray("color");
    mapper->SetColorModeToDirectScalars();
    mapper->ScalarVisibilityOn();
    actor->SetMapper(mapper);
    actor->GetProperty()->SetSpecular(0.35);
    actor->GetProperty()->SetSpecularPower(30.0);

    labelHierarchy->SetInputData(points);
    labelHierarchy->SetLabelArrayName("label");
    labelHierarchy->SetPriorityArrayName("priority");
    vtkTextProperty* text = labelHierarchy->GetTextProperty();
    text->SetFontSize(13);
    text->SetColor(0.93, 0.94, 0.96);
    text->SetFontFamilyToArial();
    text->BoldOff();
    text->ShadowOn();
    text->SetJustificationToLeft();
    text->SetVerticalJustificationToBottom();
    labelMapper->SetInputConnection(labelHierarchy->GetOutputPort());
    labelMapper->SetShapeToNone();
    labelMapper->UseDepthBufferOff();
    labelMapper->SetMargin(1.0);
    labels->SetMapper(labelMapper);
    labels->SetVisibility(false);
    rebuild();
  }

  Color colorOf(int marker) const {
    if (marker == selected) return selectionColor();
    if (marker >= 0 && marker < static_cast<int>(colors.size())) return colors[marker];
    return unassignedColor();
  }

  void rebuild() {
    vtkNew<vtkPoints> positions;
    positions->SetDataTypeToDouble();
    vtkNew<vtkUnsignedCharArray> rgb;
    rgb->SetName("color");
    rgb->SetNumberOfComponents(3);
    vtkNew<vtkFloatArray> scale;
    scale->SetName("scale");
    vtkNew<vtkStringArray> names;
    names->SetName("label");
    vtkNew<vtkIntArray> priority;
    priority->SetName("priority");
    markerOfPoint.clear();

    if (trial && frame >= 0 && frame < trial->frameCount()) {
      for (int m = 0; m < trial->markerCount(); ++m) {
        if (trial->isMissing(frame, m)) continue;
        const Eigen::Vector3d& p = trial->position(frame, m);
        positions->InsertNextPoint(p.x(), p.y(), p.z());
        unsigned char bytes[3];
        toBytes(colorOf(m), bytes);
        rgb->InsertNextTypedTuple(bytes);
        scale->InsertNextValue(
            static_cast<float>(m == selected ? radius * kSelectedScale : radius));
        names->InsertNextValue(trial->labels()[m]);
        priority->InsertNextValue(m == selected ? 2 : 1);
        markerOfPoint.push_back(m);
      }
    }
    points->Initialize();
    points->SetPoints(positions);
    points->GetPointData()->AddArray(rgb);
    points->GetPointData()->AddArray(scale);
    points->GetPointData()->AddArray(names);
    points->GetPointData()->AddArray(priority);
    points->Modified();
    updateVisibility();
  }

  void updateVisibility() {
    const bool any = !markerOfPoint.empty();
    actor->SetVisibility(visible && any);
    // The label hierarchy rejects empty inputs, so the overlay is off when nothing is drawn.
    labels->SetVisibility(visible && labelsVisible && any);
  }
};

MarkersActor::MarkersActor() : impl_(std::make_unique<Impl>()) {}
MarkersActor::~MarkersActor() = default;

void MarkersActor::addTo(vtkRenderer* renderer) {
  renderer->AddActor(impl_->actor);
  renderer->AddActor2D(impl_->labels);
}

void MarkersActor::removeFrom(vtkRenderer* renderer) {
  renderer->RemoveActor(impl_->actor);
  renderer->RemoveActor2D(impl_->labels);
}

void MarkersActor::setVisible(bool visible) {
  impl_->visible = visible;
  impl_->updateVisibility();
}

bool MarkersActor::isVisible() const { return impl_->visible; }

void MarkersActor::setTrial(std::shared_ptr<const MarkerTrial> trial) {
  const int oldCount = impl_->trial ? impl_->trial->markerCount() : -1;
  impl_->trial = std::move(trial);
  const int newCount = impl_->trial ? impl_->trial->markerCount() : -1;
  if (oldCount != newCount) {
    impl_->colors.clear();
    impl_->selected = -1;
  }
  impl_->rebuild();
}

const std::shared_ptr<const MarkerTrial>& MarkersActor::trial() const { return impl_->trial; }

void MarkersActor::setFrame(int frame) {
  if (frame == impl_->frame) return;
  impl_->frame = frame;
  impl_->rebuild();
}

int MarkersActor::frame() const { return impl_->frame; }

void MarkersActor::setMarkerColors(std::vector<Color> colors) {
  impl_->colors = std::move(colors);
  impl_->rebuild();
}

const std::vector<Color>& MarkersActor::markerColors() const { return impl_->colors; }

void MarkersActor::setSelectedMarker(int marker) {
  if (marker == impl_->selected) return;
  impl_->selected = marker;
  impl_->rebuild();
}

int MarkersActor::selectedMarker() const { return impl_->selected; }

void MarkersActor::setRadius(double radius) {
  impl_->radius = radius;
  impl_->rebuild();
}

double MarkersActor::radius() const { return impl_->radius; }

void MarkersActor::setLabelsVisible(bool visible) {
  impl_->labelsVisible = visible;
  impl_->updateVisibility();
}

bool MarkersActor::labelsVisible() const { return impl_->labelsVisible; }

void MarkersActor::setLabelFontSize(int size) {
  impl_->labelHierarchy->GetTextProperty()->SetFontSize(size);
  impl_->labelHierarchy->Modified();
}

int MarkersActor::drawnCount() const { return static_cast<int>(impl_->markerOfPoint.size()); }

int MarkersActor::pick(vtkRenderer* renderer, double displayX, double displayY,
                       double tolerance) const {
  int best = -1;
  double bestDistance = tolerance * tolerance;
  vtkPoints* positions = impl_->points->GetPoints();
  for (vtkIdType i = 0; i < positions->GetNumberOfPoints(); ++i) {
    double world[4] = {0.0, 0.0, 0.0, 1.0};
    positions->GetPoint(i, world);
    renderer->SetWorldPoint(world);
    renderer->WorldToDisplay();
    double display[3];
    renderer->GetDisplayPoint(display);
    const double dx = display[0] - displayX;
    const double dy = display[1] - displayY;
    const double distance = dx * dx + dy * dy;
    if (distance <= bestDistance) {
      best = impl_->markerOfPoint[static_cast<size_t>(i)];
      bestDistance = distance;
    }
  }
  return best;
}

vtkActor* MarkersActor::sphereActor() const { return impl_->actor; }
vtkActor2D* MarkersActor::labelActor() const { return impl_->labels; }

}  // namespace skelfit::viz
