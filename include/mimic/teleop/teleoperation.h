// From tracked frames to robot commands: the person's arm directions
// (shoulder->elbow, elbow->wrist) retargeted onto a robot arm each frame, and
// held at the last good posture whenever tracking is not `ok`, so that the
// robot is never commanded from a bad estimate.
#pragma once

#include <string>
#include <vector>

#include "mimic/robot/retarget.h"
#include "mimic/robot/robot.h"
#include "mimic/tracking/tracker.h"

namespace mimic {

class Teleoperator {
 public:
  // Throws mimic::Error when the model lacks the shoulder, elbow and wrist
  // joints the retargeting needs.
  Teleoperator(const Robot& robot, const RobotArm& arm, const Model& model,
               const RetargetOptions& options = {});

  // The posture for this frame: retargeted when the estimate is ok, else the
  // last good one (all zeros before the first).
  const Posture& Update(const FrameEstimate& estimate);
  const Posture& posture() const { return posture_; }
  const RetargetResult& last_result() const { return last_; }
  const RobotArm& arm() const { return arm_; }

 private:
  const Robot& robot_;
  RobotArm arm_;
  RetargetOptions options_;
  int shoulder_ = -1, elbow_ = -1, wrist_ = -1;  // indices into JointPositions
  Posture posture_;
  RetargetResult last_;
};

// The arm of a robot file that mimic knows how to command: Robonaut 2's right
// arm when the URDF has its joints, else the bundled mini arm's. Throws
// mimic::Error naming the file when it has neither.
RobotArm ArmOf(const Robot& robot, const std::string& urdf_path);

}  // namespace mimic
