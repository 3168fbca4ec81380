#include "skelfit/viz/RotationFitActor.h"

#include <vtkActor.h>
#include <vtkCellArray.h>
#include <vtkNew.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper.h>
#include <vtkProperty.h>
#include <vtkRegularPolygonSource.h>
#include <vtkRenderer.h>
#include <vtkSphereSource.h>

#include "BrokenPolyline.h"

namespace skelfit::viz {

namespace {

// Radius of the drawn fit centre and joint centre, mm.
constexpr double kFitCentreRadius = 5.0;
constexpr double kJointRadius = 9.0;

void showAs(vtkActor* actor, const Color& color, double opacity) {
  actor->GetProperty()->SetColor(color.red, color.green, color.blue);
  actor->GetProperty()->SetOpacity(opacity);
}

}  // namespace

struct RotationFitActor::Impl {
  bool visible = true;
  int pieces = 0;
  FitShape shape = FitShape::kNone;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  Eigen::Vector3d axis = Eigen::Vector3d::Zero();
  double radius = 0.0;
  std::optional<Eigen::Vector3d> joint;

  vtkNew<vtkPolyData> path;
  vtkNew<vtkPolyDataMapper> pathMapper;
  vtkNew<vtkActor> pathActor;
  vtkNew<vtkSphereSource> sphere;
  vtkNew<vtkPolyDataMapper> sphereMapper;
  vtkNew<vtkActor> sphereActor;
  vtkNew<vtkRegularPolygonSource> circle;
  vtkNew<vtkPolyDataMapper> circleMapper;
  vtkNew<vtkActor> circleActor;
  vtkNew<vtkSphereSource> centreSource;
  vtkNew<vtkPolyDataMapper> centreMapper;
  vtkNew<vtkActor> centreActor;
  vtkNew<vtkSphereSource> jointSource;
  vtkNew<vtkPolyDataMapper> jointMapper;
  vtkNew<vtkActor> jointActor;

  Impl() {
    pathMapper->SetInputData(path);
    pathMapper->ScalarVisibilityOff();
    pathActor->SetMapper(pathMapper);
    pathActor->GetProperty()->SetLineWidth(2.0);
    pathActor->GetProperty()->LightingOff();
    showAs(pathActor, selectionColor(), 0.9);

    sphere->SetThetaResolution(24);
    sphere->SetPhiResolution(12);
    sphereMapper->SetInputConnection(sphere->GetOutputPort());
    sphereActor->SetMapper(sphereMapper);
    sphereActor->GetProperty()->SetRepresentationToWireframe();
    sphereActor->GetProperty()->LightingOff();
    showAs(sphereActor, {0.55, 0.75, 1.0}, 0.45);

    circle->SetNumberOfSides(72);
    circle->GeneratePolygonOff();
    circleMapper->SetInputConnection(circle->GetOutputPort());
    circleActor->SetMapper(circleMapper);
    circleActor->GetProperty()->SetLineWidth(2.0);
    circleActor->GetProperty()->LightingOff();
    showAs(circleActor, {0.55, 0.75, 1.0}, 0.8);

    centreSource->SetRadius(kFitCentreRadius);
    centreMapper->SetInputConnection(centreSource->GetOutputPort());
    centreActor->SetMapper(centreMapper);
    showAs(centreActor, {0.55, 0.75, 1.0}, 1.0);

    jointSource->SetRadius(kJointRadius);
    jointSource->SetThetaResolution(16);
    jointSource->SetPhiResolution(12);
    jointMapper->SetInputConnection(jointSource->GetOutputPort());
    jointActor->SetMapper(jointMapper);
    showAs(jointActor, {1.0, 1.0, 1.0}, 1.0);
    update();
  }

  void update() {
    pathActor->SetVisibility(visible && pieces > 0);
    sphereActor->SetVisibility(visible && shape == FitShape::kSphere);
    circleActor->SetVisibility(visible && shape == FitShape::kCircle);
    centreActor->SetVisibility(visible && shape != FitShape::kNone);
    jointActor->SetVisibility(visible && joint.has_value());
  }

  std::vector<vtkActor*> actors() const {
    return {pathActor, sphereActor, circleActor, centreActor, jointActor};
  }
};

RotationFitActor::RotationFitActor() : impl_(std::make_unique<Impl>()) {}
RotationFitActor::~RotationFitActor() = default;

void RotationFitActor::addTo(vtkRenderer* renderer) {
  for (vtkActor* actor : impl_->actors()) renderer->AddActor(actor);
}

void RotationFitActor::removeFrom(vtkRenderer* renderer) {
  for (vtkActor* actor : impl_->actors()) renderer->RemoveActor(actor);
}

void RotationFitActor::setVisible(bool visible) {
  impl_->visible = visible;
  impl_->update();
}

bool RotationFitActor::isVisible() const { return impl_->visible; }

void RotationFitActor::setPath(const std::vector<Eigen::Vector3d>& points) {
  vtkNew<vtkPoints> drawn;
  drawn->SetDataTypeToDouble();
  vtkNew<vtkCellArray> lines;
  int samples = 0;
  impl_->pieces = detail::appendBrokenPolyline(points, drawn, lines, &samples);
  impl_->path->Initialize();
  impl_->path->SetPoints(drawn);
  impl_->path->SetLines(lines);
  impl_->path->Modified();
  impl_->update();
}

std::vector<Eigen::Vector3d> RotationFitActor::pathPoints() const {
  std::vector<Eigen::Vector3d> points;
  vtkPoints* drawn = impl_->path->GetPoints();
  if (!drawn) return points;
  for (vtkIdType i = 0; i < drawn->GetNumberOfPoints(); ++i) {
    double p[3];
    drawn->GetPoint(i, p);
    points.emplace_back(p[0], p[1], p[2]);
  }
  return points;
}

void RotationFitActor::setPathColor(const Color& color) { showAs(impl_->pathActor, color, 0.9); }

void RotationFitActor::setSphere(const Eigen::Vector3d& centre, double radius) {
  impl_->shape = FitShape::kSphere;
  impl_->centre = centre;
  impl_->axis = Eigen::Vector3d::Zero();
  impl_->radius = radius;
  impl_->sphere->SetCenter(centre.x(), centre.y(), centre.z());
  impl_->sphere->SetRadius(radius);
  impl_->centreSource->SetCenter(centre.x(), centre.y(), centre.z());
  impl_->update();
}

void RotationFitActor::setCircle(const Eigen::Vector3d& centre, const Eigen::Vector3d& axis,
                                 double radius) {
  impl_->shape = FitShape::kCircle;
  impl_->centre = centre;
  impl_->axis = axis;
  impl_->radius = radius;
  impl_->circle->SetCenter(centre.x(), centre.y(), centre.z());
  impl_->circle->SetNormal(axis.x(), axis.y(), axis.z());
  impl_->circle->SetRadius(radius);
  impl_->centreSource->SetCenter(centre.x(), centre.y(), centre.z());
  impl_->update();
}

void RotationFitActor::clearFit() {
  impl_->shape = FitShape::kNone;
  impl_->update();
}

FitShape RotationFitActor::fitShape() const { return impl_->shape; }
const Eigen::Vector3d& RotationFitActor::fitCentre() const { return impl_->centre; }
const Eigen::Vector3d& RotationFitActor::fitAxis() const { return impl_->axis; }
double RotationFitActor::fitRadius() const { return impl_->radius; }

void RotationFitActor::setJoint(const std::optional<Eigen::Vector3d>& joint) {
  impl_->joint = joint;
  if (joint) impl_->jointSource->SetCenter(joint->x(), joint->y(), joint->z());
  impl_->update();
}

const std::optional<Eigen::Vector3d>& RotationFitActor::joint() const { return impl_->joint; }

}  // namespace skelfit::viz
