#include "mimic/core/geometry.h"

namespace mimic {

Eigen::Vector3d RotationVectorFromMatrix(const Eigen::Matrix3d& rotation) {
  // Through a quaternion: Eigen picks the largest diagonal term when building
  // it (accurate near pi) and takes the angle as 2 atan2(|v|, |w|), which
  // keeps full relative precision near 0 and lands in [0, pi].
  const Eigen::AngleAxisd angle_axis(Eigen::Quaterniond(rotation).normalized());
  return angle_axis.angle() * angle_axis.axis();
}

Rigid3d LinkMotionTransform(const Eigen::Vector3d& rotation_vector,
                            const Eigen::Vector3d& translation, const Eigen::Vector3d& center) {
  // P' = R (P - C) + C + dT = R P + (C - R C + dT).
  const Eigen::Matrix3d r = RotationFromVector(rotation_vector);
  return {r, center - r * center + translation};
}

}  // namespace mimic
