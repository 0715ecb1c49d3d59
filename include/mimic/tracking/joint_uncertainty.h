// Per-joint uncertainty: each link's covariance of (rotation, translation)
// about its joint, carried to the joints it moves. A point P of link l moves
// as dP = [-(P - C_l)]x dw + dt, so Sigma_P = J Sigma_l J^T with
// J = [-[P - C_l]x  I]; a child's translation block is already its parent's
// uncertainty carried to the shared joint (Tracker::Apply), so the chain's
// uncertainty accumulates down the tree.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <vector>

#include "mimic/core/camera.h"
#include "mimic/model/model.h"

namespace mimic {

struct JointUncertainty {
  // Standard deviation of the joint's position along the camera's x, y, z, metres.
  Eigen::Vector3d sigma = Eigen::Vector3d::Constant(NAN);
  // Of its image position, pixels: the square root of the larger eigenvalue
  // of the 2x2 image covariance (the longer axis of the 1-sigma ellipse).
  double sigma_px = NAN;
};

// The 3x6 Jacobian of a point's position with respect to a link's
// (rotation, translation) about CENTER, at zero motion.
Eigen::Matrix<double, 3, 6> PointMotionJacobian(const Eigen::Vector3d& point,
                                                const Eigen::Vector3d& center);

// In JointPositions(model, pose) order. LINK_COVARIANCE has one 6x6 matrix
// per link; a joint behind the camera gets NaN for sigma_px.
std::vector<JointUncertainty> JointUncertainties(
    const Model& model, const Camera& camera, const ModelPose& pose,
    const std::vector<Eigen::Matrix<double, 6, 6>>& link_covariance);

}  // namespace mimic
