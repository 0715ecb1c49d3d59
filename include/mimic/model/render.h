// Software z-buffer renderer (no OpenGL, no display). Rasterises every link
// of a model at given poses into a textured image, a depth map and a link-id
// map. Anti-aliased by supersampling: each pixel is the mean of s x s
// samples on a regular grid, as a camera's pixel integrates light over its
// area. The tracker uses the same renderer for visibility.
//
// Vertices are projected with the camera's full model (distortion included)
// and triangles are filled as straight-edged in the image; with the fine
// meshes used for limbs the error of that approximation is far below a
// pixel. Texture coordinates are interpolated perspective-correctly.
//
// Optionally, surfaces are shaded by a light at the camera (Lambert), so that
// a limb is brightest where it faces the camera and its brightness changes as
// it turns; by default colours are unlit.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "mimic/core/camera.h"
#include "mimic/model/model.h"

namespace mimic {

struct RenderOptions {
  int supersampling = 3;     // samples per pixel along each axis; odd puts one at the centre
  double near_plane = 0.01;  // metres; triangles with a vertex nearer are skipped
  // Lambert shading from a light at the camera centre (no falloff with
  // distance): each sample's colour is multiplied by
  //   ambient + (1 - ambient) * max(0, n . l)
  // with n the outward surface normal (the mesh's vertex normals interpolated
  // perspective-correctly, else the triangle's normal) and l the unit vector
  // from the surface point to the camera. The background is not shaded. Off,
  // the image is exactly the unlit one.
  bool lambert_shading = false;
  double ambient = 0.3;  // in [0, 1]: the brightness of a surface seen edge-on
  // False, with the offending option named in *WHY, when a value is out of range.
  bool IsValid(std::string* why = nullptr) const;
};

// How the views that decide visibility are rendered (initial texture, point
// selection, tracking, overlays): one sample at each pixel centre (the tests
// read single pixels), near plane 1 cm.
inline constexpr RenderOptions kVisibilityRendering{1, 0.01};

// How a link looks: a texture addressed by the mesh's UVs (u wraps around,
// v is clamped), or a uniform colour when the texture is empty or the mesh
// has no UVs.
struct LinkAppearance {
  cv::Mat texture;  // CV_8UC1, CV_8UC3 (BGR) or CV_32FC3 (BGR, 0..255: no conversion per frame)
  cv::Scalar color{128, 128, 128};  // BGR, 0..255
};

struct RenderOutput {
  cv::Mat image;     // CV_32FC3, BGR in grey levels 0..255
  cv::Mat depth;     // CV_32F, camera z (metres) of the surface at the pixel centre; 0 = none
  cv::Mat link_id;   // CV_32S, link index at the pixel centre; -1 = background
  cv::Mat coverage;  // CV_32F, fraction of the pixel's samples that hit a link
};

class Renderer {
 public:
  Renderer(const Camera& camera, const RenderOptions& options = {});

  // `appearance` has one entry per link. `background` (CV_8UC1/3 or
  // CV_32FC3, any size: it is resized to the image) may be empty for black.
  RenderOutput Render(const Model& model, const ModelPose& pose,
                      const std::vector<LinkAppearance>& appearance,
                      const cv::Mat& background = cv::Mat()) const;

  // Only depth and link ids at pixel centres (no texture, no supersampling):
  // what visibility tests need, cheaply. `triangle_id` (optional, CV_32S)
  // receives the index of the visible triangle in its link's mesh, -1 = none.
  void RenderDepth(const Model& model, const ModelPose& pose, cv::Mat* depth, cv::Mat* link_id,
                   cv::Mat* triangle_id = nullptr) const;

  const Camera& camera() const { return camera_; }

 private:
  Camera camera_;
  RenderOptions options_;
};

}  // namespace mimic
