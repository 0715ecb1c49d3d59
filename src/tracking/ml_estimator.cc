#include "mimic/tracking/ml_estimator.h"

#include <ceres/jet.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <utility>
#include <vector>

#include "core/text_format.h"
#include "mimic/core/check.h"
#include "tracking/intensity_residual.h"
#include "tracking/small_least_squares.h"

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
  if (!(point.z() > 1e-6)) return false;
  if (!camera.HasDistortion()) {  // the pinhole's, by hand: most of the estimator's points
    const double inverse_z = 1 / point.z();
    const double x = point.x() * inverse_z, y = point.y() * inverse_z;
    *pixel = Eigen::Vector2d(camera.fx * x + camera.cx, camera.fy * y + camera.cy);
    *jacobian << camera.fx * inverse_z, 0, -camera.fx * x * inverse_z, 0, camera.fy * inverse_z,
        -camera.fy * y * inverse_z;
    return pixel->allFinite();
  }
  using Jet = ceres::Jet<double, 3>;
  const Vector3<Jet> p(Jet(point.x(), 0), Jet(point.y(), 1), Jet(point.z(), 2));
  const Vector2<Jet> q = camera.Project(p);
  *pixel = Eigen::Vector2d(q.x().a, q.y().a);
  jacobian->row(0) = q.x().v.transpose();
  jacobian->row(1) = q.y().v.transpose();
  return pixel->allFinite();
}

// Catmull-Rom weights of the four samples around a position FRACTION past
// the second, and of their derivative: ceres::CubicHermiteSpline's.
inline void CubicWeights(double fraction, double w[4], double dw[4]) {
  const double x = fraction, x2 = x * x, x3 = x2 * x;
  w[0] = 0.5 * (-x + 2 * x2 - x3);
  w[1] = 1 + 0.5 * (-5 * x2 + 3 * x3);
  w[2] = 0.5 * (x + 4 * x2 - 3 * x3);
  w[3] = 0.5 * (-x2 + x3);
  dw[0] = 0.5 * (-1 + 4 * x - 3 * x2);
  dw[1] = 0.5 * (-10 * x + 9 * x2);
  dw[2] = 0.5 * (1 + 8 * x - 9 * x2);
  dw[3] = 0.5 * (-2 * x + 3 * x2);
}

// ceres::BiCubicInterpolator over a CV_32F image, the same function, with
// its 4 x 4 samples read directly where they are all inside the image (the
// interpolator clamps every index and builds five splines).
class BicubicImage {
 public:
  explicit BicubicImage(const cv::Mat& image)
      : data_(image.ptr<float>()),
        rows_(image.rows),
        cols_(image.cols),
        grid_(data_, 0, rows_, 0, cols_),
        clamped_(grid_) {}
  void Evaluate(double r, double c, double* value, double* d_row, double* d_col) const {
    // Where the fast path applies r and c are positive: truncation is floor
    // (and cheaper than std::floor on a baseline x86-64 build).
    if (!(r >= 1 && r < rows_ - 2 && c >= 1 && c < cols_ - 2)) {
      clamped_.Evaluate(r, c, value, d_row, d_col);
      return;
    }
    const int row = int(r), col = int(c);
    const double fr = row, fc = col;
    double wr[4], dwr[4], wc[4], dwc[4];
    CubicWeights(r - fr, wr, dwr);
    CubicWeights(c - fc, wc, dwc);
    double f = 0, fdr = 0, fdc = 0;
    const float* p = data_ + size_t(row - 1) * size_t(cols_) + (col - 1);
    for (int i = 0; i < 4; ++i, p += cols_) {
      const double along = wc[0] * p[0] + wc[1] * p[1] + wc[2] * p[2] + wc[3] * p[3];
      const double slope = dwc[0] * p[0] + dwc[1] * p[1] + dwc[2] * p[2] + dwc[3] * p[3];
      f += wr[i] * along;
      fdr += dwr[i] * along;
      fdc += wr[i] * slope;
    }
    *value = f;
    *d_row = fdr;
    *d_col = fdc;
  }

 private:
  const float* data_;
  int rows_, cols_;
  ImageGrid grid_;
  ImageInterpolator clamped_;
};

// The photometric part of the model (Illumination), as the cost sees it:
// which of it is estimated, and the values of what is not.
struct Photometry {
  bool estimate_gain = false;
  bool estimate_bias = false;
  bool estimate_light = false;
  double gain = 1, bias = 0;                        // when not estimated
  Eigen::Vector3d light = Eigen::Vector3d::Zero();  // when not estimated
};

// Shading factors 1 + light . s below this are taken as this: a surface
// turned from the light still gets the ambient's share, and a ratio of two
// shadings must not divide by zero.
constexpr double kMinShading = 0.1;

// Where each estimated quantity sits in a solve's parameter vector:
// rotation, then translation (a root), gain, bias and light, each when
// estimated; -1 when not.
struct ParameterLayout {
  ParameterLayout(bool with_translation, const Photometry& photometry) {
    int next = 3;
    if (with_translation) translation = std::exchange(next, next + 3);
    if (photometry.estimate_gain) gain = next++;
    if (photometry.estimate_bias) bias = next++;
    if (photometry.estimate_light) light = std::exchange(next, next + 3);
    size = next;
  }
  int translation = -1, gain = -1, bias = -1, light = -1;
  int size = 3;
};

// The frame differences of one link's observation points at one pyramid
// level: each point's weighted residual r_i = (I_k(pi(P')) - gain I_i
// shading - bias) / sigma_i and its row of d r_i / d parameters.
class LinkResiduals {
 public:
  LinkResiduals(const ImagePyramid& frame, int level, const std::vector<PointObservation>& points,
                const std::vector<double>& inverse_sigma, const Eigen::Vector3d& center,
                bool with_translation, const Photometry& photometry)
      : image_(frame.image(level)),
        camera_(frame.camera(level)),
        level_(level),
        center_(center),
        photometry_(photometry),
        layout_(with_translation, photometry),
        shading_(photometry.estimate_light || !photometry.light.isZero()) {
    packed_.reserve(points.size());
    for (size_t i = 0; i < points.size(); ++i) {
      const PointObservation& p = points[i];
      packed_.push_back({p.point - center, p.normal, p.source->reference_lighting, p.frame_path,
                         p.ReferenceIntensity(level), inverse_sigma[i]});
    }
  }

  const ParameterLayout& layout() const { return layout_; }
  size_t size() const { return packed_.size(); }

  // VISIT(i, inside, r, row) for every point at parameters X, with row the
  // Jacobian row (layout().size entries) when JACOBIAN; a point outside the
  // image (less the border) has r = 0 and a zero row.
  template <typename Visit>
  void ForEach(const SolveVector& x, bool jacobian, Visit&& visit) const {
    const ParameterLayout& l = layout_;
    const Eigen::Vector3d w = x.head<3>();
    const Eigen::Vector3d t =
        l.translation >= 0 ? Eigen::Vector3d(x.segment<3>(l.translation)) : Eigen::Vector3d::Zero();
    const double gain = l.gain >= 0 ? x[l.gain] : photometry_.gain;
    const double bias = l.bias >= 0 ? x[l.bias] : photometry_.bias;
    const Eigen::Vector3d light =
        l.light >= 0 ? Eigen::Vector3d(x.segment<3>(l.light)) : photometry_.light;
    const Eigen::Matrix3d rotation = RotationFromVector(w);
    // d(R(w) x)/dw = -R(w) [x]x Jr(w) = -[R x]x R Jr: every derivative by
    // the rotation is (R Jr)^T times one taken in camera coordinates.
    const Eigen::Matrix3d to_rotation =
        jacobian ? Eigen::Matrix3d((rotation * RightJacobian(w)).transpose())
                 : Eigen::Matrix3d::Identity();
    const Eigen::Vector3d moved_center = center_ + t;
    const bool pinhole = !camera_.HasDistortion();
    double row[kMaxSolveParameters];
    for (size_t i = 0; i < packed_.size(); ++i) {
      const Packed& point = packed_[i];
      const Eigen::Vector3d rotated = rotation * point.arm;
      const Eigen::Vector3d moved = rotated + moved_center;
      Eigen::Vector2d pixel;
      Eigen::Matrix<double, 2, 3> d_pixel;
      bool projected;
      if (pinhole) {  // ProjectWithJacobian's, inline (5 % of the solve, measured)
        projected = moved.z() > 1e-6;
        const double inverse_z = 1 / moved.z();
        pixel = Eigen::Vector2d(camera_.fx * moved.x() * inverse_z + camera_.cx,
                                camera_.fy * moved.y() * inverse_z + camera_.cy);
        projected = projected && pixel.allFinite();
        if (projected && jacobian) {
          d_pixel << camera_.fx * inverse_z, 0, -camera_.fx * moved.x() * inverse_z * inverse_z, 0,
              camera_.fy * inverse_z, -camera_.fy * moved.y() * inverse_z * inverse_z;
        }
      } else {
        projected = ProjectWithJacobian(camera_, moved, &pixel, &d_pixel);
      }
      if (!projected || !camera_.Contains(pixel, kBorder)) {
        if (jacobian) std::fill(row, row + l.size, 0.0);
        visit(i, false, 0.0, row);
        continue;
      }
      double value, d_row, d_col;
      SampleAlong(pixel, point.frame_path, &value, &d_row, &d_col);
      const double weight = point.weight;
      const double reference = point.reference;
      double shading = 1;  // (1 + light . s) / (1 + light . s_0)
      // Through the shading, in camera coordinates: d r / d P' and d r / d n.
      Eigen::Vector3d by_point = Eigen::Vector3d::Zero(), by_normal = Eigen::Vector3d::Zero();
      Eigen::Vector3d n = Eigen::Vector3d::Zero();
      Eigen::Vector3d d_light = Eigen::Vector3d::Zero();
      if (shading_) {
        // s = (n_x, n_y, -n . p / |p|) (LightingBasis) with n = R n_link, p the moved point.
        const Eigen::Vector3d& s0 = point.reference_lighting;
        n = rotation * point.normal;
        const double inverse_length = 1 / moved.norm();
        const Eigen::Vector3d ray = moved * inverse_length;
        const double n_ray = n.dot(ray);
        const Eigen::Vector3d s(n.x(), n.y(), -n_ray);
        const double before = 1 + light.dot(s0), now = 1 + light.dot(s);
        const double inverse_den = 1 / std::max(before, kMinShading);
        shading = std::max(now, kMinShading) * inverse_den;
        const double scale = gain * reference * weight * inverse_den;
        if (jacobian && now > kMinShading) {
          // d(light . s)/dn = (l_x, l_y, 0) - l_z ray; d(light . s)/dp = -l_z d(n . ray)/dp.
          by_point = (scale * light[2] * inverse_length) * (n - n_ray * ray);
          by_normal = -scale * (Eigen::Vector3d(light[0], light[1], 0) - light[2] * ray);
        }
        if (jacobian && l.light >= 0) {
          if (now > kMinShading) d_light += s;
          if (before > kMinShading) d_light -= shading * s0;
          d_light *= -scale;
        }
      }
      const double r = (value - gain * reference * shading - bias) * weight;
      if (jacobian) {
        // d r / d P' = the image's (through the projection) plus the shading's.
        const Eigen::Vector3d d_point =
            weight * d_pixel.transpose() * Eigen::Vector2d(d_col, d_row) + by_point;
        // d n / dw = -[n]x R Jr too, and -(a^T [x]x) = (x x a)^T.
        const Eigen::Vector3d d_w = to_rotation * (rotated.cross(d_point) + n.cross(by_normal));
        std::copy(d_w.data(), d_w.data() + 3, row);
        if (l.translation >= 0) std::copy(d_point.data(), d_point.data() + 3, row + l.translation);
        if (l.gain >= 0) row[l.gain] = -reference * shading * weight;
        if (l.bias >= 0) row[l.bias] = -weight;
        if (l.light >= 0) std::copy(d_light.data(), d_light.data() + 3, row + l.light);
      }
      visit(i, true, r, row);
    }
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

  // What the loop reads of each point at this level.
  struct Packed {
    Eigen::Vector3d arm;     // from the centre, before the motion
    Eigen::Vector3d normal;  // before the motion
    Eigen::Vector3d reference_lighting;
    Eigen::Vector2d frame_path;
    double reference;  // intensity at this level
    double weight;     // 1 / sigma_i
  };
  BicubicImage image_;
  const Camera& camera_;
  int level_;
  Eigen::Vector3d center_;
  std::vector<Packed> packed_;
  Photometry photometry_;
  ParameterLayout layout_;
  bool shading_;  // whether the light enters at all
};

// The prior on the light, two Gaussians in one: no shading give or take
// light_prior_sigma, and the last frame's light give or take
// light_change_sigma (the scene's light does not jump between frames).
struct LightPrior {
  LightPrior(const Eigen::Vector3d& last, const EstimatorOptions& options)
      : information(Information(options)),
        mean(last / (options.light_change_sigma * options.light_change_sigma) / information) {}
  // Of each component.
  static double Information(const EstimatorOptions& options) {
    return 1 / (options.light_prior_sigma * options.light_prior_sigma) +
           1 / (options.light_change_sigma * options.light_change_sigma);
  }
  // Its three residuals sqrt(information) (light - mean).
  void AddTo(const Eigen::Vector3d& light, int at, NormalEquations* equations) const {
    const double sqrt_information = std::sqrt(information);
    for (int i = 0; i < 3; ++i) {
      double row[kMaxSolveParameters] = {};
      row[at + i] = sqrt_information;
      const double r = sqrt_information * (light[i] - mean[i]);
      equations->Add(r, row, r * r, 1);
    }
  }
  double information;
  Eigen::Vector3d mean;
};

// 1 / sigma_i for every point at one level, at the current estimate.
std::vector<double> InverseSigmas(const ImagePyramid& frame, int level,
                                  const std::vector<PointObservation>& points,
                                  const Eigen::Vector3d& center, const LinkMotion& motion,
                                  const ErrorModelOptions& options) {
  const Camera& camera = frame.camera(level);
  const Eigen::Matrix3d rotation = RotationFromVector(motion.rotation);
  const double noise = 2 * options.camera_noise_sigma * options.camera_noise_sigma;
  const double shape = options.shape_sigma * options.shape_sigma;
  std::vector<double> inverse(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    const PointObservation& p = points[i];
    const Eigen::Vector3d moved = rotation * (p.point - center) + center + motion.translation;
    // IntensityErrorVariance with the moved point's Sigma_P (R Sigma_P R^T)
    // and normal (R n): the same with the gradient turned back, g^T J_pi R.
    const Eigen::Vector3d g =
        rotation.transpose() *
        (ProjectionJacobian(camera, moved).transpose() * p.source->gradient[level]);
    const double along_normal = g.dot(p.normal);
    double variance = noise + shape * along_normal * along_normal;
    if (options.use_position_error) variance += g.dot(p.position_covariance * g);
    // A point the motion takes behind the camera has no error model (its
    // projection's Jacobian is not finite): it gets no weight, rather than
    // a NaN that fails the whole solve.
    const double weight = 1.0 / std::sqrt(variance);
    inverse[i] = std::isfinite(weight) ? weight : 0.0;
  }
  return inverse;
}

// Huber's loss as Ceres' HuberLoss(a) applies it to a squared residual S:
// (rho(S), rho'(S)); a = 0, none.
inline void Loss(double s, double a, double* rho, double* rho_derivative) {
  if (a > 0 && s > a * a) {
    const double r = std::sqrt(s);
    *rho = 2 * a * r - a * a;
    *rho_derivative = a / r;
  } else {
    *rho = s;
    *rho_derivative = 1;
  }
}

// Solves for RESIDUALS' parameters: MOTION (translation only for a root),
// and as its layout says, GAIN_BIAS and LIGHT in place, the light with
// PRIOR. Returns the iterations; *termination says how it ended.
int Solve(const LinkResiduals& residuals, double huber, LinkMotion* motion, double* gain_bias,
          Eigen::Vector3d* light, const LightPrior* prior, int max_iterations,
          SolverTermination* termination) {
  const ParameterLayout& l = residuals.layout();
  SolveVector x(l.size);
  SmallSolveOptions options;
  options.lower = SolveVector::Constant(l.size, -std::numeric_limits<double>::infinity());
  options.upper = SolveVector::Constant(l.size, std::numeric_limits<double>::infinity());
  x.head<3>() = motion->rotation;
  if (l.translation >= 0) x.segment<3>(l.translation) = motion->translation;
  if (l.gain >= 0) {
    x[l.gain] = gain_bias[0];
    // A gain near zero would fit any uniform patch (a model flung far away
    // projects into one): brightness may change, not vanish.
    options.lower[l.gain] = kMinGain;
    options.upper[l.gain] = 1 / kMinGain;
    options.bounded = true;
  }
  if (l.bias >= 0) x[l.bias] = gain_bias[1];
  if (l.light >= 0) {
    MIMIC_CHECK(prior != nullptr);
    x.segment<3>(l.light) = *light;
    options.lower.segment<3>(l.light).setConstant(-kMaxLight);
    options.upper.segment<3>(l.light).setConstant(kMaxLight);
    options.bounded = true;
  }
  options.max_iterations = max_iterations;
  // A relative decrease of the cost below 1e-6 ends the solve (Ceres'
  // default). 1e-10 took a third more iterations for no measurable accuracy
  // (seed_arm's errors within 0.001 mm, the short real-motion clips' within
  // 0.1 mm; README, Speed).
  options.function_tolerance = 1e-6;
  options.parameter_tolerance = 1e-10;
  options.gradient_tolerance = 1e-14;
  auto evaluate = [&](const SolveVector& at, NormalEquations* equations) {
    WithParameterCount(l.size, [&](auto size) {
      FixedNormalEquations<decltype(size)::value> sum;
      residuals.ForEach(at, /*jacobian=*/true,
                        [&](size_t, bool inside, double r, const double* row) {
                          if (!inside) return;
                          double rho, rho_derivative;
                          Loss(r * r, huber, &rho, &rho_derivative);
                          sum.Add(r, row, rho, rho_derivative);
                        });
      sum.AddTo(equations);
    });
    if (l.light >= 0) prior->AddTo(at.segment<3>(l.light), l.light, equations);
    return std::isfinite(equations->cost) && equations->jtj.allFinite() &&
           equations->jtr.allFinite();
  };
  const SmallSolveResult result = SolveSmallLeastSquares(evaluate, options, &x);
  motion->rotation = x.head<3>();
  if (l.translation >= 0) motion->translation = x.segment<3>(l.translation);
  if (l.gain >= 0) gain_bias[0] = x[l.gain];
  if (l.bias >= 0) gain_bias[1] = x[l.bias];
  if (l.light >= 0) *light = x.segment<3>(l.light);
  *termination = result.termination;
  return result.iterations;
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
    p.estimate_gain = p.estimate_bias = full_resolution && with_illumination;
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
      if (level > 0 && with_illumination) photometry.estimate_bias = true;
      // The light joins once the motion, gain and bias have converged: free
      // from the start, it let a brightness step (20 %, measured) lead the
      // first solve astray, to a flat patch at gain 0.5.
      photometry.estimate_light = photometry.estimate_light && (s > 0 || solves == 1);
      const LinkResiduals residuals(frame, level, points, inverse_sigma, center,
                                    estimate_translation, photometry);
      const LightPrior prior(illumination ? illumination->light : Eigen::Vector3d::Zero(), options);
      summary.iterations += Solve(residuals, options.huber_threshold, motion, gain_bias, &light,
                                  &prior, options.max_iterations, &summary.termination);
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

  // Residual and covariance at the solution, full resolution: of
  // (rotation, translation), with the illumination estimated alongside.
  const std::vector<double> inverse_sigma =
      InverseSigmas(frame, 0, points, center, *motion, options.error_model);
  const LinkResiduals residuals(frame, 0, points, inverse_sigma, center, estimate_translation,
                                given(true));
  const ParameterLayout& layout = residuals.layout();
  SolveVector x(layout.size);
  x.head<3>() = motion->rotation;
  if (layout.translation >= 0) x.segment<3>(layout.translation) = motion->translation;
  if (layout.gain >= 0) x[layout.gain] = gain_bias[0];
  if (layout.bias >= 0) x[layout.bias] = gain_bias[1];
  if (layout.light >= 0) x.segment<3>(layout.light) = light;
  NormalEquations information(layout.size);
  double sum2 = 0;
  int used = 0;
  residuals.ForEach(x, /*jacobian=*/true, [&](size_t i, bool inside, double r, const double* row) {
    if (!inside) return;
    const double fd = r / inverse_sigma[i];
    // A point the final motion sends nowhere (a non-finite projection) says
    // nothing about the fit; counted, it made the frame's RMS NaN.
    if (!std::isfinite(fd) || !Eigen::Map<const SolveVector>(row, layout.size).allFinite()) return;
    sum2 += fd * fd;
    ++used;
    information.Add(r, row, r * r, 1);
  });
  information.Symmetrise();
  summary.points_in_image = used;
  summary.residual_rms = used > 0 ? std::sqrt(sum2 / used) : 0;
  if (layout.light >= 0) {
    information.jtj.block<3, 3>(layout.light, layout.light) +=
        LightPrior::Information(options) * Eigen::Matrix3d::Identity();
  }
  const Eigen::LDLT<SolveMatrix> ldlt(information.jtj);
  const int all = layout.size;
  const int k = estimate_translation ? 6 : 3;              // motion parameters
  const int data_parameters = all - (with_light ? 3 : 0);  // the prior pins the light
  if (used >= data_parameters && ldlt.info() == Eigen::Success && ldlt.isPositive()) {
    const SolveMatrix inverse = ldlt.solve(SolveMatrix::Identity(all, all));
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
