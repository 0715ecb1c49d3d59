// A robot from its URDF (through liburdfdom, only in robot.cc): its links,
// their visual meshes, and the kinematic tree; forward kinematics of any
// posture; and retargeting of a tracked human arm onto one of its arms.
//
// Robot frames are the URDF's own (R2's root is a stand's world frame, its
// chest x forward, y right, z down); RobotArm::base_from_body says how an
// arm's base is turned. Angles in radians, lengths in metres.
#pragma once

#include <Eigen/Core>
#include <map>
#include <string>
#include <vector>

#include "mimic/geometry.h"
#include "mimic/mesh.h"

namespace mimic {

struct RobotJoint {
  std::string name;
  std::string parent_link, child_link;
  bool revolute = false;      // revolute or continuous; everything else is treated as fixed
  Rigid3d parent_from_joint;  // the joint's origin in the parent link
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();  // in the joint frame, unit
  double lower = 0, upper = 0;                      // limits (revolute); continuous: -inf, +inf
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

// Reads a URDF. `package://PKG/path` mesh names resolve to `<urdf folder>/path`
// (the layout of data/robots/r2), relative names to the URDF's folder.
// Meshes are loaded with LoadMesh unless `load_meshes` is false. Throws
// mimic::Error naming the file (and joint or link) when it is missing or malformed.
Robot LoadRobot(const std::string& urdf_path, bool load_meshes = true);

// Posture: angle per revolute joint name; absent joints are at 0.
using Posture = std::map<std::string, double>;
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

struct RetargetOptions {
  // Maps directions in the camera frame (x right, y down, z forward) to the
  // body frame of the person, which the robot's body frame copies (not the
  // URDF's root link: RobotArm::base_from_body takes it on to the arm's base
  // link). For a person facing the camera: their forward is the camera's -z,
  // their left the camera's +x, up the camera's -y; their right arm drives
  // the robot's right arm, a hanging arm a hanging arm.
  Eigen::Matrix3d robot_from_camera = (Eigen::Matrix3d() << 0, 0, -1, 1, 0, 0, 0, -1, 0).finished();
  // Pulls towards the previous posture, per radian: it picks among the
  // postures that match (and holds joints that move neither elbow nor
  // wrist, as R2's j4..j6) and decides when a limit forces a swing to
  // another branch: at 0.05, 1 rad of swing weighs as much as 2.9 degrees
  // of direction error. It does not bias a match: the answer is polished
  // with a tenth of it, pulled towards itself.
  double continuity_weight = 0.05;
  int max_iterations = 50;  // per Ceres solve
  // False, with the offending option named in *WHY, when a value is out of range.
  bool IsValid(std::string* why = nullptr) const;
};

struct RetargetResult {
  Posture posture;             // the arm's joints, within the limits, always finite
  double upper_arm_error = 0;  // angle (rad) between robot and person upper-arm directions
  double forearm_error = 0;    // the same for the forearm; both NaN for an invalid input
  // The solver met its tolerances, also for a direction out of reach (whose
  // nearest pose is returned). False when it ran out of max_iterations (the
  // posture is its best), and for a non-finite or zero input direction or a
  // failed solve (the posture is then `previous`, clamped).
  bool converged = false;
};

// Joint angles of `arm` whose shoulder->elbow and elbow->wrist directions
// match the person's upper arm and forearm (camera frame, need not be
// unit), within the joint limits. Starts from, and stays close to,
// `previous` (absent joints at 0; clamped into the limits). A pose the robot
// cannot reach gives the nearest it can: bounded least squares on the unit
// direction differences (Ceres), restarted from a coarse grid when the
// previous posture leads nowhere exact. About 0.1 ms a frame while the
// person stays in reach, 3 ms out of reach. Throws mimic::Error when the
// robot lacks a joint or link of `arm`, or an arm joint is not revolute.
RetargetResult RetargetArm(const Robot& robot, const RobotArm& arm,
                           const Eigen::Vector3d& upper_arm_in_cam,
                           const Eigen::Vector3d& forearm_in_cam, const Posture& previous,
                           const RetargetOptions& options = {});

}  // namespace mimic
