#include "mimic/model/render.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "core/text_format.h"
#include "mimic/core/check.h"
#include "mimic/core/error.h"

namespace mimic {
namespace {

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
  thread_local SampleBuffers buffers;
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

}  // namespace

bool RenderOptions::IsValid(std::string* why) const {
  std::string problem;
  if (supersampling < 1 || supersampling > 16) {
    problem = "supersampling must be in [1, 16], got " + std::to_string(supersampling);
  } else if (!(near_plane > 0 && std::isfinite(near_plane))) {
    problem = "near_plane must be a positive number of metres, got " + FormatNumber(near_plane);
  } else if (!(ambient >= 0 && ambient <= 1)) {
    problem = "ambient must be in [0, 1], got " + FormatNumber(ambient);
  }
  if (why) *why = problem;
  return problem.empty();
}

Renderer::Renderer(const Camera& camera, const RenderOptions& options)
    : camera_(camera), options_(options) {
  std::string why;
  if (!options.IsValid(&why)) throw Error("render options: " + why);
}

RenderOutput Renderer::Render(const Model& model, const ModelPose& pose,
                              const std::vector<LinkAppearance>& appearance,
                              const cv::Mat& background) const {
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

void Renderer::RenderDepth(const Model& model, const ModelPose& pose, cv::Mat* depth,
                           cv::Mat* link_id, cv::Mat* triangle_id) const {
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

}  // namespace mimic
