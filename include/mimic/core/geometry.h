// Rotations, rigid transforms and their maths. Everything that the estimator
// differentiates is templated on the scalar so that ceres::Jet passes through.
//
// Naming: a transform is named by what it maps, `cam_from_link` maps a point
// in link coordinates to camera coordinates (COLMAP's convention). Camera
// frame: x right, y down, z forward (OpenCV). Units: metres and radians.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>

namespace mimic {

template <typename T>
using Vector3 = Eigen::Matrix<T, 3, 1>;
template <typename T>
using Matrix3 = Eigen::Matrix<T, 3, 3>;

// Skew-symmetric matrix: Hat(a) * b == a.cross(b).
template <typename T>
Matrix3<T> Hat(const Vector3<T>& a) {
  Matrix3<T> m;
  m << T(0), -a.z(), a.y(), a.z(), T(0), -a.x(), -a.y(), a.x(), T(0);
  return m;
}

// Rotation matrix of a rotation vector (axis times angle, radians), by
// Rodrigues' formula. Near zero the formula's sin(theta)/theta is replaced by
// its Taylor expansion, so derivatives stay exact at the identity, where the
// estimator starts every solve.
template <typename T>
Matrix3<T> RotationFromVector(const Vector3<T>& rotation_vector) {
  using std::cos;
  using std::sin;
  using std::sqrt;
  const T theta2 = rotation_vector.squaredNorm();
  const Matrix3<T> w = Hat(rotation_vector);
  if (theta2 > T(1e-12)) {
    const T theta = sqrt(theta2);
    const T a = sin(theta) / theta;
    const T b = (T(1) - cos(theta)) / theta2;
    return Matrix3<T>::Identity() + a * w + b * w * w;
  }
  return Matrix3<T>::Identity() + w + T(0.5) * w * w;
}

// Rotates a point by a rotation vector without forming the matrix.
template <typename T>
Vector3<T> RotatePoint(const Vector3<T>& rotation_vector, const Vector3<T>& point) {
  return RotationFromVector(rotation_vector) * point;
}

// Inverse of RotationFromVector; the angle is in [0, pi].
Eigen::Vector3d RotationVectorFromMatrix(const Eigen::Matrix3d& rotation);

// A rigid transform y = rotation * x + translation. Named by what it maps.
struct Rigid3d {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  Rigid3d() = default;
  Rigid3d(const Eigen::Matrix3d& r, const Eigen::Vector3d& t) : rotation(r), translation(t) {}
  static Rigid3d FromVectors(const Eigen::Vector3d& rotation_vector, const Eigen::Vector3d& t) {
    return {RotationFromVector(rotation_vector), t};
  }

  Eigen::Vector3d operator*(const Eigen::Vector3d& point) const {
    return rotation * point + translation;
  }
  // (a_from_b * b_from_c) is a_from_c.
  Rigid3d operator*(const Rigid3d& other) const {
    return {rotation * other.rotation, rotation * other.translation + translation};
  }
  Rigid3d Inverse() const {
    const Eigen::Matrix3d rt = rotation.transpose();
    return {rt, -(rt * translation)};
  }
  Eigen::Vector3d RotationVector() const { return RotationVectorFromMatrix(rotation); }
};

// The seed's motion of one link from frame k-1 to frame k: a rotation by
// `rotation_vector` about the centre `center` (camera coordinates, frame k-1),
// then a translation: P' = R(dR) (P - C) + C + dT.
template <typename T>
Vector3<T> ApplyLinkMotion(const Vector3<T>& rotation_vector, const Vector3<T>& translation,
                           const Vector3<T>& center, const Vector3<T>& point) {
  return RotatePoint(rotation_vector, Vector3<T>(point - center)) + center + translation;
}

// The same motion as a transform of camera coordinates: new_cam_from_old_cam.
Rigid3d LinkMotionTransform(const Eigen::Vector3d& rotation_vector,
                            const Eigen::Vector3d& translation, const Eigen::Vector3d& center);

// Is every coefficient finite?
template <typename Derived>
bool AllFinite(const Eigen::MatrixBase<Derived>& m) {
  return m.allFinite();
}

}  // namespace mimic
