#include "skelfit/viz/SkeletonActor.h"

#include <vtkActor.h>
#include <vtkCellArray.h>
#include <vtkFloatArray.h>
#include <vtkGlyph3DMapper.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper.h>
#include <vtkProperty.h>
#include <vtkRenderer.h>
#include <vtkSphereSource.h>
#include <vtkTubeFilter.h>
#include <vtkUnsignedCharArray.h>

#include <stdexcept>

namespace skelfit::viz {

struct SkeletonActor::Impl {
  std::vector<Eigen::Vector3d> joints;
  std::vector<int> parents;
  std::vector<Color> colors;
  bool uniform = false;
  Color uniformColor;
  bool visible = true;
  bool lines = false;
  int bones = 0;

  vtkNew<vtkPolyData> jointPoints;
  vtkNew<vtkSphereSource> sphere;
  vtkNew<vtkGlyph3DMapper> jointMapper;
  vtkNew<vtkActor> jointActor;
  vtkNew<vtkPolyData> boneLines;
  vtkNew<vtkTubeFilter> tubes;
  vtkNew<vtkPolyDataMapper> boneMapper;
  vtkNew<vtkActor> boneActor;

  Impl() {
    sphere->SetRadius(18.0);
    sphere->SetThetaResolution(18);
    sphere->SetPhiResolution(12);
    jointMapper->SetInputData(jointPoints);
    jointMapper->SetSourceConnection(sphere->GetOutputPort());
    jointMapper->ScalingOff();
    jointMapper->OrientOff();
    jointMapper->SetScalarModeToUsePointFieldData();
    jointMapper->SelectColorArray("color");
    jointMapper->SetColorModeToDirectScalars();
    jointActor->SetMapper(jointMapper);
    jointActor->GetProperty()->SetSpecular(0.3);
    jointActor->GetProperty()->SetSpecularPower(20.0);

    tubes->SetInputData(boneLines);
    tubes->SetRadius(7.0);
    tubes->SetNumberOfSides(12);
    tubes->CappingOn();
    boneMapper->SetInputConnection(tubes->GetOutputPort());
    boneMapper->SetScalarModeToUsePointFieldData();
    boneMapper->SelectColorArray("color");
    boneMapper->SetColorModeToDirectScalars();
    boneActor->SetMapper(boneMapper);
    boneActor->GetProperty()->SetOpacity(0.9);
    rebuild();
  }

  Color colorOf(int joint) const {
    if (uniform) return uniformColor;
    if (joint < static_cast<int>(colors.size())) return colors[joint];
    return segmentColor(joint);
  }

  bool isParentValid(int joint) const {
    const int parent = parents[joint];
    return parent >= 0 && parent < joint;
  }

  void rebuild() {
    vtkNew<vtkPoints> jointPositions;
    jointPositions->SetDataTypeToDouble();
    vtkNew<vtkUnsignedCharArray> jointRgb;
    jointRgb->SetName("color");
    jointRgb->SetNumberOfComponents(3);
    vtkNew<vtkPoints> bonePoints;
    bonePoints->SetDataTypeToDouble();
    vtkNew<vtkUnsignedCharArray> boneRgb;
    boneRgb->SetName("color");
    boneRgb->SetNumberOfComponents(3);
    vtkNew<vtkCellArray> boneCells;
    bones = 0;

    for (int j = 0; j < static_cast<int>(joints.size()); ++j) {
      if (!joints[j].allFinite()) continue;
      unsigned char bytes[3];
      toBytes(colorOf(j), bytes);
      jointPositions->InsertNextPoint(joints[j].data());
      jointRgb->InsertNextTypedTuple(bytes);
      if (!isParentValid(j)) continue;
      const Eigen::Vector3d& from = joints[parents[j]];
      if (!from.allFinite() || (joints[j] - from).norm() < 1e-6) continue;
      // Each bone has its own two points so that it takes its child's colour end to end.
      const vtkIdType ids[2] = {bonePoints->InsertNextPoint(from.data()),
                                bonePoints->InsertNextPoint(joints[j].data())};
      boneRgb->InsertNextTypedTuple(bytes);
      boneRgb->InsertNextTypedTuple(bytes);
      boneCells->InsertNextCell(2, ids);
      ++bones;
    }
    jointPoints->Initialize();
    jointPoints->SetPoints(jointPositions);
    jointPoints->GetPointData()->AddArray(jointRgb);
    jointPoints->Modified();
    boneLines->Initialize();
    boneLines->SetPoints(bonePoints);
    boneLines->SetLines(boneCells);
    boneLines->GetPointData()->AddArray(boneRgb);
    boneLines->Modified();
    if (lines) {
      boneMapper->SetInputData(boneLines);
    } else {
      boneMapper->SetInputConnection(tubes->GetOutputPort());
    }
    updateVisibility();
  }

  void updateVisibility() {
    jointActor->SetVisibility(visible && jointPoints->GetNumberOfPoints() > 0);
    boneActor->SetVisibility(visible && bones > 0);
  }
};

SkeletonActor::SkeletonActor() : impl_(std::make_unique<Impl>()) {}
SkeletonActor::~SkeletonActor() = default;

void SkeletonActor::addTo(vtkRenderer* renderer) {
  renderer->AddActor(impl_->boneActor);
  renderer->AddActor(impl_->jointActor);
}

void SkeletonActor::removeFrom(vtkRenderer* renderer) {
  renderer->RemoveActor(impl_->boneActor);
  renderer->RemoveActor(impl_->jointActor);
}

void SkeletonActor::setVisible(bool visible) {
  impl_->visible = visible;
  impl_->updateVisibility();
}

bool SkeletonActor::isVisible() const { return impl_->visible; }

void SkeletonActor::setSkeleton(const std::vector<Eigen::Vector3d>& joints,
                                const std::vector<int>& parents) {
  if (joints.size() != parents.size()) {
    throw std::invalid_argument("SkeletonActor: one parent index per joint is needed");
  }
  impl_->joints = joints;
  impl_->parents = parents;
  impl_->rebuild();
}

void SkeletonActor::setJointPositions(const std::vector<Eigen::Vector3d>& joints) {
  if (joints.size() != impl_->parents.size()) {
    throw std::invalid_argument("SkeletonActor: joint count differs from the skeleton's");
  }
  impl_->joints = joints;
  impl_->rebuild();
}

void SkeletonActor::setJointColors(std::vector<Color> colors) {
  impl_->colors = std::move(colors);
  impl_->uniform = false;
  impl_->rebuild();
}

void SkeletonActor::setUniformColor(const Color& color) {
  impl_->uniformColor = color;
  impl_->uniform = true;
  impl_->rebuild();
}

void SkeletonActor::setJointRadius(double radius) { impl_->sphere->SetRadius(radius); }
double SkeletonActor::jointRadius() const { return impl_->sphere->GetRadius(); }
void SkeletonActor::setBoneRadius(double radius) { impl_->tubes->SetRadius(radius); }

void SkeletonActor::setBonesAsLines(bool lines) {
  impl_->lines = lines;
  impl_->boneActor->GetProperty()->SetLineWidth(lines ? 3.0f : 1.0f);
  impl_->rebuild();
}

int SkeletonActor::jointCount() const { return static_cast<int>(impl_->joints.size()); }
int SkeletonActor::boneCount() const { return impl_->bones; }
vtkActor* SkeletonActor::jointActor() const { return impl_->jointActor; }
vtkActor* SkeletonActor::boneActor() const { return impl_->boneActor; }

}  // namespace skelfit::viz
