#include "skelfit/solver/PoseSolver.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <array>
#include <cmath>

#include "skelfit/core/Error.h"

namespace skelfit {

namespace {

constexpr double kPi = 3.14159265358979323846;
// Most parameters one target can depend on (root and its chain of articulations).
constexpr int kMaxColumns = 96;
// The root orientation's prior acts as if on a point this far from the root (mm).
constexpr double kRootLeverSquared = 100.0 * 100.0;

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

Eigen::Matrix3d expMap(const Eigen::Vector3d& w) {
  const double angle = w.norm();
  if (angle < 1e-12) return Eigen::Matrix3d::Identity() + skew(w);
  return Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
}

Eigen::Vector3d logMap(const Eigen::Matrix3d& r) {
  const Eigen::AngleAxisd aa(r);
  return aa.angle() * aa.axis();
}

double wrapNear(double angle, double reference) {
  while (angle - reference > kPi) angle -= 2 * kPi;
  while (angle - reference < -kPi) angle += 2 * kPi;
  return angle;
}

Eigen::Matrix3d composeAngles(const Eigen::Vector3d& a0, const Eigen::Vector3d& a1,
                              const Eigen::Vector3d& a2, const Eigen::Vector3d& q) {
  return (Eigen::AngleAxisd(q[0], a0) * Eigen::AngleAxisd(q[1], a1) * Eigen::AngleAxisd(q[2], a2))
      .toRotationMatrix();
}

// R = Rx(a) Ry(b) Rz(c): both solutions (b and pi - b). At gimbal lock (cos b = 0) only a + c
// (or a - c) is defined: a keeps the hint's value (`nearA`) and c takes the rest.
void decomposeXyz(const Eigen::Matrix3d& r, double nearA, Eigen::Vector3d* first,
                  Eigen::Vector3d* second) {
  // cos b from the first row (better conditioned than asin near the lock).
  const double cb = std::hypot(r(0, 0), r(0, 1));
  const double b = std::atan2(r(0, 2), cb);
  if (cb < 1e-6) {
    const double sum = std::atan2(r(1, 0), r(1, 1));
    const double a = nearA;
    const double c = b > 0 ? sum - a : sum + a;
    *first = Eigen::Vector3d(a, b, c);
    *second = *first;
    return;
  }
  const double a = std::atan2(-r(1, 2), r(2, 2));
  const double c = std::atan2(-r(0, 1), r(0, 0));
  *first = Eigen::Vector3d(a, b, c);
  *second = Eigen::Vector3d(a + kPi, kPi - b, c + kPi);
}

}  // namespace

Eigen::Vector3d PointTarget::nearestPoint(const Eigen::Vector3d& observedLocal) const {
  if (model == TargetModel::kFixed) return local;
  Eigen::Vector3d v = observedLocal - local;
  if (model == TargetModel::kCircle) v -= axis * axis.dot(v);
  const double length = v.norm();
  // An observation on the axis (or at the centre) is equally near every point: keep the mean one.
  if (!(length > 1e-9)) return restPoint();
  return local + (radius / length) * v;
}

Eigen::Vector3d PointTarget::restPoint() const {
  return model == TargetModel::kFixed ? local : Eigen::Vector3d(local + radius * reference);
}

PointTarget attachmentTarget(int segment, const MarkerAttachment& attachment) {
  if (!attachment.circle) return PointTarget{segment, *attachment.localPosition, attachment.weight};
  const SlidingCircle& circle = *attachment.circle;
  PointTarget target{segment, circle.centre, attachment.weight, TargetModel::kCircle};
  target.axis = circle.axis;
  target.radius = circle.radius;
  target.reference = circle.reference;
  return target;
}

std::optional<SlidingCircle> slidingCircle(const PointTarget& target) {
  if (target.model != TargetModel::kCircle) return std::nullopt;
  return SlidingCircle{target.axis, target.local, target.radius, target.reference};
}

bool PoseSolverSettings::isValid(std::string* why) const {
  auto fail = [&](const char* message) {
    if (why) *why = message;
    return false;
  };
  if (maxIterations < 1) return fail("maxIterations must be at least 1");
  if (!(huberMm >= 0.0)) return fail("huberMm must be >= 0");
  if (!(priorWeight >= 0.0)) return fail("priorWeight must be >= 0");
  if (!(restWeight >= 0.0)) return fail("restWeight must be >= 0");
  if (!(stepTolerance > 0.0)) return fail("stepTolerance must be > 0");
  if (!(costTolerance >= 0.0)) return fail("costTolerance must be >= 0");
  return true;
}

Eigen::Vector3d decomposeRotation(const Eigen::Matrix3d& rotation, const Eigen::Vector3d& a0,
                                  const Eigen::Vector3d& a1, const Eigen::Vector3d& a2,
                                  const Eigen::Vector3d* hint) {
  Eigen::Matrix3d basis;
  basis << a0.normalized(), a1.normalized(), a2.normalized();
  const double orthogonality = (basis.transpose() * basis - Eigen::Matrix3d::Identity()).norm();
  Eigen::Vector3d candidates[2];
  if (orthogonality < 1e-9) {
    const double sign = basis.determinant() > 0 ? 1.0 : -1.0;
    decomposeXyz(basis.transpose() * rotation * basis, hint ? sign * (*hint)[0] : 0.0,
                 &candidates[0], &candidates[1]);
    candidates[0] *= sign;
    candidates[1] *= sign;
  } else {
    // General axes: Gauss-Newton on the rotation error from the orthogonalised guess.
    Eigen::Vector3d q = hint ? *hint : Eigen::Vector3d::Zero();
    for (int iteration = 0; iteration < 50; ++iteration) {
      const Eigen::Vector3d error = logMap(composeAngles(a0, a1, a2, q).transpose() * rotation);
      if (error.norm() < 1e-13) break;
      Eigen::Matrix3d jacobian;
      for (int k = 0; k < 3; ++k) {
        Eigen::Vector3d dq = q;
        dq[k] += 1e-7;
        jacobian.col(k) =
            (logMap(composeAngles(a0, a1, a2, q).transpose() * composeAngles(a0, a1, a2, dq))) /
            1e-7;
      }
      q += jacobian.colPivHouseholderQr().solve(error);
    }
    candidates[0] = candidates[1] = q;
  }
  if (!hint) return candidates[0];
  Eigen::Vector3d best = candidates[0];
  double bestDistance = 1e300;
  for (auto candidate : candidates) {
    for (int k = 0; k < 3; ++k) candidate[k] = wrapNear(candidate[k], (*hint)[k]);
    const double distance = (candidate - *hint).squaredNorm();
    if (distance < bestDistance) {
      bestDistance = distance;
      best = candidate;
    }
  }
  return best;
}

PoseSolver::PoseSolver(const SkeletonTemplate& skeleton, std::vector<PointTarget> targets,
                       PoseSolverSettings settings)
    : skeleton_(skeleton), targets_(std::move(targets)), settings_(settings) {
  const int n = skeleton.articulationCount();
  dofOffset_.resize(n);
  tangentOffset_.assign(n, -1);
  ballJoint_.assign(n, 0);
  ancestors_.resize(n);
  int dofs = 0;
  tangentSize_ = 6;
  for (int i = 0; i < n; ++i) {
    const Articulation& a = skeleton.articulation(i);
    dofOffset_[i] = dofs;
    dofs += static_cast<int>(a.dofs.size());
    for (int j = i; j >= 0; j = skeleton.articulation(j).parent) ancestors_[i].push_back(j);
    if (a.parent < 0 || a.dofs.empty()) continue;  // root DOFs are held at rest
    if (a.dofs.size() == 3) {
      Eigen::Matrix3d basis;
      basis << a.dofs[0].axis, a.dofs[1].axis, a.dofs[2].axis;
      ballJoint_[i] = std::abs(basis.determinant()) > 0.5 ? 1 : 0;
    }
    tangentOffset_[i] = tangentSize_;
    tangentSize_ += ballJoint_[i] ? 3 : static_cast<int>(a.dofs.size());
  }
  for (int i = 0; i < n; ++i) {
    int columns = 6;
    for (int j : ancestors_[i]) {
      if (tangentOffset_[j] >= 0) {
        columns += ballJoint_[j] ? 3 : static_cast<int>(skeleton.articulation(j).dofs.size());
      }
    }
    if (columns > kMaxColumns) {
      throw InputError(ErrorKind::kUnsupported, "",
                       "template '" + skeleton.name() + "': the chain to '" +
                           skeleton.articulation(i).name + "' has " + std::to_string(columns) +
                           " parameters; at most " + std::to_string(kMaxColumns) +
                           " are supported");
    }
  }
}

namespace {

// Solves A x = b for a symmetric positive definite A given by its lower triangle, which is
// overwritten by its Cholesky factor. Left-looking, one matrix-vector product per column: at the
// sizes of a pose (tens of parameters) this is several times faster than a blocked factorisation.
// Returns false (x unspecified) when A is not numerically positive definite.
bool solveCholesky(Eigen::MatrixXd* a, const Eigen::VectorXd& b, Eigen::VectorXd* x) {
  Eigen::MatrixXd& l = *a;
  const Eigen::Index n = l.rows();
  for (Eigen::Index j = 0; j < n; ++j) {
    if (j > 0) {
      l.col(j).tail(n - j).noalias() -= l.block(j, 0, n - j, j) * l.row(j).head(j).transpose();
    }
    const double d = l(j, j);
    if (!(d > 0.0) || !std::isfinite(d)) return false;
    l.col(j).tail(n - j) /= std::sqrt(d);
  }
  *x = b;
  l.triangularView<Eigen::Lower>().solveInPlace(*x);
  l.triangularView<Eigen::Lower>().transpose().solveInPlace(*x);
  return x->allFinite();
}

// The solve's working state: root pose, per-articulation local DOF rotation and angles.
struct State {
  Eigen::Vector3d rootPosition;
  Eigen::Matrix3d rootRotation;
  std::vector<Eigen::Matrix3d> ballRotation;  // per articulation (ball joints only)
  std::vector<double> angles;                 // Pose::dofValues layout
};

}  // namespace

// One frame's solve: its observations, its state and the kinematics of that state, and the
// steps of the Levenberg-Marquardt iteration (PoseSolver::solve).
class PoseSolver::Solve {
 public:
  Solve(const PoseSolver& solver, const Eigen::Vector3d* observed, const std::uint8_t* seen,
        const Pose& start, const Pose* prior);

  /// Iterates from the start; the report's iterations and convergence.
  PoseFitReport run();
  /// Writes the state into `pose` (ball joints decomposed near its current DOF values) and the
  /// report's seen targets and RMS distance.
  void finish(Pose* pose, PoseFitReport* report) const;

 private:
  std::array<Eigen::Vector3d, 3> axesOf(int i) const {
    const auto& d = skeleton_.articulation(i).dofs;
    return {d[0].axis, d[1].axis, d[2].axis};
  }
  // Forward kinematics of `s` into world_; with `withAxes`, each free parameter's world axis
  // too.
  void kinematics(const State& s, bool withAxes);
  // Lab position of target k's model point for the current kinematics: a sliding target's
  // point nearest its observation. Linearising about that point (held fixed in the segment
  // frame) majorises the distance to the circle or sphere; each step is accepted only when it
  // lowers the cost.
  Eigen::Vector3d modelPoint(size_t k) const;
  // Cost of a state: robust data term + priors (evaluated after kinematics()).
  double cost(const State& s) const;
  void applyStep(const State& from, const Eigen::VectorXd& step, State* to) const;
  // The normal equations at state_ (after kinematics(state_, true)): the targets', then the
  // priors'.
  void formNormalEquations();
  void addTarget(size_t k);
  void addPriors();
  // Levenberg-Marquardt: retries with more damping until the cost decreases (at most 8 times).
  // Whether it did; `step` is the last step tried.
  bool dampedStep(Eigen::VectorXd* step);

  const PoseSolver& solver_;
  const SkeletonTemplate& skeleton_;
  const PoseSolverSettings& settings_;
  const Eigen::Vector3d* observed_;
  const std::uint8_t* seen_;
  const Pose* prior_;
  const int n_, m_;
  const double lp_, lr_;  // the prior's and the rest's squared weights

  State state_, candidate_;
  double currentCost_ = 0.0;
  double lambda_ = 1e-3;
  // Prior and rest rotations of ball joints.
  std::vector<Eigen::Matrix3d> priorBall_, restBall_;
  Eigen::Matrix3d priorRoot_ = Eigen::Matrix3d::Identity();
  std::vector<Eigen::Isometry3d> world_;
  // World axis of each free parameter.
  std::vector<Eigen::Vector3d> parameterAxis_;

  Eigen::MatrixXd hessian_;
  Eigen::VectorXd gradient_;
  Eigen::Matrix<double, 3, Eigen::Dynamic> compact_;
  Eigen::MatrixXd damped_;
  std::vector<int> columns_;
};

PoseSolver::Solve::Solve(const PoseSolver& solver, const Eigen::Vector3d* observed,
                         const std::uint8_t* seen, const Pose& start, const Pose* prior)
    : solver_(solver),
      skeleton_(solver.skeleton_),
      settings_(solver.settings_),
      observed_(observed),
      seen_(seen),
      prior_(prior),
      n_(solver.skeleton_.articulationCount()),
      m_(solver.tangentSize_),
      lp_(settings_.priorWeight * settings_.priorWeight),
      lr_(settings_.restWeight * settings_.restWeight),
      priorBall_(n_),
      restBall_(n_),
      world_(n_),
      parameterAxis_(m_),
      hessian_(m_, m_),
      gradient_(m_),
      compact_(3, m_),
      damped_(m_, m_) {
  state_.rootPosition = start.rootPosition;
  state_.rootRotation = start.rootOrientation.normalized().toRotationMatrix();
  state_.angles = start.dofValues;
  state_.ballRotation.assign(n_, Eigen::Matrix3d::Identity());
  // Root articulation DOFs are held at rest.
  for (size_t k = 0; k < skeleton_.articulation(0).dofs.size(); ++k) {
    state_.angles[k] = skeleton_.articulation(0).dofs[k].restValue;
  }
  // Each ball joint's rotation from its start angles, its rest and its prior rotations.
  for (int i = 0; i < n_; ++i) {
    if (!solver_.ballJoint_[i]) continue;
    const auto axes = axesOf(i);
    const double* q = &state_.angles[solver_.dofOffset_[i]];
    state_.ballRotation[i] =
        composeAngles(axes[0], axes[1], axes[2], Eigen::Vector3d(q[0], q[1], q[2]));
    const auto& d = skeleton_.articulation(i).dofs;
    restBall_[i] = composeAngles(axes[0], axes[1], axes[2],
                                 Eigen::Vector3d(d[0].restValue, d[1].restValue, d[2].restValue));
    if (prior_) {
      const double* p = &prior_->dofValues[solver_.dofOffset_[i]];
      priorBall_[i] = composeAngles(axes[0], axes[1], axes[2], Eigen::Vector3d(p[0], p[1], p[2]));
    }
  }
  if (prior_) priorRoot_ = prior_->rootOrientation.normalized().toRotationMatrix();
  candidate_ = state_;
  columns_.reserve(m_);
}

void PoseSolver::Solve::kinematics(const State& s, bool withAxes) {
  for (int i = 0; i < n_; ++i) {
    const Articulation& a = skeleton_.articulation(i);
    Eigen::Isometry3d parent = Eigen::Isometry3d::Identity();
    if (a.parent < 0) {
      parent.translation() = s.rootPosition;
      parent.linear() = s.rootRotation;
    } else {
      parent = world_[a.parent];
    }
    Eigen::Isometry3d local = Eigen::Isometry3d::Identity();
    local.translation() = a.lengthScale * a.restTranslation;
    Eigen::Matrix3d rotation = parent.linear() * a.restRotation.toRotationMatrix();
    const int t = solver_.tangentOffset_[i];
    if (solver_.ballJoint_[i]) {
      rotation = rotation * s.ballRotation[i];
      if (withAxes) {
        for (int k = 0; k < 3; ++k) parameterAxis_[t + k] = rotation.col(k);
      }
    } else {
      for (size_t k = 0; k < a.dofs.size(); ++k) {
        if (withAxes && t >= 0) parameterAxis_[t + k] = rotation * a.dofs[k].axis;
        rotation = rotation * Eigen::AngleAxisd(s.angles[solver_.dofOffset_[i] + k], a.dofs[k].axis)
                                  .toRotationMatrix();
      }
    }
    world_[i].translation() = parent * local.translation();
    world_[i].linear() = rotation;
  }
}

Eigen::Vector3d PoseSolver::Solve::modelPoint(size_t k) const {
  const PointTarget& target = solver_.targets_[k];
  const Eigen::Isometry3d& frame = world_[target.segment];
  if (target.model == TargetModel::kFixed) return frame * target.local;
  return frame * target.nearestPoint(frame.inverse() * observed_[k]);
}

double PoseSolver::Solve::cost(const State& s) const {
  const double huber = settings_.huberMm;
  double total = 0.0;
  for (size_t k = 0; k < solver_.targets_.size(); ++k) {
    if (!seen_[k]) continue;
    const PointTarget& target = solver_.targets_[k];
    const double d = target.weight * (observed_[k] - modelPoint(k)).norm();
    total += (huber > 0.0 && d > huber) ? 2.0 * huber * d - huber * huber : d * d;
  }
  if (prior_ && lp_ > 0) {
    total += lp_ * (s.rootPosition - prior_->rootPosition).squaredNorm();
    total +=
        lp_ * kRootLeverSquared * logMap(s.rootRotation * priorRoot_.transpose()).squaredNorm();
  }
  for (int i = 0; i < n_; ++i) {
    if (solver_.tangentOffset_[i] < 0) continue;
    if (solver_.ballJoint_[i]) {
      if (prior_ && lp_ > 0) {
        total += lp_ * logMap(priorBall_[i].transpose() * s.ballRotation[i]).squaredNorm();
      }
      total += lr_ * logMap(restBall_[i].transpose() * s.ballRotation[i]).squaredNorm();
    } else {
      const auto& dofs = skeleton_.articulation(i).dofs;
      for (size_t k = 0; k < dofs.size(); ++k) {
        const double q = s.angles[solver_.dofOffset_[i] + k];
        if (prior_ && lp_ > 0) {
          const double dq = q - prior_->dofValues[solver_.dofOffset_[i] + k];
          total += lp_ * dq * dq;
        }
        total += lr_ * (q - dofs[k].restValue) * (q - dofs[k].restValue);
      }
    }
  }
  return total;
}

void PoseSolver::Solve::applyStep(const State& from, const Eigen::VectorXd& step,
                                  State* result) const {
  State& to = *result;
  to = from;
  to.rootPosition += step.segment<3>(0);
  to.rootRotation = expMap(step.segment<3>(3)) * from.rootRotation;
  for (int i = 0; i < n_; ++i) {
    const int t = solver_.tangentOffset_[i];
    if (t < 0) continue;
    if (solver_.ballJoint_[i]) {
      to.ballRotation[i] = from.ballRotation[i] * expMap(step.segment<3>(t));
    } else {
      const auto& dofs = skeleton_.articulation(i).dofs;
      for (size_t k = 0; k < dofs.size(); ++k) {
        double& q = to.angles[solver_.dofOffset_[i] + k];
        q += step[t + static_cast<int>(k)];
        if (settings_.respectLimits) q = std::clamp(q, dofs[k].lowerLimit, dofs[k].upperLimit);
      }
    }
  }
}

void PoseSolver::Solve::addTarget(size_t k) {
  const PointTarget& target = solver_.targets_[k];
  const Eigen::Vector3d p = modelPoint(k);
  const Eigen::Vector3d r = target.weight * (observed_[k] - p);
  const double w = huberWeight(r.norm(), settings_.huberMm);
  // Columns touched: root (0..5) and the parameters of the target's ancestors, gathered in a
  // compact block then scattered into the normal equations.
  columns_.clear();
  int count = 0;
  for (int c = 0; c < 3; ++c) {
    compact_.col(count++) = Eigen::Vector3d::Unit(c);
    columns_.push_back(c);
  }
  const Eigen::Vector3d fromRoot = p - state_.rootPosition;
  for (int c = 0; c < 3; ++c) {
    compact_.col(count++) = Eigen::Vector3d::Unit(c).cross(fromRoot);
    columns_.push_back(3 + c);
  }
  for (int j : solver_.ancestors_[target.segment]) {
    const int t = solver_.tangentOffset_[j];
    if (t < 0) continue;
    const int size =
        solver_.ballJoint_[j] ? 3 : static_cast<int>(skeleton_.articulation(j).dofs.size());
    const Eigen::Vector3d arm = p - world_[j].translation();
    for (int c = 0; c < size; ++c) {
      compact_.col(count++) = parameterAxis_[t + c].cross(arm);
      columns_.push_back(t + c);
    }
  }
  // On a circle, the distance does not change to first order as the nearest point slides along
  // the circle's tangent u (the angle is free per frame): the Gauss-Newton Jacobian of the
  // distance is the point's with its component along u taken out, (I - u u^T) J. Without it
  // every step also turns the segment to drag the point along the circle, and the solve
  // converges several times more slowly.
  if (target.model == TargetModel::kCircle) {
    const Eigen::Isometry3d& frame = world_[target.segment];
    const Eigen::Vector3d radial = frame.inverse() * p - target.local;
    const Eigen::Vector3d tangent = frame.linear() * target.axis.cross(radial);
    if (tangent.norm() > 1e-9) {
      const Eigen::Vector3d u = tangent.normalized();
      for (int a = 0; a < count; ++a) compact_.col(a) -= u * u.dot(compact_.col(a));
    }
  }
  // Only the lower triangle of the normal equations is formed (the Cholesky reads no more);
  // with three rows per target, dot products beat a general matrix product.
  const double ww = w * target.weight * target.weight;
  const double wr = w * target.weight;
  for (int a = 0; a < count; ++a) {
    const Eigen::Vector3d ca = compact_.col(a);
    const int ia = columns_[a];
    gradient_[ia] += wr * ca.dot(r);
    for (int b = a; b < count; ++b) {
      const int ib = columns_[b];
      const double v = ww * ca.dot(compact_.col(b));
      if (ia >= ib) {
        hessian_(ia, ib) += v;
      } else {
        hessian_(ib, ia) += v;
      }
    }
  }
}

// Priors: residual lambda * (x - x0) with unit Jacobian in the tangent.
void PoseSolver::Solve::addPriors() {
  if (prior_ && lp_ > 0) {
    for (int c = 0; c < 3; ++c) hessian_(c, c) += lp_;
    gradient_.segment<3>(0) -= lp_ * (state_.rootPosition - prior_->rootPosition);
    for (int c = 0; c < 3; ++c) hessian_(3 + c, 3 + c) += lp_ * kRootLeverSquared;
    gradient_.segment<3>(3) -=
        lp_ * kRootLeverSquared * logMap(state_.rootRotation * priorRoot_.transpose());
  }
  for (int i = 0; i < n_; ++i) {
    const int t = solver_.tangentOffset_[i];
    if (t < 0) continue;
    if (solver_.ballJoint_[i]) {
      for (int c = 0; c < 3; ++c) hessian_(t + c, t + c) += lr_ + (prior_ ? lp_ : 0.0);
      gradient_.segment<3>(t) -= lr_ * logMap(restBall_[i].transpose() * state_.ballRotation[i]);
      if (prior_ && lp_ > 0) {
        gradient_.segment<3>(t) -= lp_ * logMap(priorBall_[i].transpose() * state_.ballRotation[i]);
      }
    } else {
      const auto& dofs = skeleton_.articulation(i).dofs;
      for (size_t k = 0; k < dofs.size(); ++k) {
        const int c = t + static_cast<int>(k);
        const double q = state_.angles[solver_.dofOffset_[i] + k];
        hessian_(c, c) += lr_ + (prior_ ? lp_ : 0.0);
        gradient_[c] -= lr_ * (q - dofs[k].restValue);
        if (prior_ && lp_ > 0) {
          gradient_[c] -= lp_ * (q - prior_->dofValues[solver_.dofOffset_[i] + k]);
        }
      }
    }
  }
}

void PoseSolver::Solve::formNormalEquations() {
  hessian_.setZero();
  gradient_.setZero();
  for (size_t k = 0; k < solver_.targets_.size(); ++k) {
    if (seen_[k]) addTarget(k);
  }
  addPriors();
}

bool PoseSolver::Solve::dampedStep(Eigen::VectorXd* step) {
  for (int attempt = 0; attempt < 8; ++attempt) {
    damped_ = hessian_;
    for (int c = 0; c < m_; ++c) damped_(c, c) += lambda_ * (hessian_(c, c) + 1e-6);
    if (!solveCholesky(&damped_, gradient_, step)) {
      lambda_ *= 10;
      continue;
    }
    applyStep(state_, *step, &candidate_);
    kinematics(candidate_, false);
    const double candidateCost = cost(candidate_);
    if (candidateCost <= currentCost_) {
      state_ = candidate_;
      currentCost_ = candidateCost;
      lambda_ = std::max(lambda_ * 0.3, 1e-7);
      return true;
    }
    lambda_ *= 10;
  }
  return false;
}

PoseFitReport PoseSolver::Solve::run() {
  PoseFitReport report;
  kinematics(state_, true);
  currentCost_ = cost(state_);
  Eigen::VectorXd step;
  for (int iteration = 0; iteration < settings_.maxIterations; ++iteration) {
    report.iterations = iteration + 1;
    formNormalEquations();
    const double costBefore = currentCost_;
    const bool improved = dampedStep(&step);
    kinematics(state_, true);
    if (!improved || step.lpNorm<Eigen::Infinity>() < settings_.stepTolerance ||
        costBefore - currentCost_ <= settings_.costTolerance * costBefore) {
      report.converged = true;
      break;
    }
  }
  return report;
}

void PoseSolver::Solve::finish(Pose* pose, PoseFitReport* report) const {
  // Back to the template's DOF values.
  pose->rootPosition = state_.rootPosition;
  pose->rootOrientation = Eigen::Quaterniond(state_.rootRotation).normalized();
  std::vector<double> angles = state_.angles;
  for (int i = 0; i < n_; ++i) {
    if (!solver_.ballJoint_[i]) continue;
    const auto axes = axesOf(i);
    double* q = &angles[solver_.dofOffset_[i]];
    const int o = solver_.dofOffset_[i];
    const Eigen::Vector3d hint(pose->dofValues[o], pose->dofValues[o + 1], pose->dofValues[o + 2]);
    const Eigen::Vector3d decomposed =
        decomposeRotation(state_.ballRotation[i], axes[0], axes[1], axes[2], &hint);
    q[0] = decomposed[0];
    q[1] = decomposed[1];
    q[2] = decomposed[2];
  }
  pose->dofValues = angles;

  double sum = 0.0;
  for (size_t k = 0; k < solver_.targets_.size(); ++k) {
    if (!seen_[k]) continue;
    sum += (observed_[k] - modelPoint(k)).squaredNorm();
    ++report->seenTargets;
  }
  report->rmsMm = report->seenTargets ? std::sqrt(sum / report->seenTargets) : 0.0;
}

PoseFitReport PoseSolver::solve(const Eigen::Vector3d* observed, const std::uint8_t* seen,
                                Pose* pose, const Pose* prior) const {
  if (static_cast<int>(pose->dofValues.size()) != skeleton_.dofCount()) {
    pose->dofValues = skeleton_.restDofValues();
  }
  Solve solve(*this, observed, seen, *pose, prior);
  PoseFitReport report = solve.run();
  solve.finish(pose, &report);
  return report;
}

void PoseSolver::predict(const Pose& pose, std::vector<Eigen::Vector3d>* positions) const {
  std::vector<Eigen::Isometry3d> world;
  forwardKinematics(skeleton_, pose, &world);
  positions->resize(targets_.size());
  for (size_t k = 0; k < targets_.size(); ++k) {
    (*positions)[k] = world[targets_[k].segment] * targets_[k].restPoint();
  }
}

}  // namespace skelfit
