#include "mimic/tracking/ml_estimator.h"

#include <ceres/ceres.h>
#include <ceres/jet.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

#include "core/text_format.h"
#include "mimic/core/check.h"
#include "tracking/intensity_residual.h"

namespace mimic {
namespace {

// Pixels this close to the border are not compared: bicubic interpolation
// there would read clamped values.
constexpr double kBorder = 2.0;
// An Illumination's gain stays within [kMinGain, 1 / kMinGain].
constexpr double kMinGain = 0.5;

// Right Jacobian of SO(3): R(w + d) ~= R(w) Exp(Jr(w) d).
Eigen::Matrix3d RightJacobian(const Eigen::Vector3d& w) {
  const double theta2 = w.squaredNorm();
  const Eigen::Matrix3d W = Hat(w);
  if (theta2 < 1e-10) return Eigen::Matrix3d::Identity() - 0.5 * W + W * W / 6.0;
  const double theta = std::sqrt(theta2);
  return Eigen::Matrix3d::Identity() - (1 - std::cos(theta)) / theta2 * W +
         (theta - std::sin(theta)) / (theta2 * theta) * W * W;
}

bool ProjectWithJacobian(const Camera& camera, const Eigen::Vector3d& point, Eigen::Vector2d* pixel,
                         Eigen::Matrix<double, 2, 3>* jacobian) {
  using Jet = ceres::Jet<double, 3>;
  if (!(point.z() > 1e-6)) return false;
  const Vector3<Jet> p(Jet(point.x(), 0), Jet(point.y(), 1), Jet(point.z(), 2));
  const Vector2<Jet> q = camera.Project(p);
  *pixel = Eigen::Vector2d(q.x().a, q.y().a);
  jacobian->row(0) = q.x().v.transpose();
  jacobian->row(1) = q.y().v.transpose();
  return pixel->allFinite();
}

// All observation points of one link at one pyramid level as one residual
// block: one Ceres block with N residuals keeps the solver's per-block
// overhead out of the loop over points.
class LinkCostFunction : public ceres::CostFunction {
 public:
  LinkCostFunction(const ImagePyramid& frame, int level,
                   const std::vector<PointObservation>& points,
                   const std::vector<double>& inverse_sigma, const Eigen::Vector3d& center,
                   bool with_translation, bool with_illumination, const double* illumination)
      : grid_(frame.image(level).ptr<float>(), 0, frame.image(level).rows, 0,
              frame.image(level).cols),
        image_(grid_),
        camera_(frame.camera(level)),
        level_(level),
        points_(points),
        inverse_sigma_(inverse_sigma),
        center_(center),
        with_translation_(with_translation),
        illumination_block_(with_illumination ? (with_translation ? 2 : 1) : -1),
        fixed_gain_(illumination[0]),
        fixed_bias_(illumination[1]) {
    set_num_residuals(static_cast<int>(points.size()));
    mutable_parameter_block_sizes()->push_back(3);
    if (with_translation) mutable_parameter_block_sizes()->push_back(3);
    if (with_illumination) mutable_parameter_block_sizes()->push_back(2);
  }

  // Parameter blocks: rotation, then translation (a root), then (gain, bias).
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const Eigen::Map<const Eigen::Vector3d> w(parameters[0]);
    const Eigen::Vector3d t =
        with_translation_ ? Eigen::Vector3d(Eigen::Map<const Eigen::Vector3d>(parameters[1]))
                          : Eigen::Vector3d::Zero();
    const int ib = illumination_block_;
    const double gain = ib >= 0 ? parameters[ib][0] : fixed_gain_;
    const double bias = ib >= 0 ? parameters[ib][1] : fixed_bias_;
    const Eigen::Matrix3d rotation = RotationFromVector(Eigen::Vector3d(w));
    const bool want_w = jacobians && jacobians[0];
    const bool want_t = jacobians && with_translation_ && jacobians[1];
    double* want_i = jacobians && ib >= 0 ? jacobians[ib] : nullptr;
    const Eigen::Matrix3d right_jacobian =
        want_w ? RightJacobian(Eigen::Vector3d(w)) : Eigen::Matrix3d::Identity();
    for (size_t i = 0; i < points_.size(); ++i) {
      const Eigen::Vector3d arm = points_[i].point - center_;
      const Eigen::Vector3d rotated = rotation * arm;
      const Eigen::Vector3d moved = rotated + center_ + t;
      Eigen::Vector2d pixel;
      Eigen::Matrix<double, 2, 3> d_pixel;
      Eigen::RowVector3d d_point = Eigen::RowVector3d::Zero();
      residuals[i] = 0;
      double d_gain = 0, d_bias = 0;
      if (ProjectWithJacobian(camera_, moved, &pixel, &d_pixel) &&
          camera_.Contains(pixel, -kBorder)) {
        double value, d_row, d_col;
        image_.Evaluate(pixel.y(), pixel.x(), &value, &d_row, &d_col);
        const double weight = inverse_sigma_[i];
        const double reference = points_[i].source->intensity[level_];
        residuals[i] = (value - gain * reference - bias) * weight;
        d_point = weight * Eigen::RowVector2d(d_col, d_row) * d_pixel;
        d_gain = -reference * weight;
        d_bias = -weight;
      }
      if (want_i) {
        want_i[2 * i] = d_gain;
        want_i[2 * i + 1] = d_bias;
      }
      // d(R(w) x)/dw = -R(w) [x]x Jr(w);  d P'/dt = I.
      if (want_w) {
        Eigen::Map<Eigen::RowVector3d>(jacobians[0] + 3 * i) =
            -d_point * rotation * Hat(arm) * right_jacobian;
      }
      if (want_t) Eigen::Map<Eigen::RowVector3d>(jacobians[1] + 3 * i) = d_point;
    }
    return true;
  }

 private:
  ImageGrid grid_;
  ImageInterpolator image_;
  const Camera& camera_;
  int level_;
  const std::vector<PointObservation>& points_;
  const std::vector<double>& inverse_sigma_;
  Eigen::Vector3d center_;
  bool with_translation_;
  int illumination_block_;          // index of (gain, bias) in the parameters; -1: not estimated
  double fixed_gain_, fixed_bias_;  // (gain, bias) when not estimated
};

// 1 / sigma_i for every point at one level, at the current estimate.
std::vector<double> InverseSigmas(const ImagePyramid& frame, int level,
                                  const std::vector<PointObservation>& points,
                                  const Eigen::Vector3d& center, const LinkMotion& motion,
                                  const ErrorModelOptions& options) {
  const Camera& camera = frame.camera(level);
  const Eigen::Matrix3d rotation = RotationFromVector(motion.rotation);
  std::vector<double> inverse(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    const PointObservation& p = points[i];
    const Eigen::Vector3d moved = rotation * (p.point - center) + center + motion.translation;
    const Eigen::Vector3d normal = rotation * p.normal;
    const Eigen::Matrix3d position =
        options.use_position_error
            ? Eigen::Matrix3d(rotation * p.position_covariance * rotation.transpose())
            : Eigen::Matrix3d::Zero();
    const double variance = IntensityErrorVariance(
        p.source->gradient[level], ProjectionJacobian(camera, moved), position, normal, options);
    // A point the motion takes behind the camera has no error model (its
    // projection's Jacobian is not finite): it gets no weight, rather than
    // a NaN that fails the whole solve.
    const double weight = 1.0 / std::sqrt(variance);
    inverse[i] = std::isfinite(weight) ? weight : 0.0;
  }
  return inverse;
}

SolverTermination FromCeres(ceres::TerminationType type) {
  switch (type) {
    case ceres::CONVERGENCE: return SolverTermination::kConvergence;
    case ceres::NO_CONVERGENCE: return SolverTermination::kNoConvergence;
    case ceres::FAILURE: return SolverTermination::kFailure;
    case ceres::USER_SUCCESS: return SolverTermination::kUserSuccess;
    case ceres::USER_FAILURE: return SolverTermination::kUserFailure;
  }
  return SolverTermination::kFailure;
}

// Returns the iterations Ceres took; *termination says how it ended.
int Solve(ceres::CostFunction* cost, double huber, LinkMotion* motion, bool with_translation,
          double* illumination, int max_iterations, SolverTermination* termination) {
  ceres::Problem::Options problem_options;
  ceres::Problem problem(problem_options);
  ceres::LossFunction* loss = huber > 0 ? new ceres::HuberLoss(huber) : nullptr;
  std::vector<double*> blocks = {motion->rotation.data()};
  if (with_translation) blocks.push_back(motion->translation.data());
  if (illumination) blocks.push_back(illumination);
  problem.AddResidualBlock(cost, loss, blocks);
  if (illumination) {
    // A gain near zero would fit any uniform patch (a model flung far away
    // projects into one): brightness may change, not vanish.
    problem.SetParameterLowerBound(illumination, 0, kMinGain);
    problem.SetParameterUpperBound(illumination, 0, 1 / kMinGain);
  }
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  options.max_num_iterations = max_iterations;
  options.num_threads = 1;
  options.logging_type = ceres::SILENT;
  options.function_tolerance = 1e-10;
  options.parameter_tolerance = 1e-10;
  options.gradient_tolerance = 1e-14;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  *termination = FromCeres(summary.termination_type);
  return summary.num_successful_steps + summary.num_unsuccessful_steps;
}

}  // namespace

bool ErrorModelOptions::IsValid(std::string* why) const {
  std::string problem;
  if (!(camera_noise_sigma > 0)) {
    problem = "camera_noise_sigma must be a positive number of grey levels, got " +
              FormatNumber(camera_noise_sigma);
  } else if (!(shape_sigma >= 0)) {
    problem = "shape_sigma must be >= 0 m, got " + FormatNumber(shape_sigma);
  }
  if (why) *why = problem;
  return problem.empty();
}

bool EstimatorOptions::IsValid(std::string* why) const {
  std::string problem;
  if (!error_model.IsValid(&problem)) {
    problem = "error_model." + problem;
  } else if (!(max_iterations > 0)) {
    problem = "max_iterations must be positive, got " + std::to_string(max_iterations);
  } else if (!(reweightings >= 0)) {
    problem = "reweightings must be >= 0, got " + std::to_string(reweightings);
  } else if (!(update_tolerance >= 0)) {
    problem = "update_tolerance must be >= 0, got " + FormatNumber(update_tolerance);
  } else if (!(huber_threshold >= 0)) {
    problem = "huber_threshold must be >= 0 sigmas, got " + FormatNumber(huber_threshold);
  }
  if (why) *why = problem;
  return problem.empty();
}

const char* SolverTerminationName(SolverTermination termination) {
  switch (termination) {
    case SolverTermination::kNotSolved: return "not solved";
    case SolverTermination::kConvergence: return "convergence";
    case SolverTermination::kNoConvergence: return "no convergence";
    case SolverTermination::kFailure: return "failure";
    case SolverTermination::kUserSuccess: return "user success";
    case SolverTermination::kUserFailure: return "user failure";
  }
  return "?";
}

double IntensityErrorVariance(const Eigen::Vector2d& gradient,
                              const Eigen::Matrix<double, 2, 3>& projection_jacobian,
                              const Eigen::Matrix3d& position_covariance,
                              const Eigen::Vector3d& normal, const ErrorModelOptions& options) {
  const double s2 = options.shape_sigma * options.shape_sigma;
  const Eigen::Matrix3d spatial = position_covariance + s2 * normal * normal.transpose();
  const Eigen::RowVector3d g = gradient.transpose() * projection_jacobian;  // grey levels per metre
  const double sn = options.camera_noise_sigma;
  return 2 * sn * sn + g * spatial * g.transpose();
}

Eigen::Matrix<double, 2, 3> ProjectionJacobian(const Camera& camera, const Eigen::Vector3d& point) {
  Eigen::Vector2d pixel;
  Eigen::Matrix<double, 2, 3> jacobian = Eigen::Matrix<double, 2, 3>::Zero();
  ProjectWithJacobian(camera, point, &pixel, &jacobian);
  return jacobian;
}

LinkMotion MotionBetween(const Rigid3d& before, const Rigid3d& after) {
  LinkMotion motion;
  motion.rotation = RotationVectorFromMatrix(after.rotation * before.rotation.transpose());
  motion.translation = after.translation - before.translation;
  return motion;
}

EstimateSummary EstimateLinkMotion(const ImagePyramid& frame,
                                   const std::vector<PointObservation>& points,
                                   const Eigen::Vector3d& center, bool estimate_translation,
                                   const EstimatorOptions& options, LinkMotion* motion, int levels,
                                   Illumination* illumination) {
  MIMIC_CHECK(motion != nullptr);
  MIMIC_CHECK(levels >= 0);
  if (levels == 0 || levels > frame.levels()) levels = frame.levels();
  EstimateSummary summary;
  summary.points_given = static_cast<int>(points.size());
  if (points.size() < (estimate_translation ? 6u : 3u)) {
    summary.message = "too few observation points";
    return summary;
  }
  for (const PointObservation& p : points) {
    if (!p.source || p.source->intensity.size() < size_t(levels) ||
        p.source->gradient.size() < size_t(levels)) {
      summary.message = "observation points have fewer pyramid levels than the frame";
      return summary;
    }
  }
  if (!estimate_translation) motion->translation.setZero();
  // (gain, bias), solved for in place when estimated.
  const bool with_illumination = illumination && options.estimate_illumination;
  double photometric[2] = {1, 0};
  if (with_illumination) {
    photometric[0] = std::clamp(illumination->gain, kMinGain, 1 / kMinGain);
    photometric[1] = illumination->bias;
  }

  // Coarse to fine: each level starts where the coarser one ended.
  for (int level = levels - 1; level >= 0; --level) {
    const int solves = level == 0 ? 1 + options.reweightings : 1;
    for (int s = 0; s < solves; ++s) {
      const LinkMotion before = *motion;
      const std::vector<double> inverse_sigma =
          InverseSigmas(frame, level, points, center, *motion, options.error_model);
      // The illumination is estimated at full resolution only: at the coarse
      // levels a free gain and bias flatten the cost of a far-off start (the
      // gain at its bound, the bias taking up the mean) and narrow the basin
      // the levels are for; there it stays at its start.
      const bool illumination_here = with_illumination && level == 0;
      auto* cost = new LinkCostFunction(frame, level, points, inverse_sigma, center,
                                        estimate_translation, illumination_here, photometric);
      summary.iterations += Solve(cost, options.huber_threshold, motion, estimate_translation,
                                  illumination_here ? photometric : nullptr, options.max_iterations,
                                  &summary.termination);
      const double change = std::max((motion->rotation - before.rotation).norm(),
                                     (motion->translation - before.translation).norm());
      if (s > 0 && change < options.update_tolerance) break;
    }
  }
  if (!motion->rotation.allFinite() || !motion->translation.allFinite() ||
      !std::isfinite(photometric[0]) || !std::isfinite(photometric[1])) {
    summary.message = "the estimate is not finite";
    return summary;
  }
  if (with_illumination) *illumination = {photometric[0], photometric[1]};

  // Residual and covariance at the solution, full resolution.
  const std::vector<double> inverse_sigma =
      InverseSigmas(frame, 0, points, center, *motion, options.error_model);
  LinkCostFunction cost(frame, 0, points, inverse_sigma, center, estimate_translation,
                        with_illumination, photometric);
  const int n = static_cast<int>(points.size());
  const int k = estimate_translation ? 6 : 3;       // motion parameters
  const int all = k + (with_illumination ? 2 : 0);  // ... and (gain, bias)
  std::vector<double> residuals(n);
  Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> jw(n, 3), jt(n, 3);
  Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor> ji(n, 2);
  std::vector<double*> jacobians = {jw.data()};
  std::vector<const double*> parameters = {motion->rotation.data()};
  if (estimate_translation) {
    jacobians.push_back(jt.data());
    parameters.push_back(motion->translation.data());
  }
  if (with_illumination) {
    jacobians.push_back(ji.data());
    parameters.push_back(photometric);
  }
  cost.Evaluate(parameters.data(), residuals.data(), jacobians.data());
  Eigen::MatrixXd j(n, all);
  j.leftCols(3) = jw;
  if (estimate_translation) j.middleCols(3, 3) = jt;
  if (with_illumination) j.rightCols(2) = ji;
  double sum2 = 0;
  int used = 0;
  for (int i = 0; i < n; ++i) {
    if (residuals[i] == 0 && j.row(i).isZero()) continue;  // left the image
    const double fd = residuals[i] / inverse_sigma[i];
    // A point the final motion sends nowhere (a non-finite projection) says
    // nothing about the fit; counted, it made the frame's RMS NaN.
    if (!std::isfinite(fd) || !j.row(i).allFinite()) continue;
    sum2 += fd * fd;
    ++used;
  }
  summary.points_in_image = used;
  summary.residual_rms = used > 0 ? std::sqrt(sum2 / used) : 0;
  const Eigen::MatrixXd information = j.transpose() * j;
  Eigen::LDLT<Eigen::MatrixXd> ldlt(information);
  if (used >= all && ldlt.info() == Eigen::Success && ldlt.isPositive()) {
    summary.covariance.topLeftCorner(k, k) =
        ldlt.solve(Eigen::MatrixXd::Identity(all, all)).topLeftCorner(k, k);
  }
  summary.usable = used >= all && summary.covariance.allFinite();
  if (!summary.usable) summary.message = "too few observation points inside the image";
  return summary;
}

}  // namespace mimic
