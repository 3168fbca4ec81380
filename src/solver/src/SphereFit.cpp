#include "skelfit/solver/SphereFit.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <unordered_map>

namespace skelfit {

namespace {
constexpr double kMaxDensityWeight = 5.0;
}  // namespace

std::vector<double> densityWeights(const std::vector<Eigen::Vector3d>& points, int cellsPerAxis) {
  const size_t n = points.size();
  std::vector<double> weights(n, 1.0);
  if (n == 0 || cellsPerAxis < 1) return weights;
  Eigen::Vector3d low = points[0], high = points[0];
  for (const auto& p : points) {
    low = low.cwiseMin(p);
    high = high.cwiseMax(p);
  }
  const Eigen::Vector3d size = (high - low).cwiseMax(1e-9);
  const int k = cellsPerAxis;
  std::vector<int> cell(n);
  std::unordered_map<int, int> counts;
  for (size_t i = 0; i < n; ++i) {
    int index = 0;
    for (int c = 0; c < 3; ++c) {
      const int at = std::clamp(static_cast<int>((points[i][c] - low[c]) / size[c] * k), 0, k - 1);
      index = index * k + at;
    }
    cell[i] = index;
    ++counts[index];
  }
  double sum = 0.0;
  for (size_t i = 0; i < n; ++i) {
    weights[i] = 1.0 / counts[cell[i]];
    sum += weights[i];
  }
  for (double& w : weights) w *= static_cast<double>(n) / sum;
  // A lone point in a cell must not outweigh the whole trajectory: cap at kMaxDensityWeight times
  // the mean, then normalise again.
  sum = 0.0;
  for (double& w : weights) {
    w = std::min(w, kMaxDensityWeight);
    sum += w;
  }
  for (double& w : weights) w *= static_cast<double>(n) / sum;
  return weights;
}

PlaneFit fitPlane(const std::vector<Eigen::Vector3d>& points, const std::vector<double>& weights) {
  PlaneFit plane;
  double total = 0.0;
  for (size_t i = 0; i < points.size(); ++i) {
    plane.centroid += weights[i] * points[i];
    total += weights[i];
  }
  if (!(total > 0.0)) return plane;
  plane.centroid /= total;
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d d = points[i] - plane.centroid;
    scatter += weights[i] * d * d.transpose();
  }
  scatter /= total;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(scatter);
  const Eigen::Vector3d values = eigen.eigenvalues().cwiseMax(0.0);
  plane.normal = eigen.eigenvectors().col(0);
  plane.extents = values.cwiseSqrt();
  plane.planarity = values[1] > 0.0 ? std::sqrt(values[0] / values[1]) : 1.0;
  return plane;
}

namespace {

// Algebraic fit in D dimensions: |x|^2 = 2 c.x + k.
template <int D>
bool algebraic(const std::vector<Eigen::Matrix<double, D, 1>>& points,
               const std::vector<double>& weights, Eigen::Matrix<double, D, 1>* centre,
               double* radius) {
  using Vector = Eigen::Matrix<double, D + 1, 1>;
  Eigen::Matrix<double, D + 1, D + 1> normal = Eigen::Matrix<double, D + 1, D + 1>::Zero();
  Vector rhs = Vector::Zero();
  // Centre the data for conditioning.
  Eigen::Matrix<double, D, 1> mean = Eigen::Matrix<double, D, 1>::Zero();
  double total = 0.0;
  for (size_t i = 0; i < points.size(); ++i) {
    mean += weights[i] * points[i];
    total += weights[i];
  }
  if (!(total > 0.0) || points.size() < static_cast<size_t>(D + 1)) return false;
  mean /= total;
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Matrix<double, D, 1> x = points[i] - mean;
    Vector row;
    row.template head<D>() = 2.0 * x;
    row[D] = 1.0;
    const double w2 = weights[i] * weights[i];
    normal += w2 * row * row.transpose();
    rhs += w2 * row * x.squaredNorm();
  }
  Eigen::FullPivLU<Eigen::Matrix<double, D + 1, D + 1>> lu(normal);
  lu.setThreshold(1e-12);
  if (lu.rank() < D + 1) return false;
  const Vector solution = lu.solve(rhs);
  const Eigen::Matrix<double, D, 1> c = solution.template head<D>();
  const double r2 = solution[D] + c.squaredNorm();
  if (!(r2 > 0.0) || !std::isfinite(r2)) return false;
  *centre = c + mean;
  *radius = std::sqrt(r2);
  return true;
}

// Levenberg-Marquardt on (c, r) for residuals w_i (|x_i - c| - r).
template <int D>
int geometric(const std::vector<Eigen::Matrix<double, D, 1>>& points,
              const std::vector<double>& weights, int maxIterations,
              Eigen::Matrix<double, D, 1>* centre, double* radius) {
  using Parameters = Eigen::Matrix<double, D + 1, 1>;
  Parameters p;
  p.template head<D>() = *centre;
  p[D] = *radius;
  auto cost = [&](const Parameters& q, Eigen::Matrix<double, D + 1, D + 1>* jtj, Parameters* jtr) {
    double sum = 0.0;
    if (jtj) jtj->setZero();
    if (jtr) jtr->setZero();
    for (size_t i = 0; i < points.size(); ++i) {
      const Eigen::Matrix<double, D, 1> d = points[i] - q.template head<D>();
      const double norm = d.norm();
      const double residual = weights[i] * (norm - q[D]);
      sum += residual * residual;
      if (jtj && norm > 1e-12) {
        Parameters row;
        row.template head<D>() = -weights[i] * d / norm;
        row[D] = -weights[i];
        *jtj += row * row.transpose();
        *jtr += row * residual;
      }
    }
    return sum;
  };
  double lambda = 1e-3;
  int iteration = 0;
  Eigen::Matrix<double, D + 1, D + 1> jtj;
  Parameters jtr;
  double current = cost(p, &jtj, &jtr);
  for (; iteration < maxIterations; ++iteration) {
    bool improved = false;
    for (int attempt = 0; attempt < 10 && !improved; ++attempt) {
      Eigen::Matrix<double, D + 1, D + 1> damped = jtj;
      damped.diagonal() += lambda * jtj.diagonal().cwiseMax(1e-9);
      const Parameters step = damped.ldlt().solve(-jtr);
      const Parameters trial = p + step;
      const double next = cost(trial, nullptr, nullptr);
      if (next < current) {
        const double relative = (current - next) / std::max(current, 1e-300);
        p = trial;
        current = cost(p, &jtj, &jtr);
        lambda = std::max(lambda * 0.3, 1e-9);
        improved = true;
        if (relative < 1e-12 || step.norm() < 1e-9) iteration = maxIterations;
      } else {
        lambda *= 10.0;
      }
    }
    if (!improved) break;
  }
  *centre = p.template head<D>();
  *radius = std::abs(p[D]);
  return iteration;
}

// Marginal information of the centre of a D-dimensional fit (see the header).
template <int D>
Eigen::Matrix<double, D, D> centreInformation(
    const std::vector<Eigen::Matrix<double, D, 1>>& points, const std::vector<double>& weights,
    const Eigen::Matrix<double, D, 1>& centre, double radius) {
  using Parameters = Eigen::Matrix<double, D + 1, 1>;
  Eigen::Matrix<double, D + 1, D + 1> h = Eigen::Matrix<double, D + 1, D + 1>::Zero();
  double squares = 0.0;
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Matrix<double, D, 1> d = points[i] - centre;
    const double norm = d.norm();
    if (norm < 1e-12) continue;
    Parameters row;
    row.template head<D>() = -weights[i] * d / norm;
    row[D] = -weights[i];
    h += row * row.transpose();
    const double r = weights[i] * (norm - radius);
    squares += r * r;
  }
  const double dof = std::max<double>(1.0, static_cast<double>(points.size()) - (D + 1));
  const double variance = std::max(squares / dof, 1e-6);
  const Eigen::Matrix<double, D, D> schur =
      h.template topLeftCorner<D, D>() - h.template topRightCorner<D, 1>() *
                                             h.template bottomLeftCorner<1, D>() /
                                             std::max(h(D, D), 1e-300);
  return schur / variance;
}

double weightedRms(const std::vector<double>& residuals, const std::vector<double>& weights) {
  double sum = 0.0, total = 0.0;
  for (size_t i = 0; i < residuals.size(); ++i) {
    sum += weights[i] * residuals[i] * residuals[i];
    total += weights[i];
  }
  return total > 0.0 ? std::sqrt(sum / total) : 0.0;
}

}  // namespace

RotationFit algebraicSphere(const std::vector<Eigen::Vector3d>& points,
                            const std::vector<double>& weights) {
  RotationFit fit;
  fit.valid = algebraic<3>(points, weights, &fit.centre, &fit.radius);
  return fit;
}

RotationFit fitSphere(const std::vector<Eigen::Vector3d>& points,
                      const std::vector<double>& weights, int maxIterations) {
  RotationFit fit = algebraicSphere(points, weights);
  fit.planarity = fitPlane(points, weights).planarity;
  if (!fit.valid) return fit;
  fit.iterations = geometric<3>(points, weights, maxIterations, &fit.centre, &fit.radius);
  std::vector<double> residuals(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    residuals[i] = (points[i] - fit.centre).norm() - fit.radius;
  }
  fit.rmsResidual = weightedRms(residuals, weights);
  fit.valid = std::isfinite(fit.centre.squaredNorm()) && std::isfinite(fit.radius);
  if (fit.valid) {
    fit.information = centreInformation<3>(points, weights, fit.centre, fit.radius);
    measurePrecision(points, &fit);
  }
  return fit;
}

RotationFit fitCircle(const std::vector<Eigen::Vector3d>& points,
                      const std::vector<double>& weights, int maxIterations) {
  RotationFit fit;
  const PlaneFit plane = fitPlane(points, weights);
  fit.planarity = plane.planarity;
  fit.circle = true;
  fit.axis = plane.normal;
  const Eigen::Vector3d u = plane.normal.unitOrthogonal();
  const Eigen::Vector3d v = plane.normal.cross(u);
  std::vector<Eigen::Vector2d> flat(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d d = points[i] - plane.centroid;
    flat[i] = Eigen::Vector2d(d.dot(u), d.dot(v));
  }
  Eigen::Vector2d centre;
  if (!algebraic<2>(flat, weights, &centre, &fit.radius)) return fit;
  fit.iterations = geometric<2>(flat, weights, maxIterations, &centre, &fit.radius);
  fit.centre = plane.centroid + centre.x() * u + centre.y() * v;
  std::vector<double> residuals(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    const double height = (points[i] - plane.centroid).dot(plane.normal);
    residuals[i] = std::hypot((flat[i] - centre).norm() - fit.radius, height);
  }
  fit.rmsResidual = weightedRms(residuals, weights);
  fit.valid = std::isfinite(fit.centre.squaredNorm()) && std::isfinite(fit.radius);
  if (fit.valid) {
    const Eigen::Matrix2d information = centreInformation<2>(flat, weights, centre, fit.radius);
    Eigen::Matrix<double, 3, 2> basis;
    basis << u, v;
    fit.information = basis * information * basis.transpose();
    measurePrecision(points, &fit);
  }
  return fit;
}

void measurePrecision(const std::vector<Eigen::Vector3d>& points, RotationFit* fit) {
  if (points.empty()) return;
  std::vector<double> deviations(points.size());
  std::vector<Eigen::Vector3d> directions(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    Eigen::Vector3d d = points[i] - fit->centre;
    if (fit->circle) d -= d.dot(fit->axis) * fit->axis;
    deviations[i] = std::abs(d.norm() - fit->radius);
    directions[i] = d.normalized();
  }
  const size_t rank = static_cast<size_t>(0.99 * (deviations.size() - 1));
  std::nth_element(deviations.begin(), deviations.begin() + rank, deviations.end());
  fit->maxDeviation = deviations[rank];
  double alpha = 0.0;
  if (fit->circle) {
    // The arc covered is the full turn minus the largest empty gap between the angles.
    const Eigen::Vector3d u = fit->axis.unitOrthogonal();
    const Eigen::Vector3d v = fit->axis.cross(u);
    std::vector<double> angles(points.size());
    for (size_t i = 0; i < points.size(); ++i) {
      angles[i] = std::atan2(directions[i].dot(v), directions[i].dot(u));
    }
    std::sort(angles.begin(), angles.end());
    double gap = angles.front() + 2.0 * M_PI - angles.back();
    for (size_t i = 1; i < angles.size(); ++i) gap = std::max(gap, angles[i] - angles[i - 1]);
    alpha = 2.0 * M_PI - gap;
  } else {
    // Angular diameter of the directions by two farthest-point passes.
    auto farthest = [&](const Eigen::Vector3d& from) {
      size_t best = 0;
      double lowest = 2.0;
      for (size_t i = 0; i < directions.size(); ++i) {
        const double c = directions[i].dot(from);
        if (c < lowest) {
          lowest = c;
          best = i;
        }
      }
      return best;
    };
    const size_t a = farthest(directions[0]);
    const size_t b = farthest(directions[a]);
    alpha = std::acos(std::clamp(directions[a].dot(directions[b]), -1.0, 1.0));
  }
  fit->arcDegrees = alpha * 180.0 / M_PI;
  const double denominator = 1.0 - std::cos(alpha / 2.0);
  fit->precision = denominator > 1e-12 ? fit->maxDeviation / denominator
                                       : std::numeric_limits<double>::infinity();
}

}  // namespace skelfit
