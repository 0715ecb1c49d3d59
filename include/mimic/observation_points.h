// The seed's step 3: observation points. Points on the model's surface that
// carry the first image's intensity and its linear intensity gradient
// (Sobel), at every level of an image pyramid. Only points with a high
// gradient are kept, only where the surface is visible in the first frame,
// and not on a silhouette, whose pixels mix the body with the background.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <vector>

#include "mimic/camera.h"
#include "mimic/model.h"

namespace mimic {

// A grey image at several resolutions, each with its camera. Level 0 is
// the image; level l+1 is cv::pyrDown of level l (so a level-(l+1) pixel
// centre x is the level-l position 2x). Intensities are float grey levels;
// gradients are Sobel / 8, in grey levels per pixel of their level.
class ImagePyramid {
 public:
  ImagePyramid() = default;
  // Gradients are only computed when asked for: the tracker needs them on
  // the first frame (the points' g_i), not on the frames it compares.
  // `smoothing_sigma` (pixels, 0 = none) blurs level 0 first: it removes
  // the aliasing that makes a fine texture look different at every sub-pixel
  // position, which the frame difference would otherwise read as motion.
  ImagePyramid(const cv::Mat& grey, const Camera& camera, int levels, bool with_gradients = true,
               double smoothing_sigma = 0);

  int levels() const { return static_cast<int>(images_.size()); }
  const cv::Mat& image(int level) const { return images_[level]; }
  const cv::Mat& gradient_x(int level) const { return gradient_x_[level]; }
  const cv::Mat& gradient_y(int level) const { return gradient_y_[level]; }
  const Camera& camera(int level) const { return cameras_[level]; }

 private:
  std::vector<cv::Mat> images_;  // CV_32F
  std::vector<cv::Mat> gradient_x_, gradient_y_;
  std::vector<Camera> cameras_;
};

// Bilinear sample of a CV_32F image at a pixel position (OpenCV centres),
// clamped at the border.
float SampleBilinear(const cv::Mat& image, const Eigen::Vector2d& pixel);

struct ObservationPoint {
  int link = 0;
  Eigen::Vector3d point_in_link = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal_in_link = Eigen::Vector3d::Zero();  // outward, unit
  // Per pyramid level: the first frame's intensity at the point's projection
  // (I_i) and its gradient (g_i).
  std::vector<float> intensity;
  std::vector<Eigen::Vector2d> gradient;
};

struct ObservationOptions {
  double min_gradient = 5.0;      // |g| in grey levels per pixel at level 0
  int max_points_per_link = 2000;  // the strongest gradients, at most one per cell
  int cell_size = 2;              // pixels
  int silhouette_margin = 2;      // pixels kept away from any link's outline
  double min_view_cosine = 0.25;  // surface must face the camera at least this much
  bool IsValid() const {
    return min_gradient >= 0 && max_points_per_link > 0 && cell_size >= 1 &&
           silhouette_margin >= 0 && min_view_cosine >= 0 && min_view_cosine < 1;
  }
};

// Selects the points on the first frame (the pose the initialisation found).
std::vector<ObservationPoint> SelectObservationPoints(const Model& model, const ModelPose& pose,
                                                      const ImagePyramid& first,
                                                      const ObservationOptions& options);

}  // namespace mimic
