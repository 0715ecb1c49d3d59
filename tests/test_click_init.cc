// Click initialisation without a window: which joints are asked for (exactly
// those InitialArticulation needs), the clicker's order, undo, redo and keys,
// and the drawing shown while clicking.
#include <gtest/gtest.h>

#include <cmath>
#include <initializer_list>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "mimic/core/camera.h"
#include "mimic/core/error.h"
#include "mimic/tracking/initialize.h"
#include "mimic/ui/click_init.h"

namespace mimic {
namespace {

using Names = std::vector<std::string>;
using Keys = std::initializer_list<int>;
using Action = JointClicker::Action;

const std::string kModels = std::string(MIMIC_DATA_DIR) + "/models/";

Camera SeedCamera() {
  return LoadCamera(std::string(MIMIC_DATA_DIR) + "/cameras/seed_640x480.yaml");
}

// Clicks `pixels` in order, initialises from them alone (no dimensions) and
// checks that every clicked joint projects back onto its click.
void ExpectClicksPlaceTheJoints(const Model& model, const std::vector<Eigen::Vector2d>& pixels) {
  JointClicker clicker(InitJointNames(model));
  ASSERT_EQ(clicker.joint_names().size(), pixels.size());
  for (const Eigen::Vector2d& p : pixels) clicker.Click(p.x(), p.y());
  ASSERT_TRUE(clicker.Complete());
  const Camera camera = SeedCamera();
  InitData init;
  init.joint_pixels = clicker.Pixels();
  const ModelPose pose = ForwardKinematics(model, InitialArticulation(model, camera, init));
  const std::vector<JointPosition> joints = JointPositions(model, pose);
  EXPECT_EQ(joints.size(), pixels.size());  // every joint of these models is clicked
  for (const JointPosition& j : joints) {
    ASSERT_GT(j.position_in_cam.z(), 0) << j.name;
    EXPECT_LT((camera.Project(j.position_in_cam) - init.joint_pixels.at(j.name)).norm(), 0.5)
        << j.name;
  }
}

Link MakeLink(const std::string& name, int parent, const std::string& joint, const std::string& end,
              const Eigen::Vector3d& joint_in_parent = Eigen::Vector3d::Zero()) {
  Link link;
  link.name = name;
  link.parent = parent;
  link.joint = joint;
  link.end_joint = end;
  link.length = 0.3;
  link.joint_in_parent = joint_in_parent;
  return link;
}

// A tree whose link order is not depth-first preorder: a torso pointing at
// the neck, two arms hanging off its sides, a neck with no end of its own
// (it points at its child's joint) and an end-less head.
Model TreeModel() {
  Model m;
  m.name = "tree";
  m.links = {MakeLink("torso", -1, "pelvis", "neck"),
             MakeLink("l_upper", 0, "l_shoulder", "l_elbow", {0.2, 0, 0.3}),
             MakeLink("r_upper", 0, "r_shoulder", "r_elbow", {-0.2, 0, 0.3}),
             MakeLink("l_fore", 1, "l_elbow", "l_wrist", {0, 0, 0.3}),
             MakeLink("head_base", 0, "neck", "", {0, 0, 0.3}),
             MakeLink("head", 4, "head_joint", "", {0, 0, 0.1})};
  return m;
}

TEST(InitJointNames, RightArmIsShoulderElbowWrist) {
  const Model model = LoadModel(kModels + "right_arm.yaml");
  EXPECT_EQ(InitJointNames(model), (Names{"shoulder", "elbow", "wrist"}));
}

TEST(InitJointNames, RightArmHandEndsAtTheFingertips) {
  const Model model = LoadModel(kModels + "right_arm_hand.yaml");
  EXPECT_EQ(InitJointNames(model), (Names{"shoulder", "elbow", "wrist", "fingertips"}));
}

// Depth-first, each joint once, and every one of them needed: dropping any
// makes InitialArticulation refuse.
TEST(InitJointNames, TreeIsDepthFirstAndEveryJointIsNeeded) {
  const Model model = TreeModel();
  const Names names = InitJointNames(model);
  EXPECT_EQ(names, (Names{"pelvis", "neck", "l_elbow", "l_wrist", "r_elbow", "head_joint"}));
  InitData init;
  for (size_t i = 0; i < names.size(); ++i)
    init.joint_pixels[names[i]] = {300.0 + 7 * i, 100.0 + 40 * i};
  EXPECT_NO_THROW(InitialArticulation(model, SeedCamera(), init));
  for (const std::string& name : names) {
    InitData missing = init;
    missing.joint_pixels.erase(name);
    EXPECT_THROW(InitialArticulation(model, SeedCamera(), missing), Error) << name;
  }
}

// InitData holds one pixel per name: an end two links share is clicked once.
TEST(InitJointNames, SharedEndIsClickedOnce) {
  Model model;
  model.name = "fork";
  model.links = {MakeLink("palm", -1, "wrist", "knuckles"),
                 MakeLink("f1", 0, "k1", "tip", {0.01, 0, 0.3}),
                 MakeLink("f2", 0, "k2", "tip", {-0.01, 0, 0.3})};
  EXPECT_EQ(InitJointNames(model), (Names{"wrist", "knuckles", "tip"}));
}

TEST(InitJointNames, RootWithNothingToPointAtIsRefused) {
  Model model;
  model.name = "stump";
  model.links = {MakeLink("stump", -1, "base", "")};
  EXPECT_THROW(InitJointNames(model), Error);
}

TEST(ClickInit, ClickedPixelsPlaceTheRightArmWhereClicked) {
  ExpectClicksPlaceTheJoints(LoadModel(kModels + "right_arm.yaml"),
                             {{300, 200}, {360, 280}, {420, 250}});
}

TEST(ClickInit, ClickedPixelsPlaceTheRightArmHandWhereClicked) {
  ExpectClicksPlaceTheJoints(LoadModel(kModels + "right_arm_hand.yaml"),
                             {{300, 200}, {360, 280}, {420, 250}, {460, 230}});
}

TEST(JointClicker, NoJointsIsRefused) { EXPECT_THROW(JointClicker(Names{}), Error); }

TEST(JointClicker, ClicksPlaceTheJointsInOrder) {
  JointClicker c({"a", "b", "c"});
  EXPECT_EQ(c.NextJoint(), "a");
  c.Click(1, 2);
  EXPECT_EQ(c.NextJoint(), "b");
  c.Click(3, 4);
  EXPECT_FALSE(c.Complete());
  c.Click(5, 6);
  EXPECT_TRUE(c.Complete());
  EXPECT_EQ(c.NextJoint(), "");
  EXPECT_EQ(c.Pixels(),
            (std::map<std::string, Eigen::Vector2d>{{"a", {1, 2}}, {"b", {3, 4}}, {"c", {5, 6}}}));
}

TEST(JointClicker, ClicksWhenCompleteAndNonFiniteClicksAreIgnored) {
  JointClicker c({"a", "b"});
  c.Click(NAN, 2);
  c.Click(1, INFINITY);
  EXPECT_EQ(c.NextJoint(), "a");
  EXPECT_TRUE(c.Pixels().empty());
  c.Click(1, 2);
  c.Click(3, 4);
  c.Click(9, 9);
  EXPECT_TRUE(c.Complete());
  EXPECT_EQ(c.Pixels().size(), 2u);
  EXPECT_EQ(c.Pixels().at("b"), Eigen::Vector2d(3, 4));
}

TEST(JointClicker, UndoRemovesTheLastAndRedoStartsOver) {
  JointClicker c({"a", "b", "c"});
  c.Click(1, 2);
  c.Click(3, 4);
  EXPECT_EQ(c.Key('u'), Action::kUndone);
  EXPECT_EQ(c.NextJoint(), "b");
  EXPECT_EQ(c.Pixels().count("b"), 0u);
  c.Click(7, 8);
  EXPECT_EQ(c.Pixels().at("b"), Eigen::Vector2d(7, 8));
  EXPECT_EQ(c.Key(8), Action::kUndone);  // Backspace
  EXPECT_EQ(c.Key('u'), Action::kUndone);
  EXPECT_EQ(c.Key('u'), Action::kNone);  // nothing left
  c.Click(1, 2);
  c.Click(3, 4);
  c.Click(5, 6);
  EXPECT_EQ(c.Key('r'), Action::kRedone);
  EXPECT_EQ(c.NextJoint(), "a");
  EXPECT_TRUE(c.Pixels().empty());
  EXPECT_EQ(c.Key('R'), Action::kNone);
}

TEST(JointClicker, ConfirmOnlyWhenCompleteAndCancel) {
  JointClicker c({"a", "b"});
  c.Click(1, 2);
  for (int key : Keys{10, 13, ' '}) EXPECT_EQ(c.Key(key), Action::kNone) << key;
  c.Click(3, 4);
  for (int key : Keys{10, 13, ' ', 0x10000 | 13}) EXPECT_EQ(c.Key(key), Action::kConfirmed) << key;
  for (int key : Keys{27, 'q', 'Q'}) EXPECT_EQ(c.Key(key), Action::kCancelled) << key;
  for (int key : Keys{-1, 'x', 0}) EXPECT_EQ(c.Key(key), Action::kNone) << key;
  EXPECT_TRUE(c.Complete());  // neither confirming nor cancelling changes the clicks
}

TEST(JointClicker, DrawMarksTheClicksOnACopy) {
  cv::Mat frame(240, 320, CV_8UC3, cv::Scalar(90, 90, 90));
  const cv::Mat before = frame.clone();
  JointClicker c({"shoulder", "elbow", "wrist"});
  const cv::Mat empty = c.Draw(frame);
  c.Click(100, 150);
  c.Click(200, 120);
  const cv::Mat drawn = c.Draw(frame);
  EXPECT_EQ(cv::norm(frame, before, cv::NORM_INF), 0);
  EXPECT_EQ(drawn.size(), frame.size());
  EXPECT_EQ(drawn.type(), CV_8UC3);
  auto changed_near = [&](const cv::Mat& image, cv::Point p) {
    const cv::Rect r(p - cv::Point(3, 3), cv::Size(7, 7));
    return cv::norm(image(r), before(r), cv::NORM_INF) > 0;
  };
  for (cv::Point p : {cv::Point(100, 150), cv::Point(200, 120), cv::Point(150, 135)}) {
    EXPECT_TRUE(changed_near(drawn, p)) << p;
    EXPECT_FALSE(changed_near(empty, p)) << p;
  }
  EXPECT_GT(cv::norm(empty.rowRange(0, 25), before.rowRange(0, 25), cv::NORM_INF),
            0);  // the prompt
  const cv::Mat grey(240, 320, CV_8UC1, cv::Scalar(90));
  EXPECT_EQ(c.Draw(grey).type(), CV_8UC3);
  EXPECT_THROW(c.Draw(cv::Mat()), Error);
}

}  // namespace
}  // namespace mimic
