// Each joint's uncertainty (tracking/joint_uncertainty.h): the links'
// (rotation, translation) covariances carried to the joints, checked against
// a Monte-Carlo propagation of sampled link motions on a hand-built two-link
// arm; and, on rendered seed_arm frames, that the tracker's uncertainty grows
// when it has fewer observation points.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <random>
#include <string>
#include <vector>

#include "mimic/synthetic/synthetic.h"
#include "mimic/tracking/joint_uncertainty.h"
#include "mimic/tracking/tracker.h"

namespace mimic {
namespace {

using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Vector6d = Eigen::Matrix<double, 6, 1>;

// upper_arm (shoulder -> elbow, 0.30 m) and forearm (elbow -> wrist, 0.26 m),
// 1.5 m in front of the camera, the elbow bent.
struct TwoLinks {
  Model model;
  Camera camera;
  ModelPose pose;
};

TwoLinks MakeTwoLinks() {
  TwoLinks t;
  Link upper;
  upper.name = "upper_arm";
  upper.joint = "shoulder";
  upper.end_joint = "elbow";
  upper.length = 0.30;
  Link fore;
  fore.name = "forearm";
  fore.parent = 0;
  fore.joint = "elbow";
  fore.end_joint = "wrist";
  fore.length = 0.26;
  fore.joint_in_parent = Eigen::Vector3d(0, 0, 0.30);
  t.model.links = {upper, fore};
  t.camera.width = 640;
  t.camera.height = 480;
  t.camera.fx = t.camera.fy = 800;
  t.camera.cx = 319.5;
  t.camera.cy = 239.5;
  Articulation a = ZeroArticulation(t.model);
  a.cam_from_root = Rigid3d::FromVectors({1.2, 0.4, -0.3}, {-0.1, -0.15, 1.5});
  a.joint_rotations[1] = Eigen::Vector3d(-0.9, 0.2, 0.1);
  t.pose = ForwardKinematics(t.model, a);
  return t;
}

// A full, correlated covariance: rotation standard deviations ROTATION (rad),
// translation ones TRANSLATION (m).
Matrix6d Covariance(double rotation, double translation, unsigned seed) {
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> uniform(-1, 1);
  Matrix6d a;
  for (int i = 0; i < 36; ++i) a(i) = uniform(random);
  Matrix6d c = a * a.transpose() + 0.5 * Matrix6d::Identity();
  const Eigen::VectorXd d = c.diagonal().cwiseSqrt().cwiseInverse();
  c = d.asDiagonal() * c * d.asDiagonal();  // a correlation matrix
  Vector6d s;
  s << rotation, rotation, rotation, translation, translation, translation;
  return s.asDiagonal() * c * s.asDiagonal();
}

// A child's covariance as Tracker::Apply leaves it: its own rotation, and as
// its translation the parent's uncertainty carried to the shared joint.
Matrix6d ChildCovariance(const Matrix6d& parent, const Eigen::Vector3d& joint,
                         const Eigen::Vector3d& parent_joint, const Matrix6d& own) {
  Matrix6d c = Matrix6d::Zero();
  c.topLeftCorner<3, 3>() = own.topLeftCorner<3, 3>();
  const Eigen::Matrix<double, 3, 6> j = PointMotionJacobian(joint, parent_joint);
  c.bottomRightCorner<3, 3>() = j * parent * j.transpose();
  return c;
}

// The sample standard deviations of sampled positions of one joint: along
// x, y, z, and in the image along the longer axis of the covariance ellipse.
JointUncertainty Sampled(const Camera& camera, const std::vector<Eigen::Vector3d>& points) {
  const double n = double(points.size());
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  Eigen::Vector2d pixel_mean = Eigen::Vector2d::Zero();
  std::vector<Eigen::Vector2d> pixels;
  for (const Eigen::Vector3d& p : points) {
    mean += p;
    pixels.push_back(camera.Project(p));
    pixel_mean += pixels.back();
  }
  mean /= n;
  pixel_mean /= n;
  Eigen::Vector3d square = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& p : points) square += (p - mean).cwiseAbs2();
  Eigen::Matrix2d c = Eigen::Matrix2d::Zero();
  for (const Eigen::Vector2d& p : pixels) c += (p - pixel_mean) * (p - pixel_mean).transpose();
  JointUncertainty u;
  u.sigma = (square / (n - 1)).cwiseSqrt();
  u.sigma_px = std::sqrt(
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(c / (n - 1)).eigenvalues().maxCoeff());
  return u;
}

// 200000 samples: a standard deviation to about 0.2 %; the linearisation is
// good to well under 1 % at these angles (0.4 % measured).
constexpr int kSamples = 200000;

void ExpectAgree(const JointUncertainty& computed, const JointUncertainty& sampled) {
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(computed.sigma(i) / sampled.sigma(i), 1.0, 0.02) << "axis " << i;
  }
  EXPECT_NEAR(computed.sigma_px / sampled.sigma_px, 1.0, 0.02);
}

// Samples a link's (rotation, translation) about its joint from COVARIANCE
// (positive semi-definite: a block may be zero).
class MotionSampler {
 public:
  MotionSampler(const Matrix6d& covariance, unsigned seed) : random_(seed) {
    const Eigen::SelfAdjointEigenSolver<Matrix6d> eigen(covariance);
    root_ = eigen.eigenvectors() * eigen.eigenvalues().cwiseMax(0).cwiseSqrt().asDiagonal();
  }
  Vector6d Next() {
    Vector6d z;
    for (int i = 0; i < 6; ++i) z(i) = normal_(random_);
    return root_ * z;
  }

 private:
  Matrix6d root_;  // root_ root_^T = the covariance
  std::mt19937 random_;
  std::normal_distribution<double> normal_;
};

// P' = R(dr)(P - C) + C + dt.
Eigen::Vector3d Moved(const Vector6d& motion, const Eigen::Vector3d& point,
                      const Eigen::Vector3d& center) {
  return RotationFromVector(Eigen::Vector3d(motion.head<3>())) * (point - center) + center +
         motion.tail<3>();
}

TEST(JointUncertainties, AJointAtALinksOriginHasItsTranslationSigma) {
  const TwoLinks t = MakeTwoLinks();
  const Matrix6d upper = Covariance(0.01, 0.002, 1);
  const Matrix6d fore = Covariance(0.02, 0.003, 2);
  const std::vector<JointUncertainty> u =
      JointUncertainties(t.model, t.camera, t.pose, {upper, fore});
  const std::vector<JointPosition> joints = JointPositions(t.model, t.pose);
  ASSERT_EQ(u.size(), 3u);
  ASSERT_EQ(joints.size(), 3u);  // shoulder, elbow, wrist: the same order
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(u[0].sigma(i), std::sqrt(upper(3 + i, 3 + i)), 1e-15) << i;
    EXPECT_NEAR(u[1].sigma(i), std::sqrt(fore(3 + i, 3 + i)), 1e-15) << i;
  }
  // The wrist: the forearm's translation plus its rotation on the lever arm
  // from the elbow, with their correlation.
  const Eigen::Vector3d lever = joints[2].position_in_cam - joints[1].position_in_cam;
  const Eigen::Matrix3d wrist = Hat(lever) * fore.topLeftCorner<3, 3>() * Hat(lever).transpose() -
                                Hat(lever) * fore.topRightCorner<3, 3>() -
                                fore.bottomLeftCorner<3, 3>() * Hat(lever).transpose() +
                                fore.bottomRightCorner<3, 3>();
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(u[2].sigma(i), std::sqrt(wrist(i, i)), 1e-12) << i;
  // Without rotation uncertainty the wrist is as uncertain as the elbow.
  Matrix6d translation_only = Matrix6d::Zero();
  translation_only.bottomRightCorner<3, 3>() = fore.bottomRightCorner<3, 3>();
  const std::vector<JointUncertainty> still =
      JointUncertainties(t.model, t.camera, t.pose, {upper, translation_only});
  EXPECT_LT((still[2].sigma - still[1].sigma).norm(), 1e-15);
  EXPECT_GT(u[2].sigma.norm(), 1.5 * u[1].sigma.norm());  // 0.02 rad x 0.26 m = 5.2 mm
}

// One link, the root: its end joint from the full covariance, the
// correlation of rotation and translation included.
TEST(JointUncertainties, AgreeWithMonteCarloOnOneLink) {
  TwoLinks t = MakeTwoLinks();
  t.model.links.pop_back();
  t.pose.cam_from_link.pop_back();
  const std::vector<JointPosition> joints = JointPositions(t.model, t.pose);
  ASSERT_EQ(joints.size(), 2u);  // shoulder, elbow
  const Matrix6d covariance = Covariance(0.02, 0.002, 8);
  const std::vector<JointUncertainty> u =
      JointUncertainties(t.model, t.camera, t.pose, {covariance});
  MotionSampler sample(covariance, 9);
  std::vector<std::vector<Eigen::Vector3d>> moved(2);
  for (int n = 0; n < kSamples; ++n) {
    const Vector6d m = sample.Next();
    for (int j = 0; j < 2; ++j) {
      moved[j].push_back(Moved(m, joints[j].position_in_cam, joints[0].position_in_cam));
    }
  }
  for (int j = 0; j < 2; ++j) {
    SCOPED_TRACE(joints[j].name);
    ExpectAgree(u[j], Sampled(t.camera, moved[j]));
  }
}

// Samples each link's motion from its covariance and moves the chain: the
// upper arm's (rotation, translation) about the shoulder, then the forearm's
// rotation about the moved elbow (the forearm's own estimate, independent of
// the upper arm's: the child is estimated after its joint is placed).
TEST(JointUncertainties, AgreeWithMonteCarloAlongTheChain) {
  const TwoLinks t = MakeTwoLinks();
  const std::vector<JointPosition> joints = JointPositions(t.model, t.pose);
  const Eigen::Vector3d shoulder = joints[0].position_in_cam, elbow = joints[1].position_in_cam,
                        wrist = joints[2].position_in_cam;
  const Matrix6d upper = Covariance(0.01, 0.002, 3);
  Matrix6d fore_own = Matrix6d::Zero();  // the forearm's rotation only
  fore_own.topLeftCorner<3, 3>() = Covariance(0.02, 0.0, 4).topLeftCorner<3, 3>();
  const Matrix6d fore = ChildCovariance(upper, elbow, shoulder, fore_own);
  const std::vector<JointUncertainty> u =
      JointUncertainties(t.model, t.camera, t.pose, {upper, fore});

  MotionSampler upper_motion(upper, 5);
  MotionSampler fore_motion(fore_own, 6);
  std::vector<std::vector<Eigen::Vector3d>> moved(3);
  for (int n = 0; n < kSamples; ++n) {
    const Vector6d m = upper_motion.Next();
    const Eigen::Vector3d e = Moved(m, elbow, shoulder);
    Vector6d w = fore_motion.Next();
    w.tail<3>() = e - elbow;  // the forearm's joint goes where the upper arm takes it
    moved[0].push_back(Moved(m, shoulder, shoulder));
    moved[1].push_back(e);
    moved[2].push_back(Moved(w, wrist, elbow));
  }
  for (int j = 0; j < 3; ++j) {
    SCOPED_TRACE(joints[j].name);
    ExpectAgree(u[j], Sampled(t.camera, moved[j]));
  }
  // About 1.3 mm at the shoulder's 2 mm over 1.5 m: a pixel or two.
  EXPECT_GT(u[0].sigma_px, 0.5);
}

TEST(JointUncertainties, AJointBehindTheCameraHasNoImageSigma) {
  TwoLinks t = MakeTwoLinks();
  for (Rigid3d& l : t.pose.cam_from_link) l.translation.z() -= 3;
  const std::vector<JointUncertainty> u = JointUncertainties(
      t.model, t.camera, t.pose, {Covariance(0.01, 0.002, 6), Covariance(0.01, 0.002, 7)});
  for (const JointUncertainty& j : u) {
    EXPECT_TRUE(j.sigma.allFinite());
    EXPECT_TRUE(std::isnan(j.sigma_px));
  }
}

// ---- The tracker on rendered seed_arm frames ---------------------------------

constexpr int kFrames = 8;

// The wrist's uncertainty on frames 1..kFrames-1 of seed_arm, tracked with OPTIONS.
std::vector<JointUncertainty> TrackedWristUncertainty(const TrackerOptions& options) {
  static const Scenario* s =
      new Scenario(LoadScenario(std::string(MIMIC_DATA_DIR) + "/scenarios/seed_arm.yaml"));
  static std::vector<cv::Mat>* frames = new std::vector<cv::Mat>;
  if (frames->empty()) {
    const Renderer renderer(s->camera, s->render);
    for (int k = 0; k < kFrames; ++k) {
      cv::Mat grey, image = RenderScenarioFrame(*s, renderer, k);
      if (image.channels() == 1) {
        grey = image;
      } else {
        cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
      }
      frames->push_back(grey);
    }
  }
  InitData init;
  const ModelPose truth = ForwardKinematics(s->model, s->trajectory.At(s->model, 0));
  for (const JointPosition& j : JointPositions(s->model, truth)) {
    init.joint_pixels[j.name] = s->camera.Project(j.position_in_cam);
  }
  init.dimensions = s->dimensions;
  init.source_path = "true-init";
  Tracker tracker(s->model, s->camera, options);
  const FrameEstimate first = tracker.Initialise((*frames)[0], init, 0);
  const std::vector<std::string> names = s->model.JointNames();
  const size_t wrist = std::find(names.begin(), names.end(), "wrist") - names.begin();
  EXPECT_LT(wrist, names.size());
  std::vector<JointUncertainty> out;
  for (int k = 1; k < kFrames; ++k) {
    const FrameEstimate e = tracker.Track((*frames)[k], k, k / s->fps);
    EXPECT_EQ(e.status, TrackStatus::kOk) << "frame " << k << ": " << e.message;
    EXPECT_EQ(e.joint_uncertainty.size(), e.joints.size());
    if (wrist < e.joint_uncertainty.size()) out.push_back(e.joint_uncertainty[wrist]);
  }
  EXPECT_EQ(first.joint_uncertainty.size(), first.joints.size());
  return out;
}

TEST(TrackerUncertainty, GrowsWhenThePointsAreFewer) {
  TrackerOptions few;
  few.points.max_points_per_link = 60;
  const std::vector<JointUncertainty> many = TrackedWristUncertainty(TrackerOptions{});
  const std::vector<JointUncertainty> sparse = TrackedWristUncertainty(few);
  ASSERT_EQ(many.size(), size_t(kFrames - 1));
  ASSERT_EQ(sparse.size(), many.size());
  for (size_t k = 0; k < many.size(); ++k) {
    SCOPED_TRACE("frame " + std::to_string(k + 1));
    ASSERT_TRUE(many[k].sigma.allFinite() && std::isfinite(many[k].sigma_px));
    ASSERT_TRUE(sparse[k].sigma.allFinite() && std::isfinite(sparse[k].sigma_px));
    EXPECT_GT(many[k].sigma.norm(), 0);
    // Some thirty times fewer points: several times the standard deviation
    // (1 / sqrt(N) would say about five).
    EXPECT_GT(sparse[k].sigma.norm(), 2 * many[k].sigma.norm());
    EXPECT_GT(sparse[k].sigma_px, 2 * many[k].sigma_px);
  }
  RecordProperty("wrist_sigma_mm_default", std::to_string(many.back().sigma.norm() * 1e3));
  RecordProperty("wrist_sigma_mm_60_points", std::to_string(sparse.back().sigma.norm() * 1e3));
}

}  // namespace
}  // namespace mimic
