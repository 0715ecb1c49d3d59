#include "mimic/tracking/image_pyramid.h"

#include <algorithm>
#include <opencv2/imgproc.hpp>

#include "mimic/core/check.h"

namespace mimic {

ImagePyramid::ImagePyramid(const cv::Mat& grey, const Camera& camera, int levels,
                           bool with_gradients, double smoothing_sigma) {
  MIMIC_CHECK(levels >= 1);
  cv::Mat level;
  grey.convertTo(level, CV_32F);
  if (smoothing_sigma > 0) cv::GaussianBlur(level, level, cv::Size(), smoothing_sigma);
  Camera c = camera;
  for (int l = 0; l < levels; ++l) {
    if (l > 0) {
      cv::Mat down;
      cv::pyrDown(level, down);
      level = down;
      // pyrDown's output pixel x sits at input 2x: halve, no half-pixel shift.
      c.fx *= 0.5;
      c.fy *= 0.5;
      c.cx *= 0.5;
      c.cy *= 0.5;
      c.width = level.cols;
      c.height = level.rows;
    }
    cv::Mat gx, gy;
    if (with_gradients) {
      cv::Sobel(level, gx, CV_32F, 1, 0, 3, 1.0 / 8);
      cv::Sobel(level, gy, CV_32F, 0, 1, 3, 1.0 / 8);
    }
    images_.push_back(level);
    gradient_x_.push_back(gx);
    gradient_y_.push_back(gy);
    cameras_.push_back(c);
  }
}

float SampleBilinear(const cv::Mat& image, const Eigen::Vector2d& pixel) {
  const double x = std::clamp(pixel.x(), 0.0, image.cols - 1.0);
  const double y = std::clamp(pixel.y(), 0.0, image.rows - 1.0);
  const int x0 = std::min(static_cast<int>(x), image.cols - 2 < 0 ? 0 : image.cols - 2);
  const int y0 = std::min(static_cast<int>(y), image.rows - 2 < 0 ? 0 : image.rows - 2);
  const int x1 = std::min(x0 + 1, image.cols - 1), y1 = std::min(y0 + 1, image.rows - 1);
  const float fx = float(x - x0), fy = float(y - y0);
  const float* r0 = image.ptr<float>(y0);
  const float* r1 = image.ptr<float>(y1);
  return (r0[x0] * (1 - fx) + r0[x1] * fx) * (1 - fy) + (r1[x0] * (1 - fx) + r1[x1] * fx) * fy;
}

}  // namespace mimic
