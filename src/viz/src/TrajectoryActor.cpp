#include "skelfit/viz/TrajectoryActor.h"

#include <vtkActor.h>
#include <vtkCellArray.h>
#include <vtkNew.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper.h>
#include <vtkProperty.h>
#include <vtkRenderer.h>

#include <algorithm>
#include <cmath>

#include "BrokenPolyline.h"

namespace skelfit::viz {

struct TrajectoryActor::Impl {
  std::shared_ptr<const MarkerTrial> trial;
  int marker = -1;
  int begin = 0;
  int end = 0;
  bool visible = true;
  int pieces = 0;
  int samples = 0;

  vtkNew<vtkPolyData> path;
  vtkNew<vtkPolyDataMapper> mapper;
  vtkNew<vtkActor> actor;

  Impl() {
    mapper->SetInputData(path);
    mapper->ScalarVisibilityOff();
    actor->SetMapper(mapper);
    actor->GetProperty()->SetLineWidth(2.0);
    actor->GetProperty()->SetOpacity(0.85);
    actor->GetProperty()->LightingOff();
    const Color color = selectionColor();
    actor->GetProperty()->SetColor(color.red, color.green, color.blue);
    rebuild();
  }

  void rebuild() {
    vtkNew<vtkPoints> points;
    points->SetDataTypeToDouble();
    vtkNew<vtkCellArray> lines;
    pieces = 0;
    samples = 0;
    if (trial && marker >= 0 && marker < trial->markerCount()) {
      const int first = std::clamp(begin, 0, trial->frameCount());
      const int last = std::clamp(end, first, trial->frameCount());
      std::vector<Eigen::Vector3d> positions;
      positions.reserve(static_cast<size_t>(last - first));
      for (int f = first; f < last; ++f) {
        positions.push_back(trial->isMissing(f, marker) ? Eigen::Vector3d::Constant(std::nan(""))
                                                        : trial->position(f, marker));
      }
      pieces = detail::appendBrokenPolyline(positions, points, lines, &samples);
    }
    path->Initialize();
    path->SetPoints(points);
    path->SetLines(lines);
    path->Modified();
    actor->SetVisibility(visible && pieces > 0);
  }
};

TrajectoryActor::TrajectoryActor() : impl_(std::make_unique<Impl>()) {}
TrajectoryActor::~TrajectoryActor() = default;

void TrajectoryActor::addTo(vtkRenderer* renderer) { renderer->AddActor(impl_->actor); }
void TrajectoryActor::removeFrom(vtkRenderer* renderer) { renderer->RemoveActor(impl_->actor); }

void TrajectoryActor::setVisible(bool visible) {
  impl_->visible = visible;
  impl_->actor->SetVisibility(visible && impl_->pieces > 0);
}

bool TrajectoryActor::isVisible() const { return impl_->visible; }

void TrajectoryActor::setTrial(std::shared_ptr<const MarkerTrial> trial) {
  impl_->trial = std::move(trial);
  impl_->rebuild();
}

void TrajectoryActor::setMarker(int marker) {
  if (marker == impl_->marker) return;
  impl_->marker = marker;
  impl_->rebuild();
}

int TrajectoryActor::marker() const { return impl_->marker; }

void TrajectoryActor::setFrameRange(int begin, int end) {
  if (begin == impl_->begin && end == impl_->end) return;
  impl_->begin = begin;
  impl_->end = end;
  impl_->rebuild();
}

int TrajectoryActor::beginFrame() const { return impl_->begin; }
int TrajectoryActor::endFrame() const { return impl_->end; }

void TrajectoryActor::setColor(const Color& color) {
  impl_->actor->GetProperty()->SetColor(color.red, color.green, color.blue);
}

void TrajectoryActor::setLineWidth(double width) {
  impl_->actor->GetProperty()->SetLineWidth(static_cast<float>(width));
}

int TrajectoryActor::pieceCount() const { return impl_->pieces; }
int TrajectoryActor::sampleCount() const { return impl_->samples; }
vtkActor* TrajectoryActor::actor() const { return impl_->actor; }

}  // namespace skelfit::viz
