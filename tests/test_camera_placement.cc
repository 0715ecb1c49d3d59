#include <gtest/gtest.h>

#include <cmath>

#include "mimic/core/error.h"
#include "mimic/synthetic/camera_placement.h"

namespace mimic {
namespace {

Camera TestCamera() {
  Camera camera;
  camera.width = 640;
  camera.height = 480;
  camera.fx = camera.fy = 650;
  camera.cx = 319.5;
  camera.cy = 239.5;
  return camera;
}

// A bent arm in a tilted plane, the wrist sweeping over 40 frames.
PlacementInput SweepingArm() {
  PlacementInput input;
  const Eigen::Vector3d shoulder(0.2, 1.4, 0.1), elbow(0.35, 1.2, 0.25);
  for (int k = 0; k < 40; ++k) {
    const double a = 0.03 * k;
    const Eigen::Vector3d wrist = elbow + 0.27 * Eigen::Vector3d(std::cos(a), 0.3, std::sin(a));
    input.joints.push_back({shoulder, elbow, wrist});
  }
  input.chain = input.joints[0];
  input.world_up = Eigen::Vector3d::UnitY();
  input.body = Eigen::Vector3d(0, 1.2, 0);
  input.limb_radius = 0.04;
  return input;
}

TEST(CameraPlacement, FrameZeroLinksAreParallelToTheImagePlaneAtTheAskedLength) {
  const Camera camera = TestCamera();
  const PlacementInput input = SweepingArm();
  ArmPlanePlacement options;
  options.arm_pixels = 250;
  const Rigid3d cam_from_world = PlaceCameraOnArmPlane(camera, input, options);
  double pixels = 0;
  for (size_t i = 1; i < input.chain.size(); ++i) {
    const Eigen::Vector3d a = cam_from_world * input.chain[i - 1];
    const Eigen::Vector3d b = cam_from_world * input.chain[i];
    const double tilt = std::asin(std::abs((b - a).normalized().z())) * 180 / M_PI;
    EXPECT_LT(tilt, 0.01) << "link " << i;
    pixels += (camera.Project(b) - camera.Project(a)).norm();
  }
  EXPECT_NEAR(pixels, 250, 1e-6);
  // Image up is world up: the shoulder (higher) is above the elbow in the image.
  EXPECT_LT(camera.Project(Eigen::Vector3d(cam_from_world * input.chain[0])).y(),
            camera.Project(Eigen::Vector3d(cam_from_world * input.chain[1])).y());
  // The body is behind the arm.
  EXPECT_GT((cam_from_world * input.body).z(), (cam_from_world * input.chain[1]).z());
}

TEST(CameraPlacement, EveryJointOfEveryFrameStaysInsideTheImageWithItsMargin) {
  const Camera camera = TestCamera();
  const PlacementInput input = SweepingArm();
  ArmPlanePlacement options;
  options.arm_pixels = 300;
  options.margin_pixels = 15;
  const Rigid3d cam_from_world = PlaceCameraOnArmPlane(camera, input, options);
  for (const auto& frame : input.joints) {
    for (const Eigen::Vector3d& p : frame) {
      const Eigen::Vector3d q = cam_from_world * p;
      const Eigen::Vector2d uv = camera.Project(q);
      const double margin = 15 + camera.fx * input.limb_radius / q.z() - 1e-6;
      EXPECT_GE(uv.x(), margin);
      EXPECT_GE(uv.y(), margin);
      EXPECT_LE(uv.x(), camera.width - 1 - margin);
      EXPECT_LE(uv.y(), camera.height - 1 - margin);
    }
  }
}

TEST(CameraPlacement, RefusesMotionThatCannotStayInView) {
  const Camera camera = TestCamera();
  ArmPlanePlacement options;
  options.arm_pixels = 2000;  // so near that the sweeping wrist reaches the camera
  try {
    PlaceCameraOnArmPlane(camera, SweepingArm(), options);
    FAIL() << "expected an Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("lower arm_pixels"), std::string::npos) << e.what();
  }
  // The arm walks 3 m sideways in its own plane: wider than the image at 300 px.
  PlacementInput walking = SweepingArm();
  for (size_t k = 0; k < walking.joints.size(); ++k) {
    for (Eigen::Vector3d& p : walking.joints[k]) p.x() += 0.075 * k;
  }
  options.arm_pixels = 300;
  try {
    PlaceCameraOnArmPlane(camera, walking, options);
    FAIL() << "expected an Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("does not fit the image width"), std::string::npos)
        << e.what();
  }
  options.arm_pixels = 0;
  EXPECT_THROW(PlaceCameraOnArmPlane(camera, SweepingArm(), options), Error);
}

TEST(CameraPlacement, AStraightArmIsSeenSideOn) {
  const Camera camera = TestCamera();
  PlacementInput input;
  const Eigen::Vector3d shoulder(0, 1.4, 0), elbow(0.3, 1.4, 0), wrist(0.57, 1.4, 0);
  input.joints = {{shoulder, elbow, wrist}};
  input.chain = input.joints[0];
  input.body = Eigen::Vector3d(0.1, 1.2, -0.2);
  const Rigid3d cam_from_world = PlaceCameraOnArmPlane(camera, input, {});
  const Eigen::Vector3d along = cam_from_world.rotation * (wrist - shoulder);
  EXPECT_NEAR(along.z(), 0, 1e-9);
  EXPECT_NEAR(along.y(), 0, 1e-9);  // horizontal arm, horizontal in the image
}

}  // namespace
}  // namespace mimic
