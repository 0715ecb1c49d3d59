#include "mimic/robot/robot_view.h"

#include <opencv2/imgproc.hpp>

#include "mimic/model/render.h"

namespace mimic {
namespace {

// Lambert shading from the depth map: the renderer draws flat colours, and a
// robot in flat colours is a silhouette. Normals come from the back-projected
// neighbours; the light is at the viewer.
void Shade(const Camera& camera, const RenderOutput& out, cv::Mat* image) {
  for (int y = 1; y + 1 < image->rows; ++y) {
    for (int x = 1; x + 1 < image->cols; ++x) {
      const float z = out.depth.at<float>(y, x);
      if (z <= 0) continue;
      const float zr = out.depth.at<float>(y, x + 1), zd = out.depth.at<float>(y + 1, x);
      double shade = 0.8;
      if (zr > 0 && zd > 0 && std::fabs(zr - z) < 0.05 && std::fabs(zd - z) < 0.05) {
        const Eigen::Vector3d p = camera.Unproject(Eigen::Vector2d(x, y), z);
        const Eigen::Vector3d n = (camera.Unproject(Eigen::Vector2d(x + 1, y), zr) - p)
                                      .cross(camera.Unproject(Eigen::Vector2d(x, y + 1), zd) - p);
        if (n.norm() > 0) shade = 0.25 + 0.75 * std::fabs(n.normalized().dot(p.normalized()));
      }
      cv::Vec3f& c = image->at<cv::Vec3f>(y, x);
      c *= static_cast<float>(shade);
    }
  }
}

}  // namespace

RobotView::RobotView(const Robot& robot, const RobotArm& arm, cv::Size view_size) : robot_(robot) {
  for (size_t v = 0; v < robot.visuals.size(); ++v) {
    Link link;
    link.name = robot.visuals[v].link + "#" + std::to_string(v);
    link.joint = link.name;
    link.length = 1;
    link.mesh = robot.visuals[v].mesh;
    scene_.links.push_back(link);
    LinkAppearance look;
    const Eigen::Vector3d& c = robot.visuals[v].color;
    look.color = cv::Scalar(255 * c.x(), 255 * c.y(), 255 * c.z());
    appearance_.push_back(look);
  }
  // Frame what the zero posture shows: the bounding box of every mesh.
  const std::map<std::string, Rigid3d> base_from_link = RobotForwardKinematics(robot, {});
  Eigen::AlignedBox3d box;
  for (const RobotVisual& visual : robot.visuals) {
    const auto it = base_from_link.find(visual.link);
    if (it == base_from_link.end()) continue;
    const Rigid3d base_from_visual = it->second * visual.link_from_visual;
    for (const Eigen::Vector3d& p : visual.mesh.vertices) box.extend(base_from_visual * p);
  }
  if (box.isEmpty()) box.extend(Eigen::Vector3d::Zero());
  // The body frame in the root's: where the robot faces and which way is up.
  Eigen::Matrix3d root_from_body = Eigen::Matrix3d::Identity();
  const int first = arm.joints.empty() ? -1 : robot.JointIndex(arm.joints.front());
  if (first >= 0) {
    const auto it = base_from_link.find(robot.joints[first].parent_link);
    if (it != base_from_link.end()) root_from_body = it->second.rotation * arm.base_from_body;
  }
  const Eigen::Vector3d centre = box.center();
  const double extent = std::max(box.sizes().maxCoeff(), 0.1);

  camera_.width = view_size.width;
  camera_.height = view_size.height;
  camera_.fx = camera_.fy = 1.2 * std::min(view_size.width, view_size.height);
  camera_.cx = (view_size.width - 1) / 2.0;
  camera_.cy = (view_size.height - 1) / 2.0;
  const double distance = 1.3 * extent * camera_.fx / std::min(view_size.width, view_size.height);

  // In the body frame: coronal, in front of the robot (its +x) looking back,
  // its left (+y) on the image's right, up (+z) up; sagittal, from its right
  // (-y), its front on the image's right.
  Eigen::Matrix3d coronal, sagittal;
  coronal << 0, 1, 0, 0, 0, -1, -1, 0, 0;
  sagittal << 1, 0, 0, 0, 0, -1, 0, 1, 0;
  coronal = coronal * root_from_body.transpose();  // cam_from_body * body_from_root
  sagittal = sagittal * root_from_body.transpose();
  coronal_from_base_ = Rigid3d(coronal, Eigen::Vector3d(0, 0, distance) - coronal * centre);
  sagittal_from_base_ = Rigid3d(sagittal, Eigen::Vector3d(0, 0, distance) - sagittal * centre);
}

cv::Mat RobotView::RenderFrom(const Rigid3d& cam_from_base, const Posture& posture) const {
  const std::map<std::string, Rigid3d> base_from_link = RobotForwardKinematics(robot_, posture);
  ModelPose pose;
  for (const RobotVisual& visual : robot_.visuals) {
    const auto it = base_from_link.find(visual.link);
    const Rigid3d base_from_visual =
        (it == base_from_link.end() ? Rigid3d() : it->second) * visual.link_from_visual;
    pose.cam_from_link.push_back(cam_from_base * base_from_visual);
  }
  const cv::Mat background(camera_.height, camera_.width, CV_8UC3, cv::Scalar(60, 50, 40));
  const RenderOutput out =
      Renderer(camera_, RenderOptions{2, 0.01}).Render(scene_, pose, appearance_, background);
  cv::Mat image = out.image.clone();
  Shade(camera_, out, &image);
  cv::Mat image8;
  image.convertTo(image8, CV_8UC3);
  return image8;
}

cv::Mat RobotView::RenderCoronal(const Posture& posture) const {
  return RenderFrom(coronal_from_base_, posture);
}

cv::Mat RobotView::RenderSagittal(const Posture& posture) const {
  return RenderFrom(sagittal_from_base_, posture);
}

cv::Mat RobotView::Render(const Posture& posture, const std::string& caption) const {
  cv::Mat both;
  cv::hconcat(RenderCoronal(posture), RenderSagittal(posture), both);
  const auto label = [&](const std::string& text, int x) {
    cv::putText(both, text, {x, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(255, 255, 255), 1,
                cv::LINE_AA);
  };
  label("coronal", 8);
  label("sagittal", camera_.width + 8);
  if (!caption.empty()) label(caption, 8 + 80);
  return both;
}

}  // namespace mimic
