// The seed's step 3: observation points. Points on the model's surface that
// carry the first image's intensity and its linear intensity gradient
// (Sobel), at every level of an image pyramid. Only points with a high
// gradient are kept, only where the surface is visible in the first frame,
// and not on a silhouette, whose pixels mix the body with the background.
// The same visibility test (IsVisible) decides, every frame of step 4, which
// points the tracker compares.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "mimic/core/camera.h"
#include "mimic/model/model.h"
#include "mimic/model/render.h"
#include "mimic/tracking/image_pyramid.h"

namespace mimic {

// The frame a set of observation points took its reference from: its
// pyramid (a point's neighbourhood there, which motion blur mixes into the
// point; motion_blur.h) and the model's pose then; and, once known, the
// pose one frame interval from it, for the blur the reference itself has.
struct ReferenceFrame {
  ImagePyramid pyramid;
  ModelPose pose;
  ModelPose one_frame_away;  // empty until known
};

struct ObservationPoint {
  int link = 0;
  Eigen::Vector3d point_in_link = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal_in_link = Eigen::Vector3d::Zero();  // outward, unit
  // LightingBasis in the frame the reference was taken from: the shading the
  // reference intensities carry (Illumination).
  Eigen::Vector3d reference_lighting = Eigen::Vector3d::Zero();
  // Per pyramid level: the first frame's intensity at the point's projection
  // (I_i) and its gradient (g_i).
  std::vector<float> intensity;
  std::vector<Eigen::Vector2d> gradient;
  std::shared_ptr<const ReferenceFrame> reference;  // shared by the points selected together
};

// The basis Illumination's light acts on at a surface point with outward
// unit NORMAL at POINT, camera coordinates: (n_x, n_y, n . v), with
// v = -POINT / |POINT| the direction to the camera.
Eigen::Vector3d LightingBasis(const Eigen::Vector3d& point, const Eigen::Vector3d& normal);

struct ObservationOptions {
  double min_gradient = 5.0;       // |g| in grey levels per pixel at level 0
  int max_points_per_link = 2000;  // the strongest gradients, at most one per cell
  int cell_size = 2;               // pixels
  int silhouette_margin = 2;       // pixels kept away from any link's outline
  double min_view_cosine = 0.25;   // surface must face the camera at least this much
  // False, with the offending option named in *WHY, when a value is out of range.
  bool IsValid(std::string* why = nullptr) const;
};

// Selects the points on the first frame (the pose the initialisation found):
// per cell, the strongest gradient among the pixels whose whole
// (2 margin + 1)^2 square shows the link, if IsVisible there.
std::vector<ObservationPoint> SelectObservationPoints(const Model& model, const ModelPose& pose,
                                                      const ImagePyramid& first,
                                                      const ObservationOptions& options);

// ---- Visibility: the seed's "visible surface, not on a silhouette" ----------

// The model rendered at one pose (Renderer::RenderDepth): what IsVisible reads.
struct VisibilityView {
  cv::Mat depth;    // CV_32F, camera z of the surface at the pixel centre, metres
  cv::Mat link_id;  // CV_32S, the link seen there; -1 = background
};

// One decision for point selection (first frame, at the pose the points are
// taken from) and for the tracker (every frame, at the predicted pose). Where
// the two must differ it is a parameter here, never a second test. Selection
// also looks only where the whole (2 margin + 1)^2 square shows the link (one
// erosion of the image, which picks each cell's strongest interior pixel);
// that implies this test's four pixels, so every point passes it where it
// was selected. Asking the same square every frame, or only the four pixels
// at selection, would change which points are used.
struct VisibilityTest {
  int silhouette_margin = 2;      // ObservationOptions::silhouette_margin
  double min_view_cosine = 0.25;  // ObservationOptions::min_view_cosine
  // Metres between the point and the rendered surface. Selection takes its
  // points from the rendered depth, so it passes any tolerance; the tracker
  // needs one (TrackerOptions::visibility_depth_tolerance): the model's
  // surface is a mesh and the prediction is not the pose, yet a point behind
  // another link must still be left out.
  double depth_tolerance = 0.01;
  // Whether the image's edge counts as an outline. The tracker: yes, so that
  // every pixel it reads is in the image and no point is compared within the
  // margin of the edge. Selection: no (its eroded mask counts pixels beyond
  // the edge as the link's, as cv::erode does), so a link cut by the image
  // edge keeps points there, which the tracker compares once they move in.
  bool image_edge_is_outline = true;
};

// Whether an observation point of `link` at `point` with outward unit
// `normal` (both camera coordinates) is visible in `view`, seen at pixel
// (u, v): the pixel shows `link` at the point's depth (within the
// tolerance), so do the four pixels `silhouette_margin` away along its row
// and column (not near an outline, whose pixels mix the link with what is
// behind it), and the surface faces the camera (-n . p / |p| at least
// min_view_cosine). (u, v) must be in the image.
bool IsVisibleAt(const VisibilityView& view, int u, int v, int link, const Eigen::Vector3d& point,
                 const Eigen::Vector3d& normal, const VisibilityTest& test);
// The same at the pixel the point projects to (rounded); false behind the
// camera or outside the image (by the margin, when its edge is an outline).
bool IsVisible(const VisibilityView& view, const Camera& camera, int link,
               const Eigen::Vector3d& point, const Eigen::Vector3d& normal,
               const VisibilityTest& test);

}  // namespace mimic
