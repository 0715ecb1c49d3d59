// Retargeting a tracked human arm onto a robot arm: the joint angles q whose
// shoulder->elbow and elbow->wrist directions match the person's.
//
// With s(q), e(q), w(q) the arm's shoulder, elbow and wrist link origins in
// its base link (forward kinematics of the chain, robot.h), u and f the
// person's unit upper-arm and forearm directions taken into the base link
// (base_from_body * robot_from_camera), q_prev the previous posture and
// lambda = continuity_weight, RetargetArm solves
//
//   min_q  || (e - s)/|e - s| - u ||^2 + || (w - e)/|w - e| - f ||^2
//          + lambda^2 || q - q_prev ||^2        subject to  lower <= q <= upper
//
// by bounded least squares (Ceres, automatic derivatives), then polishes the
// answer with lambda/10 pulled towards itself (which removes the bias of the
// continuity term and keeps the branch it chose).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "mimic/robot/posture.h"
#include "mimic/robot/robot.h"

namespace mimic {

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
