#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>

#include "mimic/core/error.h"
#include "mimic/model/mesh.h"
#include "mimic/model/render.h"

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

}  // namespace
}  // namespace mimic
