#pragma once
// A polyline through points that breaks where a point is unknown (NaN), shared by the actors
// that draw trajectories.

#include <vtkCellArray.h>
#include <vtkPoints.h>

#include <Eigen/Core>
#include <cmath>
#include <vector>

namespace skelfit::viz::detail {

/// Appends the known points to `points` and one line cell per run of at least two consecutive
/// known points to `lines`. Returns the number of lines; `samples` gets the known points drawn.
inline int appendBrokenPolyline(const std::vector<Eigen::Vector3d>& path, vtkPoints* points,
                                vtkCellArray* lines, int* samples) {
  int pieces = 0;
  std::vector<vtkIdType> run;
  const auto flush = [&] {
    // A single known sample between gaps has no extent; it is not a line.
    if (run.size() >= 2) {
      lines->InsertNextCell(static_cast<vtkIdType>(run.size()), run.data());
      ++pieces;
    }
    run.clear();
  };
  for (const Eigen::Vector3d& p : path) {
    if (!std::isfinite(p.x()) || !std::isfinite(p.y()) || !std::isfinite(p.z())) {
      flush();
      continue;
    }
    run.push_back(points->InsertNextPoint(p.x(), p.y(), p.z()));
    ++*samples;
  }
  flush();
  return pieces;
}

}  // namespace skelfit::viz::detail
