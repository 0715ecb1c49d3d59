#include "mimic/tracking/joint_uncertainty.h"

#include <Eigen/Eigenvalues>
#include <set>

#include "mimic/core/check.h"
#include "mimic/core/geometry.h"
#include "mimic/tracking/ml_estimator.h"

namespace mimic {
namespace {

JointUncertainty FromCovariance(const Camera& camera, const Eigen::Vector3d& at,
                                const Eigen::Matrix3d& covariance) {
  JointUncertainty u;
  u.sigma = covariance.diagonal().cwiseMax(0).cwiseSqrt();
  if (at.z() > 0) {
    const Eigen::Matrix<double, 2, 3> j = ProjectionJacobian(camera, at);
    const Eigen::Matrix2d image = j * covariance * j.transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eigen(image, Eigen::EigenvaluesOnly);
    u.sigma_px = std::sqrt(std::max(0.0, eigen.eigenvalues().maxCoeff()));
  }
  return u;
}

}  // namespace

Eigen::Matrix<double, 3, 6> PointMotionJacobian(const Eigen::Vector3d& point,
                                                const Eigen::Vector3d& center) {
  Eigen::Matrix<double, 3, 6> j;
  j.leftCols(3) = -Hat(Eigen::Vector3d(point - center));
  j.rightCols(3) = Eigen::Matrix3d::Identity();
  return j;
}

std::vector<JointUncertainty> JointUncertainties(
    const Model& model, const Camera& camera, const ModelPose& pose,
    const std::vector<Eigen::Matrix<double, 6, 6>>& link_covariance) {
  MIMIC_CHECK(link_covariance.size() == model.links.size());
  MIMIC_CHECK(pose.cam_from_link.size() == model.links.size());
  // The same joints, in the same order, as JointPositions.
  std::vector<JointUncertainty> out;
  std::set<std::string> proximal;
  for (size_t i = 0; i < model.links.size(); ++i) {
    const Eigen::Vector3d at = pose.cam_from_link[i].translation;
    out.push_back(FromCovariance(camera, at, link_covariance[i].bottomRightCorner<3, 3>()));
    proximal.insert(model.links[i].joint);
  }
  for (size_t i = 0; i < model.links.size(); ++i) {
    const Link& link = model.links[i];
    if (link.end_joint.empty() || proximal.count(link.end_joint)) continue;
    const Rigid3d& t = pose.cam_from_link[i];
    const Eigen::Vector3d at = t * Eigen::Vector3d(0, 0, link.length);
    const Eigen::Matrix<double, 3, 6> j = PointMotionJacobian(at, t.translation);
    out.push_back(FromCovariance(camera, at, j * link_covariance[i] * j.transpose()));
  }
  return out;
}

}  // namespace mimic
