#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <set>

#include "mimic/core/error.h"
#include "mimic/robot/retarget.h"
#include "mimic/robot/robot.h"
#include "mimic/synthetic/synthetic.h"

namespace mimic {
namespace {

const std::string kR2Dir = std::string(MIMIC_DATA_DIR) + "/robots/r2";
const std::string kR2 = kR2Dir + "/r2.urdf.xml";
const std::string kMiniArm = std::string(MIMIC_DATA_DIR) + "/robots/mini_arm.urdf";
constexpr double kDeg = M_PI / 180;

const Robot& R2() {  // kinematics only: fast
  static const Robot robot = LoadRobot(kR2, false);
  return robot;
}
const Robot& Mini() {
  static const Robot robot = LoadRobot(kMiniArm);
  return robot;
}

std::string WriteFile(const std::string& name, const std::string& text) {
  const std::string dir = std::string(MIMIC_TEST_TMP_DIR) + "/robot";
  std::filesystem::create_directories(dir);
  const std::string path = dir + "/" + name;
  std::ofstream(path) << text;
  return path;
}

Eigen::Matrix3d Rx(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()).matrix(); }
Eigen::Matrix3d Ry(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()).matrix(); }
Eigen::Matrix3d Rz(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).matrix(); }
// A URDF origin by hand: fixed-axis roll, pitch, yaw.
Rigid3d Origin(double x, double y, double z, double roll, double pitch, double yaw) {
  return Rigid3d(Rz(yaw) * Ry(pitch) * Rx(roll), Eigen::Vector3d(x, y, z));
}

const RobotJoint& JointOf(const Robot& robot, const std::string& name) {
  const int i = robot.JointIndex(name);
  EXPECT_GE(i, 0) << name;
  return robot.joints.at(std::max(i, 0));
}

std::set<std::string> Descendants(const Robot& robot, const std::string& link) {
  std::set<std::string> out = {link};
  for (const RobotJoint& joint : robot.joints) {  // parents come first
    if (out.count(joint.parent_link)) out.insert(joint.child_link);
  }
  return out;
}

// Random angles within the arm's limits (continuous joints within +-pi).
Posture RandomPosture(const Robot& robot, const RobotArm& arm, std::mt19937* rng) {
  Posture q;
  for (const std::string& name : arm.joints) {
    const RobotJoint& j = JointOf(robot, name);
    std::uniform_real_distribution<double> u(std::max(j.lower, -M_PI), std::min(j.upper, M_PI));
    q[name] = u(*rng);
  }
  return q;
}

// The arm's shoulder->elbow and elbow->wrist directions in the camera frame
// of RetargetOptions, by the public forward kinematics.
struct ArmDirections {
  Eigen::Vector3d upper_arm, forearm;
};
ArmDirections DirectionsInCamera(const Robot& robot, const RobotArm& arm, const Posture& q,
                                 const RetargetOptions& options = {}) {
  const std::map<std::string, Rigid3d> fk = RobotForwardKinematics(robot, q);
  const Rigid3d& base = fk.at(JointOf(robot, arm.joints[0]).parent_link);
  const Eigen::Matrix3d cam_from_base =
      (arm.base_from_body * options.robot_from_camera).transpose();
  const Eigen::Vector3d s = fk.at(arm.shoulder_link).translation;
  const Eigen::Vector3d e = fk.at(arm.elbow_link).translation;
  const Eigen::Vector3d w = fk.at(arm.wrist_link).translation;
  return {cam_from_base * base.rotation.transpose() * (e - s),
          cam_from_base * base.rotation.transpose() * (w - e)};
}

double Angle(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

void ExpectWithinLimits(const Robot& robot, const RobotArm& arm, const Posture& q) {
  ASSERT_EQ(q.size(), arm.joints.size());
  for (const std::string& name : arm.joints) {
    const RobotJoint& j = JointOf(robot, name);
    ASSERT_TRUE(q.count(name)) << name;
    const double v = q.at(name);
    ASSERT_TRUE(std::isfinite(v)) << name;
    EXPECT_GE(v, j.lower) << name;
    EXPECT_LE(v, j.upper) << name;
  }
}

// Distance of point p from the line through o along unit a.
double FromLine(const Eigen::Vector3d& p, const Eigen::Vector3d& o, const Eigen::Vector3d& a) {
  return (p - o).cross(a).norm();
}

// ---------------------------------------------------------------------------
// Loading

TEST(LoadRobot, Robonaut2JointsAndLimits) {
  const Robot& r2 = R2();
  EXPECT_EQ(r2.name, "r2a");
  EXPECT_EQ(r2.root_link, "world");
  EXPECT_EQ(r2.joints.size(), 90u);  // 54 revolute, 36 fixed, as the file says
  int revolute = 0;
  std::set<std::string> known = {r2.root_link};
  for (const RobotJoint& j : r2.joints) {
    revolute += j.revolute;
    EXPECT_TRUE(known.count(j.parent_link)) << j.name << " before its parent";
    known.insert(j.child_link);
    EXPECT_NEAR(j.axis.norm(), 1, 1e-12) << j.name;
  }
  EXPECT_EQ(revolute, 54);

  // The right arm: seven revolute joints, each hanging on the one before.
  const RobotArm arm = Robonaut2RightArm();
  ASSERT_EQ(arm.joints.size(), 7u);
  for (size_t i = 0; i < arm.joints.size(); ++i) {
    const RobotJoint& j = JointOf(r2, arm.joints[i]);
    EXPECT_TRUE(j.revolute) << j.name;
    if (i > 0) {
      EXPECT_EQ(j.parent_link, JointOf(r2, arm.joints[i - 1]).child_link);
    }
  }
  EXPECT_EQ(JointOf(r2, "right/j0").parent_link, "chest_base");
  EXPECT_DOUBLE_EQ(JointOf(r2, "right/j0").lower, -1.57);
  EXPECT_DOUBLE_EQ(JointOf(r2, "right/j0").upper, 1.57);
  EXPECT_DOUBLE_EQ(JointOf(r2, "right/j2").lower, 0.0);
  EXPECT_DOUBLE_EQ(JointOf(r2, "right/j2").upper, 5.675);
  EXPECT_DOUBLE_EQ(JointOf(r2, "right/j3").lower, -2.877);
  EXPECT_FALSE(JointOf(r2, "right/j7").revolute);
}

TEST(LoadRobot, Robonaut2ForwardKinematicsByHand) {
  // Origins copied from r2.urdf.xml: world/dummy, base/b0, base/b1, robot/j0,
  // waist/j0, chest/j0, chest/j1, right/j0, right/j1.
  const Rigid3d chest = Origin(0, 0, 0, 0, 0, 0) * Origin(0, 0, 0, 0, 0, 1.57) *
                        Origin(0, 0, 0.70, 0, 0, 3.14) * Origin(0, 0, 0.02, 0, 3.14, 3.14) *
                        Origin(0, 0, 0, 0, 0, 0) * Origin(-0.01235, 0, 0, 0, 0, 0) *
                        Origin(-0.05299202, 0, -0.5442458, 0, 0, 0);
  const Rigid3d roll = chest * Origin(0, 0, 0, -1.5596, 0, -0.26157);
  const Rigid3d pitch = roll * Origin(0, 0, 0.320929, 1.5637, 0, -1.570796);
  const std::map<std::string, Rigid3d> zero = RobotForwardKinematics(R2(), {});
  for (const auto& [link, expected] : std::map<std::string, Rigid3d>{
           {"chest_base", chest}, {"right_shoulder_roll", roll}, {"right_shoulder_pitch", pitch}}) {
    EXPECT_LT((zero.at(link).translation - expected.translation).norm(), 1e-12) << link;
    EXPECT_LT((zero.at(link).rotation - expected.rotation).norm(), 1e-12) << link;
  }
  EXPECT_EQ(zero.size(), R2().joints.size() + 1);  // every link

  // Revolute joints rotate about their z axes here: waist, shoulder roll, pitch.
  const Posture q = {{"waist/j0", 0.3}, {"right/j0", -0.4}, {"right/j1", 0.1}};
  const Rigid3d r_chest = Origin(0, 0, 0, 0, 0, 1.57) * Origin(0, 0, 0.70, 0, 0, 3.14) *
                          Origin(0, 0, 0.02, 0, 3.14, 3.14) * Origin(0, 0, 0, 0, 0, 0.3) *
                          Origin(-0.01235, 0, 0, 0, 0, 0) *
                          Origin(-0.05299202, 0, -0.5442458, 0, 0, 0);
  const Rigid3d r_pitch = r_chest * Origin(0, 0, 0, -1.5596, 0, -0.26157) *
                          Origin(0, 0, 0, 0, 0, -0.4) *
                          Origin(0, 0, 0.320929, 1.5637, 0, -1.570796) * Origin(0, 0, 0, 0, 0, 0.1);
  const Rigid3d got = RobotForwardKinematics(R2(), q).at("right_shoulder_pitch");
  EXPECT_LT((got.translation - r_pitch.translation).norm(), 1e-12);
  EXPECT_LT((got.rotation - r_pitch.rotation).norm(), 1e-12);
}

TEST(LoadRobot, Robonaut2ArmMeshesResolveAndLoad) {
  const Robot r2 = LoadRobot(kR2);
  const std::map<std::string, std::string> expected = {
      {"right_shoulder_roll", "Right_Shoulder_Upper.dae"},
      {"right_shoulder_pitch", "Right_Shoulder_Lower.dae"},
      {"right_upper_arm", "Right_Upper_Arm.dae"},
      {"right_elbow", "Right_Elbow.dae"},
      {"right_lower_arm", "Right_Forearm.dae"},
      {"right_palm", "Right_Palm.dae"}};
  std::set<std::string> seen;
  for (const RobotVisual& v : r2.visuals) {
    EXPECT_FALSE(v.mesh_file.empty()) << v.link;  // R2 has mesh visuals only
    const auto it = expected.find(v.link);
    if (it == expected.end()) continue;
    seen.insert(v.link);
    ASSERT_TRUE(std::filesystem::exists(v.mesh_file)) << v.mesh_file;
    EXPECT_TRUE(std::filesystem::equivalent(v.mesh_file, kR2Dir + "/meshes/" + it->second))
        << v.mesh_file;
    EXPECT_GT(v.mesh.triangles.size(), 100u) << v.mesh_file;
    // Metres: an arm segment is centimetres to half a metre across.
    const double extent = v.mesh.Bounds().sizes().maxCoeff();
    EXPECT_GT(extent, 0.05) << v.mesh_file;
    EXPECT_LT(extent, 0.6) << v.mesh_file;
  }
  EXPECT_EQ(seen.size(), expected.size());
  // Material "dirty_white" (rgba 0.856 0.856 0.856) and the visual's origin.
  for (const RobotVisual& v : r2.visuals) {
    if (v.link != "right_upper_arm") continue;
    EXPECT_TRUE(v.color.isApprox(Eigen::Vector3d::Constant(0.856), 1e-6));
    EXPECT_TRUE(v.link_from_visual.translation.isApprox(Eigen::Vector3d(0, 0, 0.1016)));
  }
}

TEST(LoadRobot, MiniArm) {
  const Robot& mini = Mini();
  EXPECT_EQ(mini.root_link, "torso");
  ASSERT_EQ(mini.joints.size(), 8u);
  const RobotArm arm = MiniArm();
  for (const std::string& name : arm.joints) {
    const RobotJoint& j = JointOf(mini, name);
    EXPECT_TRUE(j.revolute) << name;
    EXPECT_LT(j.lower, j.upper) << name;
    EXPECT_TRUE(std::isfinite(j.lower) && std::isfinite(j.upper)) << name;
  }
  EXPECT_FALSE(JointOf(mini, "right/fingertips").revolute);
  // Primitive visuals: volumes and placement of the box and a cylinder.
  bool box = false, cylinder = false;
  for (const RobotVisual& v : mini.visuals) {
    EXPECT_TRUE(v.mesh_file.empty());
    EXPECT_GT(v.mesh.triangles.size(), 10u) << v.link;
    EXPECT_GT(v.mesh.Volume(), 0) << v.link;  // closed, outward
    if (v.link == "torso") {
      box = true;
      EXPECT_NEAR(v.mesh.Volume(), 0.2 * 0.3 * 0.5, 1e-12);
      EXPECT_TRUE(v.color.isApprox(Eigen::Vector3d(0.6, 0.55, 0.55), 1e-6));  // BGR
    }
    if (v.link == "right_upper_arm") {
      cylinder = true;
      EXPECT_NEAR(v.mesh.Volume(), M_PI * 0.045 * 0.045 * 0.3, 0.01 * M_PI * 0.045 * 0.045 * 0.3);
      Eigen::AlignedBox3d in_link;
      for (const Eigen::Vector3d& p : v.mesh.vertices) in_link.extend(v.link_from_visual * p);
      EXPECT_NEAR(in_link.min().z(), -0.3, 1e-9);  // the cylinder spans the upper arm
      EXPECT_NEAR(in_link.max().z(), 0.0, 1e-9);
    }
  }
  EXPECT_TRUE(box && cylinder);
}

// LoadRobot must throw an Error naming `path` (and `field`) on one line.
void ExpectRefused(const std::string& path, const std::string& field) {
  try {
    LoadRobot(path);
    FAIL() << path << " was accepted";
  } catch (const Error& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find(path), std::string::npos) << message;
    EXPECT_NE(message.find(field), std::string::npos) << message;
    EXPECT_EQ(message.find('\n'), std::string::npos) << message;
  }
}

std::string OneLinkUrdf(const std::string& visual) {
  return "<robot name='t'><link name='a'><visual><geometry>" + visual +
         "</geometry></visual></link><link name='b'/>"
         "<joint name='j' type='continuous'><parent link='a'/><child link='b'/>"
         "<axis xyz='0 0 2'/></joint></robot>";
}

TEST(LoadRobot, RefusesBadFilesAndToleratesAbsentMeshes) {
  ExpectRefused(std::string(MIMIC_TEST_TMP_DIR) + "/robot/absent.urdf", "no such file");
  ExpectRefused(WriteFile("broken.urdf", "<robot name='t'><link name='a'>"), "not a valid URDF");
  ExpectRefused(WriteFile("nolimit.urdf",
                          "<robot name='t'><link name='a'/><link name='b'/>"
                          "<joint name='j' type='revolute'><parent link='a'/>"
                          "<child link='b'/></joint></robot>"),
                "not a valid URDF");
  // A mesh file that exists but is not a mesh: the file and the link named.
  WriteFile("garbage.obj", "this is not a mesh\n");
  const std::string garbage =
      WriteFile("garbage.urdf", OneLinkUrdf("<mesh filename='garbage.obj'/>"));
  ExpectRefused(garbage, "link 'a'");
  ExpectRefused(garbage, "garbage.obj");

  // An absent mesh file: kept as an empty mesh, its resolved name recorded;
  // package:// resolves to the URDF's folder; continuous joints are unlimited.
  const std::string absent =
      WriteFile("absent_mesh.urdf", OneLinkUrdf("<mesh filename='package://pkg/meshes/leg.dae'/>"));
  const Robot robot = LoadRobot(absent);
  ASSERT_EQ(robot.visuals.size(), 1u);
  EXPECT_TRUE(robot.visuals[0].mesh.vertices.empty());
  EXPECT_EQ(std::filesystem::path(robot.visuals[0].mesh_file),
            std::filesystem::path(MIMIC_TEST_TMP_DIR) / "robot" / "meshes" / "leg.dae");
  ASSERT_EQ(robot.joints.size(), 1u);
  EXPECT_TRUE(robot.joints[0].revolute);
  EXPECT_TRUE(std::isinf(robot.joints[0].lower) && robot.joints[0].lower < 0);
  EXPECT_TRUE(std::isinf(robot.joints[0].upper) && robot.joints[0].upper > 0);
  EXPECT_TRUE(robot.joints[0].axis.isApprox(Eigen::Vector3d::UnitZ()));  // normalised
}

// A chain of 20,000 links overflowed the stack (LoadRobot walks the tree
// recursively), and TinyXML, under urdfdom, recurses once per nested element:
// at most 256 links and joints, and elements nested at most 64 deep.
TEST(LoadRobot, RefusesThousandsOfLinksAndDeepNesting) {
  auto chain = [](int links) {
    std::string text = "<robot name='chain'>";
    for (int i = 0; i < links; ++i) text += "<link name='l" + std::to_string(i) + "'/>";
    for (int i = 0; i + 1 < links; ++i) {
      text += "<joint name='j" + std::to_string(i) + "' type='continuous'><parent link='l" +
              std::to_string(i) + "'/><child link='l" + std::to_string(i + 1) + "'/></joint>";
    }
    return text + "</robot>";
  };
  const Robot longest = LoadRobot(WriteFile("chain_256.urdf", chain(kMaxRobotLinks)));
  EXPECT_EQ(longest.joints.size(), 255u);
  ExpectRefused(WriteFile("chain_257.urdf", chain(kMaxRobotLinks + 1)),
                ": 257 links, more than 256");
  ExpectRefused(WriteFile("chain_20000.urdf", chain(20000)), ": 20000 links, more than 256");
  std::string deep = "<?xml version='1.0'?>\n<robot name='deep'>\n<link name='a'/>\n";
  for (int i = 0; i < 100000; ++i) deep += "<x>";
  ExpectRefused(WriteFile("deep.urdf", deep + "</robot>"),
                ": line 4: XML elements nested deeper than 64");
}

// ---------------------------------------------------------------------------
// Forward kinematics

void ExpectOnlyDescendantsMove(const Robot& robot, const std::vector<std::string>& joints) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> angle(-1, 1);
  Posture q;
  for (const RobotJoint& j : robot.joints) q[j.name] = angle(rng);
  const std::map<std::string, Rigid3d> before = RobotForwardKinematics(robot, q);
  for (const std::string& name : joints) {
    Posture moved = q;
    moved[name] += 0.4;
    const std::map<std::string, Rigid3d> after = RobotForwardKinematics(robot, moved);
    const std::set<std::string> below = Descendants(robot, JointOf(robot, name).child_link);
    for (const auto& [link, pose] : before) {
      const double change = (after.at(link).rotation - pose.rotation).norm() +
                            (after.at(link).translation - pose.translation).norm();
      if (below.count(link)) {
        EXPECT_GT((after.at(link).rotation - pose.rotation).norm(), 0.1) << name << " " << link;
      } else {
        EXPECT_EQ(change, 0) << name << " moved " << link;
      }
    }
  }
}

TEST(RobotForwardKinematics, RotatingAJointMovesOnlyItsDescendants) {
  ExpectOnlyDescendantsMove(Mini(), MiniArm().joints);
  ExpectOnlyDescendantsMove(
      R2(), {"waist/j0", "right/j1", "right/j3", "neck/j1", "right_index/j1", "left/j5"});
}

// A revolute joint turns its child about the joint's axis through the joint's
// origin: points on that line stay, others turn by the angle.
void ExpectRotationAboutAxis(const Robot& robot, const std::vector<std::string>& joints) {
  for (const std::string& name : joints) {
    const RobotJoint& j = JointOf(robot, name);
    Posture q = {{name, 0.2}};
    const Rigid3d a = RobotForwardKinematics(robot, q).at(j.child_link);
    q[name] = 0.2 + 0.7;
    const Rigid3d b = RobotForwardKinematics(robot, q).at(j.child_link);
    const Eigen::Vector3d axis = a.rotation * j.axis;  // the axis is fixed in the child too
    for (const double t : {-0.5, 0.0, 0.3}) {
      const Eigen::Vector3d on_axis = j.axis * t;  // child coordinates
      EXPECT_LT((a * on_axis - b * on_axis).norm(), 1e-12) << name;
    }
    const Eigen::Vector3d off(0.1, -0.2, 0.05);
    const Eigen::Vector3d expected =
        Eigen::AngleAxisd(0.7, axis) * (a * off - a.translation) + a.translation;
    EXPECT_LT((b * off - expected).norm(), 1e-12) << name;
  }
}

TEST(RobotForwardKinematics, RevoluteJointRotatesAboutItsAxis) {
  ExpectRotationAboutAxis(Mini(), MiniArm().joints);
  ExpectRotationAboutAxis(R2(), Robonaut2RightArm().joints);
  ExpectRotationAboutAxis(R2(), {"waist/j0", "neck/j2", "right_thumb/j3"});
}

// ---------------------------------------------------------------------------
// The arms' links

TEST(RobotArm, Robonaut2LinksAreTheJointCentres) {
  const Robot& r2 = R2();
  const RobotArm arm = Robonaut2RightArm();
  std::mt19937 rng(3);
  for (int trial = 0; trial < 20; ++trial) {
    const Posture q = trial == 0 ? Posture{} : RandomPosture(r2, arm, &rng);
    const std::map<std::string, Rigid3d> fk = RobotForwardKinematics(r2, q);
    const auto origin = [&](const std::string& link) { return fk.at(link).translation; };
    const auto axis_of = [&](int i) {  // the joint's line, in the root frame
      const RobotJoint& j = JointOf(r2, arm.joints[i]);
      return std::make_pair(origin(j.child_link), fk.at(j.child_link).rotation * j.axis);
    };
    const Eigen::Vector3d s = origin(arm.shoulder_link), e = origin(arm.elbow_link),
                          w = origin(arm.wrist_link);
    // Shoulder: where j0, j1, j2 meet; elbow on j3; wrist where j4 and j5 meet.
    for (int i : {0, 1, 2}) EXPECT_LT(FromLine(s, axis_of(i).first, axis_of(i).second), 1e-3);
    EXPECT_LT(FromLine(e, axis_of(3).first, axis_of(3).second), 1e-9);
    for (int i : {4, 5}) EXPECT_LT(FromLine(w, axis_of(i).first, axis_of(i).second), 1e-3);
    EXPECT_LT((axis_of(6).first - w).norm(), 0.01);  // j6 is 6.5 mm off
    // Rigid bones of a human-sized arm.
    EXPECT_NEAR((e - s).norm(), 0.3592, 1e-3);
    EXPECT_NEAR((w - e).norm(), 0.3610, 1e-3);
  }
  // The body frame: right shoulder on the right, left on the left, neck up,
  // the head's cameras in front of the neck.
  const std::map<std::string, Rigid3d> fk = RobotForwardKinematics(r2, {});
  const Rigid3d body_from_root = Rigid3d(arm.base_from_body, Eigen::Vector3d::Zero()).Inverse() *
                                 fk.at("chest_base").Inverse();
  const auto body = [&](const std::string& link) {
    return body_from_root * fk.at(link).translation;
  };
  EXPECT_LT(body("right_shoulder_pitch").y(), -0.25);
  EXPECT_GT(body("left_shoulder_pitch").y(), 0.25);
  EXPECT_GT(body("neck_base").z(), body("right_shoulder_pitch").z() + 0.05);
  EXPECT_GT(body("left_camera_frame").x(), body("neck_base").x() + 0.03);
  // Shoulder pitch at -pi/2 hangs the arm down.
  const ArmDirections down =
      DirectionsInCamera(r2, arm, {{"right/j1", -M_PI / 2}, {"right/j3", -0.3}});
  EXPECT_LT(Angle(down.upper_arm, Eigen::Vector3d(0, 1, 0)), 10 * kDeg);  // camera y is down
  EXPECT_LT(Angle(down.forearm, Eigen::Vector3d(0, 1, 0)), 10 * kDeg);
}

TEST(RobotArm, MiniArmLinks) {
  const Robot& mini = Mini();
  const RobotArm arm = MiniArm();
  const std::map<std::string, Rigid3d> fk = RobotForwardKinematics(mini, {});
  const Eigen::Vector3d s = fk.at(arm.shoulder_link).translation;
  EXPECT_TRUE(s.isApprox(Eigen::Vector3d(0, -0.2, 0.45)));
  EXPECT_TRUE((fk.at(arm.elbow_link).translation - s).isApprox(Eigen::Vector3d(0, 0, -0.3)));
  EXPECT_TRUE((fk.at(arm.wrist_link).translation - s).isApprox(Eigen::Vector3d(0, 0, -0.57)));
  const ArmDirections down = DirectionsInCamera(mini, arm, {});
  EXPECT_LT(Angle(down.upper_arm, Eigen::Vector3d(0, 1, 0)), 1e-9);
  // Negative shoulder roll lifts the arm to the right: the camera's -x.
  const ArmDirections side = DirectionsInCamera(mini, arm, {{"right/shoulder_roll", -M_PI / 2}});
  EXPECT_LT(Angle(side.upper_arm, Eigen::Vector3d(-1, 0, 0)), 1e-9);
}

// ---------------------------------------------------------------------------
// Retargeting

struct RoundTrip {
  double max_error = 0;                   // radians, over both directions and every frame
  int frames = 0, within = 0, exact = 0;  // within the tolerance, within 0.01 degrees
};

// Retargets `targets` in order, each from the last result, checking limits;
// counts frames whose both directions are within `tolerance`.
RoundTrip Retarget(const Robot& robot, const RobotArm& arm,
                   const std::vector<ArmDirections>& targets, double tolerance,
                   const RetargetOptions& options = {}) {
  RoundTrip out;
  Posture q;
  for (const ArmDirections& t : targets) {
    const RetargetResult r = RetargetArm(robot, arm, t.upper_arm, t.forearm, q, options);
    ExpectWithinLimits(robot, arm, r.posture);
    EXPECT_TRUE(r.converged);
    const ArmDirections got = DirectionsInCamera(robot, arm, r.posture, options);
    const double error = std::max(Angle(got.upper_arm, t.upper_arm), Angle(got.forearm, t.forearm));
    EXPECT_NEAR(error, std::max(r.upper_arm_error, r.forearm_error), 1e-9);
    out.max_error = std::max(out.max_error, error);
    out.within += error <= tolerance;
    out.exact += error <= 0.01 * kDeg;
    ++out.frames;
    q = r.posture;
  }
  return out;
}

// Targets from FK of random postures: reachable by construction. A smooth
// random walk (teleoperation) and independent jumps (a restart anywhere).
void ExpectReachableRoundTrip(const Robot& robot, const RobotArm& arm) {
  std::mt19937 rng(11);
  std::vector<ArmDirections> walk, jumps;
  Posture q = RandomPosture(robot, arm, &rng);
  std::normal_distribution<double> step(0, 0.03);
  for (int k = 0; k < 300; ++k) {
    for (const std::string& name : arm.joints) {
      const RobotJoint& j = JointOf(robot, name);
      q[name] = std::clamp(q[name] + step(rng), j.lower, j.upper);
    }
    walk.push_back(DirectionsInCamera(robot, arm, q));
  }
  for (int k = 0; k < 200; ++k) {
    jumps.push_back(DirectionsInCamera(robot, arm, RandomPosture(robot, arm, &rng)));
  }
  const RoundTrip a = Retarget(robot, arm, walk, 0.05 * kDeg);
  // Far jumps: the continuity term would rather keep a close posture with a
  // few degrees of error than swing the arm round (its purpose); without it
  // the search must find the exact match. It misses about 1 in 1000 on R2
  // (a local minimum within 2 degrees); none of these 200.
  RetargetOptions free;
  free.continuity_weight = 0;
  const RoundTrip b = Retarget(robot, arm, jumps, 0.05 * kDeg, free);
  std::printf("%s walk: max %.4f deg, %d/%d within 0.05; jumps: max %.4f deg, %d/%d\n",
              robot.name.c_str(), a.max_error / kDeg, a.within, a.frames, b.max_error / kDeg,
              b.within, b.frames);
  EXPECT_EQ(a.within, a.frames);
  EXPECT_LE(a.max_error, 0.02 * kDeg);
  EXPECT_GE(b.within, b.frames - 1);
  EXPECT_LE(b.max_error, 2 * kDeg);
}

TEST(RetargetArm, ReachableDirectionsRoundTripMiniArm) {
  ExpectReachableRoundTrip(Mini(), MiniArm());
}

TEST(RetargetArm, ReachableDirectionsRoundTripRobonaut2) {
  ExpectReachableRoundTrip(R2(), Robonaut2RightArm());
}

// The arm's shoulder, elbow and wrist origins in its base link, by chaining
// the joints' origins and rotations: fast enough for a brute-force search,
// and independent of robot.cc's solver.
class ArmChainFk {
 public:
  ArmChainFk(const Robot& robot, const RobotArm& arm, const RetargetOptions& options = {})
      : base_from_cam_(arm.base_from_body * options.robot_from_camera) {
    const std::string base = JointOf(robot, arm.joints[0]).parent_link;
    for (const std::string* link : {&arm.shoulder_link, &arm.elbow_link, &arm.wrist_link}) {
      std::vector<Step> chain;
      for (std::string at = *link; at != base;) {
        const RobotJoint* joint = nullptr;
        for (const RobotJoint& j : robot.joints) {
          if (j.child_link == at) joint = &j;
        }
        EXPECT_NE(joint, nullptr) << at;
        if (joint == nullptr) break;
        const auto in_arm = std::find(arm.joints.begin(), arm.joints.end(), joint->name);
        chain.insert(chain.begin(), {joint, in_arm == arm.joints.end()
                                                ? -1
                                                : static_cast<int>(in_arm - arm.joints.begin())});
        at = joint->parent_link;
      }
      chains_.push_back(chain);
    }
  }
  // Sum of squared differences of unit directions, the solver's measure.
  double Cost(const std::vector<double>& q, const Eigen::Vector3d& upper_in_cam,
              const Eigen::Vector3d& fore_in_cam) const {
    const Eigen::Vector3d s = Origin(0, q), e = Origin(1, q), w = Origin(2, q);
    return ((e - s).normalized() - (base_from_cam_ * upper_in_cam).normalized()).squaredNorm() +
           ((w - e).normalized() - (base_from_cam_ * fore_in_cam).normalized()).squaredNorm();
  }

 private:
  struct Step {
    const RobotJoint* joint;
    int index;  // into q; -1: not an arm joint, at 0
  };
  Eigen::Vector3d Origin(int link, const std::vector<double>& q) const {
    Rigid3d t;
    for (const Step& step : chains_[link]) {
      t = t * step.joint->parent_from_joint;
      if (step.joint->revolute && step.index >= 0) {
        t.rotation = t.rotation * Eigen::AngleAxisd(q[step.index], step.joint->axis).matrix();
      }
    }
    return t.translation;
  }
  Eigen::Matrix3d base_from_cam_;
  std::vector<std::vector<Step>> chains_;
};

// The lowest Cost over a grid of `steps` values per joint of `joints` (the
// rest at 0), limits included.
double GridBest(const Robot& robot, const RobotArm& arm, const ArmChainFk& fk,
                const std::vector<int>& joints, int steps, const ArmDirections& target) {
  std::vector<double> q(arm.joints.size(), 0.0);
  std::vector<int> k(joints.size(), 0);
  double best = std::numeric_limits<double>::infinity();
  for (bool more = true; more;) {
    for (size_t a = 0; a < joints.size(); ++a) {
      const RobotJoint& j = JointOf(robot, arm.joints[joints[a]]);
      q[joints[a]] = j.lower + (j.upper - j.lower) * k[a] / (steps - 1);
    }
    best = std::min(best, fk.Cost(q, target.upper_arm, target.forearm));
    more = false;
    for (size_t a = 0; a < joints.size() && !more; ++a) {
      more = ++k[a] < steps;
      if (!more) k[a] = 0;
    }
  }
  return best;
}

std::vector<double> Angles(const RobotArm& arm, const Posture& q) {
  std::vector<double> out;
  for (const std::string& name : arm.joints) out.push_back(q.at(name));
  return out;
}

int JointsAtLimits(const Robot& robot, const RobotArm& arm, const Posture& q) {
  int n = 0;
  for (const std::string& name : arm.joints) {
    const RobotJoint& j = JointOf(robot, name);
    n += std::abs(q.at(name) - j.lower) < 1e-6 || std::abs(q.at(name) - j.upper) < 1e-6;
  }
  return n;
}

std::vector<ArmDirections> SeedArmDirections() {
  const Scenario scenario = LoadScenario(std::string(MIMIC_DATA_DIR) + "/scenarios/seed_arm.yaml");
  std::vector<ArmDirections> out;
  for (const std::vector<JointPosition>& frame : ScenarioJointTrack(scenario)) {
    std::map<std::string, Eigen::Vector3d> p;
    for (const JointPosition& j : frame) p[j.name] = j.position_in_cam;
    out.push_back({p.at("elbow") - p.at("shoulder"), p.at("wrist") - p.at("elbow")});
  }
  return out;
}

// Directions out of reach: a finite posture against some limit, and as near
// as the robot gets: no worse than the best of a brute-force grid over the
// joints that move the elbow and wrist.
void ExpectNearestReachable(const Robot& robot, const RobotArm& arm, const std::vector<int>& moving,
                            const std::vector<ArmDirections>& targets, int steps) {
  const ArmChainFk fk(robot, arm);
  for (size_t t = 0; t < targets.size(); ++t) {
    RetargetOptions options;
    options.continuity_weight = 0;  // the nearest, whatever it takes to get there
    const RetargetResult r =
        RetargetArm(robot, arm, targets[t].upper_arm, targets[t].forearm, {}, options);
    ExpectWithinLimits(robot, arm, r.posture);
    EXPECT_TRUE(r.converged) << t;
    EXPECT_GE(JointsAtLimits(robot, arm, r.posture), 1) << t;
    const double got = fk.Cost(Angles(arm, r.posture), targets[t].upper_arm, targets[t].forearm);
    const double grid = GridBest(robot, arm, fk, moving, steps, targets[t]);
    std::printf("%s target %zu: errors %.2f, %.2f deg; cost %.5f, grid's best %.5f\n",
                robot.name.c_str(), t, r.upper_arm_error / kDeg, r.forearm_error / kDeg, got, grid);
    EXPECT_GT(got, 1e-4) << "target " << t << " was meant to be out of reach";
    EXPECT_LE(got, grid + 1e-4) << t;
  }
}

// Camera frame: x right, y down, z forward; the person faces the camera.
const Eigen::Vector3d kDown(0, 1, 0), kUp(0, -1, 0), kBackwards(0, 0, 1), kPersonsLeft(1, 0, 0);

TEST(RetargetArm, OutOfReachGivesTheNearestReachable) {
  const std::vector<ArmDirections> targets = {
      {kDown, kUp},              // forearm folded back onto the upper arm
      {kBackwards, kBackwards},  // straight back through the shoulder blade
      {kBackwards + kUp, kUp},
      {kPersonsLeft, kPersonsLeft},  // the right arm across, through the chest
      {kPersonsLeft + kBackwards, kPersonsLeft},
      {kUp, kBackwards}};
  ExpectNearestReachable(Mini(), MiniArm(), {0, 1, 2, 3}, targets, 19);
  ExpectNearestReachable(R2(), Robonaut2RightArm(), {0, 1, 2, 3}, targets, 19);
  // Folding the elbow beyond its limit stops at it: R2's elbow bends the
  // bones by at most 147.7 degrees, so 32.3 degrees are missing.
  const RetargetResult folded = RetargetArm(R2(), Robonaut2RightArm(), kDown, kUp, {});
  EXPECT_NEAR(folded.posture.at("right/j3"), -2.877, 1e-6);
  EXPECT_NEAR(folded.upper_arm_error + folded.forearm_error, 32.3 * kDeg, 0.2 * kDeg);
}

// The person directions of data/scenarios/seed_arm.yaml, frame by frame. Its
// arm swings in the image plane from 27 degrees outwards to 77 degrees
// inwards, with the elbow bending in that plane too: for a person facing the
// camera (the default robot_from_camera) the right arm passes through the
// torso about half the time; seen from behind, it swings out to the side.
TEST(RetargetArm, SeedArmSequence) {
  const std::vector<ArmDirections> seed = SeedArmDirections();
  ASSERT_EQ(seed.size(), 400u);
  RetargetOptions behind;  // the person's back to the camera
  behind.robot_from_camera << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  struct Case {
    const Robot* robot;
    RobotArm arm;
    const char* view;
    RetargetOptions options;
    int at_least;  // frames within 2 degrees, a little under what was measured
  };
  std::vector<Case> cases = {{&Mini(), MiniArm(), "facing", {}, 200},
                             {&Mini(), MiniArm(), "from behind", behind, 300}};
  if (std::filesystem::exists(kR2)) {
    cases.push_back({&R2(), Robonaut2RightArm(), "facing", {}, 195});
    cases.push_back({&R2(), Robonaut2RightArm(), "from behind", behind, 245});
  }
  for (const Case& c : cases) {
    const RoundTrip r = Retarget(*c.robot, c.arm, seed, 2 * kDeg, c.options);
    std::printf("seed_arm on %s, %s: %d/%d frames within 2 deg (%d within 0.01), worst %.1f deg\n",
                c.robot->name.c_str(), c.view, r.within, r.frames, r.exact, r.max_error / kDeg);
    EXPECT_GE(r.within, c.at_least) << c.robot->name;
  }
  // The frames out of reach get the nearest the arm reaches, as far as a
  // coarse brute-force search over the shoulder and elbow can tell.
  const RobotArm arm = Robonaut2RightArm();
  const ArmChainFk fk(R2(), arm);
  Posture q;
  for (size_t k = 0; k < seed.size(); ++k) {
    const RetargetResult r = RetargetArm(R2(), arm, seed[k].upper_arm, seed[k].forearm, q);
    q = r.posture;
    if (k % 40) continue;
    const double got = fk.Cost(Angles(arm, r.posture), seed[k].upper_arm, seed[k].forearm);
    EXPECT_LE(got, GridBest(R2(), arm, fk, {0, 1, 2, 3}, 15, seed[k]) + 1e-4) << k;
  }
}

TEST(RetargetArm, InvalidInputKeepsThePreviousPostureClamped) {
  const Robot& mini = Mini();
  const RobotArm arm = MiniArm();
  const Posture previous = {{"right/shoulder_roll", -0.5},
                            {"right/shoulder_pitch", 7.0},  // beyond 0.9
                            {"right/elbow", std::nan("")}};
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (const auto& [upper, fore] :
       std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>>{{Eigen::Vector3d(nan, 1, 0), kDown},
                                                                {kDown, Eigen::Vector3d(0, inf, 0)},
                                                                {Eigen::Vector3d::Zero(), kDown}}) {
    const RetargetResult r = RetargetArm(mini, arm, upper, fore, previous);
    EXPECT_FALSE(r.converged);
    ExpectWithinLimits(mini, arm, r.posture);
    EXPECT_EQ(r.posture.at("right/shoulder_roll"), -0.5);
    EXPECT_EQ(r.posture.at("right/shoulder_pitch"), 0.9);
    EXPECT_EQ(r.posture.at("right/elbow"), 0.0);
    EXPECT_EQ(r.posture.at("right/wrist_pitch"), 0.0);
    EXPECT_TRUE(std::isnan(r.upper_arm_error) && std::isnan(r.forearm_error));
  }
  // Not the arm of this robot: an Error, not a guess.
  EXPECT_THROW(RetargetArm(mini, Robonaut2RightArm(), kDown, kDown, {}), Error);
}

TEST(RetargetArm, HangingArmHangsAndContinuityHoldsTheWrist) {
  const Robot& r2 = R2();
  const RobotArm arm = Robonaut2RightArm();
  const Posture previous = {{"right/j4", 0.3}, {"right/j5", -0.2}, {"right/j6", 0.1}};
  const RetargetResult r = RetargetArm(r2, arm, kDown, kDown * 0.27, previous);
  EXPECT_TRUE(r.converged);
  // Not quite: R2's shoulder axes are a fraction of a degree off square
  // (rpy 1.5596, 1.5637, ...), which leaves straight down 0.079 degrees out
  // of reach (a brute-force search finds no better).
  EXPECT_NEAR(r.upper_arm_error, 0.0793 * kDeg, 0.001 * kDeg);
  EXPECT_NEAR(r.forearm_error, 0.0793 * kDeg, 0.001 * kDeg);
  // Down in the chest frame (z down), by the public forward kinematics.
  const std::map<std::string, Rigid3d> fk = RobotForwardKinematics(r2, r.posture);
  const Eigen::Matrix3d chest_from_root = fk.at("chest_base").rotation.transpose();
  const Eigen::Vector3d elbow = fk.at(arm.elbow_link).translation;
  EXPECT_LT(Angle(chest_from_root * (elbow - fk.at(arm.shoulder_link).translation),
                  Eigen::Vector3d::UnitZ()),
            0.1 * kDeg);
  EXPECT_LT(Angle(chest_from_root * (fk.at(arm.wrist_link).translation - elbow),
                  Eigen::Vector3d::UnitZ()),
            0.1 * kDeg);
  // The wrist joints do not move the elbow or wrist: they stay where they were.
  for (const auto& [joint, angle] : previous) EXPECT_NEAR(r.posture.at(joint), angle, 1e-6);
  // The same target again: the same posture.
  const RetargetResult again = RetargetArm(r2, arm, kDown, kDown, r.posture);
  for (const auto& [joint, angle] : r.posture) EXPECT_NEAR(again.posture.at(joint), angle, 1e-6);
}

TEST(RetargetArm, OutOfRangeOptionsAreNamed) {
  RetargetOptions options;
  std::string why;
  EXPECT_TRUE(options.IsValid(&why));
  options.max_iterations = 0;
  EXPECT_FALSE(options.IsValid(&why));
  EXPECT_EQ(why, "max_iterations must be at least 1, got 0");
  options = {};
  options.robot_from_camera *= 2;
  EXPECT_FALSE(options.IsValid(&why));
  EXPECT_EQ(why, "robot_from_camera must be a rotation");
  options = {};
  options.continuity_weight = -1;
  try {
    RetargetArm(Mini(), MiniArm(), Eigen::Vector3d(0, 1, 0), Eigen::Vector3d(0, 1, 0), {}, options);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("retarget options: continuity_weight"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace mimic
