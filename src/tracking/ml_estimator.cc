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
// An Illumination's gain stays within [kMinGain, 1 / kMinGain], each
// component of its light within kMaxLight ambients.
constexpr double kMinGain = 0.5;
constexpr double kMaxLight = 10;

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

// The photometric part of the model (Illumination), as the cost sees it:
// which of it is estimated, and the values of what is not.
struct Photometry {
  bool estimate_gain_bias = false;
  bool estimate_light = false;
  double gain = 1, bias = 0;                        // when not estimated
  Eigen::Vector3d light = Eigen::Vector3d::Zero();  // when not estimated
};

// Shading factors 1 + light . s below this are taken as this: a surface
// turned from the light still gets the ambient's share, and a ratio of two
// shadings must not divide by zero.
constexpr double kMinShading = 0.1;

// All observation points of one link at one pyramid level as one residual
// block: one Ceres block with N residuals keeps the solver's per-block
// overhead out of the loop over points.
class LinkCostFunction : public ceres::CostFunction {
 public:
  LinkCostFunction(const ImagePyramid& frame, int level,
                   const std::vector<PointObservation>& points,
                   const std::vector<double>& inverse_sigma, const Eigen::Vector3d& center,
                   bool with_translation, const Photometry& photometry)
      : grid_(frame.image(level).ptr<float>(), 0, frame.image(level).rows, 0,
              frame.image(level).cols),
        image_(grid_),
        camera_(frame.camera(level)),
        level_(level),
        points_(points),
        inverse_sigma_(inverse_sigma),
        center_(center),
        with_translation_(with_translation),
        photometry_(photometry),
        shading_(photometry.estimate_light || !photometry.light.isZero()) {
    set_num_residuals(static_cast<int>(points.size()));
    mutable_parameter_block_sizes()->push_back(3);
    if (with_translation) mutable_parameter_block_sizes()->push_back(3);
    int next = with_translation ? 2 : 1;
    if (photometry.estimate_gain_bias) {
      gain_bias_block_ = next++;
      mutable_parameter_block_sizes()->push_back(2);
    }
    if (photometry.estimate_light) {
      light_block_ = next++;
      mutable_parameter_block_sizes()->push_back(3);
    }
  }

  // Parameter blocks: rotation, then translation (a root), then (gain,
  // bias), then the light, each when estimated.
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const Eigen::Map<const Eigen::Vector3d> w(parameters[0]);
    const Eigen::Vector3d t =
        with_translation_ ? Eigen::Vector3d(Eigen::Map<const Eigen::Vector3d>(parameters[1]))
                          : Eigen::Vector3d::Zero();
    const int gb = gain_bias_block_, lb = light_block_;
    const double gain = gb >= 0 ? parameters[gb][0] : photometry_.gain;
    const double bias = gb >= 0 ? parameters[gb][1] : photometry_.bias;
    const Eigen::Vector3d light =
        lb >= 0 ? Eigen::Vector3d(Eigen::Map<const Eigen::Vector3d>(parameters[lb]))
                : photometry_.light;
    const Eigen::Matrix3d rotation = RotationFromVector(Eigen::Vector3d(w));
    const bool want_w = jacobians && jacobians[0];
    const bool want_t = jacobians && with_translation_ && jacobians[1];
    double* want_gb = jacobians && gb >= 0 ? jacobians[gb] : nullptr;
    double* want_light = jacobians && lb >= 0 ? jacobians[lb] : nullptr;
    const Eigen::Matrix3d right_jacobian =
        want_w ? RightJacobian(Eigen::Vector3d(w)) : Eigen::Matrix3d::Identity();
    for (size_t i = 0; i < points_.size(); ++i) {
      const Eigen::Vector3d arm = points_[i].point - center_;
      const Eigen::Vector3d rotated = rotation * arm;
      const Eigen::Vector3d moved = rotated + center_ + t;
      Eigen::Vector2d pixel;
      Eigen::Matrix<double, 2, 3> d_pixel;
      Eigen::RowVector3d d_point = Eigen::RowVector3d::Zero();
      Eigen::RowVector3d d_rotation = Eigen::RowVector3d::Zero();     // through the shading
      Eigen::RowVector3d d_translation = Eigen::RowVector3d::Zero();  // the same
      Eigen::RowVector3d d_light = Eigen::RowVector3d::Zero();
      residuals[i] = 0;
      double d_gain = 0, d_bias = 0;
      if (ProjectWithJacobian(camera_, moved, &pixel, &d_pixel) &&
          camera_.Contains(pixel, -kBorder)) {
        double value, d_row, d_col;
        SampleAlong(pixel, points_[i].frame_path, &value, &d_row, &d_col);
        const double weight = inverse_sigma_[i];
        const double reference = points_[i].ReferenceIntensity(level_);
        double shading = 1;  // (1 + light . s) / (1 + light . s_0)
        if (shading_) {
          const Eigen::Vector3d& s0 = points_[i].source->reference_lighting;
          const Eigen::Vector3d n = rotation * points_[i].normal;
          const Eigen::Vector3d s = LightingBasis(moved, n);
          const double before = 1 + light.dot(s0), now = 1 + light.dot(s);
          const double den = std::max(before, kMinShading), num = std::max(now, kMinShading);
          shading = num / den;
          const double scale = gain * reference * weight / den;
          if (now > kMinShading && (want_w || want_t)) {
            // s = (n_x, n_y, -n . p / |p|) with n = R n_link, p the moved point:
            // d n/dw = -R [n_link]x Jr, d p/dw = -R [arm]x Jr, d p/dt = I, and
            // a^T R [x]x = ((R^T a) x x)^T keeps it to vectors.
            const double length = moved.norm();
            const Eigen::Vector3d ray = moved / length;
            const double along = light[2];
            const Eigen::Vector3d n_d_ray = (n - n.dot(ray) * ray) / length;  // d(n . ray)/dp
            if (want_w) {
              const Eigen::Vector3d by_normal =
                  Eigen::Vector3d(light[0], light[1], 0) - along * ray;
              d_rotation = scale *
                           ((rotation.transpose() * by_normal).cross(points_[i].normal) -
                            along * (rotation.transpose() * n_d_ray).cross(arm))
                               .transpose() *
                           right_jacobian;
            }
            if (want_t) d_translation = scale * along * n_d_ray.transpose();
          }
          if (want_light) {
            Eigen::Vector3d d = Eigen::Vector3d::Zero();
            if (now > kMinShading) d += s;
            if (before > kMinShading) d -= shading * s0;
            d_light = -scale * d.transpose();
          }
        }
        residuals[i] = (value - gain * reference * shading - bias) * weight;
        d_point = weight * Eigen::RowVector2d(d_col, d_row) * d_pixel;
        d_gain = -reference * shading * weight;
        d_bias = -weight;
      }
      if (want_gb) {
        want_gb[2 * i] = d_gain;
        want_gb[2 * i + 1] = d_bias;
      }
      if (want_light) Eigen::Map<Eigen::RowVector3d>(want_light + 3 * i) = d_light;
      // d(R(w) x)/dw = -R(w) [x]x Jr(w);  d P'/dt = I.
      if (want_w) {
        Eigen::Map<Eigen::RowVector3d>(jacobians[0] + 3 * i) =
            -d_point * rotation * Hat(arm) * right_jacobian + d_rotation;
      }
      if (want_t) Eigen::Map<Eigen::RowVector3d>(jacobians[1] + 3 * i) = d_point + d_translation;
    }
    return true;
  }

 private:
  // The frame's mean intensity and gradient along PATH (level-0 pixels)
  // centred on PIXEL, a sample a pixel or less apart; at PIXEL alone when
  // the path is under half a pixel at this level.
  void SampleAlong(const Eigen::Vector2d& pixel, const Eigen::Vector2d& path, double* value,
                   double* d_row, double* d_col) const {
    const Eigen::Vector2d step = path / double(1 << level_);
    const double length = step.norm();
    if (!(length >= 0.5)) {
      image_.Evaluate(pixel.y(), pixel.x(), value, d_row, d_col);
      return;
    }
    const int samples = int(std::ceil(length)) + 1;
    *value = *d_row = *d_col = 0;
    for (int s = 0; s < samples; ++s) {
      const Eigen::Vector2d at = pixel + (double(s) / (samples - 1) - 0.5) * step;
      double v, dr, dc;
      image_.Evaluate(at.y(), at.x(), &v, &dr, &dc);
      *value += v;
      *d_row += dr;
      *d_col += dc;
    }
    *value /= samples;
    *d_row /= samples;
    *d_col /= samples;
  }

  ImageGrid grid_;
  ImageInterpolator image_;
  const Camera& camera_;
  int level_;
  const std::vector<PointObservation>& points_;
  const std::vector<double>& inverse_sigma_;
  Eigen::Vector3d center_;
  bool with_translation_;
  Photometry photometry_;
  bool shading_;              // whether the light enters at all
  int gain_bias_block_ = -1;  // index of (gain, bias) in the parameters; -1: not estimated
  int light_block_ = -1;      // index of the light; -1: not estimated
};

// The prior on the light, two Gaussians in one: no shading give or take
// light_prior_sigma, and the last frame's light give or take
// light_change_sigma (the scene's light does not jump between frames).
class LightPrior : public ceres::SizedCostFunction<3, 3> {
 public:
  LightPrior(const Eigen::Vector3d& last, const EstimatorOptions& options)
      : sqrt_information_(std::sqrt(Information(options))),
        mean_(last / (options.light_change_sigma * options.light_change_sigma) /
              Information(options)) {}
  // Of each component.
  static double Information(const EstimatorOptions& options) {
    return 1 / (options.light_prior_sigma * options.light_prior_sigma) +
           1 / (options.light_change_sigma * options.light_change_sigma);
  }
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    for (int i = 0; i < 3; ++i) residuals[i] = sqrt_information_ * (parameters[0][i] - mean_[i]);
    if (jacobians && jacobians[0]) {
      Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> d(jacobians[0]);
      d = sqrt_information_ * Eigen::Matrix3d::Identity();
    }
    return true;
  }

 private:
  double sqrt_information_;
  Eigen::Vector3d mean_;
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
// GAIN_BIAS and LIGHT are solved for when given, the light with PRIOR;
// HOLD_GAIN keeps the gain and solves for the bias only.
int Solve(ceres::CostFunction* cost, double huber, LinkMotion* motion, bool with_translation,
          double* gain_bias, double* light, ceres::CostFunction* prior, int max_iterations,
          SolverTermination* termination, bool hold_gain = false) {
  ceres::Problem::Options problem_options;
  ceres::Problem problem(problem_options);
  ceres::LossFunction* loss = huber > 0 ? new ceres::HuberLoss(huber) : nullptr;
  std::vector<double*> blocks = {motion->rotation.data()};
  if (with_translation) blocks.push_back(motion->translation.data());
  if (gain_bias) blocks.push_back(gain_bias);
  if (light) blocks.push_back(light);
  problem.AddResidualBlock(cost, loss, blocks);
  if (gain_bias && hold_gain) problem.SetManifold(gain_bias, new ceres::SubsetManifold(2, {0}));
  if (gain_bias && !hold_gain) {
    // A gain near zero would fit any uniform patch (a model flung far away
    // projects into one): brightness may change, not vanish.
    problem.SetParameterLowerBound(gain_bias, 0, kMinGain);
    problem.SetParameterUpperBound(gain_bias, 0, 1 / kMinGain);
  }
  if (light) {
    MIMIC_CHECK(prior != nullptr);
    problem.AddResidualBlock(prior, nullptr, light);
    for (int i = 0; i < 3; ++i) {
      problem.SetParameterLowerBound(light, i, -kMaxLight);
      problem.SetParameterUpperBound(light, i, kMaxLight);
    }
  }
  ceres::Solver::Options options;
  // Thousands of residuals, at most 11 parameters: J^T J is small and well
  // scaled, and forming it is cheaper than QR (measured: a few per cent).
  options.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  options.max_num_iterations = max_iterations;
  options.num_threads = 1;
  options.logging_type = ceres::SILENT;
  // Ceres' default: a relative decrease of the cost below 1e-6 ends the
  // solve. 1e-10 took a third more iterations for no measurable accuracy
  // (seed_arm's errors within 0.001 mm, the short real-motion clips' within
  // 0.1 mm; README, Speed).
  options.function_tolerance = 1e-6;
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
  } else if (!(light_change_sigma > 0)) {
    problem = "light_change_sigma must be a positive number of ambients, got " +
              FormatNumber(light_change_sigma);
  } else if (!(light_prior_sigma > 0)) {
    problem = "light_prior_sigma must be a positive number of ambients, got " +
              FormatNumber(light_prior_sigma);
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
  // (gain, bias) and the light, solved for in place when estimated.
  const bool with_illumination = illumination && options.estimate_illumination;
  const bool with_light = with_illumination && options.estimate_shading;
  double gain_bias[2] = {1, 0};
  Eigen::Vector3d light = Eigen::Vector3d::Zero();
  if (with_illumination) {
    gain_bias[0] = std::clamp(illumination->gain, kMinGain, 1 / kMinGain);
    gain_bias[1] = illumination->bias;
  }
  if (with_light) light = illumination->light.cwiseMax(-kMaxLight).cwiseMin(kMaxLight);
  // What the cost takes as given: at the coarse levels the gain and light
  // stay at their start, where a free gain flattens the cost of a far-off
  // start (the gain at its bound, the bias taking up the mean) and narrows
  // the basin the levels are for (the shading stays in: without it,
  // measured, the coarse levels lead astray under a light at the camera);
  // the bias alone is estimated there (below). At full resolution,
  // everything not estimated.
  auto given = [&](bool full_resolution) {
    Photometry p;
    p.estimate_gain_bias = full_resolution && with_illumination;
    p.estimate_light = full_resolution && with_light;
    p.gain = gain_bias[0];
    p.bias = gain_bias[1];
    p.light = light;
    return p;
  };

  // Coarse to fine: each level starts where the coarser one ended.
  for (int level = levels - 1; level >= 0; --level) {
    const int solves = level == 0 ? 1 + options.reweightings : 1;
    for (int s = 0; s < solves; ++s) {
      const LinkMotion before = *motion;
      const std::vector<double> inverse_sigma =
          InverseSigmas(frame, level, points, center, *motion, options.error_model);
      Photometry photometry = given(level == 0);
      // At the coarse levels the bias alone (with_illumination): a brighter
      // frame would otherwise pull the motion towards brighter surfaces.
      const bool bias_only = level > 0 && with_illumination;
      photometry.estimate_gain_bias = photometry.estimate_gain_bias || bias_only;
      // The light joins once the motion, gain and bias have converged: free
      // from the start, it let a brightness step (20 %, measured) lead the
      // first solve astray, to a flat patch at gain 0.5.
      photometry.estimate_light = photometry.estimate_light && (s > 0 || solves == 1);
      auto* cost = new LinkCostFunction(frame, level, points, inverse_sigma, center,
                                        estimate_translation, photometry);
      auto* prior =
          photometry.estimate_light ? new LightPrior(illumination->light, options) : nullptr;
      summary.iterations += Solve(cost, options.huber_threshold, motion, estimate_translation,
                                  photometry.estimate_gain_bias ? gain_bias : nullptr,
                                  photometry.estimate_light ? light.data() : nullptr, prior,
                                  options.max_iterations, &summary.termination, bias_only);
      const double change = std::max((motion->rotation - before.rotation).norm(),
                                     (motion->translation - before.translation).norm());
      if (s > 0 && change < options.update_tolerance) break;
    }
  }
  if (!motion->rotation.allFinite() || !motion->translation.allFinite() ||
      !std::isfinite(gain_bias[0]) || !std::isfinite(gain_bias[1]) || !light.allFinite()) {
    summary.message = "the estimate is not finite";
    return summary;
  }

  // Residual and covariance at the solution, full resolution.
  const std::vector<double> inverse_sigma =
      InverseSigmas(frame, 0, points, center, *motion, options.error_model);
  const Photometry photometry = given(true);
  LinkCostFunction cost(frame, 0, points, inverse_sigma, center, estimate_translation, photometry);
  const int n = static_cast<int>(points.size());
  const int k = estimate_translation ? 6 : 3;  // motion parameters
  const int gb = with_illumination ? k : -1;   // (gain, bias)
  const int lb = with_light ? k + 2 : -1;      // the light
  const int all = k + (with_illumination ? 2 : 0) + (with_light ? 3 : 0);
  std::vector<double> residuals(n);
  Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> jw(n, 3), jt(n, 3);
  Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> jl(n, 3);
  Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor> jgb(n, 2);
  std::vector<double*> jacobians = {jw.data()};
  std::vector<const double*> parameters = {motion->rotation.data()};
  if (estimate_translation) {
    jacobians.push_back(jt.data());
    parameters.push_back(motion->translation.data());
  }
  if (with_illumination) {
    jacobians.push_back(jgb.data());
    parameters.push_back(gain_bias);
  }
  if (with_light) {
    jacobians.push_back(jl.data());
    parameters.push_back(light.data());
  }
  cost.Evaluate(parameters.data(), residuals.data(), jacobians.data());
  Eigen::MatrixXd j(n, all);
  j.leftCols(3) = jw;
  if (estimate_translation) j.middleCols(3, 3) = jt;
  if (gb >= 0) j.middleCols(gb, 2) = jgb;
  if (lb >= 0) j.middleCols(lb, 3) = jl;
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
  Eigen::MatrixXd information = j.transpose() * j;
  if (lb >= 0) {
    const double p = LightPrior::Information(options);
    information.block<3, 3>(lb, lb) += p * Eigen::Matrix3d::Identity();
  }
  Eigen::LDLT<Eigen::MatrixXd> ldlt(information);
  const int data_parameters = all - (with_light ? 3 : 0);  // the prior pins the light
  if (used >= data_parameters && ldlt.info() == Eigen::Success && ldlt.isPositive()) {
    const Eigen::MatrixXd inverse = ldlt.solve(Eigen::MatrixXd::Identity(all, all));
    summary.covariance.topLeftCorner(k, k) = inverse.topLeftCorner(k, k);
  }
  if (with_illumination) {
    illumination->gain = gain_bias[0];
    illumination->bias = gain_bias[1];
  }
  if (with_light) illumination->light = light;
  summary.usable = used >= data_parameters && summary.covariance.allFinite();
  if (!summary.usable) summary.message = "too few observation points inside the image";
  return summary;
}

}  // namespace mimic
