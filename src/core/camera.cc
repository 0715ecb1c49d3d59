#include "mimic/core/camera.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/core.hpp>

#include "core/image_header.h"
#include "core/yaml_io.h"
#include "mimic/core/check.h"
#include "mimic/core/error.h"

namespace mimic {
namespace {

// Distort() and its 2x2 Jacobian with respect to the undistorted normalised
// coordinates, for Newton's method in Undistort().
Eigen::Vector2d DistortWithJacobian(const std::array<double, 8>& d, const Eigen::Vector2d& n,
                                    Eigen::Matrix2d* jacobian) {
  const double x = n.x(), y = n.y();
  const double r2 = x * x + y * y;
  const double num = 1 + r2 * (d[0] + r2 * (d[1] + r2 * d[4]));
  const double den = 1 + r2 * (d[5] + r2 * (d[6] + r2 * d[7]));
  const double dnum = d[0] + r2 * (2 * d[1] + 3 * r2 * d[4]);  // d num / d r2
  const double dden = d[5] + r2 * (2 * d[6] + 3 * r2 * d[7]);
  const double radial = num / den;
  const double dradial = (dnum * den - num * dden) / (den * den);
  const double p1 = d[2], p2 = d[3];
  const double off = 2 * x * y * dradial + 2 * p1 * x + 2 * p2 * y;
  (*jacobian) << radial + 2 * x * x * dradial + 2 * p1 * y + 6 * p2 * x, off,  //
      off, radial + 2 * y * y * dradial + 6 * p1 * y + 2 * p2 * x;
  return {x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x),
          y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y};
}

void CheckCameraMatrix(const yaml::Node& node, const cv::Mat& k) {
  if (k.rows != 3 || k.cols != 3 || k.channels() != 1) node.Fail("expected a 3x3 matrix");
  const double fx = k.at<double>(0, 0), fy = k.at<double>(1, 1);
  if (!(fx > 0) || !(fy > 0)) node.Fail("focal lengths fx and fy must be positive");
  // Exact zeros are what calibration tools write; the tolerance only forgives
  // a float round trip through another tool.
  const double tolerance = 1e-9;
  if (std::fabs(k.at<double>(0, 1)) > tolerance * fx) node.Fail("skew must be 0");
  if (std::fabs(k.at<double>(1, 0)) > tolerance * fy) node.Fail("element (1, 0) must be 0");
  if (std::fabs(k.at<double>(2, 0)) > tolerance || std::fabs(k.at<double>(2, 1)) > tolerance ||
      std::fabs(k.at<double>(2, 2) - 1) > tolerance) {
    node.Fail("last row must be 0 0 1");
  }
}

// Reads distortion_coefficients into `camera`; absent or empty means none.
void ReadDistortion(const yaml::Node& node, Camera* camera) {
  camera->distortion.fill(0.0);
  camera->distortion_count = 0;
  if (!node.Exists()) return;
  // cv::FileStorage writes an empty cv::Mat as rows: 0, cols: 0, which
  // yaml::Node::Matrix() refuses; it means no distortion.
  // (Each compared with 0: their product overflows for large sides.)
  if (node.node.isMap() && (node["rows"].Int(1) == 0 || node["cols"].Int(1) == 0)) return;
  const cv::Mat m = node.Matrix();
  if (m.channels() != 1 || (m.rows != 1 && m.cols != 1)) {
    node.Fail("expected a row or column matrix");
  }
  const int count = static_cast<int>(m.total());
  if (count == 12 || count == 14) {
    node.Fail(std::to_string(count) +
              " coefficients (thin prism / tilted sensor model) are not supported");
  }
  if (count != 4 && count != 5 && count != 8) {
    node.Fail("expected 4, 5 or 8 coefficients, got " + std::to_string(count));
  }
  for (int i = 0; i < count; ++i) camera->distortion[i] = m.at<double>(i);
  camera->distortion_count = count;
}

// An image side in pixels: positive, and no larger than any camera makes
// (kMaxImageSide; 8K is 7680), so that a typing error does not allocate
// gigabytes for every frame rendered or compared.
int ImageSide(const yaml::Node& node) {
  const int value = node.Int();
  if (value <= 0) node.Fail("must be positive, got " + std::to_string(value));
  if (value > kMaxImageSide) {
    node.Fail("must be at most " + std::to_string(kMaxImageSide) + " pixels, got " +
              std::to_string(value));
  }
  return value;
}

}  // namespace

Eigen::Matrix3d Camera::Matrix() const {
  Eigen::Matrix3d k;
  k << fx, 0, cx, 0, fy, cy, 0, 0, 1;
  return k;
}

bool Camera::Contains(const Eigen::Vector2d& pixel, double margin) const {
  // Written so that NaN compares false and is outside.
  return pixel.x() >= -0.5 + margin && pixel.x() <= width - 0.5 - margin &&
         pixel.y() >= -0.5 + margin && pixel.y() <= height - 0.5 - margin;
}

Eigen::Vector2d Camera::Undistort(const Eigen::Vector2d& pixel) const {
  const Eigen::Vector2d target((pixel.x() - cx) / fx, (pixel.y() - cy) / fy);
  // Same condition as Project(), so Undistort inverts exactly what it does.
  if (distortion_count == 0) return target;

  // Newton's method on Distort(n) = target, from n = target as
  // cv::undistortPoints starts. Its fixed-point iteration converges only
  // linearly and stops short of 1e-9 px; Newton reaches machine precision in
  // a few steps. Halving the step keeps it from running away where the
  // distortion is strong; the best iterate is kept.
  Eigen::Vector2d n = target;
  Eigen::Matrix2d jacobian;
  Eigen::Vector2d residual = DistortWithJacobian(distortion, n, &jacobian) - target;
  double error = residual.squaredNorm();
  // In normalised units; 1e-14 is 1e-11 px at f = 1000.
  const double tolerance2 = 1e-28;
  for (int iteration = 0; iteration < 50 && error > tolerance2; ++iteration) {
    const double det = jacobian.determinant();
    if (!(std::fabs(det) > 1e-12)) break;  // folded-over distortion: no unique inverse
    const Eigen::Vector2d step = jacobian.inverse() * residual;
    bool improved = false;
    for (double scale = 1.0; scale > 1e-4; scale *= 0.5) {
      const Eigen::Vector2d candidate = n - scale * step;
      Eigen::Matrix2d candidate_jacobian;
      const Eigen::Vector2d candidate_residual =
          DistortWithJacobian(distortion, candidate, &candidate_jacobian) - target;
      const double candidate_error = candidate_residual.squaredNorm();
      if (candidate_error < error) {
        n = candidate;
        jacobian = candidate_jacobian;
        residual = candidate_residual;
        error = candidate_error;
        improved = true;
        break;
      }
    }
    if (!improved) break;  // at the limit of double precision
  }
  return n;
}

Eigen::Vector3d Camera::Unproject(const Eigen::Vector2d& pixel, double depth) const {
  const Eigen::Vector2d n = Undistort(pixel);
  return {n.x() * depth, n.y() * depth, depth};
}

Camera Camera::Scaled(double factor) const {
  MIMIC_CHECK(factor > 0);
  Camera scaled = *this;
  scaled.fx = fx * factor;
  scaled.fy = fy * factor;
  // Pixel edges scale, centres sit half a pixel in: the image's corner -0.5
  // stays at -0.5.
  scaled.cx = (cx + 0.5) * factor - 0.5;
  scaled.cy = (cy + 0.5) * factor - 0.5;
  scaled.width = static_cast<int>(std::lround(width * factor));
  scaled.height = static_cast<int>(std::lround(height * factor));
  return scaled;
}

Camera LoadCamera(const std::string& path) {
  const cv::FileStorage storage = yaml::OpenForRead(path);
  const yaml::Node root = yaml::Root(storage, path);
  // opencv_interactive-calibration's name stands in for a missing standard one.
  auto either = [&root](const char* standard, const char* interactive) {
    const yaml::Node node = root[standard];
    if (node.Exists()) return node;
    const yaml::Node other = root[interactive];
    return other.Exists() ? other : node;
  };
  Camera camera;
  const yaml::Node resolution = root["cameraResolution"];
  if (!root["image_width"].Exists() && !root["image_height"].Exists() && resolution.Exists()) {
    if (resolution.Size() != 2) resolution.Fail("expected [width, height]");
    camera.width = ImageSide(resolution[0]);
    camera.height = ImageSide(resolution[1]);
    if (const std::string why = CheckImageSize(camera.width, camera.height); !why.empty()) {
      resolution.Fail(why);
    }
  } else {
    camera.width = ImageSide(root["image_width"]);
    camera.height = ImageSide(root["image_height"]);
    // And the area: a frame of 16384 x 16384 is 268 megapixels (800 MB in colour).
    if (const std::string why = CheckImageSize(camera.width, camera.height); !why.empty()) {
      yaml::Node{cv::FileNode(), path, "image_width x image_height"}.Fail(why);
    }
  }

  const yaml::Node k_node = either("camera_matrix", "cameraMatrix");
  const cv::Mat k = k_node.Matrix();
  CheckCameraMatrix(k_node, k);
  camera.fx = k.at<double>(0, 0);
  camera.fy = k.at<double>(1, 1);
  camera.cx = k.at<double>(0, 2);
  camera.cy = k.at<double>(1, 2);

  ReadDistortion(either("distortion_coefficients", "dist_coeffs"), &camera);
  return camera;
}

void SaveCamera(const Camera& camera, const std::string& path, const CalibrationRecord* record) {
  MIMIC_CHECK(camera.distortion_count == 0 || camera.distortion_count == 4 ||
              camera.distortion_count == 5 || camera.distortion_count == 8);
  yaml::Writer writer(path);
  cv::FileStorage& fs = writer.fs();
  // The record's fields in the places OpenCV's calibration sample puts them.
  if (record != nullptr) {
    if (!record->calibration_time.empty()) fs << "calibration_time" << record->calibration_time;
    fs << "nframes" << static_cast<int>(record->per_view_reprojection_errors.size());
  }
  fs << "image_width" << camera.width;
  fs << "image_height" << camera.height;
  if (record != nullptr) {
    fs << "board_width" << record->board_width;
    fs << "board_height" << record->board_height;
    fs << "square_size" << record->square_size;
  }
  const cv::Mat k =
      (cv::Mat_<double>(3, 3) << camera.fx, 0, camera.cx, 0, camera.fy, camera.cy, 0, 0, 1);
  fs << "camera_matrix" << k;
  // Omitted when there is none: LoadCamera reads that back as count 0, while
  // five zeros would come back as count 5.
  if (camera.distortion_count > 0) {
    cv::Mat d(camera.distortion_count, 1, CV_64F);
    for (int i = 0; i < camera.distortion_count; ++i) d.at<double>(i) = camera.distortion[i];
    fs << "distortion_coefficients" << d;
  }
  if (record != nullptr) {
    fs << "avg_reprojection_error" << record->avg_reprojection_error;
    if (!record->per_view_reprojection_errors.empty()) {
      fs << "per_view_reprojection_errors" << cv::Mat(record->per_view_reprojection_errors, true);
    }
    if (!record->views.empty()) {
      fs << "views"
         << "[";
      for (const std::string& view : record->views) fs << view;
      fs << "]";
    }
  }
  writer.Close();
}

}  // namespace mimic
