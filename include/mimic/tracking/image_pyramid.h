// The images the seed's steps 3 and 5 read: observation points take the
// first frame's intensity I_i and gradient g_i at every pyramid level (step
// 3), and the ML estimator compares each new frame coarse to fine (step 5).
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <vector>

#include "mimic/core/camera.h"

namespace mimic {

constexpr int kMaxPyramidLevels = 6;  // what the tracker's options allow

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

}  // namespace mimic
