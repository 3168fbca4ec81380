#pragma once
// Ceres cost functors of the skeleton adjustment (paper section 3.5, Fig. 10, and eq. 12).
//
// The template's joint j sits, in the lab, at
//
//   x_j = t_root + Q_root * D_root * D_a1 * ... * D_ak * (p_j t_j)          (eq. 12)
//
// with D_a = T(p_a t_a) R_a G_a over the chain of ancestors a of j, p the bone-length
// coefficients and G_a the DOF rotation of articulation a. For articulations with three DOFs G_a
// is a unit quaternion (w, x, y, z) on ceres::QuaternionManifold, which has no singularity (an
// arm abducted near 90 degrees passes through the singularity of the template's Euler order);
// otherwise G_a = Rot(a_0, q_0) * Rot(a_1, q_1) * ... with the DOF angles as parameters.

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

namespace skelfit {

/// One articulation of a kinematic chain as the functors see it.
struct ChainLink {
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();     ///< t_a (mm)
  Eigen::Quaterniond rest = Eigen::Quaterniond::Identity();  ///< R_a
  std::vector<Eigen::Vector3d> axes;                         ///< DOF axes when the DOFs are angles
  /// Index of the DOF parameter block in the cost's parameter list; -1 when the link has none.
  int dofBlock = -1;
  bool quaternion = false;  ///< the DOF block is a quaternion (4) rather than angles
  int scaleBlock = -1;      ///< index of the coefficient p_a block; -1: the constant fixedScale
  double fixedScale = 1.0;
};

/// Rotates v by angle q about the unit axis a (Rodrigues), for any scalar type.
template <typename T>
void rotateAboutAxis(const Eigen::Vector3d& a, const T& q, T v[3]) {
  const T c = cos(q), s = sin(q);
  const T dot = T(a.x()) * v[0] + T(a.y()) * v[1] + T(a.z()) * v[2];
  const T cross[3] = {T(a.y()) * v[2] - T(a.z()) * v[1], T(a.z()) * v[0] - T(a.x()) * v[2],
                      T(a.x()) * v[1] - T(a.y()) * v[0]};
  for (int i = 0; i < 3; ++i) v[i] = v[i] * c + cross[i] * s + T(a[i]) * dot * (T(1) - c);
}

/// Residual (3): r = w (x_j(P) - y), the lab position of joint j by eq. 12 minus its estimate y.
/// Parameter blocks: 0 the root position (3), 1 the root quaternion (4), then the blocks that
/// the links name (DOF blocks, coefficients). The target and the weight are read through
/// pointers, so that one problem can be re-solved frame after frame.
struct ChainJointCost {
  std::vector<ChainLink> links;  ///< root first; the last link is joint j itself
  const Eigen::Vector3d* target = nullptr;
  const double* weight = nullptr;

  template <typename T>
  bool operator()(T const* const* parameters, T* residuals) const {
    T p[3];
    const ChainLink& last = links.back();
    const T lastScale = last.scaleBlock >= 0 ? parameters[last.scaleBlock][0] : T(last.fixedScale);
    for (int i = 0; i < 3; ++i) p[i] = lastScale * T(last.translation[i]);
    for (int k = static_cast<int>(links.size()) - 2; k >= 0; --k) {
      const ChainLink& link = links[k];
      if (link.dofBlock >= 0) {
        const T* dofs = parameters[link.dofBlock];
        if (link.quaternion) {
          T rotated[3];
          ceres::QuaternionRotatePoint(dofs, p, rotated);
          for (int i = 0; i < 3; ++i) p[i] = rotated[i];
        } else {
          for (int d = static_cast<int>(link.axes.size()) - 1; d >= 0; --d) {
            rotateAboutAxis(link.axes[d], dofs[d], p);
          }
        }
      }
      const T rest[4] = {T(link.rest.w()), T(link.rest.x()), T(link.rest.y()), T(link.rest.z())};
      T rotated[3];
      ceres::UnitQuaternionRotatePoint(rest, p, rotated);
      const T scale = link.scaleBlock >= 0 ? parameters[link.scaleBlock][0] : T(link.fixedScale);
      for (int i = 0; i < 3; ++i) p[i] = rotated[i] + scale * T(link.translation[i]);
    }
    T lab[3];
    ceres::QuaternionRotatePoint(parameters[1], p, lab);
    const T w(*weight);
    for (int i = 0; i < 3; ++i) residuals[i] = w * (lab[i] + parameters[0][i] - T((*target)[i]));
    return true;
  }

  /// Builds the cost; blockSizes lists the size of every parameter block after the first two, in
  /// parameter-list order (the indices the links use, minus two).
  static ceres::CostFunction* Create(std::vector<ChainLink> links,
                                     const std::vector<int>& blockSizes,
                                     const Eigen::Vector3d* target, const double* weight) {
    auto* functor = new ChainJointCost{std::move(links), target, weight};
    auto* cost = new ceres::DynamicAutoDiffCostFunction<ChainJointCost, 4>(functor);
    cost->AddParameterBlock(3);
    cost->AddParameterBlock(4);
    for (int size : blockSizes) cost->AddParameterBlock(size);
    cost->SetNumResiduals(3);
    return cost;
  }
};

/// Residual (1): r = w (p - p0), a prior on a bone-length coefficient.
struct ScalePriorCost {
  double prior = 1.0;
  double weight = 1.0;
  template <typename T>
  bool operator()(const T* scale, T* residual) const {
    residual[0] = T(weight) * (scale[0] - T(prior));
    return true;
  }
  static ceres::CostFunction* Create(double prior, double weight) {
    return new ceres::AutoDiffCostFunction<ScalePriorCost, 1, 1>(new ScalePriorCost{prior, weight});
  }
};

/// Residual (N): r = w (q - q0), a prior on N DOF angles (radians).
template <int N>
struct AnglePriorCost {
  Eigen::Matrix<double, N, 1> prior;
  double weight = 1.0;
  template <typename T>
  bool operator()(const T* angles, T* residual) const {
    Eigen::Map<const Eigen::Matrix<T, N, 1>> q(angles);
    Eigen::Map<Eigen::Matrix<T, N, 1>> r(residual);
    r = T(weight) * (q - prior.template cast<T>());
    return true;
  }
  static ceres::CostFunction* Create(const Eigen::Matrix<double, N, 1>& prior, double weight) {
    return new ceres::AutoDiffCostFunction<AnglePriorCost, N, N>(new AnglePriorCost{prior, weight});
  }
};

/// Residual (3): r = 2 w vec(q0^-1 * q), about w times the rotation angle (radians) between the
/// unit quaternions q and q0 (w, x, y, z), as a rotation vector.
struct QuaternionPriorCost {
  Eigen::Vector4d prior = Eigen::Vector4d(1, 0, 0, 0);  ///< q0 as (w, x, y, z)
  double weight = 1.0;
  template <typename T>
  bool operator()(const T* q, T* residual) const {
    const T inverse[4] = {T(prior[0]), T(-prior[1]), T(-prior[2]), T(-prior[3])};
    T relative[4];
    ceres::QuaternionProduct(inverse, q, relative);
    for (int i = 0; i < 3; ++i) residual[i] = T(2.0 * weight) * relative[i + 1];
    return true;
  }
  static ceres::CostFunction* Create(const Eigen::Vector4d& prior, double weight) {
    return new ceres::AutoDiffCostFunction<QuaternionPriorCost, 3, 4>(
        new QuaternionPriorCost{prior, weight});
  }
};

}  // namespace skelfit
