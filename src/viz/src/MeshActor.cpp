#include "skelfit/viz/MeshActor.h"

#include <vtkActor.h>
#include <vtkCellArray.h>
#include <vtkNew.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper.h>
#include <vtkPolyDataNormals.h>
#include <vtkProperty.h>
#include <vtkRenderer.h>

#include <algorithm>
#include <stdexcept>

namespace skelfit::viz {

struct MeshActor::Impl {
  vtkNew<vtkPolyData> mesh;
  vtkNew<vtkPolyDataNormals> normals;
  vtkNew<vtkPolyDataMapper> mapper;
  vtkNew<vtkActor> actor;
  bool visible = true;

  Impl() {
    normals->SetInputData(mesh);
    normals->ComputePointNormalsOn();
    normals->ComputeCellNormalsOff();
    normals->SplittingOff();
    normals->ConsistencyOff();
    normals->AutoOrientNormalsOff();
    mapper->SetInputConnection(normals->GetOutputPort());
    mapper->ScalarVisibilityOff();
    actor->SetMapper(mapper);
    vtkProperty* property = actor->GetProperty();
    property->SetColor(0.86, 0.72, 0.62);
    property->SetSpecular(0.15);
    property->SetSpecularPower(15.0);
    property->SetOpacity(0.6);
    updateVisibility();
  }

  void updateVisibility() { actor->SetVisibility(visible && mesh->GetNumberOfPolys() > 0); }
};

MeshActor::MeshActor() : impl_(std::make_unique<Impl>()) {}
MeshActor::~MeshActor() = default;

void MeshActor::addTo(vtkRenderer* renderer) { renderer->AddActor(impl_->actor); }

void MeshActor::removeFrom(vtkRenderer* renderer) { renderer->RemoveActor(impl_->actor); }

void MeshActor::setVisible(bool visible) {
  impl_->visible = visible;
  impl_->updateVisibility();
}

bool MeshActor::isVisible() const { return impl_->actor->GetVisibility() != 0; }

void MeshActor::setMesh(const std::vector<Eigen::Vector3f>& vertices,
                        const std::vector<std::array<int, 3>>& triangles) {
  const int count = static_cast<int>(vertices.size());
  vtkNew<vtkCellArray> cells;
  cells->AllocateExact(static_cast<vtkIdType>(triangles.size()),
                       static_cast<vtkIdType>(3 * triangles.size()));
  for (const std::array<int, 3>& triangle : triangles) {
    for (int corner : triangle) {
      if (corner < 0 || corner >= count) {
        throw std::invalid_argument("MeshActor: a triangle indexes past the vertices");
      }
    }
    const vtkIdType ids[3] = {triangle[0], triangle[1], triangle[2]};
    cells->InsertNextCell(3, ids);
  }
  vtkNew<vtkPoints> points;
  points->SetDataTypeToFloat();
  points->SetNumberOfPoints(count);
  for (int i = 0; i < count; ++i)
    points->SetPoint(i, vertices[i].x(), vertices[i].y(), vertices[i].z());
  impl_->mesh->Initialize();
  impl_->mesh->SetPoints(points);
  impl_->mesh->SetPolys(cells);
  impl_->mesh->Modified();
  impl_->updateVisibility();
}

void MeshActor::setVertexPositions(const std::vector<Eigen::Vector3f>& vertices) {
  vtkPoints* points = impl_->mesh->GetPoints();
  if (!points || points->GetNumberOfPoints() != static_cast<vtkIdType>(vertices.size())) {
    throw std::invalid_argument("MeshActor: the vertex count does not match the mesh");
  }
  for (size_t i = 0; i < vertices.size(); ++i) {
    points->SetPoint(static_cast<vtkIdType>(i), vertices[i].x(), vertices[i].y(), vertices[i].z());
  }
  points->Modified();
  impl_->mesh->Modified();
}

std::vector<Eigen::Vector3f> MeshActor::vertexPositions() const {
  std::vector<Eigen::Vector3f> vertices;
  vtkPoints* points = impl_->mesh->GetPoints();
  if (!points) return vertices;
  vertices.reserve(static_cast<size_t>(points->GetNumberOfPoints()));
  for (vtkIdType i = 0; i < points->GetNumberOfPoints(); ++i) {
    double p[3];
    points->GetPoint(i, p);
    vertices.emplace_back(static_cast<float>(p[0]), static_cast<float>(p[1]),
                          static_cast<float>(p[2]));
  }
  return vertices;
}

void MeshActor::clear() {
  impl_->mesh->Initialize();
  impl_->mesh->Modified();
  impl_->updateVisibility();
}

void MeshActor::setColor(const Color& color) {
  impl_->actor->GetProperty()->SetColor(color.red, color.green, color.blue);
}

void MeshActor::setOpacity(double opacity) {
  impl_->actor->GetProperty()->SetOpacity(std::clamp(opacity, 0.0, 1.0));
}

double MeshActor::opacity() const { return impl_->actor->GetProperty()->GetOpacity(); }

int MeshActor::vertexCount() const { return static_cast<int>(impl_->mesh->GetNumberOfPoints()); }

int MeshActor::triangleCount() const { return static_cast<int>(impl_->mesh->GetNumberOfPolys()); }

vtkActor* MeshActor::actor() const { return impl_->actor; }

}  // namespace skelfit::viz
