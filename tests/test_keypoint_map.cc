// KeypointMap on seed_arm frames rendered here with known ground truth: a
// link is found where it is, in the frame its keypoints came from and in one
// it has moved far in; nothing is found where the arm is not; bad options
// are named.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "mimic/model/render.h"
#include "mimic/tracking/keypoint_map.h"
#include "seed_arm_frames.h"

namespace mimic {
namespace {

// The map of seed_arm's frame 0 at its true pose, every link.
KeypointMap FirstFrameMap() {
  const Scenario& s = SeedArm();
  KeypointMap map(s.camera, KeypointMapOptions{});
  VisibilityView view;
  Renderer(s.camera, kVisibilityRendering)
      .RenderDepth(s.model, TruePose(s, 0), &view.depth, &view.link_id);
  map.AddKeyframe(SeedFrame(0), TruePose(s, 0), view,
                  std::vector<bool>(s.model.links.size(), true));
  return map;
}

double AngleDegrees(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Rigid3d(a * b.transpose(), Eigen::Vector3d::Zero()).RotationVector().norm() * 180 / M_PI;
}

TEST(KeypointMap, FindsEveryLinkInItsOwnFrame) {
  const Scenario& s = SeedArm();
  const KeypointMap map = FirstFrameMap();
  const std::vector<std::optional<LocatedLink>> found = map.Locate(SeedFrame(0));
  ASSERT_EQ(found.size(), s.model.links.size());
  for (size_t l = 0; l < found.size(); ++l) {
    SCOPED_TRACE(s.model.links[l].name);
    EXPECT_GT(map.Size(int(l)), 100);  // 238 and 138 measured
    ASSERT_TRUE(found[l].has_value());
    const Rigid3d truth = TruePose(s, 0).cam_from_link[l];
    EXPECT_LT((found[l]->cam_from_link.translation - truth.translation).norm(), 1e-3);
    EXPECT_LT(AngleDegrees(found[l]->cam_from_link.rotation, truth.rotation), 0.5);
  }
}

// 120 frames on, the upper arm has turned by about 60 degrees in the image
// and moved by 110 px at the shoulder: ORB's descriptors follow it.
TEST(KeypointMap, FindsTheUpperArmFarFromWhereItWas) {
  const Scenario& s = SeedArm();
  const KeypointMap map = FirstFrameMap();
  const std::vector<std::optional<LocatedLink>> found = map.Locate(SeedFrame(120));
  ASSERT_TRUE(found[0].has_value());
  const Rigid3d truth = TruePose(s, 120).cam_from_link[0];
  const Rigid3d before = TruePose(s, 0).cam_from_link[0];
  ASSERT_GT(AngleDegrees(before.rotation, truth.rotation), 30);  // the case is what it says
  EXPECT_GE(found[0]->inliers, KeypointMapOptions{}.min_inliers);
  // Where the tracker's search starts from, not its answer: the shoulder
  // in the image and the direction of the arm's axis are close; its roll
  // about that axis, which a cylinder's keypoints hardly fix, is not checked.
  const Rigid3d& at = found[0]->cam_from_link;
  const double pixels =
      (s.camera.Project(at.translation) - s.camera.Project(truth.translation)).norm();
  const Eigen::Vector3d axis = at.rotation.col(2), true_axis = truth.rotation.col(2);
  const double axis_degrees = std::acos(std::min(1.0, axis.dot(true_axis))) * 180 / M_PI;
  EXPECT_LT(pixels, 25);  // 15.5 px measured: within the pyramid's basin
  EXPECT_LT(axis_degrees, 10);
  RecordProperty("upper_arm_inliers", found[0]->inliers);
  RecordProperty("shoulder_px", std::to_string(pixels));
  RecordProperty("axis_degrees", std::to_string(axis_degrees));
  RecordProperty("distance_mm", std::to_string((at.translation - truth.translation).norm() * 1e3));
}

// A frame of texture that is not the arm's (noise: thousands of keypoints,
// some matches by chance, none that agree on a pose) finds nothing, and a
// map without keyframes finds nothing anywhere.
TEST(KeypointMap, FindsNothingWhereTheArmIsNot) {
  const KeypointMap map = FirstFrameMap();
  cv::Mat noise(SeedFrame(0).size(), CV_8UC1);
  cv::RNG(7).fill(noise, cv::RNG::UNIFORM, 0, 256);
  cv::GaussianBlur(noise, noise, cv::Size(0, 0), 1.0);  // corners ORB keeps
  for (const std::optional<LocatedLink>& link : map.Locate(noise)) EXPECT_FALSE(link.has_value());
  const KeypointMap blank(SeedArm().camera, KeypointMapOptions{});
  EXPECT_TRUE(blank.Locate(SeedFrame(0)).empty());
  EXPECT_EQ(blank.Size(0), 0);
}

TEST(KeypointMap, BadOptionsAreNamed) {
  std::string why;
  KeypointMapOptions o;
  EXPECT_TRUE(o.IsValid(&why)) << why;
  o.min_inliers = 3;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_EQ(why, "min_inliers must be at least 6, got 3");
  o = KeypointMapOptions{};
  o.match_ratio = 1.5;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_EQ(why, "match_ratio must be in (0, 1], got 1.5");
  TrackerOptions t;
  t.keypoints.keyframes_per_link = 0;
  EXPECT_FALSE(t.IsValid(&why));
  EXPECT_EQ(why, "keypoints.keyframes_per_link must be at least 2, got 0");
}

}  // namespace
}  // namespace mimic
