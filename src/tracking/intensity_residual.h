// The estimator's residual at one observation point, as a templated functor
// for automatic differentiation. The tracker uses the analytic batch form
// in ml_estimator.cc; this one exists to check it (tests) and to read the
// equation in one place:
//
//   r_i(w, t) = (I_k(pi(R(w) (P_i - C) + C + t)) - I_i) / sigma_i
//
// with I_k sampled by bicubic interpolation (ceres::BiCubicInterpolator), so
// derivatives flow through the image.
#pragma once

#include <ceres/cubic_interpolation.h>

#include "mimic/core/camera.h"
#include "mimic/core/geometry.h"

namespace mimic {

using ImageGrid = ceres::Grid2D<float, 1>;
using ImageInterpolator = ceres::BiCubicInterpolator<ImageGrid>;

struct IntensityResidual {
  IntensityResidual(const ImageInterpolator& image, const Camera& camera,
                    const Eigen::Vector3d& point, const Eigen::Vector3d& center, double reference,
                    double sigma)
      : image(image),
        camera(camera),
        point(point),
        center(center),
        reference(reference),
        sigma(sigma) {}

  template <typename T>
  bool operator()(const T* rotation, const T* translation, T* residual) const {
    const Vector3<T> w(rotation[0], rotation[1], rotation[2]);
    const Vector3<T> t(translation[0], translation[1], translation[2]);
    const Vector3<T> moved = ApplyLinkMotion<T>(w, t, center.cast<T>(), point.cast<T>());
    const Vector2<T> pixel = camera.Project(moved);
    T value;
    image.Evaluate(pixel.y(), pixel.x(), &value);
    residual[0] = (value - T(reference)) / T(sigma);
    return true;
  }

  const ImageInterpolator& image;
  const Camera& camera;
  Eigen::Vector3d point, center;
  double reference, sigma;
};

// The same with the brightness change (Illumination): gain, bias and the
// light acting on the lighting basis s = (n_x, n_y, n . v) (LightingBasis),
//
//   r_i = (I_k(pi(P')) - gain I_i (1 + light . s') / (1 + light . s_0) - bias) / sigma_i
//
// with s' at the moved point and normal. Parameters: rotation, translation,
// (gain, bias), light.
struct PhotometricIntensityResidual {
  PhotometricIntensityResidual(const ImageInterpolator& image, const Camera& camera,
                               const Eigen::Vector3d& point, const Eigen::Vector3d& normal,
                               const Eigen::Vector3d& center, double reference,
                               const Eigen::Vector3d& reference_lighting, double sigma)
      : image(image),
        camera(camera),
        point(point),
        normal(normal),
        center(center),
        reference(reference),
        reference_lighting(reference_lighting),
        sigma(sigma) {}

  template <typename T>
  bool operator()(const T* rotation, const T* translation, const T* gain_bias, const T* light,
                  T* residual) const {
    const Vector3<T> w(rotation[0], rotation[1], rotation[2]);
    const Vector3<T> t(translation[0], translation[1], translation[2]);
    const Vector3<T> moved = ApplyLinkMotion<T>(w, t, center.cast<T>(), point.cast<T>());
    const Vector3<T> n = RotationFromVector<T>(w) * normal.cast<T>();
    const Vector2<T> pixel = camera.Project(moved);
    T value;
    image.Evaluate(pixel.y(), pixel.x(), &value);
    const T view_cosine = -n.dot(moved) / moved.norm();
    const T now = T(1) + light[0] * n.x() + light[1] * n.y() + light[2] * view_cosine;
    const T before = T(1) + light[0] * reference_lighting.x() + light[1] * reference_lighting.y() +
                     light[2] * reference_lighting.z();
    residual[0] = (value - gain_bias[0] * T(reference) * now / before - gain_bias[1]) / T(sigma);
    return true;
  }

  const ImageInterpolator& image;
  const Camera& camera;
  Eigen::Vector3d point, normal, center;
  double reference;
  Eigen::Vector3d reference_lighting;
  double sigma;
};

}  // namespace mimic
