#include "mimic/model/render.h"

#include <algorithm>
#include <cmath>
#include <cstring>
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

// Where rasterisation writes: planes of WIDTH x HEIGHT samples, rows
// contiguous; a null plane is not wanted (depth and link always are). Where
// `link` is negative no surface has been drawn and `depth` is ignored (it
// may be infinity, as in SampleBuffers, or 0, as in RenderDepth's output).
struct RasterTarget {
  int width = 0;
  int height = 0;
  float* depth = nullptr;
  int* link = nullptr;
  int* triangle = nullptr;
  float* u = nullptr;  // u and v together
  float* v = nullptr;
  float* shade = nullptr;
};

RasterTarget TargetOf(SampleBuffers* b) {
  RasterTarget t;
  t.width = b->width;
  t.height = b->height;
  t.depth = b->depth.data();
  t.link = b->link.data();
  t.triangle = b->triangle.empty() ? nullptr : b->triangle.data();
  t.u = b->u.empty() ? nullptr : b->u.data();
  t.v = b->v.empty() ? nullptr : b->v.data();
  t.shade = b->shade.empty() ? nullptr : b->shade.data();
  return t;
}

// A vertex in the image: its pixel, NaN when it is nearer than the near
// plane (so that its triangles' area is NaN and they are skipped, as they
// always were), and 1 / its depth.
struct ProjectedVertex {
  double x, y, inv_z;
};

// The link's vertices in the camera, per thread so that a frame allocates
// nothing.
struct ProjectedVertices {
  std::vector<ProjectedVertex> image;
  std::vector<Eigen::Vector3d> point, normal;  // camera frame, only when shading
};

ProjectedVertices& ThreadVertices() {
  thread_local ProjectedVertices vertices;
  return vertices;
}

// Fill rule for samples exactly on an edge, so that two triangles sharing an
// edge never both claim a sample: a top or left edge owns it (y down).
bool OwnsEdgeSamples(double dx, double dy) { return dy < 0 || (dy == 0 && dx > 0); }

// static_cast<int> of a value outside int's range (or NaN) is undefined; this
// gives what x86's conversion instruction gives (INT_MIN), so that a
// triangle with absurd coordinates is treated as it always was.
int ToInt(double v) {
  return v >= -2147483648.0 && v < 2147483648.0 ? static_cast<int>(v)
                                                : std::numeric_limits<int>::min();
}

// One edge of a triangle (k opposite vertex k, positive inside):
//   e(x, y) = dx * (y - ay) - dy * (x - ax),
// the row's part computed once per row, the same operations in the same
// order as the per-sample formula it replaced, so every sample gets the
// same bits.
struct Edge {
  double ax, ay, dx, dy;
  // The least e of a sample inside: 0 if the edge owns the samples exactly
  // on it, else the least positive double (e > 0, without a branch).
  double least;
  double Row(double y) const { return dx * (y - ay); }
  double At(double row, int x) const { return row - dy * (x - ax); }
  // A NaN is outside (the old test had it inside, but its depth was NaN and
  // never drawn).
  bool Passes(double e) const { return e >= least; }
};

// What a sample's value is interpolated from.
struct Corners {
  Eigen::Vector2d uv[3];
  Eigen::Vector3d pt[3];
  Eigen::Vector3d nm[3];
};

// The triangle loop, specialised for what is written per sample.
template <bool kUv, bool kShade>
void RasteriseTriangles(const TriangleMesh& mesh, const ProjectedVertices& vx, int link_index,
                        double ambient, bool vertex_normals, const RasterTarget& out) {
  constexpr double kInfinity = std::numeric_limits<double>::infinity();
  const int w = out.width;
  const int h = out.height;
  const ProjectedVertex* image = vx.image.data();
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    const Eigen::Vector3i& tri = mesh.triangles[t];
    int i0 = tri[0], i1 = tri[1], i2 = tri[2];
    const ProjectedVertex& v0 = image[i0];
    const ProjectedVertex& v1 = image[i1];
    const ProjectedVertex& v2 = image[i2];
    // A vertex nearer than the near plane has a NaN pixel, so the area is NaN.
    double x0 = v0.x, y0 = v0.y, x1 = v1.x, y1 = v1.y, x2 = v2.x, y2 = v2.y;
    double area = (x1 - x0) * (y2 - y0) - (y1 - y0) * (x2 - x0);
    if (!(std::fabs(area) > 1e-12)) continue;  // degenerate, or NaN from a bad pose
    // An infinite area gives every sample an infinite or NaN depth: none is drawn.
    if (std::fabs(area) == kInfinity) continue;
    // Without vertex normals, the face's: counter-clockwise seen from outside,
    // so taken before the winding is swapped to the image's.
    Eigen::Vector3d face_normal = Eigen::Vector3d::Zero();
    if (kShade && !vertex_normals) {
      face_normal = (vx.point[i1] - vx.point[i0]).cross(vx.point[i2] - vx.point[i0]);
    }
    if (area < 0) {
      std::swap(i1, i2);
      std::swap(x1, x2);
      std::swap(y1, y2);
      area = -area;
    }
    const int x_min = std::max(0, ToInt(std::ceil(std::min({x0, x1, x2}))));
    const int x_max = std::min(w - 1, ToInt(std::floor(std::max({x0, x1, x2}))));
    const int y_min = std::max(0, ToInt(std::ceil(std::min({y0, y1, y2}))));
    const int y_max = std::min(h - 1, ToInt(std::floor(std::max({y0, y1, y2}))));
    if (x_min > x_max || y_min > y_max) continue;

    // Edge k is opposite vertex k, from a[k] to b[k] = (p1, p2), (p2, p0), (p0, p1).
    Edge edge[3];
    {
      const double ax[3] = {x1, x2, x0}, ay[3] = {y1, y2, y0};
      const double bx[3] = {x2, x0, x1}, by[3] = {y2, y0, y1};
      for (int k = 0; k < 3; ++k) {
        Edge& e = edge[k];
        e.ax = ax[k];
        e.ay = ay[k];
        e.dx = bx[k] - ax[k];
        e.dy = by[k] - ay[k];
        e.least = OwnsEdgeSamples(e.dx, e.dy) ? 0.0 : std::numeric_limits<double>::denorm_min();
      }
    }
    const double inv_z0 = image[i0].inv_z, inv_z1 = image[i1].inv_z, inv_z2 = image[i2].inv_z;
    Corners c;
    if (kUv) {
      c.uv[0] = mesh.uvs[i0];
      c.uv[1] = mesh.uvs[i1];
      c.uv[2] = mesh.uvs[i2];
    }
    if (kShade) {
      c.pt[0] = vx.point[i0];
      c.pt[1] = vx.point[i1];
      c.pt[2] = vx.point[i2];
      if (vertex_normals) {
        c.nm[0] = vx.normal[i0];
        c.nm[1] = vx.normal[i1];
        c.nm[2] = vx.normal[i2];
      } else {
        c.nm[0] = c.nm[1] = c.nm[2] = face_normal;
      }
    }

    for (int y = y_min; y <= y_max; ++y) {
      const double yd = y;
      const double r0 = edge[0].Row(yd), r1 = edge[1].Row(yd), r2 = edge[2].Row(yd);
      const size_t row_start = size_t(y) * w;
      for (int x = x_min; x <= x_max; ++x) {
        const double e0 = edge[0].At(r0, x);
        const double e1 = edge[1].At(r1, x);
        const double e2 = edge[2].At(r2, x);
        if (!(edge[0].Passes(e0) & edge[1].Passes(e1) & edge[2].Passes(e2))) continue;
        // Screen-space barycentrics; 1/z is affine in the image, so the
        // perspective-correct weights are b_k / z_k renormalised.
        const double w0 = e0 / area * inv_z0;
        const double w1 = e1 / area * inv_z1;
        const double w2 = e2 / area * inv_z2;
        const double z = 1.0 / (w0 + w1 + w2);
        const size_t index = row_start + x;
        const double nearest = out.link[index] < 0 ? kInfinity : double(out.depth[index]);
        if (!(z < nearest)) continue;
        out.depth[index] = static_cast<float>(z);
        out.link[index] = link_index;
        if (out.triangle) out.triangle[index] = static_cast<int>(t);
        if (kUv) {
          const Eigen::Vector2d s = (w0 * c.uv[0] + w1 * c.uv[1] + w2 * c.uv[2]) * z;
          out.u[index] = static_cast<float>(s.x());
          out.v[index] = static_cast<float>(s.y());
        }
        if (kShade) {
          // The perspective-correct point and normal are these sums times z;
          // that positive factor cancels in the normalised dot product.
          const Eigen::Vector3d q = w0 * c.pt[0] + w1 * c.pt[1] + w2 * c.pt[2];
          const Eigen::Vector3d m = w0 * c.nm[0] + w1 * c.nm[1] + w2 * c.nm[2];
          const double norms = std::sqrt(q.squaredNorm() * m.squaredNorm());
          const double cosine = norms > 0 ? -q.dot(m) / norms : 0.0;
          out.shade[index] = static_cast<float>(ambient + (1 - ambient) * std::max(0.0, cosine));
        }
      }
    }
  }
}

// Fills the target's planes that are not null; the Lambert factor (with
// `ambient`) only when it has a shade plane.
void RasteriseLink(const Camera& camera, const TriangleMesh& mesh, const Rigid3d& cam_from_link,
                   int link_index, double near_plane, double ambient, const RasterTarget& out) {
  const size_t n = mesh.vertices.size();
  const bool with_uv = out.u != nullptr && mesh.HasUvs();
  const bool with_shade = out.shade != nullptr;
  const bool vertex_normals = with_shade && mesh.HasNormals();
  ProjectedVertices& vx = ThreadVertices();
  vx.image.resize(n);
  vx.point.resize(with_shade ? n : 0);
  vx.normal.resize(vertex_normals ? n : 0);
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d p = cam_from_link * mesh.vertices[i];
    ProjectedVertex& v = vx.image[i];
    v.inv_z = 1.0 / p.z();
    if (p.z() >= near_plane) {  // also false for a NaN depth, whose pixel is NaN anyway
      const Eigen::Vector2d pixel = camera.Project(p);
      v.x = pixel.x();
      v.y = pixel.y();
    } else {
      v.x = v.y = std::numeric_limits<double>::quiet_NaN();
    }
    if (with_shade) vx.point[i] = p;
    if (vertex_normals) vx.normal[i] = cam_from_link.rotation * mesh.normals[i];
  }
  if (with_shade) {
    if (with_uv) {
      RasteriseTriangles<true, true>(mesh, vx, link_index, ambient, vertex_normals, out);
    } else {
      RasteriseTriangles<false, true>(mesh, vx, link_index, ambient, vertex_normals, out);
    }
  } else if (with_uv) {
    RasteriseTriangles<true, false>(mesh, vx, link_index, ambient, false, out);
  } else {
    RasteriseTriangles<false, false>(mesh, vx, link_index, ambient, false, out);
  }
}

void Rasterise(const Camera& camera, const Model& model, const ModelPose& pose, double near_plane,
               double ambient, const RasterTarget& out) {
  MIMIC_CHECK(pose.cam_from_link.size() == model.links.size());
  for (size_t l = 0; l < model.links.size(); ++l) {
    RasteriseLink(camera, model.links[l].mesh, pose.cam_from_link[l], static_cast<int>(l),
                  near_plane, ambient, out);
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
  Rasterise(camera_.Scaled(s), model, pose, options_.near_plane, options_.ambient,
            TargetOf(&samples));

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
  MIMIC_CHECK(pose.cam_from_link.size() == model.links.size());
  const int width = camera_.width;
  const int height = camera_.height;
  depth->create(height, width, CV_32F);
  link_id->create(height, width, CV_32S);
  if (triangle_id) triangle_id->create(height, width, CV_32S);
  if (depth->isContinuous() && link_id->isContinuous() &&
      (!triangle_id || triangle_id->isContinuous())) {
    // Straight into the outputs, cleared to the background (depth 0, ids -1:
    // all bits zero and all bits one): no frame-sized copy.
    const size_t samples = size_t(width) * height;
    if (samples > 0) {
      std::memset(depth->data, 0, samples * sizeof(float));
      std::memset(link_id->data, 0xff, samples * sizeof(int));
      if (triangle_id) std::memset(triangle_id->data, 0xff, samples * sizeof(int));
    }
    RasterTarget target;
    target.width = width;
    target.height = height;
    target.depth = depth->ptr<float>();
    target.link = link_id->ptr<int>();
    target.triangle = triangle_id ? triangle_id->ptr<int>() : nullptr;
    Rasterise(camera_, model, pose, options_.near_plane, options_.ambient, target);
    return;
  }
  // Outputs that are views into larger images: through the buffers.
  SampleBuffers& samples = ThreadBuffers();
  samples.Reset(width, height, /*with_uv=*/false, triangle_id != nullptr);
  Rasterise(camera_, model, pose, options_.near_plane, options_.ambient, TargetOf(&samples));
  for (int y = 0; y < height; ++y) {
    float* depth_row = depth->ptr<float>(y);
    int* link_row = link_id->ptr<int>(y);
    int* triangle_row = triangle_id ? triangle_id->ptr<int>(y) : nullptr;
    for (int x = 0; x < width; ++x) {
      const size_t index = size_t(y) * width + x;
      const int l = samples.link[index];
      link_row[x] = l;
      depth_row[x] = l < 0 ? 0.f : samples.depth[index];
      if (triangle_row) triangle_row[x] = l < 0 ? -1 : samples.triangle[index];
    }
  }
}

}  // namespace mimic
