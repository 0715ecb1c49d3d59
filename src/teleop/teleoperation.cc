#include "mimic/teleop/teleoperation.h"

#include "mimic/core/error.h"

namespace mimic {

Teleoperator::Teleoperator(const Robot& robot, const RobotArm& arm, const Model& model,
                           const RetargetOptions& options)
    : robot_(robot), arm_(arm), options_(options) {
  const std::vector<std::string> names = model.JointNames();
  for (size_t i = 0; i < names.size(); ++i) {
    if (names[i] == "shoulder") shoulder_ = static_cast<int>(i);
    if (names[i] == "elbow") elbow_ = static_cast<int>(i);
    if (names[i] == "wrist") wrist_ = static_cast<int>(i);
  }
  if (shoulder_ < 0 || elbow_ < 0 || wrist_ < 0) {
    throw Error("model '" + model.name +
                "': commanding a robot needs joints named shoulder, elbow and wrist");
  }
  for (const std::string& joint : arm_.joints) posture_[joint] = 0.0;
}

const Posture& Teleoperator::Update(const FrameEstimate& estimate) {
  if (!TrackStatusIsGood(estimate.status)) return posture_;  // hold
  const Eigen::Vector3d& s = estimate.joints[shoulder_].position_in_cam;
  const Eigen::Vector3d& e = estimate.joints[elbow_].position_in_cam;
  const Eigen::Vector3d& w = estimate.joints[wrist_].position_in_cam;
  last_ = RetargetArm(robot_, arm_, e - s, w - e, posture_, options_);
  if (last_.converged) posture_ = last_.posture;
  return posture_;
}

RobotArm ArmOf(const Robot& robot, const std::string& urdf_path) {
  for (const RobotArm& arm : {Robonaut2RightArm(), MiniArm()}) {
    bool all = true;
    for (const std::string& joint : arm.joints) all = all && robot.JointIndex(joint) >= 0;
    if (all) return arm;
  }
  throw Error(urdf_path +
              ": has neither Robonaut 2's right arm (right/j0..j6) nor the mini "
              "arm's joints");
}

}  // namespace mimic
