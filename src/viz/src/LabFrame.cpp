#include "skelfit/viz/LabFrame.h"

#include <vtkActor.h>
#include <vtkAxesActor.h>
#include <vtkCaptionActor2D.h>
#include <vtkCellArray.h>
#include <vtkNew.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper.h>
#include <vtkProperty.h>
#include <vtkRenderer.h>
#include <vtkTextActor.h>
#include <vtkTextProperty.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

namespace skelfit::viz {

Eigen::Vector3d upVector(UpAxis up) {
  return up == UpAxis::kY ? Eigen::Vector3d::UnitY() : Eigen::Vector3d::UnitZ();
}

Eigen::Vector3d forwardVector(UpAxis up) {
  return up == UpAxis::kY ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitX();
}

Eigen::Vector3d leftVector(UpAxis up) { return upVector(up).cross(forwardVector(up)); }

namespace {

constexpr int kMajorEvery = 10;

void styleCaption(vtkCaptionActor2D* caption) {
  caption->GetTextActor()->SetTextScaleModeToNone();
  vtkTextProperty* text = caption->GetCaptionTextProperty();
  text->SetFontSize(14);
  text->BoldOn();
  text->ItalicOff();
  text->ShadowOn();
  text->SetColor(0.92, 0.92, 0.92);
}

}  // namespace

struct LabFrameActor::Impl {
  UpAxis up = UpAxis::kZ;
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  double size = 6000.0;
  double spacing = 100.0;
  bool visible = true;
  bool gridVisible = true;
  bool axesVisible = true;

  vtkNew<vtkPolyData> minorLines;
  vtkNew<vtkPolyDataMapper> minorMapper;
  vtkNew<vtkActor> minorActor;
  vtkNew<vtkPolyData> majorLines;
  vtkNew<vtkPolyDataMapper> majorMapper;
  vtkNew<vtkActor> majorActor;
  vtkNew<vtkAxesActor> axes;

  Impl() {
    minorMapper->SetInputData(minorLines);
    minorActor->SetMapper(minorMapper);
    minorActor->GetProperty()->SetColor(0.30, 0.32, 0.36);
    minorActor->GetProperty()->LightingOff();
    minorActor->GetProperty()->SetLineWidth(1.0);
    minorActor->PickableOff();
    majorMapper->SetInputData(majorLines);
    majorActor->SetMapper(majorMapper);
    majorActor->GetProperty()->SetColor(0.45, 0.48, 0.54);
    majorActor->GetProperty()->LightingOff();
    majorActor->GetProperty()->SetLineWidth(1.5);
    majorActor->PickableOff();

    axes->SetShaftTypeToCylinder();
    axes->SetCylinderRadius(0.02);
    axes->SetConeRadius(0.08);
    axes->SetNormalizedTipLength(0.2, 0.2, 0.2);
    axes->SetNormalizedShaftLength(0.8, 0.8, 0.8);
    axes->SetTotalLength(300.0, 300.0, 300.0);
    axes->PickableOff();
    styleCaption(axes->GetXAxisCaptionActor2D());
    styleCaption(axes->GetYAxisCaptionActor2D());
    styleCaption(axes->GetZAxisCaptionActor2D());
    rebuild();
  }

  void rebuild() {
    // Two in-floor axes: u along the first horizontal lab axis, v along the other.
    const int upIndex = up == UpAxis::kY ? 1 : 2;
    const int uIndex = 0;
    const int vIndex = up == UpAxis::kY ? 2 : 1;
    const double major = spacing * kMajorEvery;
    const int halfCells =
        std::max(1, static_cast<int>(std::ceil(size / 2.0 / major))) * kMajorEvery;
    const double uCenter = std::round(center[uIndex] / major) * major;
    const double vCenter = std::round(center[vIndex] / major) * major;
    const double uMin = uCenter - halfCells * spacing;
    const double uMax = uCenter + halfCells * spacing;
    const double vMin = vCenter - halfCells * spacing;
    const double vMax = vCenter + halfCells * spacing;

    vtkNew<vtkPoints> minorPoints;
    vtkNew<vtkCellArray> minorCells;
    vtkNew<vtkPoints> majorPoints;
    vtkNew<vtkCellArray> majorCells;
    const auto addLine = [&](bool isMajor, double u0, double v0, double u1, double v1) {
      vtkPoints* points = isMajor ? majorPoints.Get() : minorPoints.Get();
      vtkCellArray* cells = isMajor ? majorCells.Get() : minorCells.Get();
      double a[3] = {0.0, 0.0, 0.0};
      double b[3] = {0.0, 0.0, 0.0};
      a[uIndex] = u0;
      a[vIndex] = v0;
      b[uIndex] = u1;
      b[vIndex] = v1;
      a[upIndex] = b[upIndex] = 0.0;
      const vtkIdType ids[2] = {points->InsertNextPoint(a), points->InsertNextPoint(b)};
      cells->InsertNextCell(2, ids);
    };
    for (int i = -halfCells; i <= halfCells; ++i) {
      const double u = uCenter + i * spacing;
      const double v = vCenter + i * spacing;
      const bool isMajor = std::lround(std::abs(u) / spacing) % kMajorEvery == 0;
      const bool isMajorV = std::lround(std::abs(v) / spacing) % kMajorEvery == 0;
      addLine(isMajor, u, vMin, u, vMax);
      addLine(isMajorV, uMin, v, uMax, v);
    }
    minorLines->Initialize();
    minorLines->SetPoints(minorPoints);
    minorLines->SetLines(minorCells);
    minorLines->Modified();
    majorLines->Initialize();
    majorLines->SetPoints(majorPoints);
    majorLines->SetLines(majorCells);
    majorLines->Modified();
    updateVisibility();
  }

  void updateVisibility() {
    minorActor->SetVisibility(visible && gridVisible);
    majorActor->SetVisibility(visible && gridVisible);
    axes->SetVisibility(visible && axesVisible);
  }
};

LabFrameActor::LabFrameActor() : impl_(std::make_unique<Impl>()) {}
LabFrameActor::~LabFrameActor() = default;

void LabFrameActor::addTo(vtkRenderer* renderer) {
  renderer->AddActor(impl_->minorActor);
  renderer->AddActor(impl_->majorActor);
  renderer->AddActor(impl_->axes);
}

void LabFrameActor::removeFrom(vtkRenderer* renderer) {
  renderer->RemoveActor(impl_->minorActor);
  renderer->RemoveActor(impl_->majorActor);
  renderer->RemoveActor(impl_->axes);
}

void LabFrameActor::setVisible(bool visible) {
  impl_->visible = visible;
  impl_->updateVisibility();
}

bool LabFrameActor::isVisible() const { return impl_->visible; }

void LabFrameActor::setUpAxis(UpAxis up) {
  if (up == impl_->up) return;
  impl_->up = up;
  impl_->rebuild();
}

UpAxis LabFrameActor::upAxis() const { return impl_->up; }

void LabFrameActor::setGrid(const Eigen::Vector3d& center, double size, double spacing) {
  impl_->center = center;
  impl_->size = std::max(size, spacing);
  impl_->spacing = spacing > 0.0 ? spacing : 100.0;
  impl_->rebuild();
}

double LabFrameActor::gridSize() const { return impl_->size; }
double LabFrameActor::gridSpacing() const { return impl_->spacing; }

void LabFrameActor::setAxesLength(double length) {
  impl_->axes->SetTotalLength(length, length, length);
}

void LabFrameActor::setGridVisible(bool visible) {
  impl_->gridVisible = visible;
  impl_->updateVisibility();
}

void LabFrameActor::setAxesVisible(bool visible) {
  impl_->axesVisible = visible;
  impl_->updateVisibility();
}

}  // namespace skelfit::viz
