// Pictures of a robot at a posture, like the seed's figures 8 and 9: its
// meshes rendered with the project's own renderer in a coronal (front) and a
// sagittal (side) view, side by side, lit from the viewer.
#pragma once

#include <opencv2/core.hpp>

#include "mimic/core/camera.h"
#include "mimic/model/model.h"
#include "mimic/model/render.h"
#include "mimic/robot/robot.h"

namespace mimic {

class RobotView {
 public:
  // `view_size`: each view's size in pixels. The views frame the whole robot
  // as it stands at the zero posture, oriented by the body frame of `arm`
  // (RobotArm::base_from_body: x forward, y left, z up).
  RobotView(const Robot& robot, const RobotArm& arm, cv::Size view_size);

  // Both views side by side (CV_8UC3), with a caption.
  cv::Mat Render(const Posture& posture, const std::string& caption = "") const;
  cv::Mat RenderCoronal(const Posture& posture) const;
  cv::Mat RenderSagittal(const Posture& posture) const;

 private:
  cv::Mat RenderFrom(const Rigid3d& cam_from_base, const Posture& posture) const;

  const Robot& robot_;
  Model scene_;  // one link per visual mesh
  std::vector<LinkAppearance> appearance_;
  Camera camera_;
  Rigid3d coronal_from_base_, sagittal_from_base_;
};

}  // namespace mimic
