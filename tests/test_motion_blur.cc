#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <opencv2/core.hpp>
#include <vector>

#include "mimic/core/camera.h"
#include "mimic/tracking/image_pyramid.h"
#include "mimic/tracking/motion_blur.h"
#include "mimic/tracking/observation_points.h"

namespace mimic {
namespace {

// A pinhole camera, no distortion.
Camera Pinhole() {
  Camera c;
  c.width = 640;
  c.height = 480;
  c.fx = c.fy = 600;
  c.cx = 320;
  c.cy = 240;
  return c;
}

// A plane facing the camera 1 m away (one link, cam_from_link a
// translation) whose reference image is (x - 320)^2 / 8 grey levels: along a
// horizontal path of L px centred on x0 its mean is (x0 - 320)^2 / 8 +
// L^2 / 96, known exactly.
struct Plane {
  Camera camera = Pinhole();
  Rigid3d at{Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 1)};
  std::shared_ptr<const ReferenceFrame> reference;
  std::vector<ObservationPoint> points;

  explicit Plane(const std::vector<double>& xs) {
    cv::Mat image(camera.height, camera.width, CV_8UC1);
    for (int y = 0; y < image.rows; ++y) {
      for (int x = 0; x < image.cols; ++x) {
        image.at<uchar>(y, x) = cv::saturate_cast<uchar>((x - 320.0) * (x - 320.0) / 8);
      }
    }
    ReferenceFrame frame;
    frame.pyramid = ImagePyramid(image, camera, 2, /*with_gradients=*/true);
    frame.pose.cam_from_link = {at};
    reference = std::make_shared<const ReferenceFrame>(frame);
    for (const double x : xs) {
      ObservationPoint p;
      p.point_in_link = camera.Unproject(Eigen::Vector2d(x, 240), 1) - at.translation;
      p.normal_in_link = Eigen::Vector3d(0, 0, -1);
      for (int level = 0; level < 2; ++level) {
        const Eigen::Vector2d px = frame.pyramid.camera(level).Project(at * p.point_in_link);
        p.intensity.push_back(SampleBilinear(frame.pyramid.image(level), px));
        p.gradient.emplace_back(0, 0);
      }
      p.reference = reference;
      points.push_back(p);
    }
  }

  std::vector<PointObservation> Observations() const {
    std::vector<PointObservation> out;
    for (const ObservationPoint& p : points) {
      PointObservation o;
      o.point = at * p.point_in_link;
      o.normal = Eigen::Vector3d(0, 0, -1);
      o.source = &p;
      out.push_back(o);
    }
    return out;
  }

  // The plane moved sideways by PX pixels.
  Rigid3d Moved(double px) const {
    return {Eigen::Matrix3d::Identity(), at.translation + Eigen::Vector3d(px / camera.fx, 0, 0)};
  }
};

TEST(MotionBlur, TheReferenceIsMixedAlongThePathOverTheExposure) {
  const Plane plane({330, 360});
  std::vector<PointObservation> seen = plane.Observations();
  // 12 px a frame, half the interval exposed: a 6 px path.
  const BlurLengths lengths = MotionBlurredReferences(&seen, 0, plane.Moved(-12), plane.at,
                                                      /*exposure=*/0.5, 0.5, /*levels=*/2);
  EXPECT_NEAR(lengths.frame, 6, 1e-6);
  EXPECT_NEAR(lengths.reference, 0, 1e-12);  // the reference's own blur is not known: sharp
  for (const PointObservation& o : seen) {
    ASSERT_EQ(o.blurred_levels, 2);
    const double x0 = plane.camera.Project(o.point).x();
    // 7 samples a pixel apart over the path: the mean of (x0 + t - 320)^2 / 8.
    double expected = 0;
    for (int s = 0; s < 7; ++s) expected += std::pow(x0 + s - 3 - 320, 2) / 8 / 7;
    EXPECT_NEAR(o.blurred[0], expected, 0.3) << x0;
    EXPECT_GT(o.blurred[0], o.source->intensity[0] + 0.2);  // a convex profile gets brighter
    EXPECT_NEAR(o.exposure_path.x(), 6, 1e-6);
    EXPECT_TRUE(o.frame_path.isZero());
  }
}

TEST(MotionBlur, WithoutMotionOrExposureTheReferenceStays) {
  const Plane plane({330});
  for (const double exposure : {0.0, 0.5}) {
    std::vector<PointObservation> seen = plane.Observations();
    MotionBlurredReferences(&seen, 0, exposure > 0 ? plane.at : plane.Moved(-12), plane.at,
                            exposure, exposure, 2);
    EXPECT_FLOAT_EQ(seen[0].ReferenceIntensity(0), plane.points[0].intensity[0]);
    EXPECT_FLOAT_EQ(seen[0].ReferenceIntensity(1), plane.points[0].intensity[1]);
  }
}

TEST(MotionBlur, TheReferencesOwnBlurIsMappedIntoTheFrame) {
  const Plane plane({330});
  // The reference moved 8 px in its frame interval, exposed over half of it.
  auto moving = std::make_shared<ReferenceFrame>(*plane.reference);
  moving->one_frame_away.cam_from_link = {plane.Moved(8)};
  std::vector<ObservationPoint> points = plane.points;
  points[0].reference = moving;
  std::vector<PointObservation> seen = plane.Observations();
  seen[0].source = &points[0];
  const BlurLengths lengths =
      MotionBlurredReferences(&seen, 0, plane.Moved(-12), plane.at, 0.5, 0.5, 2);
  EXPECT_NEAR(lengths.reference, 4, 1e-6);
  EXPECT_NEAR(std::fabs(seen[0].frame_path.x()), 4, 1e-6);
  // Not known, it may be taken as this frame's.
  seen = plane.Observations();
  MotionBlurredReferences(&seen, 0, plane.Moved(-12), plane.at, 0.5, 0.5, 2,
                          /*reference_moves=*/true);
  EXPECT_NEAR(seen[0].frame_path.x(), 6, 1e-6);
}

TEST(MotionBlur, PointsWhosePathCrossesTheOutlineAreLeftOut) {
  const Plane plane({300, 316, 318});
  // The link shows left of x = 320 only.
  VisibilityView view;
  view.depth = cv::Mat(480, 640, CV_32F, cv::Scalar(1));
  view.link_id = cv::Mat(480, 640, CV_32S, cv::Scalar(-1));
  view.link_id(cv::Rect(0, 0, 320, 480)).setTo(0);
  std::vector<PointObservation> seen = plane.Observations();
  MotionBlurredReferences(&seen, 0, plane.Moved(-12), plane.at, 0.5, 0.5, 2);  // 6 px paths
  KeepWithinOutline(&seen, 0, view, plane.camera, plane.at);
  // 316 + 3 is on the link, 318 + 3 is not.
  ASSERT_EQ(seen.size(), 2u);
  EXPECT_NEAR(plane.camera.Project(seen[0].point).x(), 300, 1e-6);
  EXPECT_NEAR(plane.camera.Project(seen[1].point).x(), 316, 1e-6);
}

}  // namespace
}  // namespace mimic
