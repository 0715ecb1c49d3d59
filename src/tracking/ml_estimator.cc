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
  double weight(size_t i) const { return packed_[i].weight; }  // 1 / sigma_i

  // VISIT(i, inside, r, row) for every point at parameters X, with row the
  // Jacobian row (layout().size entries) when JACOBIAN; a point outside the
  // image (less the border) has r = 0 and a zero row.
  template <typename Visit>
  void ForEach(const SolveVector& x, bool jacobian, Visit&& visit) const {
    const ParameterLayout& l = layout_;
    const Eigen::Vector3d w = x.head<3>();
    const Eigen::Vector3d t = l.translation >= 0
                                  ? Eigen::Vector3d(x.template segment<3>(l.translation))
                                  : Eigen::Vector3d::Zero();
    const double gain = l.gain >= 0 ? x[l.gain] : photometry_.gain;
    const double bias = l.bias >= 0 ? x[l.bias] : photometry_.bias;
    const Eigen::Vector3d light =
        l.light >= 0 ? Eigen::Vector3d(x.template segment<3>(l.light)) : photometry_.light;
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
  // Its three residuals sqrt(information) (light - mean), each with one
  // non-zero derivative, at AT + i: what NormalEquations::Add would sum.
  template <int Max>
  void AddTo(const Eigen::Vector3d& light, int at, NormalEquationsOf<Max>* equations) const {
    const double sqrt_information = std::sqrt(information);
    for (int i = 0; i < 3; ++i) {
      const double r = sqrt_information * (light[i] - mean[i]);
      equations->cost += 0.5 * r * r;
      equations->jtr[at + i] += sqrt_information * r;
      equations->jtj(at + i, at + i) += sqrt_information * sqrt_information;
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

// What the chain's solve carries for each link from level to level: the
// motion (a child's translation is its joint's displacement) and the
// photometry (gain, bias and light; estimated or given).
struct LinkState {
  LinkMotion motion;
  double gain_bias[2] = {1, 0};
  Eigen::Vector3d light = Eigen::Vector3d::Zero();
};

// Where a chain's parameters sit in its parameter vector, and each link's
// joint as a function of them. Each link owns, in order, its rotation, a
// root's translation, then the photometry its LinkResiduals estimate, laid
// out as there; a child's translation is not a parameter but its joint's
// displacement D(x), its parent's motion applied to the joint.
class ChainParameters {
 public:
  // LAYOUTS: each link's LinkResiduals' layout at this solve.
  ChainParameters(const std::vector<ChainLink>& chain, const std::vector<ParameterLayout>& layouts)
      : chain_(chain), layouts_(layouts), global_(chain.size()) {
    for (size_t l = 0; l < chain.size(); ++l) {
      const ParameterLayout& local = layouts[l];
      global_[l].assign(size_t(local.size), -1);
      for (int k = 0; k < local.size; ++k) {
        const bool displacement = chain[l].parent >= 0 && local.translation >= 0 &&
                                  k >= local.translation && k < local.translation + 3;
        if (!displacement) global_[l][size_t(k)] = size_++;
      }
    }
  }
  int size() const { return size_; }
  // The global index of link L's local parameter K; -1 for a child's
  // translation (its joint's displacement).
  int Global(size_t l, int k) const { return global_[l][size_t(k)]; }

  // A link's joint displacement at X and its derivative by the parameters
  // it depends on (its ancestors' rotations and the root's translation).
  struct Displacement {
    Eigen::Vector3d value = Eigen::Vector3d::Zero();
    std::vector<int> columns;
    Eigen::Matrix<double, 3, Eigen::Dynamic> jacobian;  // 3 x columns.size()
  };
  template <typename Vector>
  std::vector<Displacement> Displacements(const Vector& x) const {
    std::vector<Displacement> d(chain_.size());
    for (size_t l = 0; l < chain_.size(); ++l) {
      const int parent = chain_[l].parent;
      if (parent < 0) {
        const int t = layouts_[l].translation;
        if (t < 0) continue;
        const int at = Global(l, t);
        d[l].value = x.template segment<3>(at);
        d[l].columns = {at, at + 1, at + 2};
        d[l].jacobian = Eigen::Matrix3d::Identity();
        continue;
      }
      // joint = R(w_p) (j - c_p) + c_p + D_p, less the child's centre.
      const size_t p = size_t(parent);
      const int w_at = Global(p, 0);
      const Eigen::Vector3d w = x.template segment<3>(w_at);
      const Eigen::Matrix3d rotation = RotationFromVector(w);
      const Eigen::Vector3d arm =
          rotation * (chain_[l].joint_before_parent_motion - chain_[p].center);
      d[l].value = arm + chain_[p].center + d[p].value - chain_[l].center;
      d[l].columns = d[p].columns;
      d[l].columns.insert(d[l].columns.end(), {w_at, w_at + 1, w_at + 2});
      d[l].jacobian.resize(3, Eigen::Index(d[l].columns.size()));
      d[l].jacobian.leftCols(d[p].jacobian.cols()) = d[p].jacobian;
      // d(R(w) a)/dw = -[R a]x R Jr(w).
      d[l].jacobian.rightCols<3>() = -Hat(arm) * rotation * RightJacobian(w);
    }
    return d;
  }
  // Puts link L's STATE into the chain's parameters X.
  template <typename Vector>
  void Pack(size_t l, const LinkState& state, Vector* x) const {
    const ParameterLayout& local = layouts_[l];
    x->template segment<3>(Global(l, 0)) = state.motion.rotation;
    if (local.translation >= 0 && chain_[l].parent < 0) {
      x->template segment<3>(Global(l, local.translation)) = state.motion.translation;
    }
    if (local.gain >= 0) (*x)[Global(l, local.gain)] = state.gain_bias[0];
    if (local.bias >= 0) (*x)[Global(l, local.bias)] = state.gain_bias[1];
    if (local.light >= 0) x->template segment<3>(Global(l, local.light)) = state.light;
  }
  // Link L's own parameter vector, as its LinkResiduals take it.
  template <typename Vector>
  SolveVector Local(size_t l, const Vector& x, const Displacement& d) const {
    const ParameterLayout& local = layouts_[l];
    SolveVector v(local.size);
    for (int k = 0; k < local.size; ++k) {
      const int g = Global(l, k);
      v[k] = g >= 0 ? x[g] : d.value[k - local.translation];
    }
    return v;
  }
  // Adds link L's normal equations in its own parameters, M, to the
  // chain's, through the derivative of its displacement D.
  template <int N, int Max>
  void Add(size_t l, const FixedNormalEquations<N>& m, const Displacement& d,
           NormalEquationsOf<Max>* equations) const {
    equations->cost += m.cost;
    int own[N];
    for (int a = 0; a < N; ++a) own[a] = Global(l, a);
    for (int a = 0; a < N; ++a) {
      if (own[a] < 0) continue;
      equations->jtr[own[a]] += m.jtr[a];
      for (int b = 0; b < N; ++b) {
        if (own[b] >= 0) equations->jtj(own[a], own[b]) += m.jtj(a, b);
      }
    }
    const int t = layouts_[l].translation;
    if (chain_[l].parent < 0 || t < 0) return;
    // The displacement's rows: J_D^T M_tt J_D, M_at J_D, J_D^T v_t.
    const Eigen::Index columns = Eigen::Index(d.columns.size());
    const Eigen::Matrix3d mtt = m.jtj.template block<3, 3>(t, t);
    const Eigen::MatrixXd by_ancestors = d.jacobian.transpose() * mtt * d.jacobian;
    const Eigen::VectorXd rhs = d.jacobian.transpose() * m.jtr.template segment<3>(t);
    for (Eigen::Index a = 0; a < columns; ++a) {
      const int ga = d.columns[size_t(a)];
      equations->jtr[ga] += rhs[a];
      for (Eigen::Index b = 0; b < columns; ++b) {
        equations->jtj(ga, d.columns[size_t(b)]) += by_ancestors(a, b);
      }
    }
    for (int a = 0; a < N; ++a) {
      if (own[a] < 0) continue;
      const Eigen::RowVectorXd cross = m.jtj.template block<1, 3>(a, t) * d.jacobian;
      for (Eigen::Index b = 0; b < columns; ++b) {
        equations->jtj(own[a], d.columns[size_t(b)]) += cross[b];
        equations->jtj(d.columns[size_t(b)], own[a]) += cross[b];
      }
    }
  }

 private:
  const std::vector<ChainLink>& chain_;
  std::vector<ParameterLayout> layouts_;
  std::vector<std::vector<int>> global_;
  int size_ = 0;
};

// Solves for the chain's parameters from STATES, in place, each link's
// residuals RESIDUALS[l] (their layouts say what is estimated), each
// estimated light with PRIORS[l]. Returns the iterations; *termination says
// how it ended. MAX bounds the parameters (Eigen::Dynamic: any number).
template <int Max>
int SolveChain(const std::vector<ChainLink>& chain, const std::vector<LinkResiduals>& residuals,
               const std::vector<LightPrior>& priors, double huber, int max_iterations,
               std::vector<LinkState>* states, SolverTermination* termination) {
  std::vector<ParameterLayout> layouts;
  for (const LinkResiduals& r : residuals) layouts.push_back(r.layout());
  const ChainParameters parameters(chain, layouts);
  const int n = parameters.size();
  using Vector = SolveVectorOf<Max>;
  Vector x(n);
  SmallSolveOptionsOf<Max> options;
  options.lower = Vector::Constant(n, -std::numeric_limits<double>::infinity());
  options.upper = Vector::Constant(n, std::numeric_limits<double>::infinity());
  for (size_t l = 0; l < chain.size(); ++l) {
    const ParameterLayout& local = layouts[l];
    parameters.Pack(l, (*states)[l], &x);
    if (local.gain >= 0) {
      const int at = parameters.Global(l, local.gain);
      // A gain near zero would fit any uniform patch (a model flung far
      // away projects into one): brightness may change, not vanish.
      options.lower[at] = kMinGain;
      options.upper[at] = 1 / kMinGain;
      options.bounded = true;
    }
    if (local.light >= 0) {
      const int at = parameters.Global(l, local.light);
      options.lower.template segment<3>(at).setConstant(-kMaxLight);
      options.upper.template segment<3>(at).setConstant(kMaxLight);
      options.bounded = true;
    }
  }
  // A chain starts where each link's own bounded solve ended, inside the
  // bounds. On a bounded problem Ceres (and so the small solve) runs a
  // projected line search, evaluations beyond the step's, on every step; a
  // chain's bounds are applied to its result instead.
  const bool clamp_after = chain.size() > 1;
  if (clamp_after) options.bounded = false;
  options.max_iterations = max_iterations;
  // A relative decrease of the cost below 1e-6 ends the solve (Ceres'
  // default). 1e-10 took a third more iterations for no measurable accuracy
  // (seed_arm's errors within 0.001 mm, the short real-motion clips' within
  // 0.1 mm; README, Speed).
  options.function_tolerance = 1e-6;
  options.parameter_tolerance = 1e-10;
  options.gradient_tolerance = 1e-14;
  auto evaluate = [&](const Vector& at, NormalEquationsOf<Max>* equations) {
    const auto displacements = parameters.Displacements(at);
    for (size_t l = 0; l < chain.size(); ++l) {
      const SolveVector local = parameters.Local(l, at, displacements[l]);
      WithParameterCount(layouts[l].size, [&](auto size) {
        FixedNormalEquations<decltype(size)::value> sum;
        residuals[l].ForEach(local, /*jacobian=*/true,
                             [&](size_t, bool inside, double r, const double* row) {
                               if (!inside) return;
                               double rho, rho_derivative;
                               Loss(r * r, huber, &rho, &rho_derivative);
                               sum.Add(r, row, rho, rho_derivative);
                             });
        parameters.Add(l, sum, displacements[l], equations);
      });
      if (layouts[l].light >= 0) {
        const int light = parameters.Global(l, layouts[l].light);
        priors[l].AddTo(at.template segment<3>(light), light, equations);
      }
    }
    return std::isfinite(equations->cost) && equations->jtj.allFinite() &&
           equations->jtr.allFinite();
  };
  const SmallSolveResult result = SolveSmallLeastSquares(evaluate, options, &x);
  if (clamp_after) x = x.cwiseMax(options.lower).cwiseMin(options.upper);
  const auto displacements = parameters.Displacements(x);
  for (size_t l = 0; l < chain.size(); ++l) {
    const ParameterLayout& local = layouts[l];
    LinkState& s = (*states)[l];
    s.motion.rotation = x.template segment<3>(parameters.Global(l, 0));
    s.motion.translation = displacements[l].value;
    if (local.gain >= 0) s.gain_bias[0] = x[parameters.Global(l, local.gain)];
    if (local.bias >= 0) s.gain_bias[1] = x[parameters.Global(l, local.bias)];
    if (local.light >= 0) s.light = x.template segment<3>(parameters.Global(l, local.light));
  }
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

void EstimateChainMotion(const ImagePyramid& frame, const EstimatorOptions& options, int levels,
                         std::vector<ChainLink>* chain_links) {
  MIMIC_CHECK(chain_links != nullptr && !chain_links->empty());
  MIMIC_CHECK(levels >= 0);
  std::vector<ChainLink>& chain = *chain_links;
  if (levels == 0 || levels > frame.levels()) levels = frame.levels();
  const size_t links = chain.size();
  for (size_t l = 0; l < links; ++l) {
    MIMIC_CHECK(chain[l].points != nullptr && chain[l].parent < int(l));
    chain[l].summary = EstimateSummary();
    chain[l].summary.points_given = int(chain[l].points->size());
  }
  // Every link must be able to carry its own parameters, and the points their levels.
  auto refuse = [&](const std::string& why) {
    for (ChainLink& link : chain) link.summary.message = why;
  };
  for (size_t l = 0; l < links; ++l) {
    const bool translation = chain[l].parent < 0 && chain[l].estimate_translation;
    const std::string which = links > 1 ? " (link " + std::to_string(l) + ")" : "";
    if (chain[l].points->size() < (translation ? 6u : 3u)) {
      return refuse("too few observation points" + which);
    }
    for (const PointObservation& p : *chain[l].points) {
      if (!p.source || p.source->intensity.size() < size_t(levels) ||
          p.source->gradient.size() < size_t(levels)) {
        return refuse("observation points have fewer pyramid levels than the frame" + which);
      }
    }
  }
  // (gain, bias) and the light of each link, solved for in place when estimated.
  std::vector<LinkState> states(links);
  std::vector<bool> with_illumination(links), with_light(links);
  for (size_t l = 0; l < links; ++l) {
    LinkState& s = states[l];
    s.motion = chain[l].motion;
    if (chain[l].parent >= 0 || !chain[l].estimate_translation) s.motion.translation.setZero();
    const Illumination* illumination = chain[l].illumination;
    with_illumination[l] = illumination && options.estimate_illumination;
    with_light[l] = with_illumination[l] && options.estimate_shading;
    if (with_illumination[l]) {
      s.gain_bias[0] = std::clamp(illumination->gain, kMinGain, 1 / kMinGain);
      s.gain_bias[1] = illumination->bias;
    }
    if (with_light[l]) s.light = illumination->light.cwiseMax(-kMaxLight).cwiseMin(kMaxLight);
  }
  // What the cost takes as given: at the coarse levels the gain and light
  // stay at their start, where a free gain flattens the cost of a far-off
  // start (the gain at its bound, the bias taking up the mean) and narrows
  // the basin the levels are for (the shading stays in: without it,
  // measured, the coarse levels lead astray under a light at the camera);
  // the bias alone is estimated there (below). At full resolution,
  // everything not estimated.
  auto given = [&](size_t l, bool full_resolution) {
    Photometry p;
    p.estimate_gain = p.estimate_bias = full_resolution && with_illumination[l];
    p.estimate_light = full_resolution && with_light[l];
    p.gain = states[l].gain_bias[0];
    p.bias = states[l].gain_bias[1];
    p.light = states[l].light;
    return p;
  };
  auto residuals_at = [&](int level, auto&& photometry_of) {
    std::vector<LinkResiduals> residuals;
    residuals.reserve(links);
    for (size_t l = 0; l < links; ++l) {
      const ChainLink& link = chain[l];
      const std::vector<double> inverse_sigma = InverseSigmas(
          frame, level, *link.points, link.center, states[l].motion, options.error_model);
      residuals.emplace_back(frame, level, *link.points, inverse_sigma, link.center,
                             link.parent >= 0 || link.estimate_translation, photometry_of(l));
    }
    return residuals;
  };
  std::vector<LightPrior> priors;
  for (size_t l = 0; l < links; ++l) {
    const Illumination* illumination = chain[l].illumination;
    priors.emplace_back(illumination ? illumination->light : Eigen::Vector3d::Zero(), options);
  }
  // A link's parameters fit the small solve's fixed sizes; a chain's do not.
  auto solve = [&](const std::vector<LinkResiduals>& residuals, SolverTermination* termination) {
    return links == 1
               ? SolveChain<kMaxSolveParameters>(chain, residuals, priors, options.huber_threshold,
                                                 options.max_iterations, &states, termination)
               : SolveChain<Eigen::Dynamic>(chain, residuals, priors, options.huber_threshold,
                                            options.max_iterations, &states, termination);
  };

  // Coarse to fine: each level starts where the coarser one ended.
  int iterations = 0;
  SolverTermination termination = SolverTermination::kNotSolved;
  for (int level = levels - 1; level >= 0; --level) {
    const int solves = level == 0 ? 1 + options.reweightings : 1;
    for (int s = 0; s < solves; ++s) {
      std::vector<LinkMotion> before;
      for (const LinkState& state : states) before.push_back(state.motion);
      const std::vector<LinkResiduals> residuals = residuals_at(level, [&](size_t l) {
        Photometry photometry = given(l, level == 0);
        // At the coarse levels the bias alone (with_illumination): a brighter
        // frame would otherwise pull the motion towards brighter surfaces.
        if (level > 0 && with_illumination[l]) photometry.estimate_bias = true;
        // The light joins once the motion, gain and bias have converged: free
        // from the start, it let a brightness step (20 %, measured) lead the
        // first solve astray, to a flat patch at gain 0.5.
        photometry.estimate_light = photometry.estimate_light && (s > 0 || solves == 1);
        return photometry;
      });
      iterations += solve(residuals, &termination);
      double change = 0;
      for (size_t l = 0; l < links; ++l) {
        const LinkMotion& m = states[l].motion;
        change = std::max({change, (m.rotation - before[l].rotation).norm(),
                           (m.translation - before[l].translation).norm()});
      }
      if (s > 0 && change < options.update_tolerance) break;
    }
  }
  for (ChainLink& link : chain) {
    link.summary.iterations = iterations;
    link.summary.termination = termination;
  }
  for (const LinkState& s : states) {
    if (!s.motion.rotation.allFinite() || !s.motion.translation.allFinite() ||
        !std::isfinite(s.gain_bias[0]) || !std::isfinite(s.gain_bias[1]) || !s.light.allFinite()) {
      return refuse("the estimate is not finite");
    }
  }

  // Residual and covariance at the solution, full resolution: of each link's
  // (rotation, translation), with the illumination estimated alongside.
  const std::vector<LinkResiduals> residuals =
      residuals_at(0, [&](size_t l) { return given(l, true); });
  std::vector<ParameterLayout> layouts;
  for (const LinkResiduals& r : residuals) layouts.push_back(r.layout());
  const ChainParameters parameters(chain, layouts);
  const int all = parameters.size();
  Eigen::VectorXd x(all);
  for (size_t l = 0; l < links; ++l) {
    parameters.Pack(l, states[l], &x);
  }
  const auto displacements = parameters.Displacements(x);
  NormalEquationsOf<Eigen::Dynamic> information(all);
  std::vector<int> used(links, 0);
  int data_parameters = 0;  // the priors pin the lights
  for (size_t l = 0; l < links; ++l) {
    const ParameterLayout& layout = layouts[l];
    const SolveVector local = parameters.Local(l, x, displacements[l]);
    double sum2 = 0;
    WithParameterCount(layout.size, [&](auto size) {
      FixedNormalEquations<decltype(size)::value> sum;
      residuals[l].ForEach(local, /*jacobian=*/true,
                           [&](size_t i, bool inside, double r, const double* row) {
                             if (!inside) return;
                             const double fd = r / residuals[l].weight(i);
                             // A point the final motion sends nowhere (a non-finite
                             // projection) says nothing about the fit; counted, it
                             // made the frame's RMS NaN.
                             if (!std::isfinite(fd) ||
                                 !Eigen::Map<const SolveVector>(row, layout.size).allFinite()) {
                               return;
                             }
                             sum2 += fd * fd;
                             ++used[l];
                             sum.Add(r, row, r * r, 1);
                           });
      parameters.Add(l, sum, displacements[l], &information);
    });
    if (layout.light >= 0) {
      information.jtj.block<3, 3>(parameters.Global(l, layout.light),
                                  parameters.Global(l, layout.light)) +=
          LightPrior::Information(options) * Eigen::Matrix3d::Identity();
    }
    chain[l].summary.points_in_image = used[l];
    chain[l].summary.residual_rms = used[l] > 0 ? std::sqrt(sum2 / used[l]) : 0;
    data_parameters = layout.size - (layout.light >= 0 ? 3 : 0);
    chain[l].summary.usable = used[l] >= data_parameters;
  }
  information.Symmetrise();
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(information.jtj);
  if (ldlt.info() == Eigen::Success && ldlt.isPositive()) {
    const Eigen::MatrixXd inverse = ldlt.solve(Eigen::MatrixXd::Identity(all, all));
    for (size_t l = 0; l < links; ++l) {
      // (rotation, translation) of link L as a linear function of the chain's parameters.
      Eigen::MatrixXd motion = Eigen::MatrixXd::Zero(6, all);
      motion.block(0, parameters.Global(l, 0), 3, 3).setIdentity();
      const ChainParameters::Displacement& d = displacements[l];
      for (size_t c = 0; c < d.columns.size(); ++c) {
        motion.block(3, d.columns[c], 3, 1) = d.jacobian.col(Eigen::Index(c));
      }
      chain[l].summary.covariance = motion * inverse * motion.transpose();
    }
  }
  for (size_t l = 0; l < links; ++l) {
    ChainLink& link = chain[l];
    EstimateSummary& summary = link.summary;
    link.motion = states[l].motion;
    if (!summary.usable) summary.covariance.setZero();
    if (with_illumination[l]) {
      link.illumination->gain = states[l].gain_bias[0];
      link.illumination->bias = states[l].gain_bias[1];
    }
    if (with_light[l]) link.illumination->light = states[l].light;
    summary.usable = summary.usable && summary.covariance.allFinite();
    if (!summary.usable) summary.message = "too few observation points inside the image";
  }
}

EstimateSummary EstimateLinkMotion(const ImagePyramid& frame,
                                   const std::vector<PointObservation>& points,
                                   const Eigen::Vector3d& center, bool estimate_translation,
                                   const EstimatorOptions& options, LinkMotion* motion, int levels,
                                   Illumination* illumination) {
  MIMIC_CHECK(motion != nullptr);
  std::vector<ChainLink> chain(1);
  chain[0].points = &points;
  chain[0].center = center;
  chain[0].estimate_translation = estimate_translation;
  chain[0].motion = *motion;
  chain[0].illumination = illumination;
  EstimateChainMotion(frame, options, levels, &chain);
  // Not solved: as it came; otherwise the estimate, finite or not.
  if (chain[0].summary.termination != SolverTermination::kNotSolved) *motion = chain[0].motion;
  return chain[0].summary;
}

}  // namespace mimic
