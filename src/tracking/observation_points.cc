#include "mimic/tracking/observation_points.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "core/text_format.h"
#include "mimic/core/check.h"
#include "mimic/model/render.h"

namespace mimic {

bool ObservationOptions::IsValid(std::string* why) const {
  std::string problem;
  if (!(min_gradient >= 0)) {
    problem = "min_gradient must be >= 0 grey levels per pixel, got " + FormatNumber(min_gradient);
  } else if (!(max_points_per_link > 0)) {
    problem = "max_points_per_link must be positive, got " + std::to_string(max_points_per_link);
  } else if (!(cell_size >= 1)) {
    problem = "cell_size must be at least 1 pixel, got " + std::to_string(cell_size);
  } else if (!(silhouette_margin >= 0)) {
    problem = "silhouette_margin must be >= 0 pixels, got " + std::to_string(silhouette_margin);
  } else if (!(min_view_cosine >= 0 && min_view_cosine < 1)) {
    problem = "min_view_cosine must be in [0, 1), got " + FormatNumber(min_view_cosine);
  }
  if (why) *why = problem;
  return problem.empty();
}

Eigen::Vector3d LightingBasis(const Eigen::Vector3d& point, const Eigen::Vector3d& normal) {
  return {normal.x(), normal.y(), -normal.dot(point.normalized())};
}

bool IsVisibleAt(const VisibilityView& view, int u, int v, int link, const Eigen::Vector3d& point,
                 const Eigen::Vector3d& normal, const VisibilityTest& test) {
  if (view.link_id.at<int>(v, u) != link) return false;
  if (std::fabs(view.depth.at<float>(v, u) - point.z()) > test.depth_tolerance) return false;
  const int m = test.silhouette_margin;
  if (m > 0) {
    auto shows_link = [&](int x, int y) {
      if (x < 0 || y < 0 || x >= view.link_id.cols || y >= view.link_id.rows) {
        return !test.image_edge_is_outline;
      }
      return view.link_id.at<int>(y, x) == link;
    };
    if (!shows_link(u, v - m) || !shows_link(u, v + m) || !shows_link(u - m, v) ||
        !shows_link(u + m, v)) {
      return false;
    }
  }
  if (-normal.dot(point.normalized()) < test.min_view_cosine) return false;
  return true;
}

bool IsVisible(const VisibilityView& view, const Camera& camera, int link,
               const Eigen::Vector3d& point, const Eigen::Vector3d& normal,
               const VisibilityTest& test) {
  if (point.z() <= 0) return false;
  const Eigen::Vector2d px = camera.Project(point);
  const int u = static_cast<int>(std::lround(px.x())), v = static_cast<int>(std::lround(px.y()));
  const int edge = test.image_edge_is_outline ? test.silhouette_margin : 0;
  if (u < edge || v < edge || u >= camera.width - edge || v >= camera.height - edge) return false;
  return IsVisibleAt(view, u, v, link, point, normal, test);
}

namespace {

// The mesh's vertex normals interpolated at POINT (barycentric in the
// triangle TRI), as a renderer shades a smooth surface: a facet's normal is
// off by up to half the angle between facets, which the shading of a turning
// link (Illumination's light) would see. FACE when the interpolation is degenerate.
Eigen::Vector3d SmoothNormal(const TriangleMesh& mesh, const Eigen::Vector3i& tri,
                             const Eigen::Vector3d& point, const Eigen::Vector3d& face) {
  const Eigen::Vector3d& a = mesh.vertices[tri[0]];
  const Eigen::Vector3d e1 = mesh.vertices[tri[1]] - a, e2 = mesh.vertices[tri[2]] - a;
  const Eigen::Vector3d d = point - a;
  const double d11 = e1.dot(e1), d12 = e1.dot(e2), d22 = e2.dot(e2);
  const double det = d11 * d22 - d12 * d12;
  if (!(det > 0)) return face;
  const double b1 = (d22 * e1.dot(d) - d12 * e2.dot(d)) / det;
  const double b2 = (d11 * e2.dot(d) - d12 * e1.dot(d)) / det;
  const Eigen::Vector3d n =
      (1 - b1 - b2) * mesh.normals[tri[0]] + b1 * mesh.normals[tri[1]] + b2 * mesh.normals[tri[2]];
  if (!(n.norm() > 1e-9) || n.dot(face) <= 0) return face;
  return n.normalized();
}

}  // namespace

std::vector<ObservationPoint> SelectObservationPoints(const Model& model, const ModelPose& pose,
                                                      const ImagePyramid& first,
                                                      const ObservationOptions& options) {
  MIMIC_CHECK(options.IsValid());
  const Camera& camera = first.camera(0);
  VisibilityView view;
  cv::Mat triangle_id;
  Renderer(camera, kVisibilityRendering)
      .RenderDepth(model, pose, &view.depth, &view.link_id, &triangle_id);
  // The tracker's test (IsVisible), with the two differences it documents:
  // the point is on the rendered surface by construction, and a link may run
  // off the image's edge.
  VisibilityTest visible;
  visible.silhouette_margin = options.silhouette_margin;
  visible.min_view_cosine = options.min_view_cosine;
  visible.depth_tolerance = 0;
  visible.image_edge_is_outline = false;

  struct Candidate {
    double strength;
    int x, y;
  };
  std::vector<ObservationPoint> points;
  const auto reference = std::make_shared<const ReferenceFrame>(ReferenceFrame{first, pose, {}});
  const int m = options.silhouette_margin;
  for (size_t l = 0; l < model.links.size(); ++l) {
    // Where to look: the interior of the link, every pixel within the margin
    // showing it, so that no sample mixes it with the background or another
    // link. Stricter than IsVisible's four pixels, which it implies.
    cv::Mat mask = (view.link_id == int(l));
    if (m > 0)
      cv::erode(mask, mask, cv::getStructuringElement(cv::MORPH_RECT, {2 * m + 1, 2 * m + 1}));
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
      const Eigen::Vector3d in_cam =
          camera.Unproject(Eigen::Vector2d(c.x, c.y), view.depth.at<float>(c.y, c.x));
      const int t = triangle_id.at<int>(c.y, c.x);
      if (t < 0) continue;
      const Eigen::Vector3i& tri = mesh.triangles[t];
      Eigen::Vector3d normal = (mesh.vertices[tri[1]] - mesh.vertices[tri[0]])
                                   .cross(mesh.vertices[tri[2]] - mesh.vertices[tri[0]]);
      if (normal.norm() < 1e-15) continue;
      normal.normalize();
      const Eigen::Vector3d in_link = link_from_cam * in_cam;
      if (mesh.HasNormals()) normal = SmoothNormal(mesh, tri, in_link, normal);
      const Eigen::Vector3d normal_in_cam = pose.cam_from_link[l].rotation * normal;
      if (!IsVisibleAt(view, c.x, c.y, int(l), in_cam, normal_in_cam, visible)) continue;

      ObservationPoint p;
      p.link = static_cast<int>(l);
      p.point_in_link = in_link;
      p.normal_in_link = normal;
      p.reference_lighting = LightingBasis(in_cam, normal_in_cam);
      p.reference = reference;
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
