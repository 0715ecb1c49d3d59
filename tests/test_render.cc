#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <random>
#include <string>

#include "mimic/core/check.h"
#include "mimic/core/error.h"
#include "mimic/model/mesh.h"
#include "mimic/model/render.h"
#include "mimic/synthetic/synthetic.h"

namespace mimic {
namespace {

Camera TestCamera(int width = 320, int height = 240, double f = 300) {
  Camera c;
  c.width = width;
  c.height = height;
  c.fx = c.fy = f;
  c.cx = (width - 1) / 2.0;
  c.cy = (height - 1) / 2.0;
  return c;
}

Model SingleLink(const TriangleMesh& mesh) {
  Model model;
  Link link;
  link.name = "plate";
  link.joint = "j";
  link.length = 1;
  link.mesh = mesh;
  model.links.push_back(link);
  return model;
}

// A square plate of side 2h in the link's z = 0 plane, its UVs linear in x, y.
TriangleMesh Plate(double h, double u0, double u1, double v0, double v1) {
  TriangleMesh m;
  m.vertices = {{-h, -h, 0}, {h, -h, 0}, {h, h, 0}, {-h, h, 0}};
  m.uvs = {{u0, v0}, {u1, v0}, {u1, v1}, {u0, v1}};
  m.normals.assign(4, Eigen::Vector3d(0, 0, -1));
  m.triangles = {{0, 1, 2}, {0, 2, 3}};
  return m;
}

// Reference bilinear lookup with the renderer's addressing (u wraps, v
// clamps, texel centres at (i + 0.5) / size), written independently.
double ReferenceTexel(const cv::Mat& texture, double u, double v) {
  const double x = (u - std::floor(u)) * texture.cols - 0.5;
  const double y =
      std::clamp(std::clamp(v, 0.0, 1.0) * texture.rows - 0.5, 0.0, texture.rows - 1.0);
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  const double fx = x - x0, fy = y - y0;
  auto at = [&](int xi, int yi) {
    xi = (xi % texture.cols + texture.cols) % texture.cols;
    yi = std::min(yi, texture.rows - 1);
    return double(texture.at<uchar>(yi, xi));
  };
  return (at(x0, y0) * (1 - fx) + at(x0 + 1, y0) * fx) * (1 - fy) +
         (at(x0, y0 + 1) * (1 - fx) + at(x0 + 1, y0 + 1) * fx) * fy;
}

// ---------------------------------------------------------------------------
// The renderer as it was before its rasteriser was made fast (src/model/
// render.cc at 0b7e1e7, copied verbatim but for the names): the reference
// the fast one must reproduce bit for bit, in every output of Render and
// RenderDepth.
namespace reference {

// (camera_ and options_ are parameters named as the members were, so that
// the bodies are unchanged.)

// Per-sample results of rasterisation: nearest surface depth, which link,
// its (perspective-correct) texture coordinates and, when shading, the
// Lambert factor that multiplies its colour.
struct SampleBuffers {
  int width = 0;
  int height = 0;
  std::vector<float> depth;
  std::vector<int> link;
  std::vector<float> u, v;
  std::vector<int> triangle;  // index into the link's mesh, when asked for
  std::vector<float> shade;   // Lambert factor, when shading

  // Clears for a new image; reuses the memory so that rendering a sequence
  // does not fault in tens of megabytes per frame.
  void Reset(int w, int h, bool with_uv, bool with_triangle = false, bool with_shade = false) {
    width = w;
    height = h;
    depth.assign(size_t(w) * h, std::numeric_limits<float>::infinity());
    link.assign(size_t(w) * h, -1);
    u.resize(with_uv ? depth.size() : 0);
    v.resize(with_uv ? depth.size() : 0);
    triangle.resize(with_triangle ? depth.size() : 0);
    shade.resize(with_shade ? depth.size() : 0);
  }
};

// One set of buffers per thread: renderers can be used from several threads.
SampleBuffers& ThreadBuffers() {
  static SampleBuffers buffers;
  return buffers;
}

// Fill rule for samples exactly on an edge, so that two triangles sharing an
// edge never both claim a sample: a top or left edge owns it (y down).
bool OwnsEdgeSamples(double dx, double dy) { return dy < 0 || (dy == 0 && dx > 0); }

// Fills the buffers' planes that are not empty; the Lambert factor (with
// `ambient`) only when they have a shade plane.
void RasteriseLink(const Camera& camera, const TriangleMesh& mesh, const Rigid3d& cam_from_link,
                   int link_index, double near_plane, double ambient, SampleBuffers* buffers) {
  const size_t n = mesh.vertices.size();
  const bool with_uv = !buffers->u.empty() && mesh.HasUvs();
  const bool with_triangle = !buffers->triangle.empty();
  const bool with_shade = !buffers->shade.empty();
  const bool vertex_normals = with_shade && mesh.HasNormals();
  std::vector<Eigen::Vector2d> pixel(n);
  std::vector<double> depth(n);
  // Camera-frame points and normals, only when shading.
  std::vector<Eigen::Vector3d> point(with_shade ? n : 0);
  std::vector<Eigen::Vector3d> normal(vertex_normals ? n : 0);
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d p = cam_from_link * mesh.vertices[i];
    depth[i] = p.z();
    if (p.z() >= near_plane) pixel[i] = camera.Project(p);
    if (with_shade) point[i] = p;
    if (vertex_normals) normal[i] = cam_from_link.rotation * mesh.normals[i];
  }
  const int w = buffers->width;
  const int h = buffers->height;

  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    const Eigen::Vector3i& tri = mesh.triangles[t];
    int i0 = tri[0], i1 = tri[1], i2 = tri[2];
    if (depth[i0] < near_plane || depth[i1] < near_plane || depth[i2] < near_plane) continue;
    // Without vertex normals, the face's: counter-clockwise seen from outside,
    // so taken before the winding is swapped to the image's.
    const Eigen::Vector3d face_normal =
        with_shade && !vertex_normals
            ? Eigen::Vector3d((point[i1] - point[i0]).cross(point[i2] - point[i0]))
            : Eigen::Vector3d::Zero();
    Eigen::Vector2d p0 = pixel[i0], p1 = pixel[i1], p2 = pixel[i2];
    double area = (p1.x() - p0.x()) * (p2.y() - p0.y()) - (p1.y() - p0.y()) * (p2.x() - p0.x());
    if (!(std::fabs(area) > 1e-12)) continue;  // degenerate, or NaN from a bad pose
    if (area < 0) {
      std::swap(i1, i2);
      std::swap(p1, p2);
      area = -area;
    }
    const int x_min = std::max(0, static_cast<int>(std::ceil(std::min({p0.x(), p1.x(), p2.x()}))));
    const int x_max =
        std::min(w - 1, static_cast<int>(std::floor(std::max({p0.x(), p1.x(), p2.x()}))));
    const int y_min = std::max(0, static_cast<int>(std::ceil(std::min({p0.y(), p1.y(), p2.y()}))));
    const int y_max =
        std::min(h - 1, static_cast<int>(std::floor(std::max({p0.y(), p1.y(), p2.y()}))));
    if (x_min > x_max || y_min > y_max) continue;

    // Edge k is opposite vertex k; its function is positive inside.
    const Eigen::Vector2d a[3] = {p1, p2, p0};
    const Eigen::Vector2d b[3] = {p2, p0, p1};
    bool owns[3];
    for (int k = 0; k < 3; ++k) owns[k] = OwnsEdgeSamples(b[k].x() - a[k].x(), b[k].y() - a[k].y());
    const double inv_z[3] = {1.0 / depth[i0], 1.0 / depth[i1], 1.0 / depth[i2]};
    Eigen::Vector2d uv[3] = {Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero(),
                             Eigen::Vector2d::Zero()};
    if (with_uv) {
      uv[0] = mesh.uvs[i0];
      uv[1] = mesh.uvs[i1];
      uv[2] = mesh.uvs[i2];
    }
    Eigen::Vector3d pt[3] = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(),
                             Eigen::Vector3d::Zero()};
    Eigen::Vector3d nm[3] = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(),
                             Eigen::Vector3d::Zero()};
    if (with_shade) {
      pt[0] = point[i0];
      pt[1] = point[i1];
      pt[2] = point[i2];
      if (vertex_normals) {
        nm[0] = normal[i0];
        nm[1] = normal[i1];
        nm[2] = normal[i2];
      } else {
        nm[0] = nm[1] = nm[2] = face_normal;
      }
    }

    for (int y = y_min; y <= y_max; ++y) {
      for (int x = x_min; x <= x_max; ++x) {
        double e[3];
        bool inside = true;
        for (int k = 0; k < 3; ++k) {
          e[k] = (b[k].x() - a[k].x()) * (y - a[k].y()) - (b[k].y() - a[k].y()) * (x - a[k].x());
          if (e[k] < 0 || (e[k] == 0 && !owns[k])) {
            inside = false;
            break;
          }
        }
        if (!inside) continue;
        // Screen-space barycentrics; 1/z is affine in the image, so the
        // perspective-correct weights are b_k / z_k renormalised.
        const double w0 = e[0] / area * inv_z[0];
        const double w1 = e[1] / area * inv_z[1];
        const double w2 = e[2] / area * inv_z[2];
        const double z = 1.0 / (w0 + w1 + w2);
        const size_t index = size_t(y) * w + x;
        if (!(z < buffers->depth[index])) continue;
        buffers->depth[index] = static_cast<float>(z);
        buffers->link[index] = link_index;
        if (with_triangle) buffers->triangle[index] = static_cast<int>(t);
        if (with_uv) {
          const Eigen::Vector2d t = (w0 * uv[0] + w1 * uv[1] + w2 * uv[2]) * z;
          buffers->u[index] = static_cast<float>(t.x());
          buffers->v[index] = static_cast<float>(t.y());
        }
        if (with_shade) {
          // The perspective-correct point and normal are these sums times z;
          // that positive factor cancels in the normalised dot product.
          const Eigen::Vector3d q = w0 * pt[0] + w1 * pt[1] + w2 * pt[2];
          const Eigen::Vector3d m = w0 * nm[0] + w1 * nm[1] + w2 * nm[2];
          const double norms = std::sqrt(q.squaredNorm() * m.squaredNorm());
          const double cosine = norms > 0 ? -q.dot(m) / norms : 0.0;
          buffers->shade[index] =
              static_cast<float>(ambient + (1 - ambient) * std::max(0.0, cosine));
        }
      }
    }
  }
}

void Rasterise(const Camera& camera, const Model& model, const ModelPose& pose, double near_plane,
               double ambient, SampleBuffers* buffers) {
  MIMIC_CHECK(pose.cam_from_link.size() == model.links.size());
  for (size_t l = 0; l < model.links.size(); ++l) {
    RasteriseLink(camera, model.links[l].mesh, pose.cam_from_link[l], static_cast<int>(l),
                  near_plane, ambient, buffers);
  }
}

cv::Mat ToFloatBgr(const cv::Mat& image) {
  if (image.type() == CV_32FC3) return image;  // already converted by the caller
  cv::Mat bgr;
  if (image.channels() == 1) {
    cv::Mat grey;
    image.convertTo(grey, CV_32F);
    cv::Mat planes[] = {grey, grey, grey};
    cv::merge(planes, 3, bgr);
  } else {
    MIMIC_CHECK(image.channels() == 3);
    image.convertTo(bgr, CV_32FC3);
  }
  return bgr;
}

// Bilinear texture lookup; u wraps around the limb, v is clamped.
cv::Vec3f SampleTexture(const cv::Mat& texture, float u, float v) {
  const int tw = texture.cols;
  const int th = texture.rows;
  float x = (u - std::floor(u)) * tw - 0.5f;
  float y = std::clamp(v, 0.f, 1.f) * th - 0.5f;
  y = std::clamp(y, 0.f, float(th - 1));
  const int x0 = static_cast<int>(std::floor(x));
  const int y0 = std::min(static_cast<int>(y), th - 1);
  const float fx = x - x0;
  const float fy = y - y0;
  const int xa = (x0 % tw + tw) % tw;
  const int xb = (xa + 1) % tw;
  const int y1 = std::min(y0 + 1, th - 1);
  const cv::Vec3f* r0 = texture.ptr<cv::Vec3f>(y0);
  const cv::Vec3f* r1 = texture.ptr<cv::Vec3f>(y1);
  return (r0[xa] * (1 - fx) + r0[xb] * fx) * (1 - fy) + (r1[xa] * (1 - fx) + r1[xb] * fx) * fy;
}

RenderOutput ReferenceRender(const Camera& camera_, const RenderOptions& options_, const Model& model,
                             const ModelPose& pose, const std::vector<LinkAppearance>& appearance,
                             const cv::Mat& background = cv::Mat()) {
  MIMIC_CHECK(appearance.size() == model.links.size());
  const int s = options_.supersampling;
  const int width = camera_.width;
  const int height = camera_.height;
  SampleBuffers& samples = ThreadBuffers();
  const bool shaded = options_.lambert_shading;
  samples.Reset(width * s, height * s, /*with_uv=*/true, /*with_triangle=*/false, shaded);
  Rasterise(camera_.Scaled(s), model, pose, options_.near_plane, options_.ambient, &samples);

  std::vector<cv::Mat> textures(model.links.size());
  std::vector<cv::Vec3f> colors(model.links.size());
  for (size_t l = 0; l < model.links.size(); ++l) {
    if (!appearance[l].texture.empty() && model.links[l].mesh.HasUvs()) {
      textures[l] = ToFloatBgr(appearance[l].texture);
    }
    const cv::Scalar& c = appearance[l].color;
    colors[l] = cv::Vec3f(float(c[0]), float(c[1]), float(c[2]));
  }
  cv::Mat back;
  if (!background.empty()) {
    cv::Mat resized;
    if (background.cols == width && background.rows == height) {
      resized = background;
    } else {
      cv::resize(background, resized, cv::Size(width, height), 0, 0, cv::INTER_AREA);
    }
    back = ToFloatBgr(resized);
  }

  RenderOutput out;
  out.image.create(height, width, CV_32FC3);
  out.depth.create(height, width, CV_32F);
  out.link_id.create(height, width, CV_32S);
  out.coverage.create(height, width, CV_32F);
  const float inv_samples = 1.f / float(s * s);
  const int centre = s / 2;
  for (int y = 0; y < height; ++y) {
    cv::Vec3f* image_row = out.image.ptr<cv::Vec3f>(y);
    for (int x = 0; x < width; ++x) {
      cv::Vec3f sum(0, 0, 0);
      int hits = 0;
      for (int j = 0; j < s; ++j) {
        const size_t row = size_t(y * s + j) * samples.width;
        for (int i = 0; i < s; ++i) {
          const size_t index = row + size_t(x * s + i);
          const int l = samples.link[index];
          if (l < 0) continue;
          ++hits;
          cv::Vec3f color = textures[l].empty()
                                ? colors[l]
                                : SampleTexture(textures[l], samples.u[index], samples.v[index]);
          if (shaded) color *= samples.shade[index];
          sum += color;
        }
      }
      // The background is taken as constant over a pixel: it is already at
      // the image's resolution.
      const cv::Vec3f bg = back.empty() ? cv::Vec3f(0, 0, 0) : back.at<cv::Vec3f>(y, x);
      image_row[x] = (sum + bg * float(s * s - hits)) * inv_samples;
      out.coverage.at<float>(y, x) = hits * inv_samples;
      const size_t c = size_t(y * s + centre) * samples.width + size_t(x * s + centre);
      const int l = samples.link[c];
      out.link_id.at<int>(y, x) = l;
      out.depth.at<float>(y, x) = l < 0 ? 0.f : samples.depth[c];
    }
  }
  return out;
}

void ReferenceRenderDepth(const Camera& camera_, const RenderOptions& options_, const Model& model,
                          const ModelPose& pose, cv::Mat* depth, cv::Mat* link_id,
                          cv::Mat* triangle_id = nullptr) {
  SampleBuffers& samples = ThreadBuffers();
  samples.Reset(camera_.width, camera_.height, /*with_uv=*/false, triangle_id != nullptr);
  Rasterise(camera_, model, pose, options_.near_plane, options_.ambient, &samples);
  depth->create(camera_.height, camera_.width, CV_32F);
  link_id->create(camera_.height, camera_.width, CV_32S);
  if (triangle_id) triangle_id->create(camera_.height, camera_.width, CV_32S);
  for (int y = 0; y < camera_.height; ++y) {
    float* depth_row = depth->ptr<float>(y);
    int* link_row = link_id->ptr<int>(y);
    for (int x = 0; x < camera_.width; ++x) {
      const size_t index = size_t(y) * camera_.width + x;
      const int l = samples.link[index];
      link_row[x] = l;
      depth_row[x] = l < 0 ? 0.f : samples.depth[index];
      if (triangle_id) triangle_id->at<int>(y, x) = l < 0 ? -1 : samples.triangle[index];
    }
  }
}

}  // namespace reference

TEST(Render, TexturedPlaneMatchesTheAnalyticImage) {
  const Camera camera = TestCamera();
  cv::Mat texture(64, 64, CV_8UC1);
  for (int y = 0; y < 64; ++y) {
    for (int x = 0; x < 64; ++x) {
      texture.at<uchar>(y, x) =
          cv::saturate_cast<uchar>(128 + 100 * std::sin(x * 0.4) * std::cos(y * 0.3));
    }
  }
  const double h = 0.2;
  const Model model = SingleLink(Plate(h, 0.1, 0.9, 0.05, 0.95));
  // Tilted 35 degrees about y and 20 about x, so perspective matters.
  const Rigid3d cam_from_plate =
      Rigid3d::FromVectors(Eigen::Vector3d(0.35, 0.6, 0.1), Eigen::Vector3d(0.02, -0.01, 0.8));
  ModelPose pose{{cam_from_plate}};
  Renderer renderer(camera, RenderOptions{1, 0.01});
  LinkAppearance look;
  look.texture = texture;
  const RenderOutput out = renderer.Render(model, pose, {look});

  const Eigen::Vector3d normal = cam_from_plate.rotation.col(2);
  const Eigen::Vector3d origin = cam_from_plate.translation;
  int compared = 0;
  double worst = 0, worst_depth = 0;
  for (int y = 0; y < camera.height; ++y) {
    for (int x = 0; x < camera.width; ++x) {
      const Eigen::Vector3d ray((x - camera.cx) / camera.fx, (y - camera.cy) / camera.fy, 1);
      const double t = normal.dot(origin) / normal.dot(ray);
      const Eigen::Vector3d p = cam_from_plate.Inverse() * (t * ray);
      // Only pixels well inside the plate: edges are a coverage question.
      if (std::fabs(p.x()) > h * 0.97 || std::fabs(p.y()) > h * 0.97) {
        if (std::fabs(p.x()) > h * 1.03 || std::fabs(p.y()) > h * 1.03) {
          EXPECT_EQ(out.link_id.at<int>(y, x), -1);
        }
        continue;
      }
      const double u = 0.1 + (p.x() + h) / (2 * h) * 0.8;
      const double v = 0.05 + (p.y() + h) / (2 * h) * 0.9;
      const double expected = ReferenceTexel(texture, u, v);
      ASSERT_EQ(out.link_id.at<int>(y, x), 0);
      worst = std::max(worst, std::fabs(out.image.at<cv::Vec3f>(y, x)[1] - expected));
      worst_depth = std::max(worst_depth, std::fabs(out.depth.at<float>(y, x) - t));
      ++compared;
    }
  }
  EXPECT_GT(compared, 5000);
  EXPECT_LT(worst, 0.02) << "grey levels";
  EXPECT_LT(worst_depth, 1e-5) << "metres";
}

TEST(Render, TriangleCoverageMatchesItsAnalyticArea) {
  const Camera camera = TestCamera(400, 300, 350);
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> coord(-0.25, 0.25);
  for (int trial = 0; trial < 10; ++trial) {
    TriangleMesh m;
    for (int i = 0; i < 3; ++i) m.vertices.push_back({coord(rng), coord(rng), 0});
    m.triangles = {{0, 1, 2}};
    const Model model = SingleLink(m);
    const ModelPose pose{{Rigid3d(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 1))}};
    LinkAppearance white;
    white.color = cv::Scalar(255, 255, 255);
    const RenderOutput out = Renderer(camera, RenderOptions{5, 0.01}).Render(model, pose, {white});

    Eigen::Vector2d p[3];
    for (int i = 0; i < 3; ++i)
      p[i] = camera.Project(Eigen::Vector3d(m.vertices[i] + Eigen::Vector3d(0, 0, 1)));
    const double area = 0.5 * std::fabs((p[1] - p[0]).x() * (p[2] - p[0]).y() -
                                        (p[1] - p[0]).y() * (p[2] - p[0]).x());
    if (area < 2000) continue;  // small triangles: the sampling grid dominates
    cv::Mat channels[3];
    cv::split(out.image, channels);
    const double rendered = cv::sum(channels[0])[0] / 255.0;
    EXPECT_NEAR(rendered / area, 1.0, 0.005) << "trial " << trial << " area " << area;
    EXPECT_NEAR(cv::sum(out.coverage)[0], rendered, 1e-2);
  }
}

TEST(Render, SharedEdgesAreNeitherCountedTwiceNorLeftOpen) {
  // The plate's two triangles share a diagonal: full coverage, no seam.
  const Camera camera = TestCamera();
  const Model model = SingleLink(Plate(0.1, 0, 1, 0, 1));
  const ModelPose pose{{Rigid3d(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 1))}};
  LinkAppearance white;
  white.color = cv::Scalar(255, 255, 255);
  const RenderOutput out = Renderer(camera, RenderOptions{4, 0.01}).Render(model, pose, {white});
  // Square of side 2 * 0.1 * 300 = 60 px.
  EXPECT_NEAR(cv::sum(out.coverage)[0], 3600.0, 1.0);
  for (int i = 0; i < 40; ++i) EXPECT_FLOAT_EQ(out.coverage.at<float>(100 + i, 140 + i), 1.f);
}

TEST(Render, EdgesAreAntiAliased) {
  const Camera camera = TestCamera();
  const Model model = SingleLink(Plate(0.1, 0, 1, 0, 1));
  const ModelPose pose{
      {Rigid3d::FromVectors(Eigen::Vector3d(0, 0, 0.3), Eigen::Vector3d(0, 0, 1))}};
  LinkAppearance white;
  white.color = cv::Scalar(255, 255, 255);
  const RenderOutput out = Renderer(camera, RenderOptions{3, 0.01}).Render(model, pose, {white});
  int partial = 0;
  for (int y = 0; y < out.coverage.rows; ++y) {
    for (int x = 0; x < out.coverage.cols; ++x) {
      const float c = out.coverage.at<float>(y, x);
      if (c > 0.05f && c < 0.95f) ++partial;
    }
  }
  // A rotated square's outline is about 4 * 60 px long.
  EXPECT_GT(partial, 150);
}

TEST(Render, NearerLinkWinsAndDepthOnlyRenderAgrees) {
  const Camera camera = TestCamera();
  Model model = SingleLink(Plate(0.1, 0, 1, 0, 1));
  model.links.push_back(model.links[0]);
  model.links[1].name = "front";
  model.links[1].parent = 0;
  const ModelPose pose{{Rigid3d(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 1.0)),
                        Rigid3d(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.05, 0, 0.9))}};
  Renderer renderer(camera, RenderOptions{1, 0.01});
  const RenderOutput out = renderer.Render(model, pose, {LinkAppearance{}, LinkAppearance{}});
  const int cy = camera.height / 2;
  EXPECT_EQ(out.link_id.at<int>(cy, 160), 1);
  EXPECT_NEAR(out.depth.at<float>(cy, 160), 0.9, 1e-6);
  EXPECT_EQ(out.link_id.at<int>(cy, 140), 0);  // left of the front plate
  EXPECT_NEAR(out.depth.at<float>(cy, 140), 1.0, 1e-6);
  EXPECT_EQ(out.link_id.at<int>(cy, 10), -1);
  EXPECT_EQ(out.depth.at<float>(cy, 10), 0.f);
  cv::Mat depth, ids;
  renderer.RenderDepth(model, pose, &depth, &ids);
  EXPECT_EQ(cv::norm(ids, out.link_id, cv::NORM_INF), 0);
  EXPECT_LT(cv::norm(depth, out.depth, cv::NORM_INF), 1e-6);
}

TEST(Render, BackgroundShowsWhereNoLinkIs) {
  const Camera camera = TestCamera();
  const Model model = SingleLink(Plate(0.05, 0, 1, 0, 1));
  const ModelPose pose{{Rigid3d(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 1))}};
  cv::Mat background(camera.height, camera.width, CV_8UC3, cv::Scalar(10, 20, 30));
  const RenderOutput out = Renderer(camera).Render(model, pose, {LinkAppearance{}}, background);
  EXPECT_EQ(out.image.at<cv::Vec3f>(5, 5), cv::Vec3f(10, 20, 30));
  EXPECT_EQ(out.image.at<cv::Vec3f>(camera.height / 2, camera.width / 2), cv::Vec3f(128, 128, 128));
}

TEST(Render, GeometryBehindTheCameraIsNotDrawn) {
  const Camera camera = TestCamera();
  const Model model = SingleLink(Plate(0.5, 0, 1, 0, 1));
  const ModelPose pose{{Rigid3d(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, -1))}};
  const RenderOutput out = Renderer(camera).Render(model, pose, {LinkAppearance{}});
  EXPECT_EQ(cv::countNonZero(out.coverage), 0);
}

TEST(RenderOptions, AnOutOfRangeOptionIsNamed) {
  std::string why;
  EXPECT_TRUE(RenderOptions{}.IsValid(&why));
  EXPECT_EQ(why, "");
  EXPECT_FALSE((RenderOptions{0, 0.01}.IsValid(&why)));
  EXPECT_EQ(why, "supersampling must be in [1, 16], got 0");
  EXPECT_FALSE((RenderOptions{3, -1}.IsValid(&why)));
  EXPECT_NE(why.find("near_plane"), std::string::npos) << why;
  Camera camera;
  camera.width = 8;
  camera.height = 8;
  camera.fx = camera.fy = 8;
  try {
    Renderer renderer(camera, RenderOptions{17, 0.01});
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "render options: supersampling must be in [1, 16], got 17");
  }
}

// Lambert shading, light at the camera: the expected factor at a surface
// point p (camera frame) with outward normal n.
double LambertFactor(const Eigen::Vector3d& p, const Eigen::Vector3d& n, double ambient) {
  return ambient + (1 - ambient) * std::max(0.0, -n.normalized().dot(p.normalized()));
}

RenderOptions Shaded(int supersampling, double ambient) {
  RenderOptions options{supersampling, 0.01};
  options.lambert_shading = true;
  options.ambient = ambient;
  return options;
}

// A cylinder of radius 5 cm seen side-on at 1 m, its axis along the camera's y.
struct SideOnCylinder {
  static constexpr double kRadius = 0.05;
  static constexpr double kLength = 0.4;
  Camera camera = TestCamera(640, 480, 600);
  Model model = SingleLink(MakeTruncatedCone(kLength, kRadius, kRadius));
  ModelPose pose{{Rigid3d::FromVectors(Eigen::Vector3d(-M_PI / 2, 0, 0),
                                       Eigen::Vector3d(0, -kLength / 2, 1))}};

  // Where the ray through pixel (x, y) meets the ideal cylinder (false when
  // it misses), and the outward normal there.
  bool Hit(double x, double y, Eigen::Vector3d* p, Eigen::Vector3d* n) const {
    const Eigen::Vector3d d((x - camera.cx) / camera.fx, (y - camera.cy) / camera.fy, 1);
    // |(t d_x, t d_z - 1)| = r in the plane across the axis.
    const double a = d.x() * d.x() + d.z() * d.z();
    const double disc = d.z() * d.z() - a * (1 - kRadius * kRadius);
    if (disc < 0) return false;
    *p = (d.z() - std::sqrt(disc)) / a * d;
    *n = Eigen::Vector3d(p->x(), 0, p->z() - 1) / kRadius;
    return true;
  }
};

TEST(RenderShading, CylinderFollowsTheCosineLaw) {
  const SideOnCylinder cylinder;
  const double ambient = 0.2;
  LinkAppearance look;
  look.color = cv::Scalar(200, 200, 200);
  const RenderOutput out =
      Renderer(cylinder.camera, Shaded(1, ambient)).Render(cylinder.model, cylinder.pose, {look});
  const int y = 240;  // mid-length
  int compared = 0;
  double worst = 0;
  double previous_cosine = 2, previous_ratio = 0;
  double ratio_at_60 = -1;  // rendered, where the normal is at 60 degrees to the view ray
  for (int x = 0; x < cylinder.camera.width; ++x) {
    Eigen::Vector3d p, n;
    if (!cylinder.Hit(x, y, &p, &n)) {
      EXPECT_EQ(out.link_id.at<int>(y, x), -1) << x;
      continue;
    }
    const double cosine = -n.dot(p.normalized());
    const double ratio = out.image.at<cv::Vec3f>(y, x)[1] / 200.0;
    // Right of the centre line the cosine falls from 1 to 0: interpolate
    // between the two pixels either side of 0.5 (about 0.03 apart).
    if (x > cylinder.camera.cx && previous_cosine >= 0.5 && cosine < 0.5) {
      ratio_at_60 = previous_ratio +
                    (ratio - previous_ratio) * (previous_cosine - 0.5) / (previous_cosine - cosine);
    }
    previous_cosine = cosine;
    previous_ratio = ratio;
    if (cosine < 0.2) continue;  // near the silhouette the facets, not the law, decide
    ASSERT_EQ(out.link_id.at<int>(y, x), 0) << x;
    worst = std::max(worst, std::fabs(ratio - LambertFactor(p, n, ambient)));
    ++compared;
  }
  EXPECT_GT(compared, 40);
  EXPECT_LT(worst, 0.01) << "of the unlit colour";
  ASSERT_GT(ratio_at_60, 0);
  EXPECT_NEAR(ratio_at_60 / (0.5 * (1 - ambient) + ambient), 1.0, 0.02);
}

TEST(RenderShading, CentreLineIsBrighterThanTheSilhouette) {
  const SideOnCylinder cylinder;
  LinkAppearance look;
  look.color = cv::Scalar(50, 100, 200);
  const RenderOutput out =
      Renderer(cylinder.camera, Shaded(3, 0.3)).Render(cylinder.model, cylinder.pose, {look});
  const int y = 240;
  int left = -1, right = -1;
  for (int x = 0; x < cylinder.camera.width; ++x) {
    if (out.coverage.at<float>(y, x) < 1) continue;
    if (left < 0) left = x;
    right = x;
  }
  ASSERT_GT(right - left, 50);  // about 60 px across
  const cv::Vec3f centre = out.image.at<cv::Vec3f>(y, (left + right) / 2);
  EXPECT_NEAR(centre[2], 200, 1);                  // facing the camera: unattenuated
  EXPECT_NEAR(centre[0] / centre[2], 0.25, 1e-4);  // the factor scales every channel alike
  float previous = centre[2];
  for (int x = (left + right) / 2 + 1; x <= right; ++x) {  // falls towards the edge
    const float v = out.image.at<cv::Vec3f>(y, x)[2];
    EXPECT_LE(v, previous + 1e-3f) << x;
    previous = v;
  }
  EXPECT_LT(out.image.at<cv::Vec3f>(y, left)[2], 0.6f * centre[2]);
  EXPECT_LT(out.image.at<cv::Vec3f>(y, right)[2], 0.6f * centre[2]);
}

TEST(RenderShading, PlateShadedByItsVertexNormalsOrItsFaceNormal) {
  // A flat plate has one normal, so both ways of getting it give the law exactly.
  const Camera camera = TestCamera();
  const double ambient = 0.25;
  TriangleMesh with_normals = Plate(0.15, 0, 1, 0, 1);  // its normals face -z (the camera)
  TriangleMesh face_only = with_normals;
  face_only.normals.clear();
  for (Eigen::Vector3i& t : face_only.triangles) std::swap(t[1], t[2]);  // CCW from -z
  const Rigid3d cam_from_plate =
      Rigid3d::FromVectors(Eigen::Vector3d(0, 0.9, 0.2), Eigen::Vector3d(0.02, 0, 0.8));
  const Eigen::Vector3d normal = -cam_from_plate.rotation.col(2);
  const Eigen::Vector3d origin = cam_from_plate.translation;
  LinkAppearance white;
  white.color = cv::Scalar(255, 255, 255);
  for (const TriangleMesh* mesh : {&with_normals, &face_only}) {
    const RenderOutput out = Renderer(camera, Shaded(1, ambient))
                                 .Render(SingleLink(*mesh), ModelPose{{cam_from_plate}}, {white});
    int compared = 0;
    double worst = 0;
    for (int y = 0; y < camera.height; ++y) {
      for (int x = 0; x < camera.width; ++x) {
        if (out.link_id.at<int>(y, x) != 0) continue;
        const Eigen::Vector3d ray((x - camera.cx) / camera.fx, (y - camera.cy) / camera.fy, 1);
        const Eigen::Vector3d p = normal.dot(origin) / normal.dot(ray) * ray;
        const double expected = 255 * LambertFactor(p, normal, ambient);
        worst = std::max(worst, double(std::fabs(out.image.at<cv::Vec3f>(y, x)[0] - expected)));
        ++compared;
      }
    }
    EXPECT_GT(compared, 3000);
    EXPECT_LT(worst, 1e-3) << (mesh == &face_only ? "face normal" : "vertex normals");
  }
}

TEST(RenderShading, BackFacesAndTheBackgroundGetNoLight) {
  const Camera camera = TestCamera();
  TriangleMesh plate = Plate(0.1, 0, 1, 0, 1);
  plate.normals.assign(4, Eigen::Vector3d(0, 0, 1));  // facing away from the camera
  const ModelPose pose{{Rigid3d(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 1))}};
  cv::Mat background(camera.height, camera.width, CV_8UC3, cv::Scalar(10, 20, 30));
  const RenderOutput out = Renderer(camera, Shaded(3, 0.4))
                               .Render(SingleLink(plate), pose, {LinkAppearance{}}, background);
  EXPECT_EQ(out.image.at<cv::Vec3f>(5, 5), cv::Vec3f(10, 20, 30));
  EXPECT_NEAR(out.image.at<cv::Vec3f>(120, 160)[0], 0.4 * 128, 1e-3);
}

TEST(RenderShading, OffLeavesTheImageUnlit) {
  // Off, `ambient` is ignored and every covered pixel is the link's colour,
  // as before the option existed; the other outputs do not depend on it.
  const SideOnCylinder cylinder;
  LinkAppearance look;
  look.color = cv::Scalar(50, 100, 200);
  RenderOptions off{3, 0.01};
  off.ambient = 0.9;
  const RenderOutput plain = Renderer(cylinder.camera, RenderOptions{3, 0.01})
                                 .Render(cylinder.model, cylinder.pose, {look});
  const RenderOutput other =
      Renderer(cylinder.camera, off).Render(cylinder.model, cylinder.pose, {look});
  const RenderOutput shaded =
      Renderer(cylinder.camera, Shaded(3, 0.3)).Render(cylinder.model, cylinder.pose, {look});
  EXPECT_EQ(cv::norm(plain.image, other.image, cv::NORM_INF), 0);
  int full = 0;
  for (int y = 0; y < plain.image.rows; ++y) {
    for (int x = 0; x < plain.image.cols; ++x) {
      if (plain.coverage.at<float>(y, x) < 1) continue;
      ASSERT_EQ(plain.image.at<cv::Vec3f>(y, x), cv::Vec3f(50, 100, 200)) << x << "," << y;
      ++full;
    }
  }
  EXPECT_GT(full, 10000);
  EXPECT_GT(cv::norm(plain.image, shaded.image, cv::NORM_INF), 50);
  EXPECT_EQ(cv::norm(plain.coverage, shaded.coverage, cv::NORM_INF), 0);
  EXPECT_EQ(cv::norm(plain.depth, shaded.depth, cv::NORM_INF), 0);
  EXPECT_EQ(cv::norm(plain.link_id, shaded.link_id, cv::NORM_INF), 0);
}

TEST(RenderShading, AmbientOutOfRangeIsNamed) {
  std::string why;
  RenderOptions options = Shaded(3, 1.0);
  EXPECT_TRUE(options.IsValid(&why)) << why;
  options.ambient = 0;
  EXPECT_TRUE(options.IsValid(&why)) << why;
  options.ambient = 1.5;
  EXPECT_FALSE(options.IsValid(&why));
  EXPECT_EQ(why, "ambient must be in [0, 1], got 1.5");
  options.ambient = std::nan("");
  EXPECT_FALSE(options.IsValid(&why));
  EXPECT_NE(why.find("ambient"), std::string::npos) << why;
}

// ---------------------------------------------------------------------------
// The fast rasteriser against the reference (the renderer as it was), on
// seed_arm's model: every pixel of every output, bit for bit.

// Pixels whose bits differ (same size and type required).
int DifferingPixels(const cv::Mat& a, const cv::Mat& b) {
  if (a.size() != b.size() || a.type() != b.type()) return -1;
  int differing = 0;
  const size_t bytes = a.cols * a.elemSize();
  for (int y = 0; y < a.rows; ++y) {
    if (std::memcmp(a.ptr(y), b.ptr(y), bytes) == 0) continue;
    for (int x = 0; x < a.cols; ++x) {
      differing += std::memcmp(a.ptr(y) + x * a.elemSize(), b.ptr(y) + x * b.elemSize(),
                               a.elemSize()) != 0;
    }
  }
  return differing;
}

const Scenario& SeedArmScenario() {
  static const Scenario* s =
      new Scenario(LoadScenario(std::string(MIMIC_DATA_DIR) + "/scenarios/seed_arm.yaml"));
  return *s;
}

// The seed's pose at a random frame, each link turned by up to TURN radians
// and moved by up to SHIFT metres, at random.
ModelPose NearTheSeed(std::mt19937* rng, double turn = 0.15, double shift = 0.05) {
  const Scenario& s = SeedArmScenario();
  std::uniform_real_distribution<double> unit(-1, 1);
  ModelPose pose = s.PoseAt(std::uniform_int_distribution<int>(0, s.frames - 1)(*rng));
  for (Rigid3d& link : pose.cam_from_link) {
    const Eigen::Vector3d w(unit(*rng), unit(*rng), unit(*rng));
    const Eigen::Vector3d t(unit(*rng), unit(*rng), unit(*rng));
    link = Rigid3d::FromVectors(w * turn, t * shift) * link;
  }
  return pose;
}

// Every link moved by T in the camera frame.
ModelPose Moved(ModelPose pose, const Eigen::Vector3d& t) {
  for (Rigid3d& link : pose.cam_from_link) link.translation += t;
  return pose;
}

// The poses the comparisons cover: 40 near the seed's, then edge cases.
std::vector<std::pair<std::string, ModelPose>> ComparedPoses() {
  const Scenario& s = SeedArmScenario();
  std::vector<std::pair<std::string, ModelPose>> poses;
  std::mt19937 rng(15);
  for (int i = 0; i < 40; ++i) poses.emplace_back("near the seed " + std::to_string(i), NearTheSeed(&rng));
  const ModelPose seed = s.PoseAt(0);
  poses.emplace_back("seed frame 0", seed);
  poses.emplace_back("partly off the left", Moved(seed, {-0.55, 0, 0}));
  poses.emplace_back("partly off the bottom right", Moved(seed, {0.6, 0.45, 0}));
  poses.emplace_back("far off the image", Moved(seed, {30, 0, 0}));
  // The shoulder 2 cm from the camera: the upper arm crosses the near plane
  // (1 cm), and what is left projects to huge triangles far outside the image.
  poses.emplace_back("through the near plane", Moved(seed, {0.2, 0.3, -1.508}));
  poses.emplace_back("just beyond the near plane", Moved(seed, {0.21, 0.3, -1.47}));
  poses.emplace_back("behind the camera", Moved(seed, {0, 0, -3}));
  poses.emplace_back("pixels beyond int's range", Moved(seed, {3e6, 0, -1.52}));
  poses.emplace_back("far away (sub-pixel triangles)", Moved(seed, {0, 0, 40}));
  ModelPose nan = seed;
  nan.cam_from_link[1].translation.x() = std::numeric_limits<double>::quiet_NaN();
  poses.emplace_back("a NaN translation", nan);
  nan = seed;
  nan.cam_from_link[0].rotation(1, 2) = std::numeric_limits<double>::quiet_NaN();
  poses.emplace_back("a NaN rotation", nan);
  ModelPose inf = seed;
  inf.cam_from_link[0].translation.z() = std::numeric_limits<double>::infinity();
  poses.emplace_back("an infinite depth", inf);
  ModelPose flat = seed;
  flat.cam_from_link[0].rotation.row(2).setZero();  // all depths alike: degenerate but drawable
  flat.cam_from_link[1].rotation.setZero();         // every vertex at one point
  poses.emplace_back("degenerate rotations", flat);
  return poses;
}

// seed_arm's camera, and one with strong distortion.
std::vector<Camera> ComparedCameras() {
  Camera distorted = SeedArmScenario().camera;
  distorted.distortion = {-0.25, 0.08, 0.001, -0.002, 0.0, 0, 0, 0};
  distorted.distortion_count = 5;
  return {SeedArmScenario().camera, distorted};
}

TEST(RenderFast, DepthAndIdsMatchTheReferenceOnSeedArm) {
  const Scenario& s = SeedArmScenario();
  int drawn = 0;
  for (const Camera& camera : ComparedCameras()) {
    const Renderer renderer(camera, kVisibilityRendering);
    for (const auto& [name, pose] : ComparedPoses()) {
      SCOPED_TRACE(name + (camera.HasDistortion() ? ", distorted camera" : ""));
      cv::Mat depth, link, triangle, ref_depth, ref_link, ref_triangle;
      reference::ReferenceRenderDepth(camera, kVisibilityRendering, s.model, pose, &ref_depth,
                                      &ref_link, &ref_triangle);
      renderer.RenderDepth(s.model, pose, &depth, &link, &triangle);
      EXPECT_EQ(DifferingPixels(ref_link, link), 0);
      EXPECT_EQ(DifferingPixels(ref_triangle, triangle), 0);
      EXPECT_EQ(DifferingPixels(ref_depth, depth), 0);
      // Without triangle ids, into outputs that held another frame.
      std::mt19937 other(drawn);
      renderer.RenderDepth(s.model, NearTheSeed(&other), &depth, &link);
      renderer.RenderDepth(s.model, pose, &depth, &link);
      EXPECT_EQ(DifferingPixels(ref_link, link), 0);
      EXPECT_EQ(DifferingPixels(ref_depth, depth), 0);
      drawn += cv::countNonZero(ref_link >= 0) > 0;
    }
  }
  EXPECT_GT(drawn, 400);  // all but the poses that draw nothing
}

TEST(RenderFast, OutputsThatAreViewsMatchTheReference) {
  // Outputs already the right size but not continuous (views into larger
  // images) are written in place, as before.
  const Scenario& s = SeedArmScenario();
  const Renderer renderer(s.camera, kVisibilityRendering);
  const ModelPose pose = s.PoseAt(10);
  cv::Mat ref_depth, ref_link, ref_triangle;
  reference::ReferenceRenderDepth(s.camera, kVisibilityRendering, s.model, pose, &ref_depth,
                                  &ref_link, &ref_triangle);
  const cv::Rect inside(3, 2, s.camera.width, s.camera.height);
  cv::Mat big_depth(s.camera.height + 5, s.camera.width + 7, CV_32F, cv::Scalar(7));
  cv::Mat big_link(s.camera.height + 5, s.camera.width + 7, CV_32S, cv::Scalar(7));
  cv::Mat big_triangle(s.camera.height + 5, s.camera.width + 7, CV_32S, cv::Scalar(7));
  cv::Mat depth = big_depth(inside), link = big_link(inside), triangle = big_triangle(inside);
  renderer.RenderDepth(s.model, pose, &depth, &link, &triangle);
  EXPECT_EQ(depth.data, big_depth(inside).data);
  EXPECT_EQ(DifferingPixels(ref_depth, depth), 0);
  EXPECT_EQ(DifferingPixels(ref_link, link), 0);
  EXPECT_EQ(DifferingPixels(ref_triangle, triangle), 0);
  EXPECT_EQ(big_link.at<int>(0, 0), 7);  // outside the view: untouched
}

void ExpectSameRender(const RenderOutput& ref, const RenderOutput& out) {
  EXPECT_EQ(DifferingPixels(ref.image, out.image), 0);
  EXPECT_EQ(DifferingPixels(ref.depth, out.depth), 0);
  EXPECT_EQ(DifferingPixels(ref.link_id, out.link_id), 0);
  EXPECT_EQ(DifferingPixels(ref.coverage, out.coverage), 0);
}

TEST(RenderFast, TexturedAndShadedRendersMatchTheReferenceOnSeedArm) {
  // What mimic-synth renders (textures, background, 3 x 3 supersampling),
  // with and without Lambert shading by vertex normals, and by face normals
  // (a copy of the model without normals).
  const Scenario& s = SeedArmScenario();
  Model no_normals = s.model;
  for (Link& link : no_normals.links) link.mesh.normals.clear();
  RenderOptions shaded = s.render;
  shaded.lambert_shading = true;
  shaded.ambient = 0.3;
  const std::vector<std::pair<std::string, ModelPose>> poses = ComparedPoses();
  int compared = 0;
  for (const Camera& camera : ComparedCameras()) {
    for (size_t i = 0; i < poses.size(); ++i) {
      // Every fourth pose near the seed (supersampled renders are slow), all the edge cases.
      if (i < 40 && i % 4 != 0) continue;
      SCOPED_TRACE(poses[i].first + (camera.HasDistortion() ? ", distorted camera" : ""));
      const ModelPose& pose = poses[i].second;
      for (const RenderOptions& options : {s.render, shaded, RenderOptions{1, 0.01}}) {
        SCOPED_TRACE(options.lambert_shading ? "shaded" : "unlit");
        ExpectSameRender(
            reference::ReferenceRender(camera, options, s.model, pose, s.appearance, s.background),
            Renderer(camera, options).Render(s.model, pose, s.appearance, s.background));
        ++compared;
      }
      ExpectSameRender(
          reference::ReferenceRender(camera, shaded, no_normals, pose, s.appearance),
          Renderer(camera, shaded).Render(no_normals, pose, s.appearance));
    }
  }
  EXPECT_GT(compared, 100);
}

TEST(RenderFast, SamplesExactlyOnEdgesMatchTheReference) {
  // Plates whose edges and shared diagonals pass exactly through sample
  // centres (integer principal point, edges on whole pixels): the fill rule
  // decides them, also tilted and supersampled.
  Camera camera = TestCamera(320, 240, 300);
  camera.cx = 160;
  camera.cy = 120;
  std::vector<ModelPose> poses;
  for (double h : {0.1, 0.2, 1.0 / 3}) {
    poses.push_back({{Rigid3d(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 1))}});
    poses.push_back({{Rigid3d(Eigen::Matrix3d::Identity(), Eigen::Vector3d(h, -h, 2))}});
  }
  poses.push_back({{Rigid3d::FromVectors(Eigen::Vector3d(0, 0, M_PI / 4), Eigen::Vector3d(0, 0, 1))}});
  poses.push_back({{Rigid3d::FromVectors(Eigen::Vector3d(0, 0, M_PI / 2), Eigen::Vector3d(0, 0, 1))}});
  poses.push_back({{Rigid3d::FromVectors(Eigen::Vector3d(0.4, 0.2, 0.1), Eigen::Vector3d(0, 0, 0.5))}});
  int drawn = 0;
  for (double h : {0.1, 0.2, 1.0 / 3}) {
    const Model model = SingleLink(Plate(h, 0, 1, 0, 1));
    for (const ModelPose& pose : poses) {
      for (int s : {1, 2, 3}) {
        const RenderOptions options{s, 0.01};
        ExpectSameRender(reference::ReferenceRender(camera, options, model, pose, {LinkAppearance{}}),
                         Renderer(camera, options).Render(model, pose, {LinkAppearance{}}));
      }
      cv::Mat depth, link, triangle, ref_depth, ref_link, ref_triangle;
      reference::ReferenceRenderDepth(camera, kVisibilityRendering, model, pose, &ref_depth,
                                      &ref_link, &ref_triangle);
      Renderer(camera, kVisibilityRendering).RenderDepth(model, pose, &depth, &link, &triangle);
      EXPECT_EQ(DifferingPixels(ref_link, link), 0);
      EXPECT_EQ(DifferingPixels(ref_triangle, triangle), 0);
      EXPECT_EQ(DifferingPixels(ref_depth, depth), 0);
      drawn += cv::countNonZero(ref_link >= 0);
    }
  }
  EXPECT_GT(drawn, 100000);
}

}  // namespace
}  // namespace mimic
