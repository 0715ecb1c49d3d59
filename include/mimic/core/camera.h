// A calibrated pinhole camera with OpenCV's distortion model, and the
// calibration files OpenCV's own tools write (cv::FileStorage YAML with
// image_width, image_height, camera_matrix, distortion_coefficients).
//
// Pixel convention: OpenCV's, integer coordinates at pixel centres, so the
// image spans [-0.5, width - 0.5] x [-0.5, height - 0.5].
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "mimic/core/geometry.h"

namespace mimic {

template <typename T>
using Vector2 = Eigen::Matrix<T, 2, 1>;

struct Camera {
  int width = 0;
  int height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;
  // k1, k2, p1, p2, k3, k4, k5, k6 (OpenCV's rational model); missing
  // trailing coefficients are zero. `distortion_count` is how many the file
  // had (0, 4, 5 or 8) so that writing it back keeps the same shape.
  std::array<double, 8> distortion{};
  int distortion_count = 0;

  // Inline: Project asks it for every point, and all-zero coefficients (as
  // many calibration files write them) should cost nothing.
  bool HasDistortion() const {
    for (int i = 0; i < distortion_count; ++i) {
      if (distortion[i] != 0.0) return true;
    }
    return false;
  }
  Eigen::Matrix3d Matrix() const;
  bool Contains(const Eigen::Vector2d& pixel, double margin = 0.0) const;

  // Normalised image coordinates (x/z, y/z) -> distorted normalised ones.
  template <typename T>
  Vector2<T> Distort(const Vector2<T>& n) const {
    const T r2 = n.squaredNorm();
    const T r4 = r2 * r2;
    const T r6 = r4 * r2;
    const double* d = distortion.data();
    const T radial =
        (T(1) + d[0] * r2 + d[1] * r4 + d[4] * r6) / (T(1) + d[5] * r2 + d[6] * r4 + d[7] * r6);
    const T xy = n.x() * n.y();
    return {n.x() * radial + T(2 * d[2]) * xy + d[3] * (r2 + T(2) * n.x() * n.x()),
            n.y() * radial + d[2] * (r2 + T(2) * n.y() * n.y()) + T(2 * d[3]) * xy};
  }

  // Camera coordinates -> pixel. The caller checks z > 0.
  template <typename T>
  Vector2<T> Project(const Vector3<T>& point_in_cam) const {
    Vector2<T> n(point_in_cam.x() / point_in_cam.z(), point_in_cam.y() / point_in_cam.z());
    if (HasDistortion()) n = Distort(n);
    return {T(fx) * n.x() + T(cx), T(fy) * n.y() + T(cy)};
  }

  // Pixel -> undistorted normalised coordinates (iterative inverse of
  // Distort, as cv::undistortPoints does).
  Eigen::Vector2d Undistort(const Eigen::Vector2d& pixel) const;
  // Pixel and depth z -> camera coordinates.
  Eigen::Vector3d Unproject(const Eigen::Vector2d& pixel, double depth) const;

  // The camera of an image resampled by `factor` (2 = twice the pixels in
  // each direction), keeping pixel centres consistent.
  Camera Scaled(double factor) const;
};

// How a camera was calibrated, written beside it for people to read (the
// fields OpenCV's calibration sample writes, and the views' names);
// LoadCamera ignores them.
struct CalibrationRecord {
  std::string calibration_time;                      // omitted when empty
  int board_width = 0;                               // inner corners along a row
  int board_height = 0;                              // ... along a column
  double square_size = 0;                            // metres
  double avg_reprojection_error = 0;                 // RMS over every corner, px
  std::vector<double> per_view_reprojection_errors;  // px; nframes is their count
  std::vector<std::string> views;                    // the images or frames, in order
};

// Reads an OpenCV calibration file: the fields above, or the names
// opencv_interactive-calibration writes (cameraResolution [w, h], cameraMatrix,
// dist_coeffs); where a file has both, the names above win. Throws
// mimic::Error naming the file and the field when it is missing, malformed
// or not physically possible.
Camera LoadCamera(const std::string& path);
// Writes the same format, written through a temporary file and a rename;
// RECORD, when given, adds how the camera was calibrated.
void SaveCamera(const Camera& camera, const std::string& path,
                const CalibrationRecord* record = nullptr);

}  // namespace mimic
