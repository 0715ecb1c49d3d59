#include "mimic/observation_points.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "mimic/render.h"

namespace mimic {

ImagePyramid::ImagePyramid(const cv::Mat& grey, const Camera& camera, int levels,
                           bool with_gradients, double smoothing_sigma) {
  assert(levels >= 1);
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

std::vector<ObservationPoint> SelectObservationPoints(const Model& model, const ModelPose& pose,
                                                      const ImagePyramid& first,
                                                      const ObservationOptions& options) {
  assert(options.IsValid());
  const Camera& camera = first.camera(0);
  cv::Mat depth, link_id, triangle_id;
  Renderer(camera, RenderOptions{1, 0.01}).RenderDepth(model, pose, &depth, &link_id, &triangle_id);

  struct Candidate {
    double strength;
    int x, y;
  };
  std::vector<ObservationPoint> points;
  const int m = options.silhouette_margin;
  for (size_t l = 0; l < model.links.size(); ++l) {
    // Interior of the link: every pixel within the margin shows this link,
    // so no sample mixes it with the background or another link.
    cv::Mat mask = (link_id == int(l));
    if (m > 0) cv::erode(mask, mask, cv::getStructuringElement(cv::MORPH_RECT, {2 * m + 1, 2 * m + 1}));
    const Rigid3d link_from_cam = pose.cam_from_link[l].Inverse();
    const TriangleMesh& mesh = model.links[l].mesh;

    // The strongest gradient of each cell.
    const int cell = options.cell_size;
    std::vector<Candidate> candidates;
    for (int cy = 0; cy < camera.height; cy += cell) {
      for (int cx = 0; cx < camera.width; cx += cell) {
        Candidate best{-1, 0, 0};
        for (int y = cy; y < std::min(cy + cell, camera.height); ++y) {
          for (int x = cx; x < std::min(cx + cell, camera.width); ++x) {
            if (!mask.at<uchar>(y, x)) continue;
            const double g = std::hypot(first.gradient_x(0).at<float>(y, x),
                                        first.gradient_y(0).at<float>(y, x));
            if (g >= options.min_gradient && g > best.strength) best = {g, x, y};
          }
        }
        if (best.strength >= 0) candidates.push_back(best);
      }
    }
    std::sort(candidates.begin(), candidates.end(),
              [](const Candidate& a, const Candidate& b) { return a.strength > b.strength; });

    int kept = 0;
    for (const Candidate& c : candidates) {
      if (kept >= options.max_points_per_link) break;
      const Eigen::Vector3d in_cam = camera.Unproject(Eigen::Vector2d(c.x, c.y), depth.at<float>(c.y, c.x));
      const int t = triangle_id.at<int>(c.y, c.x);
      if (t < 0) continue;
      const Eigen::Vector3i& tri = mesh.triangles[t];
      Eigen::Vector3d normal = (mesh.vertices[tri[1]] - mesh.vertices[tri[0]])
                                   .cross(mesh.vertices[tri[2]] - mesh.vertices[tri[0]]);
      if (normal.norm() < 1e-15) continue;
      normal.normalize();
      const Eigen::Vector3d normal_in_cam = pose.cam_from_link[l].rotation * normal;
      if (-normal_in_cam.dot(in_cam.normalized()) < options.min_view_cosine) continue;

      ObservationPoint p;
      p.link = static_cast<int>(l);
      p.point_in_link = link_from_cam * in_cam;
      p.normal_in_link = normal;
      for (int level = 0; level < first.levels(); ++level) {
        const Eigen::Vector2d px = first.camera(level).Project(in_cam);
        p.intensity.push_back(SampleBilinear(first.image(level), px));
        p.gradient.emplace_back(SampleBilinear(first.gradient_x(level), px),
                                SampleBilinear(first.gradient_y(level), px));
      }
      points.push_back(std::move(p));
      ++kept;
    }
  }
  return points;
}

}  // namespace mimic
