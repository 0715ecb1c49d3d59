// The seed's step 2: adapt the model to the first image. Scale the links to
// the person's dimensions, place them from the joints' image positions
// assuming every link is parallel to the image plane (a link of length L
// whose joints are d pixels apart lies at depth z = f L / d), and texture
// the model by projecting the first image onto its visible surface.
#pragma once

#include <Eigen/Core>
#include <map>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "mimic/core/camera.h"
#include "mimic/model/model.h"

namespace mimic {

// init.yaml: the first frame's joint image positions and the link dimensions.
struct InitData {
  std::map<std::string, Eigen::Vector2d> joint_pixels;
  std::map<std::string, LinkDimensions> dimensions;
  std::string source_path = "init";  // for messages
};

// Throws mimic::Error naming the file and field.
InitData LoadInit(const std::string& path);
void SaveInit(const InitData& init, const std::string& path);

// The articulation of the first frame. The root is placed at the depth its
// length implies; each child hangs on its parent's joint and points at its
// end joint's pixel, at the point of that ray whose distance from the joint
// is the link's length and whose depth is nearest the joint's (parallel to
// the image plane). Rotations about a limb's own axis (roll) stay at the
// model's default: the root's x axis is as close to the optical axis as its
// limb allows, children swing from their rest orientation without twist.
// Throws mimic::Error when a needed joint pixel is missing or the root's
// two joints coincide in the image.
Articulation InitialArticulation(const Model& model, const Camera& camera, const InitData& init);

// The first image projected onto each link's visible surface: one texture
// per link in its UV space (CV_8UC3, `texture_size` square) with a mask of
// the texels that were seen (CV_8U, 255 = seen).
struct ModelTexture {
  std::vector<cv::Mat> textures;
  std::vector<cv::Mat> masks;
};
ModelTexture ProjectTexture(const Model& model, const Camera& camera, const ModelPose& pose,
                            const cv::Mat& image, int texture_size = 256);

}  // namespace mimic
