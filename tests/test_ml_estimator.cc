#include <ceres/ceres.h>
#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <string>
#include <vector>

#include "mimic/core/camera.h"
#include "mimic/model/model.h"
#include "mimic/model/render.h"
#include "mimic/tracking/ml_estimator.h"
#include "mimic/tracking/observation_points.h"
#include "mimic/tracking/tracker.h"
#include "tracking/intensity_residual.h"

namespace mimic {
namespace {

const std::string kData = MIMIC_DATA_DIR;

constexpr int kUpperArm = 0;
constexpr int kForearm = 1;

// The known motions, sized like the seed benchmark's largest steps: the
// root's moves the elbow by 4.6 px, the forearm's moves the wrist by 7.7 px
// and rolls the forearm by 2.5 degrees.
const Eigen::Vector3d kRootRotation(0.01, -0.02, 0.025);
const Eigen::Vector3d kRootTranslation(-0.003, 0.002, 0.004);
const Eigen::Vector3d kChildRotation(0.055, -0.035, 0.07);

// Tolerances: a few times the errors measured over 20 noise seeds (see the
// tests). Rotations about axes in the image plane only change depths, so they
// are known worst (the summary's covariance says so too); the rotation about
// the optical axis and lateral translation are known far better.
constexpr double kRootRotationTolerance = 2e-3;    // rad; measured <= 0.94e-3
constexpr double kRootSwingTolerance = 0.4e-3;     // rad about the optical axis; <= 0.14e-3
constexpr double kRootLateralTolerance = 0.15e-3;  // m; measured <= 0.045e-3
constexpr double kRootDepthTolerance = 0.5e-3;     // m; measured <= 0.15e-3
constexpr double kChildRotationTolerance = 3e-3;   // rad; measured <= 1.3e-3, mostly roll
constexpr double kChildAxisTolerance = 0.5e-3;     // rad of the forearm's direction; <= 0.2e-3

cv::Mat ReadTexture(const std::string& name) {
  const cv::Mat image = cv::imread(kData + "/textures/" + name, cv::IMREAD_COLOR);
  if (image.empty()) ADD_FAILURE() << "cannot read texture " << name;
  return image;
}

// A rendered image as the tracker sees a frame: grey, 8-bit, with the seed
// benchmark's camera noise so that no test relies on perfect data.
cv::Mat TrackerFrame(const cv::Mat& bgr, unsigned seed) {
  cv::Mat grey;
  cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
  std::mt19937 rng(seed);
  std::normal_distribution<float> noise(0.0f, 0.5f);
  for (auto it = grey.begin<float>(); it != grey.end<float>(); ++it) *it += noise(rng);
  cv::Mat frame;
  grey.convertTo(frame, CV_8U);
  return frame;
}

// The seed benchmark's first frame (the right arm parallel to the image,
// elbow bent by 50 degrees, floral upper arm, fur forearm, building behind)
// and frames after known motions, with observation points selected as the
// tracker does. Built once: rendering dominates the run time.
struct Scene {
  Model model;
  Camera camera;
  TrackerOptions options;  // the tracker's pyramid, smoothing, points and estimator
  ModelPose pose_a;        // frame A
  ModelPose pose_root;     // frame B: the root moved, the forearm with it
  ModelPose pose_child;    // frame C: only the forearm turned about the elbow
  std::vector<LinkAppearance> look;
  cv::Mat background;
  cv::Mat frame_a, frame_b, frame_c;
  std::vector<ObservationPoint> points;
  VisibilityView view_a;  // the model rendered at frame A, for visibility

  Eigen::Vector3d Shoulder() const { return pose_a.cam_from_link[kUpperArm].translation; }
  Eigen::Vector3d Elbow() const { return pose_a.cam_from_link[kForearm].translation; }
  Eigen::Vector3d Axis(int link) const { return pose_a.cam_from_link[link].rotation.col(2); }

  cv::Mat Frame(const ModelPose& pose, const std::vector<LinkAppearance>& appearance,
                unsigned seed) const {
    return TrackerFrame(Renderer(camera).Render(model, pose, appearance, background).image, seed);
  }
  // As the tracker builds the pyramid of every frame after the first.
  ImagePyramid Pyramid(const cv::Mat& frame) const {
    return ImagePyramid(frame, camera, options.pyramid_levels, /*with_gradients=*/false,
                        options.smoothing_sigma);
  }
  // The link's points visible at frame A, as the tracker gathers them (with
  // no position error: there is no earlier estimate).
  std::vector<PointObservation> Observations(int link) const {
    const Rigid3d& cam_from_link = pose_a.cam_from_link[link];
    return VisibleObservations(points, link, view_a, camera, TrackingVisibility(options),
                               cam_from_link, cam_from_link);
  }
};

const Scene& TheScene() {
  static const Scene* const scene = [] {
    auto* s = new Scene;
    s->model = LoadModel(kData + "/models/right_arm.yaml");
    s->camera = LoadCamera(kData + "/cameras/seed_640x480.yaml");
    // seed_arm.yaml's frame 0.
    Articulation a = ZeroArticulation(s->model);
    a.cam_from_root = Rigid3d::FromVectors(Eigen::Vector3d(-1.522907, -0.970199, -1.522907),
                                           Eigen::Vector3d(-0.2086, -0.3024, 1.5279));
    a.joint_rotations[kForearm] = Eigen::Vector3d(-0.872665, 0, 0);
    s->pose_a = ForwardKinematics(s->model, a);

    // P' = R(w) (P - C) + C + t on whole links, the motion the estimator models.
    const Rigid3d root_motion = LinkMotionTransform(kRootRotation, kRootTranslation, s->Shoulder());
    s->pose_root = s->pose_a;
    for (Rigid3d& t : s->pose_root.cam_from_link) t = root_motion * t;
    s->pose_child = s->pose_a;
    s->pose_child.cam_from_link[kForearm] =
        LinkMotionTransform(kChildRotation, Eigen::Vector3d::Zero(), s->Elbow()) *
        s->pose_a.cam_from_link[kForearm];

    s->look.resize(2);
    s->look[kUpperArm].texture = ReadTexture("fabric_floral.jpg");
    s->look[kForearm].texture = ReadTexture("fur.jpg");
    s->background = ReadTexture("background_building.jpg");
    s->frame_a = s->Frame(s->pose_a, s->look, 1);
    s->frame_b = s->Frame(s->pose_root, s->look, 2);
    s->frame_c = s->Frame(s->pose_child, s->look, 3);

    const ImagePyramid first(s->frame_a, s->camera, s->options.pyramid_levels,
                             /*with_gradients=*/true, s->options.smoothing_sigma);
    s->points = SelectObservationPoints(s->model, s->pose_a, first, s->options.points);
    Renderer(s->camera, kVisibilityRendering)
        .RenderDepth(s->model, s->pose_a, &s->view_a.depth, &s->view_a.link_id);
    return s;
  }();
  return *scene;
}

LinkMotion EstimateRoot(const cv::Mat& frame, EstimateSummary* summary,
                        const EstimatorOptions* options = nullptr) {
  const Scene& s = TheScene();
  LinkMotion motion;
  *summary = EstimateLinkMotion(s.Pyramid(frame), s.Observations(kUpperArm), s.Shoulder(),
                                /*estimate_translation=*/true,
                                options ? *options : s.options.estimator, &motion);
  return motion;
}

// The seed's Gaussian likelihood, for the tests of the estimator's basin
// from no motion at all: with Huber's loss (the default, 2 sigma) nearly
// every point starts beyond the threshold and the solve converges slowly
// (measured: the 15 px shift below needs more than 40 iterations; the
// tracker starts from its prediction and retries a failed estimate).
const EstimatorOptions& Gaussian() {
  static const EstimatorOptions options = [] {
    EstimatorOptions o = TheScene().options.estimator;
    o.huber_threshold = 0;
    return o;
  }();
  return options;
}

LinkMotion EstimateChild(const cv::Mat& frame, EstimateSummary* summary) {
  const Scene& s = TheScene();
  LinkMotion motion;
  *summary = EstimateLinkMotion(s.Pyramid(frame), s.Observations(kForearm), s.Elbow(),
                                /*estimate_translation=*/false, s.options.estimator, &motion);
  return motion;
}

double Lateral(const Eigen::Vector3d& v) { return v.head<2>().norm(); }

TEST(MlEstimatorSceneTest, HasTheIntendedImageMotionAndEnoughPoints) {
  const Scene& s = TheScene();
  const Eigen::Vector3d end(0, 0, s.model.links[kForearm].length);
  auto pixel_motion = [&](const Eigen::Vector3d& before, const Eigen::Vector3d& after) {
    return (s.camera.Project(after) - s.camera.Project(before)).norm();
  };
  EXPECT_NEAR(pixel_motion(s.Elbow(), s.pose_root.cam_from_link[kForearm].translation), 4.6, 0.2);
  EXPECT_NEAR(pixel_motion(s.pose_a.cam_from_link[kForearm] * end,
                           s.pose_child.cam_from_link[kForearm] * end),
              7.7, 0.2);
  EXPECT_GT(s.Observations(kUpperArm).size(), 500u);
  EXPECT_GT(s.Observations(kForearm).size(), 300u);
  // Where they were selected, every point passes the tracker's visibility
  // test: selection and tracking make the same decision.
  for (const int link : {kUpperArm, kForearm}) {
    size_t selected = 0;
    for (const ObservationPoint& p : s.points) selected += p.link == link;
    EXPECT_EQ(s.Observations(link).size(), selected) << "link " << link;
  }
}

TEST(MlEstimatorTest, RecoversTheRootsSixParameters) {
  const Scene& s = TheScene();
  EstimateSummary summary;
  const LinkMotion m = EstimateRoot(s.frame_b, &summary);
  ASSERT_TRUE(summary.usable) << summary.message;
  // Measured: 0.41 mrad, of which 0.13 about the optical axis; 0.009 mm
  // lateral, 0.11 mm in depth; RMS 0.86 grey levels.
  const Eigen::Vector3d dw = m.rotation - kRootRotation;
  const Eigen::Vector3d dt = m.translation - kRootTranslation;
  EXPECT_LT(dw.norm(), kRootRotationTolerance) << dw.transpose();
  EXPECT_LT(std::fabs(dw.z()), kRootSwingTolerance) << dw.transpose();
  EXPECT_LT(Lateral(dt), kRootLateralTolerance) << dt.transpose();
  EXPECT_LT(std::fabs(dt.z()), kRootDepthTolerance) << dt.transpose();
  // Near the noise floor: sqrt(2) x 0.58 grey levels of noise and
  // quantisation, plus what the rendering's sampling changes with the pose.
  EXPECT_LT(summary.residual_rms, 1.5);
  EXPECT_EQ(summary.points_given, static_cast<int>(s.Observations(kUpperArm).size()));
  EXPECT_EQ(summary.points_in_image, summary.points_given);
}

TEST(MlEstimatorTest, RecoversTheChildsRotationAboutItsJoint) {
  const Scene& s = TheScene();
  EstimateSummary summary;
  const LinkMotion m = EstimateChild(s.frame_c, &summary);
  ASSERT_TRUE(summary.usable) << summary.message;
  // Measured: 1.43 mrad, almost all roll about the forearm's own axis (the
  // fine fur texture aliases differently once turned: the residual at the
  // true motion is as large as at the estimate); 0.15 mrad of its direction.
  const Eigen::Vector3d dw = m.rotation - kChildRotation;
  EXPECT_LT(dw.norm(), kChildRotationTolerance) << dw.transpose();
  EXPECT_LT(dw.cross(s.Axis(kForearm)).norm(), kChildAxisTolerance) << dw.transpose();
  EXPECT_TRUE(m.translation.isZero()) << m.translation.transpose();
  EXPECT_LT(summary.residual_rms, 3.0);
}

// Four times the motion (the elbow moves 18 px) is beyond the reach of full
// resolution alone (measured: 890 mrad off with one level); the coarse level
// must bring the estimate into range.
TEST(MlEstimatorTest, CoarseToFineRecoversALargerMotion) {
  const Scene& s = TheScene();
  const Eigen::Vector3d rotation = 4 * kRootRotation, translation = 4 * kRootTranslation;
  const Rigid3d motion = LinkMotionTransform(rotation, translation, s.Shoulder());
  ModelPose pose = s.pose_a;
  for (Rigid3d& t : pose.cam_from_link) t = motion * t;
  EstimateSummary summary;
  const LinkMotion m = EstimateRoot(s.Frame(pose, s.look, 6), &summary, &Gaussian());
  ASSERT_TRUE(summary.usable) << summary.message;
  // Measured: 1.07 mrad, 0.046 mm lateral.
  EXPECT_LT((m.rotation - rotation).norm(), 1.5 * kRootRotationTolerance);
  EXPECT_LT(Lateral(m.translation - translation), kRootLateralTolerance);
}

// The estimate must come from the image: the same points and start, given
// images that do not show the motion, must not give it.
TEST(MlEstimatorTest, FollowsTheImageNotThePrior) {
  const Scene& s = TheScene();
  EstimateSummary summary;
  // The first frame again (new noise): no motion, and it finds none
  // (measured: 0.11 mrad, 0.019 mm).
  const LinkMotion still = EstimateRoot(s.Frame(s.pose_a, s.look, 4), &summary);
  ASSERT_TRUE(summary.usable) << summary.message;
  EXPECT_LT(still.rotation.norm(), kRootRotationTolerance);
  EXPECT_LT(Lateral(still.translation), kRootLateralTolerance);
  EXPECT_GT((still.rotation - kRootRotation).norm(), 10 * kRootRotationTolerance);
  EXPECT_GT(Lateral(still.translation - kRootTranslation), 10 * kRootLateralTolerance);
}

// Frame B shifted 15 px to the right: the estimate must follow the image,
// moving the link's joints 15 px further right than the true motion does.
TEST(MlEstimatorTest, FollowsAShiftedImage) {
  const Scene& s = TheScene();
  cv::Mat shifted;
  const cv::Mat shift = (cv::Mat_<double>(2, 3) << 1, 0, 15, 0, 1, 0);
  cv::warpAffine(s.frame_b, shifted, shift, s.frame_b.size(), cv::INTER_LINEAR,
                 cv::BORDER_REPLICATE);
  EstimateSummary summary;
  const LinkMotion m = EstimateRoot(shifted, &summary, &Gaussian());
  ASSERT_TRUE(summary.usable) << summary.message;
  // Measured: 16.8 mrad and 35 mm from the true motion; the joints 14.9 px right of it.
  EXPECT_GT((m.rotation - kRootRotation).norm(), 5 * kRootRotationTolerance);
  EXPECT_GT(Lateral(m.translation - kRootTranslation), 100 * kRootLateralTolerance);
  for (const Eigen::Vector3d& joint : {s.Shoulder(), s.Elbow()}) {
    const Eigen::Vector2d estimated =
        s.camera.Project(ApplyLinkMotion(m.rotation, m.translation, s.Shoulder(), joint));
    const Eigen::Vector2d truth =
        s.camera.Project(ApplyLinkMotion(kRootRotation, kRootTranslation, s.Shoulder(), joint));
    EXPECT_LT((estimated - truth - Eigen::Vector2d(15, 0)).norm(), 0.3)
        << (estimated - truth).transpose();
  }
}

// Frame B's pose, but another fabric on the upper arm: nothing explains the
// image, and the summary says so.
TEST(MlEstimatorTest, DoesNotFitADifferentlyTexturedImage) {
  const Scene& s = TheScene();
  EstimateSummary right;
  EstimateRoot(s.frame_b, &right);
  ASSERT_TRUE(right.usable) << right.message;
  std::vector<LinkAppearance> other = s.look;
  other[kUpperArm].texture = ReadTexture("fabric_floral_b.jpg");
  EstimateSummary summary;
  const LinkMotion m = EstimateRoot(s.Frame(s.pose_root, other, 5), &summary);
  // Measured: RMS 44 grey levels against 0.86, the estimate 1.5 rad off.
  EXPECT_GT(summary.residual_rms, 10 * right.residual_rms);
  EXPECT_GT(summary.residual_rms, s.options.lost_residual_rms);  // the tracker would call it lost
  EXPECT_GT((m.rotation - kRootRotation).norm(), 5 * kRootRotationTolerance);
}

// The image x of POINTS at frame A, in increasing order.
std::vector<double> SortedImageX(const std::vector<PointObservation>& points) {
  std::vector<double> xs;
  for (const PointObservation& p : points) xs.push_back(TheScene().camera.Project(p.point).x());
  std::sort(xs.begin(), xs.end());
  return xs;
}

// Frame B with a bright patch (a specular spot, an occluding hand) over a
// quarter of the upper arm's points: the Gaussian likelihood bends the
// estimate to fit it, Huber's loss (the default, 2 sigma) weighs it down.
TEST(MlEstimatorTest, HubersLossKeepsAPartlyCoveredLinkWhereTheGaussianBends) {
  const Scene& s = TheScene();
  const std::vector<PointObservation> points = s.Observations(kUpperArm);
  // The patch: a disc around the point a tenth of the way along the arm's
  // points in image x, over a quarter of them.
  const std::vector<double> xs = SortedImageX(points);
  cv::Mat covered = s.frame_b.clone();
  const cv::Point centre(int(xs[xs.size() / 10]), int(s.camera.Project(s.Shoulder()).y()));
  cv::circle(covered, centre, 28, cv::Scalar(235), cv::FILLED);
  int inside = 0;
  for (const PointObservation& p : points) {
    inside += (s.camera.Project(p.point) - Eigen::Vector2d(centre.x, centre.y)).norm() < 28;
  }
  ASSERT_GT(inside, int(points.size()) / 8);
  ASSERT_LT(inside, int(points.size()) / 3);
  auto error = [&](double huber) {
    EstimatorOptions options = s.options.estimator;
    options.huber_threshold = huber;
    LinkMotion m;
    const EstimateSummary summary = EstimateLinkMotion(s.Pyramid(covered), points, s.Shoulder(),
                                                       /*estimate_translation=*/true, options, &m);
    EXPECT_TRUE(summary.usable) << summary.message;
    // The image error the motion makes at the arm's far end, pixels.
    const Eigen::Vector3d end =
        s.pose_a.cam_from_link[kUpperArm] * Eigen::Vector3d(0, 0, s.model.links[kUpperArm].length);
    return (s.camera.Project(ApplyLinkMotion(m.rotation, m.translation, s.Shoulder(), end)) -
            s.camera.Project(ApplyLinkMotion(kRootRotation, kRootTranslation, s.Shoulder(), end)))
        .norm();
  };
  // Measured: 328 of 1140 points covered; 4.34 px with the Gaussian, 0.09 px with Huber's.
  const double gaussian = error(0), huber = error(EstimatorOptions().huber_threshold);
  EXPECT_GT(gaussian, 2.0);
  EXPECT_LT(huber, 0.3);
}

// A frame that cuts the upper arm in half: the points past its edge and
// those within 2 px inside it (where the bicubic would read clamped
// values) are not compared, and points_in_image counts the others.
TEST(MlEstimatorTest, PointsNearOrPastTheImageEdgeAreNotCompared) {
  const Scene& s = TheScene();
  const std::vector<PointObservation> points = s.Observations(kUpperArm);
  const std::vector<double> xs = SortedImageX(points);
  Camera cut = s.camera;
  cut.width = int(xs[xs.size() / 2]);
  const cv::Mat frame = s.frame_b.colRange(0, cut.width).clone();
  const ImagePyramid pyramid(frame, cut, s.options.pyramid_levels, /*with_gradients=*/false,
                             s.options.smoothing_sigma);
  LinkMotion m;
  const EstimateSummary summary =
      EstimateLinkMotion(pyramid, points, s.Shoulder(),
                         /*estimate_translation=*/true, s.options.estimator, &m);
  ASSERT_TRUE(summary.usable) << summary.message;
  int inside = 0, near_edge = 0;
  for (const PointObservation& p : points) {
    const Eigen::Vector2d px =
        cut.Project(ApplyLinkMotion(m.rotation, m.translation, s.Shoulder(), p.point));
    inside += cut.Contains(px, 2.0);
    near_edge += cut.Contains(px, -2.0) && !cut.Contains(px, 2.0);
  }
  EXPECT_GT(near_edge, 20);  // the band the estimator leaves out
  EXPECT_EQ(summary.points_in_image, inside);
  EXPECT_LT((m.rotation - kRootRotation).norm(), 3 * kRootRotationTolerance);
}

// Right Jacobian of SO(3), written independently of ml_estimator.cc:
// R(w + d) = R(w) Exp(Jr(w) d) to first order in d.
Eigen::Matrix3d RightJacobian(const Eigen::Vector3d& w) {
  const double theta = w.norm();
  const Eigen::Matrix3d k = Hat(w);
  if (theta < 1e-4) return Eigen::Matrix3d::Identity() - k / 2 + k * k / 6;
  return Eigen::Matrix3d::Identity() - (1 - std::cos(theta)) / (theta * theta) * k +
         (theta - std::sin(theta)) / (theta * theta * theta) * k * k;
}

TEST(MlEstimatorDerivativeTest, ClosedFormRotationDerivativeMatchesAutoDiff) {
  using Jet = ceres::Jet<double, 3>;
  std::mt19937 rng(11);
  std::normal_distribution<double> normal(0.0, 1.0);
  // Tiny angles take RotationFromVector's Taylor branch.
  for (double angle : {1e-8, 1e-3, 0.05, 1.0, 2.5, 3.1}) {
    for (int trial = 0; trial < 5; ++trial) {
      const Eigen::Vector3d axis =
          Eigen::Vector3d(normal(rng), normal(rng), normal(rng)).normalized();
      const Eigen::Vector3d w = angle * axis;
      const Eigen::Vector3d x(normal(rng), normal(rng), normal(rng));
      const Vector3<Jet> wj(Jet(w.x(), 0), Jet(w.y(), 1), Jet(w.z(), 2));
      const Vector3<Jet> rx = RotationFromVector(wj) * x.cast<Jet>();
      Eigen::Matrix3d autodiff;
      for (int i = 0; i < 3; ++i) autodiff.row(i) = rx[i].v.transpose();
      const Eigen::Matrix3d closed_form = -RotationFromVector(w) * Hat(x) * RightJacobian(w);
      EXPECT_LT((closed_form - autodiff).norm(), 1e-12 * (1 + autodiff.norm()))
          << "angle " << angle << "\n"
          << closed_form << "\n"
          << autodiff;
    }
  }
}

TEST(MlEstimatorDerivativeTest, IntensityResidualAutoDiffMatchesNumericDiff) {
  const Scene& s = TheScene();
  const ImagePyramid pyramid = s.Pyramid(s.frame_b);
  const std::vector<PointObservation> points = s.Observations(kUpperArm);
  std::mt19937 rng(12);
  std::uniform_real_distribution<double> angle(-0.03, 0.03), shift(-0.003, 0.003);
  std::uniform_int_distribution<size_t> pick(0, points.size() - 1);
  int compared = 0;
  for (int level = 0; level < pyramid.levels(); ++level) {
    const cv::Mat& image = pyramid.image(level);
    const ImageGrid grid(image.ptr<float>(), 0, image.rows, 0, image.cols);
    const ImageInterpolator interpolator(grid);
    for (int trial = 0; trial < 40; ++trial) {
      const PointObservation& p = points[pick(rng)];
      const double reference = p.source->intensity[level];
      const double sigma = 1.7;
      using AutoDiff = ceres::AutoDiffCostFunction<IntensityResidual, 1, 3, 3>;
      using NumericDiff =
          ceres::NumericDiffCostFunction<IntensityResidual, ceres::CENTRAL, 1, 3, 3>;
      const AutoDiff autodiff(new IntensityResidual(interpolator, pyramid.camera(level), p.point,
                                                    s.Shoulder(), reference, sigma));
      const NumericDiff numeric(new IntensityResidual(interpolator, pyramid.camera(level), p.point,
                                                      s.Shoulder(), reference, sigma));
      const double w[3] = {angle(rng), angle(rng), angle(rng)};
      const double t[3] = {shift(rng), shift(rng), shift(rng)};
      const double* parameters[2] = {w, t};
      double r_auto, r_numeric, jw_auto[3], jt_auto[3], jw_numeric[3], jt_numeric[3];
      double* j_auto[2] = {jw_auto, jt_auto};
      double* j_numeric[2] = {jw_numeric, jt_numeric};
      ASSERT_TRUE(autodiff.Evaluate(parameters, &r_auto, j_auto));
      ASSERT_TRUE(numeric.Evaluate(parameters, &r_numeric, j_numeric));
      EXPECT_NEAR(r_auto, r_numeric, 1e-12 * std::fabs(r_auto));
      const Eigen::Map<const Eigen::Vector3d> a_w(jw_auto), a_t(jt_auto), n_w(jw_numeric),
          n_t(jt_numeric);
      // Sensitivities are ~1e3 per rad and ~1e4 per metre: a zero Jacobian
      // (a point that left the image) would make this check vacuous.
      EXPECT_GT(a_w.norm() + a_t.norm(), 1.0);
      EXPECT_LT((a_w - n_w).norm(), 2e-6 * (1 + a_w.norm()))
          << a_w.transpose() << " | " << n_w.transpose();
      EXPECT_LT((a_t - n_t).norm(), 2e-6 * (1 + a_t.norm()))
          << a_t.transpose() << " | " << n_t.transpose();
      ++compared;
    }
  }
  EXPECT_EQ(compared, 40 * pyramid.levels());
}

// The batch cost function in ml_estimator.cc is not reachable from here, but
// its analytic Jacobian at the (non-zero) solution is what the summary's
// covariance is built of: (J^T J)^-1 must equal the one from autodiff
// through IntensityResidual with the same weights, and the RMS frame
// difference the one IntensityResidual gives.
TEST(MlEstimatorDerivativeTest, SummaryMatchesAutoDiffOfTheResidualAtTheSolution) {
  const Scene& s = TheScene();
  const ImagePyramid pyramid = s.Pyramid(s.frame_b);
  std::vector<PointObservation> points = s.Observations(kUpperArm);
  // An anisotropic position error (about 0.5 mm), so that the weights also
  // depend on rotating Sigma_P and the normal with the estimate.
  Eigen::Matrix3d position;
  position << 3, 1, 0, 1, 2, -1, 0, -1, 1;
  for (PointObservation& p : points) p.position_covariance = 1e-7 * position;
  for (const bool with_translation : {true, false}) {
    SCOPED_TRACE(with_translation ? "rotation and translation" : "rotation only");
    LinkMotion m;
    const EstimateSummary summary = EstimateLinkMotion(pyramid, points, s.Shoulder(),
                                                       with_translation, s.options.estimator, &m);
    ASSERT_TRUE(summary.usable) << summary.message;
    ASSERT_GT(m.rotation.norm(), 0.01);

    const Camera& camera = pyramid.camera(0);
    const ImageGrid grid(pyramid.image(0).ptr<float>(), 0, pyramid.image(0).rows, 0,
                         pyramid.image(0).cols);
    const ImageInterpolator interpolator(grid);
    const Eigen::Matrix3d rotation = RotationFromVector(m.rotation);
    const int k = with_translation ? 6 : 3;
    Eigen::MatrixXd information = Eigen::MatrixXd::Zero(k, k);
    double sum2 = 0;
    int used = 0;
    for (const PointObservation& p : points) {
      const Eigen::Vector3d moved =
          ApplyLinkMotion(m.rotation, m.translation, s.Shoulder(), p.point);
      if (!camera.Contains(camera.Project(moved), 2.0)) continue;  // the estimator's border
      // sigma_i at the solution: the error model with the point moved.
      const double sigma =
          std::sqrt(IntensityErrorVariance(p.source->gradient[0], ProjectionJacobian(camera, moved),
                                           rotation * p.position_covariance * rotation.transpose(),
                                           rotation * p.normal, s.options.estimator.error_model));
      const ceres::AutoDiffCostFunction<IntensityResidual, 1, 3, 3> cost(new IntensityResidual(
          interpolator, camera, p.point, s.Shoulder(), p.source->intensity[0], sigma));
      const double* parameters[2] = {m.rotation.data(), m.translation.data()};
      double residual;
      Eigen::Matrix<double, 1, 6> row;
      double jw[3], jt[3];
      double* jacobians[2] = {jw, jt};
      ASSERT_TRUE(cost.Evaluate(parameters, &residual, jacobians));
      row << jw[0], jw[1], jw[2], jt[0], jt[1], jt[2];
      information += row.leftCols(k).transpose() * row.leftCols(k);
      sum2 += residual * sigma * residual * sigma;
      ++used;
    }
    EXPECT_EQ(summary.points_in_image, used);
    EXPECT_EQ(summary.PointsUsed(), used);
    EXPECT_NEAR(summary.residual_rms, std::sqrt(sum2 / used), 1e-9 * summary.residual_rms);
    const Eigen::MatrixXd covariance = information.inverse();
    const Eigen::MatrixXd from_summary = summary.covariance.topLeftCorner(k, k);
    EXPECT_LT((from_summary - covariance).norm(), 1e-10 * covariance.norm())
        << from_summary << "\n\n"
        << covariance;
  }
}

// The same with the illumination estimated: gain, bias and a light that the
// prior keeps away from zero (it starts there), so that the shading's
// derivatives through the rotation, the translation and the light are in
// the covariance too. The light enters it with its prior's information.
TEST(MlEstimatorDerivativeTest, SummaryWithIlluminationMatchesAutoDiffAtTheSolution) {
  const Scene& s = TheScene();
  const ImagePyramid pyramid = s.Pyramid(s.frame_b);
  const std::vector<PointObservation> points = s.Observations(kUpperArm);
  EstimatorOptions options = s.options.estimator;
  options.light_change_sigma = 0.02;  // a light the data (unshaded) would take to zero stays
  LinkMotion m;
  Illumination illumination;
  illumination.gain = 1.05;
  illumination.bias = 2;
  illumination.light = Eigen::Vector3d(0.3, -0.2, 0.4);
  const Eigen::Vector3d start_light = illumination.light;
  const EstimateSummary summary = EstimateLinkMotion(
      pyramid, points, s.Shoulder(), /*estimate_translation=*/true, options, &m, 0, &illumination);
  ASSERT_TRUE(summary.usable) << summary.message;
  ASSERT_GT(illumination.light.norm(), 0.05);  // the shading terms are not zero

  const Camera& camera = pyramid.camera(0);
  const ImageGrid grid(pyramid.image(0).ptr<float>(), 0, pyramid.image(0).rows, 0,
                       pyramid.image(0).cols);
  const ImageInterpolator interpolator(grid);
  const Eigen::Matrix3d rotation = RotationFromVector(m.rotation);
  constexpr int kAll = 11;  // rotation, translation, gain and bias, light
  Eigen::Matrix<double, kAll, kAll> information = Eigen::Matrix<double, kAll, kAll>::Zero();
  double sum2 = 0;
  int used = 0;
  const double gain_bias[2] = {illumination.gain, illumination.bias};
  for (const PointObservation& p : points) {
    const Eigen::Vector3d moved = ApplyLinkMotion(m.rotation, m.translation, s.Shoulder(), p.point);
    if (!camera.Contains(camera.Project(moved), 2.0)) continue;
    const double sigma =
        std::sqrt(IntensityErrorVariance(p.source->gradient[0], ProjectionJacobian(camera, moved),
                                         rotation * p.position_covariance * rotation.transpose(),
                                         rotation * p.normal, options.error_model));
    const ceres::AutoDiffCostFunction<PhotometricIntensityResidual, 1, 3, 3, 2, 3> cost(
        new PhotometricIntensityResidual(interpolator, camera, p.point, p.normal, s.Shoulder(),
                                         p.source->intensity[0], p.source->reference_lighting,
                                         sigma));
    const double* parameters[4] = {m.rotation.data(), m.translation.data(), gain_bias,
                                   illumination.light.data()};
    double residual, jw[3], jt[3], jg[2], jl[3];
    double* jacobians[4] = {jw, jt, jg, jl};
    ASSERT_TRUE(cost.Evaluate(parameters, &residual, jacobians));
    Eigen::Matrix<double, 1, kAll> row;
    row << jw[0], jw[1], jw[2], jt[0], jt[1], jt[2], jg[0], jg[1], jl[0], jl[1], jl[2];
    information += row.transpose() * row;
    sum2 += residual * sigma * residual * sigma;
    ++used;
  }
  const double prior = 1 / (options.light_prior_sigma * options.light_prior_sigma) +
                       1 / (options.light_change_sigma * options.light_change_sigma);
  information.bottomRightCorner<3, 3>() += prior * Eigen::Matrix3d::Identity();
  EXPECT_EQ(summary.points_in_image, used);
  EXPECT_NEAR(summary.residual_rms, std::sqrt(sum2 / used), 1e-9 * summary.residual_rms);
  const Eigen::Matrix<double, 6, 6> covariance = information.inverse().topLeftCorner<6, 6>();
  EXPECT_LT((summary.covariance - covariance).norm(), 1e-8 * covariance.norm())
      << summary.covariance << "\n\n"
      << covariance;
  RecordProperty("light", std::to_string(illumination.light.norm()));
  RecordProperty("start_light", std::to_string(start_light.norm()));
}

TEST(MlEstimatorDerivativeTest, ProjectionJacobianMatchesNumericDifferences) {
  const Camera camera = LoadCamera(kData + "/cameras/opencv_left_intrinsics.yml");
  ASSERT_TRUE(camera.HasDistortion());
  std::mt19937 rng(13);
  std::uniform_real_distribution<double> lateral(-0.6, 0.6), depth(0.4, 4.0);
  const double h = 1e-6;  // metres
  for (int trial = 0; trial < 50; ++trial) {
    const double z = depth(rng);
    const Eigen::Vector3d p(lateral(rng) * z, lateral(rng) * z, z);
    const Eigen::Matrix<double, 2, 3> analytic = ProjectionJacobian(camera, p);
    Eigen::Matrix<double, 2, 3> numeric;
    for (int c = 0; c < 3; ++c) {
      const Eigen::Vector3d d = h * Eigen::Vector3d::Unit(c);
      numeric.col(c) =
          (camera.Project(Eigen::Vector3d(p + d)) - camera.Project(Eigen::Vector3d(p - d))) /
          (2 * h);
    }
    EXPECT_LT((analytic - numeric).norm(), 1e-8 * analytic.norm()) << p.transpose() << "\n"
                                                                   << analytic << "\n"
                                                                   << numeric;
  }
  // Behind the camera there is no projection: no derivative either.
  EXPECT_TRUE(ProjectionJacobian(camera, Eigen::Vector3d(0.1, 0.1, -1)).isZero());
}

// Shape term alone: sigma^2 - 2 sigma_n^2 with no position error.
double ShapeTerm(const Eigen::Vector2d& g, const Eigen::Matrix<double, 2, 3>& j,
                 const Eigen::Vector3d& n, const ErrorModelOptions& options) {
  const double sn = options.camera_noise_sigma;
  return IntensityErrorVariance(g, j, Eigen::Matrix3d::Zero(), n, options) - 2 * sn * sn;
}

TEST(IntensityErrorVarianceTest, IsTwiceTheCameraNoiseWithoutGradient) {
  ErrorModelOptions options;
  options.camera_noise_sigma = 1.3;
  options.shape_sigma = 0.002;
  Eigen::Matrix<double, 2, 3> j;
  j << 800, 10, -300, -5, 700, 150;
  const Eigen::Matrix3d position = 1e-6 * Eigen::Matrix3d::Identity();
  EXPECT_DOUBLE_EQ(IntensityErrorVariance(Eigen::Vector2d::Zero(), j, position,
                                          Eigen::Vector3d(0.6, 0, 0.8), options),
                   2 * 1.3 * 1.3);
}

TEST(IntensityErrorVarianceTest, GrowsWithTheSquaredGradient) {
  ErrorModelOptions options;
  Eigen::Matrix<double, 2, 3> j;
  j << 800, 10, -300, -5, 700, 150;
  const Eigen::Matrix3d position = Eigen::Vector3d(1e-6, 2e-6, 3e-6).asDiagonal();
  const Eigen::Vector3d n = Eigen::Vector3d(1, -2, -2) / 3;
  const Eigen::Vector2d g(4, -7);
  const double base = IntensityErrorVariance(g, j, position, n, options) - 2;
  ASSERT_GT(base, 0);
  for (double k : {0.5, 2.0, 3.0}) {
    EXPECT_NEAR(IntensityErrorVariance(k * g, j, position, n, options) - 2, k * k * base,
                1e-12 * k * k * base);
  }
}

TEST(IntensityErrorVarianceTest, MatchesTheEquationForAFixedExample) {
  // g^T J = (3000, -4000, -1000); S + s^2 n n^T = [1 1 0; 1 4 0; 0 0 9 + 1] 1e-6;
  // so the quadratic form is 9 + 64 + 10 - 24 = 59, plus 2 x 1.5^2 = 4.5.
  ErrorModelOptions options;
  options.camera_noise_sigma = 1.5;
  options.shape_sigma = 0.001;
  Eigen::Matrix<double, 2, 3> j;
  j << 1000, 0, -200, 0, 1000, 100;
  Eigen::Matrix3d position;
  position << 1e-6, 1e-6, 0, 1e-6, 4e-6, 0, 0, 0, 9e-6;
  EXPECT_NEAR(IntensityErrorVariance(Eigen::Vector2d(3, -4), j, position, Eigen::Vector3d::UnitZ(),
                                     options),
              63.5, 1e-9);
}

TEST(IntensityErrorVarianceTest, ShapeTermFollowsTheNormalsImageMotion) {
  ErrorModelOptions options;
  options.shape_sigma = 0.001;
  const Eigen::Vector2d g(3, -4);
  const Camera seed = LoadCamera(kData + "/cameras/seed_640x480.yaml");
  const Camera distorted = LoadCamera(kData + "/cameras/opencv_left_intrinsics.yml");
  for (const Camera* camera : {&seed, &distorted}) {
    // On the optical axis the viewing ray is z: J_pi z = 0, no shape term.
    const Eigen::Vector3d on_axis(0, 0, 1.5);
    const Eigen::Matrix<double, 2, 3> j_axis = ProjectionJacobian(*camera, on_axis);
    EXPECT_LT((j_axis * Eigen::Vector3d::UnitZ()).norm(), 1e-9 * j_axis.norm());
    EXPECT_NEAR(ShapeTerm(g, j_axis, Eigen::Vector3d::UnitZ(), options), 0, 1e-12);

    // Off the axis a normal along z moves the image, one along the ray does not.
    const Eigen::Vector3d off_axis(0.4, -0.3, 1.5);
    const Eigen::Matrix<double, 2, 3> j_off = ProjectionJacobian(*camera, off_axis);
    EXPECT_NEAR(ShapeTerm(g, j_off, off_axis.normalized(), options), 0, 1e-9);
    EXPECT_GT(ShapeTerm(g, j_off, Eigen::Vector3d::UnitZ(), options), 0.1);
  }

  // Largest for the normal in the image plane along the gradient:
  // s^2 (f / z)^2 |g|^2 on the axis of a pinhole camera.
  const Eigen::Matrix<double, 2, 3> j = ProjectionJacobian(seed, Eigen::Vector3d(0, 0, 1.5));
  const Eigen::Vector3d along(0.6, -0.8, 0), across(0.8, 0.6, 0);
  const double f_over_z = seed.fx / 1.5;
  const double largest = ShapeTerm(g, j, along, options);
  EXPECT_NEAR(largest, 1e-6 * f_over_z * f_over_z * 25, 1e-9 * largest);
  EXPECT_NEAR(ShapeTerm(g, j, across, options), 0, 1e-9 * largest);
  std::mt19937 rng(14);
  std::normal_distribution<double> normal(0.0, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    const Eigen::Vector3d n = Eigen::Vector3d(normal(rng), normal(rng), normal(rng)).normalized();
    EXPECT_LE(ShapeTerm(g, j, n, options), largest * (1 + 1e-12));
  }
}

bool IsSymmetricPositiveDefinite(const Eigen::MatrixXd& m) {
  if ((m - m.transpose()).norm() > 1e-12 * m.norm()) return false;
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(m);
  return eigen.info() == Eigen::Success && eigen.eigenvalues().minCoeff() > 0;
}

TEST(EstimateSummaryTest, RootCovarianceIsSymmetricPositiveDefinite) {
  const Scene& s = TheScene();
  EstimateSummary summary;
  EstimateRoot(s.frame_b, &summary);
  ASSERT_TRUE(summary.usable) << summary.message;
  EXPECT_TRUE(summary.covariance.allFinite());
  EXPECT_TRUE(IsSymmetricPositiveDefinite(summary.covariance)) << summary.covariance;
  EXPECT_GT(summary.iterations, 0);
  EXPECT_TRUE(summary.message.empty()) << summary.message;
  // The last solve starts at the re-weighted estimate and stops at a tolerance.
  EXPECT_EQ(summary.termination, SolverTermination::kConvergence)
      << SolverTerminationName(summary.termination);
}

TEST(EstimateSummaryTest, ChildCovarianceHasNoTranslationBlock) {
  const Scene& s = TheScene();
  EstimateSummary summary;
  EstimateChild(s.frame_c, &summary);
  ASSERT_TRUE(summary.usable) << summary.message;
  EXPECT_TRUE(IsSymmetricPositiveDefinite(summary.covariance.topLeftCorner<3, 3>()))
      << summary.covariance;
  EXPECT_TRUE(summary.covariance.rightCols<3>().isZero()) << summary.covariance;
  EXPECT_TRUE(summary.covariance.bottomRows<3>().isZero()) << summary.covariance;
}

TEST(EstimateSummaryTest, TooFewPointsIsNotUsable) {
  const Scene& s = TheScene();
  const ImagePyramid pyramid = s.Pyramid(s.frame_b);
  const std::vector<PointObservation> all = s.Observations(kUpperArm);
  // Six parameters need six points, three need three.
  for (const bool with_translation : {true, false}) {
    const std::vector<PointObservation> few(all.begin(), all.begin() + (with_translation ? 5 : 2));
    LinkMotion m;
    m.rotation = Eigen::Vector3d(0.1, 0.2, 0.3);
    const EstimateSummary summary =
        EstimateLinkMotion(pyramid, few, s.Shoulder(), with_translation, s.options.estimator, &m);
    EXPECT_FALSE(summary.usable);
    EXPECT_FALSE(summary.message.empty());
    EXPECT_EQ(summary.termination, SolverTermination::kNotSolved);
    EXPECT_EQ(summary.iterations, 0);
    // No solution to look at: the tracker counts every point it gave.
    EXPECT_EQ(summary.points_in_image, -1);
    EXPECT_EQ(summary.PointsUsed(), static_cast<int>(few.size()));
    EXPECT_EQ(m.rotation, Eigen::Vector3d(0.1, 0.2, 0.3));  // untouched
  }
  // Enough points, but none of them inside the image.
  std::vector<PointObservation> outside = all;
  for (PointObservation& p : outside) p.point.x() += 5.0;
  LinkMotion m;
  const EstimateSummary summary =
      EstimateLinkMotion(pyramid, outside, s.Shoulder(), true, s.options.estimator, &m);
  EXPECT_FALSE(summary.usable);
  EXPECT_EQ(summary.points_given, static_cast<int>(outside.size()));
  EXPECT_EQ(summary.points_in_image, 0);
  EXPECT_EQ(summary.PointsUsed(), 0);
  EXPECT_NE(summary.termination, SolverTermination::kNotSolved);
  EXPECT_FALSE(summary.message.empty());
}

// The scene's two links as one chain, from no motion.
std::vector<ChainLink> SceneChain(const std::vector<PointObservation>& upper_arm,
                                  const std::vector<PointObservation>& forearm) {
  const Scene& s = TheScene();
  std::vector<ChainLink> chain(2);
  chain[kUpperArm].points = &upper_arm;
  chain[kUpperArm].center = s.Shoulder();
  chain[kForearm].points = &forearm;
  chain[kForearm].parent = kUpperArm;
  chain[kForearm].center = s.Elbow();
  chain[kForearm].joint_before_parent_motion = s.Elbow();
  return chain;
}

TEST(MlEstimatorChainTest, OneLinkIsEstimateLinkMotion) {
  const Scene& s = TheScene();
  const std::vector<PointObservation> upper_arm = s.Observations(kUpperArm);
  EstimateSummary alone;
  const LinkMotion m = EstimateRoot(s.frame_b, &alone);
  std::vector<ChainLink> chain = SceneChain(upper_arm, upper_arm);
  chain.resize(1);
  EstimateChainMotion(s.Pyramid(s.frame_b), s.options.estimator, 0, &chain);
  EXPECT_EQ(chain[0].motion.rotation, m.rotation);
  EXPECT_EQ(chain[0].motion.translation, m.translation);
  EXPECT_EQ(chain[0].summary.iterations, alone.iterations);
  EXPECT_EQ(chain[0].summary.covariance, alone.covariance);
}

// Frame D: the root's motion moves the whole arm and the forearm turns about
// the moved elbow as well.
TEST(MlEstimatorChainTest, RecoversTheRootsMotionAndTheForearmsTurnInOneSolve) {
  const Scene& s = TheScene();
  ModelPose both = s.pose_root;
  const Eigen::Vector3d moved_elbow = both.cam_from_link[kForearm].translation;
  both.cam_from_link[kForearm] =
      LinkMotionTransform(kChildRotation, Eigen::Vector3d::Zero(), moved_elbow) *
      both.cam_from_link[kForearm];
  const cv::Mat frame_d = s.Frame(both, s.look, 4);
  const LinkMotion truth =
      MotionBetween(s.pose_a.cam_from_link[kForearm], both.cam_from_link[kForearm]);
  const std::vector<PointObservation> upper_arm = s.Observations(kUpperArm);
  const std::vector<PointObservation> forearm = s.Observations(kForearm);
  std::vector<ChainLink> chain = SceneChain(upper_arm, forearm);
  EstimateChainMotion(s.Pyramid(frame_d), s.options.estimator, 0, &chain);
  for (const ChainLink& link : chain) ASSERT_TRUE(link.summary.usable) << link.summary.message;
  // Measured: 0.44 mrad, 0.035 mm lateral, 0.11 mm in depth. With the sign
  // of the joint's derivative by the parent's rotation flipped, 1.38 mrad.
  const Eigen::Vector3d dw = chain[kUpperArm].motion.rotation - kRootRotation;
  const Eigen::Vector3d dt = chain[kUpperArm].motion.translation - kRootTranslation;
  EXPECT_LT(dw.norm(), 1e-3) << dw.transpose();
  EXPECT_LT(Lateral(dt), kRootLateralTolerance) << dt.transpose();
  EXPECT_LT(std::fabs(dt.z()), kRootDepthTolerance) << dt.transpose();
  // The forearm's joint rides on the upper arm's estimate: its translation
  // is the root's motion applied to the elbow, exactly.
  const Eigen::Vector3d elbow =
      LinkMotionTransform(chain[kUpperArm].motion.rotation, chain[kUpperArm].motion.translation,
                          s.Shoulder()) *
      s.Elbow();
  EXPECT_LT((s.Elbow() + chain[kForearm].motion.translation - elbow).norm(), 1e-12);
  // Measured: 0.92 mrad, the elbow 0.12 mm off.
  const Eigen::Vector3d dc = chain[kForearm].motion.rotation - truth.rotation;
  EXPECT_LT(dc.norm(), kChildRotationTolerance) << dc.transpose();
  EXPECT_LT((chain[kForearm].motion.translation - truth.translation).norm(),
            kRootLateralTolerance + kRootDepthTolerance);
  EXPECT_LT(chain[kForearm].summary.residual_rms, 3.0);
  // One solve: the same effort and ending for both.
  EXPECT_EQ(chain[kUpperArm].summary.iterations, chain[kForearm].summary.iterations);
  // The forearm's covariance carries the upper arm's: its joint's position
  // is uncertain too, and most of all in depth.
  const Eigen::Matrix<double, 6, 6>& forearm_covariance = chain[kForearm].summary.covariance;
  EXPECT_TRUE(IsSymmetricPositiveDefinite(forearm_covariance)) << forearm_covariance;
  EXPECT_GT(forearm_covariance(5, 5), forearm_covariance(3, 3));
  EXPECT_TRUE(IsSymmetricPositiveDefinite(chain[kUpperArm].summary.covariance));
}

TEST(MlEstimatorChainTest, ALinkWithTooFewPointsStopsTheWholeChain) {
  const Scene& s = TheScene();
  const std::vector<PointObservation> upper_arm = s.Observations(kUpperArm);
  const std::vector<PointObservation> all = s.Observations(kForearm);
  const std::vector<PointObservation> two(all.begin(), all.begin() + 2);
  std::vector<ChainLink> chain = SceneChain(upper_arm, two);
  chain[kUpperArm].motion.rotation = Eigen::Vector3d(0.1, 0.2, 0.3);
  EstimateChainMotion(s.Pyramid(s.frame_b), s.options.estimator, 0, &chain);
  for (const ChainLink& link : chain) {
    EXPECT_FALSE(link.summary.usable);
    EXPECT_EQ(link.summary.termination, SolverTermination::kNotSolved);
    EXPECT_NE(link.summary.message.find("(link 1)"), std::string::npos) << link.summary.message;
  }
  EXPECT_EQ(chain[kUpperArm].motion.rotation, Eigen::Vector3d(0.1, 0.2, 0.3));  // untouched
}

// The motion.csv contract: rotation about the link's joint as it was, then the
// joint's translation, so the motion applied to BEFORE gives AFTER.
TEST(MotionBetweenTest, TakesTheLinkFromBeforeToAfterAboutItsJoint) {
  const Rigid3d before = Rigid3d::FromVectors({0.3, -0.2, 1.1}, {-0.2, 0.1, 1.5});
  const Rigid3d after = Rigid3d::FromVectors({0.35, -0.1, 1.0}, {-0.19, 0.12, 1.48});
  const LinkMotion m = MotionBetween(before, after);
  const Rigid3d moved = LinkMotionTransform(m.rotation, m.translation, before.translation) * before;
  EXPECT_LT((moved.rotation - after.rotation).norm(), 1e-12);
  EXPECT_LT((moved.translation - after.translation).norm(), 1e-12);
  EXPECT_EQ(m.translation, after.translation - before.translation);
  const LinkMotion none = MotionBetween(before, before);
  EXPECT_LT(none.rotation.norm(), 1e-12);
  EXPECT_EQ(none.translation, Eigen::Vector3d::Zero());
}

TEST(EstimatorOptionsTest, OutOfRangeOptionsAreNamed) {
  struct Case {
    const char* name;
    void (*spoil)(EstimatorOptions*);
    const char* why;
  };
  const Case cases[] = {
      {"noise", [](EstimatorOptions* o) { o->error_model.camera_noise_sigma = 0; },
       "error_model.camera_noise_sigma must be a positive number of grey levels, got 0"},
      {"shape", [](EstimatorOptions* o) { o->error_model.shape_sigma = -0.001; },
       "error_model.shape_sigma must be >= 0 m, got -0.001"},
      {"iterations", [](EstimatorOptions* o) { o->max_iterations = 0; },
       "max_iterations must be positive, got 0"},
      {"reweightings", [](EstimatorOptions* o) { o->reweightings = -1; },
       "reweightings must be >= 0, got -1"},
      {"tolerance", [](EstimatorOptions* o) { o->update_tolerance = NAN; },
       "update_tolerance must be >= 0, got nan"},
      {"huber", [](EstimatorOptions* o) { o->huber_threshold = -2; },
       "huber_threshold must be >= 0 sigmas, got -2"},
  };
  std::string why = "untouched";
  EXPECT_TRUE(EstimatorOptions{}.IsValid(&why));
  EXPECT_EQ(why, "");
  for (const Case& c : cases) {
    EstimatorOptions options;
    c.spoil(&options);
    EXPECT_FALSE(options.IsValid()) << c.name;
    EXPECT_FALSE(options.IsValid(&why)) << c.name;
    EXPECT_EQ(why, c.why) << c.name;
  }
}

}  // namespace
}  // namespace mimic
