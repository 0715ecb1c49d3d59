// The seed's step 5 for one link: the Maximum-Likelihood estimate of its
// motion from frame-to-frame intensity differences at observation points.
//
// A point P of the link moves to P' = R(w) (P - C) + C + t (rotation vector
// w about the link's rotation centre C, then translation t). Its frame
// difference is FD_i = I_k(pi(P')) - I_i, with I_i the point's intensity in
// the first frame. Under the error model below, FD_i is zero-mean Gaussian
// with variance sigma_i^2, so maximising p(FD | w, t) is minimising
// sum_i FD_i^2 / sigma_i^2: a weighted non-linear least-squares problem,
// solved by Ceres with analytic derivatives, coarse to fine over an image
// pyramid, and re-weighted as the estimate moves.
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "mimic/core/camera.h"
#include "mimic/core/geometry.h"
#include "mimic/tracking/image_pyramid.h"
#include "mimic/tracking/observation_points.h"

namespace mimic {

// sigma_i^2 = 2 sigma_n^2 + g_i^T J_pi (Sigma_P + sigma_s^2 n n^T) J_pi^T g_i:
// camera noise in the two images the difference involves, the point's
// position error left by earlier estimates (Sigma_P), and the shape error
// of the model's surface along its normal n (sigma_s).
struct ErrorModelOptions {
  double camera_noise_sigma = 1.0;  // grey levels
  double shape_sigma = 0.0005;      // metres
  bool use_position_error = true;
  // False, with the offending option named in *WHY, when a value is out of range.
  bool IsValid(std::string* why = nullptr) const;
};

double IntensityErrorVariance(const Eigen::Vector2d& gradient,
                              const Eigen::Matrix<double, 2, 3>& projection_jacobian,
                              const Eigen::Matrix3d& position_covariance,
                              const Eigen::Vector3d& normal, const ErrorModelOptions& options);

// d pi / d P at a camera point (distortion included), pixels per metre.
Eigen::Matrix<double, 2, 3> ProjectionJacobian(const Camera& camera, const Eigen::Vector3d& point);

struct EstimatorOptions {
  ErrorModelOptions error_model;
  int max_iterations = 20;         // Ceres iterations per solve
  int reweightings = 2;            // extra solves at full resolution with sigma_i recomputed
  double update_tolerance = 1e-7;  // stop re-weighting below this change (rad, m)
  // Huber's loss beyond this many sigmas (of the error model's sigma_i):
  // points that no motion explains (background at an outline, an occluder,
  // a specular spot) count linearly, not squared. 0 = the pure Gaussian ML
  // estimate, the seed's. 2: measured best on the robustness benchmark
  // (README, Keeping the track).
  double huber_threshold = 2;
  // Estimate an Illumination with the motion (EstimateLinkMotion's
  // ILLUMINATION); false keeps gain 1, bias 0 and no shading, the seed's
  // likelihood.
  bool estimate_illumination = true;
  // ... its shading too (Illumination::light); false keeps light 0.
  bool estimate_shading = true;
  double light_prior_sigma = 0.5;   // of each component of the light, in ambients
  double light_change_sigma = 0.3;  // ... of its change from one frame to the next
  // False, with the offending option named in *WHY (error_model's as
  // "error_model.NAME"), when a value is out of range.
  bool IsValid(std::string* why = nullptr) const;
};

// One observation point as the estimator sees it in this frame.
struct PointObservation {
  Eigen::Vector3d point = Eigen::Vector3d::Zero();   // camera coordinates before the motion
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();  // camera coordinates
  Eigen::Matrix3d position_covariance = Eigen::Matrix3d::Zero();  // Sigma_P, m^2
  const ObservationPoint* source = nullptr;  // reference intensities and gradients
  // Motion blur (motion_blur.h): the intensity it is compared with at its
  // first `blurred_levels` levels, the reference mixed along the point's
  // path over this frame's exposure (above them, source's); and the path
  // over the reference's own exposure, as this frame shows it (pixels at
  // level 0), along which this frame is mixed in turn, so that both sides
  // carry both blurs.
  std::array<float, kMaxPyramidLevels> blurred{};
  int blurred_levels = 0;
  Eigen::Vector2d frame_path = Eigen::Vector2d::Zero();
  Eigen::Vector2d exposure_path = Eigen::Vector2d::Zero();  // this frame's, level 0
  float ReferenceIntensity(int level) const {
    return level < blurred_levels ? blurred[size_t(level)] : source->intensity[size_t(level)];
  }
};

// The brightness change of a link between its points' reference and this
// frame. A camera's auto exposure or a light that dims scale and shift every
// intensity (gain, bias); shading changes each point's intensity with the
// direction its surface faces as the link turns. Shading is that of a matte
// surface under an ambient light, a distant light and a light at the camera
// (first-order spherical-harmonic lighting plus a headlight):
//   intensity = albedo x (1 + light . s),  s = (n_x, n_y, n . v),
// n the outward normal and v the unit vector from the point to the camera,
// both in camera coordinates (LightingBasis, observation_points.h): `light`
// is the distant light's direction across the image and, along the view,
// the camera light's and the distant light's together (over a link the two
// are nearly the same function, so one component holds both), in ambients.
// A point whose reference had basis s_0 has now, at basis s,
//   I_k = gain * I_i * (1 + light . s) / (1 + light . s_0) + bias.
// Estimated with the motion, so FD_i = I_k(pi(P')) - that.
struct Illumination {
  double gain = 1;  // kept within [0.5, 2]
  double bias = 0;  // grey levels
  // Estimated afresh every frame (from the last frame's value), against
  // the references: the light's effect grows with how far the link has
  // turned since its points were taken, and so does what it is estimated
  // from. A prior (EstimatorOptions::light_prior_sigma, light_change_sigma)
  // holds it near no shading and near the last frame's light.
  Eigen::Vector3d light = Eigen::Vector3d::Zero();
};

struct LinkMotion {
  Eigen::Vector3d rotation = Eigen::Vector3d::Zero();     // rotation vector about the centre
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();  // metres
};

// The motion that takes a link from BEFORE to AFTER (cam_from_link), about its
// joint, the link frame's origin: rotation vector of after * before^T, then
// the joint's translation. So LinkMotionTransform(rotation, translation,
// before.translation) * before is AFTER. The tracker's record and the
// ground truth's motion.csv both come from here.
LinkMotion MotionBetween(const Rigid3d& before, const Rigid3d& after);

// How Ceres' solve ended (ceres::TerminationType, which this header does not
// include), or that there was none.
enum class SolverTermination {
  kNotSolved,      // refused before solving: too few points, or too few pyramid levels
  kConvergence,    // a function, gradient or parameter tolerance was reached
  kNoConvergence,  // max_iterations ran out; the estimate may still be usable
  kFailure,        // Ceres gave up (numerical failure)
  kUserSuccess,    // not used: no callbacks are installed
  kUserFailure,
};
const char* SolverTerminationName(SolverTermination termination);  // "convergence", ...

struct EstimateSummary {
  // The estimate can be applied: the solve ran, the estimate is finite, at
  // least as many points as parameters stayed inside the image, and the
  // covariance is finite (it is left zero when J^T J is not positive
  // definite). `termination` does not enter it.
  bool usable = false;
  SolverTermination termination = SolverTermination::kNotSolved;  // of the last solve
  int iterations = 0;    // Ceres iterations over all levels and re-weightings
  int points_given = 0;  // observations passed in
  // Of them, those inside the image (less a 2 px border) at the solution, the
  // ones the residual and the covariance are over (told apart by a non-zero
  // residual or Jacobian row); -1 when there was no finite solution to look at.
  int points_in_image = -1;
  double residual_rms = 0;  // RMS of FD_i at the solution, grey levels
  // Covariance of (rotation, translation) at the solution, (J^T J)^-1 of the
  // weighted residuals; the translation block is zero when it was not estimated.
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
  std::string message;  // why it is not usable

  // The points the estimate rests on, as the tracker counts them (stats.csv's
  // points, TrackerOptions::min_points): those inside the image at the
  // solution; without one, every point given.
  int PointsUsed() const { return points_in_image >= 0 ? points_in_image : points_given; }
};

// Estimates the motion of one link about `center`; only the rotation when
// `estimate_translation` is false (a child on its spherical joint).
// `motion` holds the starting value and receives the estimate. Coarse to
// fine over the finest LEVELS levels of FRAME (0: all of them). With
// ILLUMINATION and options.estimate_illumination, it is the starting value
// of the link's brightness change and receives its estimate; otherwise
// gain 1 and bias 0 are assumed. The covariance is the motion's with the
// illumination estimated alongside (marginal).
EstimateSummary EstimateLinkMotion(const ImagePyramid& frame,
                                   const std::vector<PointObservation>& points,
                                   const Eigen::Vector3d& center, bool estimate_translation,
                                   const EstimatorOptions& options, LinkMotion* motion,
                                   int levels = 0, Illumination* illumination = nullptr);

// One link of a chain solved as one problem (EstimateChainMotion): the
// root's rotation and translation and each child's rotation, each child's
// joint carried by its parent's motion, so that it stays on the parent by
// construction and the child's points pull on every link above it. The
// seed estimates the links one after another instead (EstimateLinkMotion,
// each child's joint fixed where its parent's estimate put it), which
// leaves the chain's depth to the root alone.
struct ChainLink {
  const std::vector<PointObservation>* points = nullptr;  // camera coordinates at the start
  int parent = -1;  // index in the chain, of a link before this one; -1: a root
  // The joint at the start, camera coordinates: the link's rotation centre,
  // which its points are relative to. A child's is where its parent's
  // starting motion puts joint_before_parent_motion.
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  // A child's joint before its parent's motion (in camera coordinates, at
  // the parent's start).
  Eigen::Vector3d joint_before_parent_motion = Eigen::Vector3d::Zero();
  bool estimate_translation = true;  // a root's; false holds its joint at `center`
  // In: the start (a child's rotation only). Out: the estimate; a child's
  // translation is its joint's, the parent's motion applied.
  LinkMotion motion;
  Illumination* illumination = nullptr;  // as EstimateLinkMotion's, per link
  // Out. usable, points and residual per link; termination and iterations
  // are the one solve's; covariance is the link's (rotation, translation)
  // marginal of the chain's.
  EstimateSummary summary;
};

// EstimateLinkMotion for all links of CHAIN at once (a single root link is
// exactly EstimateLinkMotion): coarse to fine over the finest LEVELS levels,
// re-weighted at full resolution, with the same error model, loss and
// illumination per link. When a link has too few points none is solved.
void EstimateChainMotion(const ImagePyramid& frame, const EstimatorOptions& options, int levels,
                         std::vector<ChainLink>* chain);

}  // namespace mimic
