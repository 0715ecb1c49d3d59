// A robot from its URDF (through liburdfdom, only in robot.cc): its links,
// their visual meshes, and the kinematic tree; forward kinematics of any
// posture. Retargeting a tracked arm onto one of its arms: retarget.h.
//
// Robot frames are the URDF's own (R2's root is a stand's world frame, its
// chest x forward, y right, z down); RobotArm::base_from_body says how an
// arm's base is turned. Angles in radians, lengths in metres.
#pragma once

#include <Eigen/Core>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "mimic/core/geometry.h"
#include "mimic/model/mesh.h"
#include "mimic/robot/posture.h"

namespace mimic {

struct RobotJoint {
  std::string name;
  std::string parent_link, child_link;
  bool revolute = false;      // revolute or continuous; everything else is treated as fixed
  Rigid3d parent_from_joint;  // the joint's origin in the parent link
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();  // in the joint frame, unit
  double lower = 0, upper = 0;                      // limits (revolute); continuous: -inf, +inf
  // The URDF's <limit velocity> (rad/s); +inf when it gives none or is continuous without limit.
  double max_velocity = std::numeric_limits<double>::infinity();
};

// A link's visual. Mesh files are loaded with LoadMesh and scaled; a file
// that does not exist gives an empty mesh, so that a description shipped
// without some meshes (R2's leaves out its legs') still loads; an existing
// one that cannot be read is an Error. Boxes, cylinders and spheres become
// closed meshes (a box, MakeTruncatedCone, MakeEllipsoid), centred as URDF
// centres them.
struct RobotVisual {
  std::string link;
  std::string mesh_file;  // the resolved path; empty for box, cylinder and sphere
  Rigid3d link_from_visual;
  TriangleMesh mesh;  // already scaled; empty when the file does not exist
  Eigen::Vector3d color = Eigen::Vector3d(0.7, 0.7, 0.7);  // BGR 0..1
};

struct Robot {
  std::string name;
  std::string root_link;
  std::vector<RobotJoint> joints;  // parents before children
  std::vector<RobotVisual> visuals;

  int JointIndex(const std::string& name) const;  // -1 when absent
};

// The most links (and joints) a URDF may have: Robonaut 2 has 91.
constexpr int kMaxRobotLinks = 256;

// Reads a URDF. `package://PKG/path` mesh names resolve to `<urdf folder>/path`
// (the layout of data/robots/r2), relative names to the URDF's folder.
// Meshes are loaded with LoadMesh unless `load_meshes` is false. Throws
// mimic::Error naming the file (and joint or link) when it is missing or
// malformed, nests XML elements more than 64 deep, or has more than
// kMaxRobotLinks links or joints.
Robot LoadRobot(const std::string& urdf_path, bool load_meshes = true);

// base_from_link for every link, in the root link's frame.
std::map<std::string, Rigid3d> RobotForwardKinematics(const Robot& robot, const Posture& posture);

// The serial chain of revolute joints of one arm: its joints in order from
// the shoulder, and the links whose origins are the shoulder, elbow and wrist
// centres. The arm's base is the parent link of joints[0] (R2: chest_base),
// so joints above it (R2's waist) do not change what the arm is asked to do.
struct RobotArm {
  std::vector<std::string> joints;  // e.g. right/j0 .. right/j6
  std::string shoulder_link, elbow_link, wrist_link;
  // The robot's body frame (x forward, y left, z up, as RetargetOptions'
  // robot_from_camera defines it) in the base link: R2's chest_base is x
  // forward, y right, z down, so diag(1, -1, -1).
  Eigen::Matrix3d base_from_body = Eigen::Matrix3d::Identity();
};
// Robonaut 2's right arm in r2.urdf.xml, and the arm of data/robots/mini_arm.urdf.
RobotArm Robonaut2RightArm();
RobotArm MiniArm();

}  // namespace mimic
