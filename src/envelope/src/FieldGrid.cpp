// Sampling the implicit body on a grid and polygonising its zero level set with VTK.

#include <vtkCellArray.h>
#include <vtkFloatArray.h>
#include <vtkFlyingEdges3D.h>
#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <thread>

#include "EnvelopeInternal.h"
#include "skelfit/core/Error.h"

namespace skelfit::envelope::detail {
namespace {

// Grids beyond this many samples are refused (a 2 m actor at 2 mm is ~ 60 M).
constexpr double kMaxSamples = 120e6;

}  // namespace

FieldGrid sampleUnionField(const std::vector<PrimitiveShape>& shapes, double spacing,
                           double blend) {
  if (shapes.empty()) throw std::runtime_error("envelope: no primitives to sample");
  // Values are exact within this distance of a primitive's box, which covers every sample next to
  // the surface; farther samples keep the positive background value.
  const double margin = 2.0 * spacing + blend;
  Eigen::Vector3d lower = shapes.front().boxMin, upper = shapes.front().boxMax;
  for (const PrimitiveShape& s : shapes) {
    lower = lower.cwiseMin(s.boxMin);
    upper = upper.cwiseMax(s.boxMax);
  }
  lower.array() -= margin;
  upper.array() += margin;
  FieldGrid grid;
  grid.origin = lower;
  grid.spacing = spacing;
  double samples = 1.0;
  for (int a = 0; a < 3; ++a) {
    grid.size[a] = static_cast<int>(std::ceil((upper[a] - lower[a]) / spacing)) + 1;
    samples *= grid.size[a];
  }
  if (samples > kMaxSamples) {
    throw InputError(ErrorKind::kInvalid, "",
                     "envelope: the sampling grid would hold " +
                         std::to_string(static_cast<long long>(samples)) +
                         " samples; use a coarser grid (gridMm)");
  }
  const int nx = grid.size[0], ny = grid.size[1], nz = grid.size[2];
  const float background = static_cast<float>(margin);
  grid.values.assign(static_cast<size_t>(nx) * ny * nz, background);

  // Slabs of z planes per thread; each primitive touches only the samples of its box.
  const auto sampleSlab = [&](int zBegin, int zEnd) {
    for (const PrimitiveShape& s : shapes) {
      std::array<int, 3> from{}, to{};
      for (int a = 0; a < 3; ++a) {
        from[a] =
            std::max(0, static_cast<int>(std::floor((s.boxMin[a] - margin - lower[a]) / spacing)));
        to[a] = std::min(grid.size[a] - 1,
                         static_cast<int>(std::ceil((s.boxMax[a] + margin - lower[a]) / spacing)));
      }
      const int z0 = std::max(from[2], zBegin), z1 = std::min(to[2], zEnd - 1);
      for (int z = z0; z <= z1; ++z) {
        for (int y = from[1]; y <= to[1]; ++y) {
          float* row = grid.values.data() + (static_cast<size_t>(z) * ny + y) * nx;
          Eigen::Vector3d x(lower[0], lower[1] + y * spacing, lower[2] + z * spacing);
          for (int i = from[0]; i <= to[0]; ++i) {
            x[0] = lower[0] + i * spacing;
            const double f = s.field(x);
            const double current = row[i];
            row[i] = static_cast<float>(current >= margin ? std::min(f, current)
                                                          : smoothMin(current, f, blend));
          }
        }
      }
    }
  };
  const int threads = std::clamp(static_cast<int>(std::thread::hardware_concurrency()), 1, 8);
  std::vector<std::thread> workers;
  const int perThread = (nz + threads - 1) / threads;
  for (int t = 0; t < threads; ++t) {
    const int zBegin = t * perThread, zEnd = std::min(nz, zBegin + perThread);
    if (zBegin < zEnd) workers.emplace_back(sampleSlab, zBegin, zEnd);
  }
  for (std::thread& worker : workers) worker.join();

  // No sample exactly on the level set: it would make zero-area triangles.
  const float epsilon = static_cast<float>(1e-4 * spacing);
  for (float& v : grid.values) {
    if (std::abs(v) < epsilon) v = v < 0 ? -epsilon : epsilon;
  }
  return grid;
}

TriangleMesh polygonise(const FieldGrid& grid) {
  vtkNew<vtkImageData> image;
  image->SetDimensions(grid.size[0], grid.size[1], grid.size[2]);
  image->SetSpacing(grid.spacing, grid.spacing, grid.spacing);
  image->SetOrigin(grid.origin[0], grid.origin[1], grid.origin[2]);
  vtkNew<vtkFloatArray> scalars;
  scalars->SetName("field");
  // VTK reads the samples in place and never frees them (save = 1).
  scalars->SetArray(const_cast<float*>(grid.values.data()),
                    static_cast<vtkIdType>(grid.values.size()), 1);
  image->GetPointData()->SetScalars(scalars);

  vtkNew<vtkFlyingEdges3D> contour;
  contour->SetInputData(image);
  contour->SetValue(0, 0.0);
  contour->ComputeNormalsOff();
  contour->ComputeGradientsOff();
  contour->ComputeScalarsOff();
  contour->InterpolateAttributesOff();
  contour->Update();
  vtkPolyData* output = contour->GetOutput();

  TriangleMesh mesh;
  vtkPoints* points = output->GetPoints();
  if (points == nullptr) return mesh;
  mesh.vertices.resize(points->GetNumberOfPoints());
  for (vtkIdType i = 0; i < points->GetNumberOfPoints(); ++i) {
    double p[3];
    points->GetPoint(i, p);
    mesh.vertices[i] = Eigen::Vector3f(static_cast<float>(p[0]), static_cast<float>(p[1]),
                                       static_cast<float>(p[2]));
  }
  vtkCellArray* polys = output->GetPolys();
  mesh.triangles.reserve(polys->GetNumberOfCells());
  vtkIdType count = 0;
  const vtkIdType* ids = nullptr;
  for (polys->InitTraversal(); polys->GetNextCell(count, ids);) {
    if (count != 3) continue;
    mesh.triangles.push_back(
        {static_cast<int>(ids[0]), static_cast<int>(ids[1]), static_cast<int>(ids[2])});
  }
  return mesh;
}

}  // namespace skelfit::envelope::detail
