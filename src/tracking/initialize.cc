#include "mimic/tracking/initialize.h"

#include <cmath>
#include <opencv2/imgproc.hpp>

#include "core/yaml_io.h"
#include "mimic/core/error.h"
#include "mimic/model/render.h"

namespace mimic {

InitData LoadInit(const std::string& path) {
  cv::FileStorage storage = yaml::OpenForRead(path);
  const yaml::Node root = yaml::Root(storage, path);
  InitData init;
  init.source_path = path;
  const yaml::Node joints = root["joints"];
  for (int i = 0; i < joints.Size(); ++i) {
    const yaml::Node j = joints[i];
    const std::string name = j["name"].String();
    if (init.joint_pixels.count(name)) j["name"].Fail("duplicate joint '" + name + "'");
    init.joint_pixels[name] = Eigen::Vector2d(j["u"].Double(), j["v"].Double());
  }
  const yaml::Node links = root["links"];
  if (links.Exists()) {
    for (int i = 0; i < links.Size(); ++i) {
      const yaml::Node l = links[i];
      LinkDimensions d;
      d.length = l["length"].Double();
      d.radius_proximal = l["radius_proximal"].Double(0.0);
      d.radius_distal = l["radius_distal"].Double(0.0);
      if (!(d.length > 0)) l["length"].Fail("must be positive");
      if (d.radius_proximal < 0) l["radius_proximal"].Fail("must not be negative");
      if (d.radius_distal < 0) l["radius_distal"].Fail("must not be negative");
      init.dimensions[l["name"].String()] = d;
    }
  }
  return init;
}

void SaveInit(const InitData& init, const std::string& path) {
  yaml::Writer writer(path);
  cv::FileStorage& fs = writer.fs();
  fs << "joints"
     << "[";
  for (const auto& [name, uv] : init.joint_pixels) {
    fs << "{"
       << "name" << name << "u" << uv.x() << "v" << uv.y() << "}";
  }
  fs << "]"
     << "links"
     << "[";
  for (const auto& [name, d] : init.dimensions) {
    fs << "{"
       << "name" << name << "length" << d.length;
    if (d.radius_proximal > 0) fs << "radius_proximal" << d.radius_proximal;
    if (d.radius_distal > 0) fs << "radius_distal" << d.radius_distal;
    fs << "}";
  }
  fs << "]";
  writer.Close();
}

namespace {

// The pixel of the point a link points at: its end joint, or else its first
// child's joint. Empty name when neither is in the init data.
std::string TargetJoint(const Model& model, int l, const InitData& init) {
  const Link& link = model.links[l];
  if (!link.end_joint.empty() && init.joint_pixels.count(link.end_joint)) return link.end_joint;
  for (int child : model.Children(l)) {
    if (init.joint_pixels.count(model.links[child].joint)) return model.links[child].joint;
  }
  return "";
}

// The rotation taking unit vector a to unit vector b about their common
// normal (no twist about either).
Eigen::Matrix3d Swing(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return Eigen::Quaterniond::FromTwoVectors(a, b).toRotationMatrix();
}

}  // namespace

Articulation InitialArticulation(const Model& model, const Camera& camera, const InitData& init) {
  Articulation a = ZeroArticulation(model);
  const Link& root = model.links[0];
  auto pixel_of = [&](const std::string& joint) {
    const auto it = init.joint_pixels.find(joint);
    if (it == init.joint_pixels.end()) {
      throw Error(init.source_path + ": joints: no image position for '" + joint + "'");
    }
    if (!AllFinite(it->second))
      throw Error(init.source_path + ": joints: " + joint + ": not finite");
    return it->second;
  };
  const std::string root_target = TargetJoint(model, 0, init);
  if (root_target.empty()) {
    throw Error(init.source_path + ": joints: the root link '" + root.name +
                "' needs the image position of '" +
                (root.end_joint.empty() ? std::string("its child's joint") : root.end_joint) + "'");
  }
  const Eigen::Vector2d n0 = camera.Undistort(pixel_of(root.joint));
  const Eigen::Vector2d n1 = camera.Undistort(pixel_of(root_target));
  const double separation = (n1 - n0).norm();
  if (!(separation > 1e-6)) {
    throw Error(init.source_path + ": joints: '" + root.joint + "' and '" + root_target +
                "' are at the same image position");
  }
  // Parallel to the image plane: both joints at depth z, |z n1 - z n0| = L.
  const double root_length = root_target == root.end_joint
                                 ? root.length
                                 : model.links[model.Children(0)[0]].joint_in_parent.norm();
  const double z = root_length / separation;
  const Eigen::Vector3d joint0(n0.x() * z, n0.y() * z, z);
  const Eigen::Vector3d joint1(n1.x() * z, n1.y() * z, z);
  const Eigen::Vector3d axis = (joint1 - joint0).normalized();
  // Roll at the default: link x as close to the optical axis as possible.
  Eigen::Vector3d x_axis = Eigen::Vector3d::UnitZ() - axis.z() * axis;
  if (x_axis.norm() < 1e-9) x_axis = Eigen::Vector3d::UnitX() - axis.x() * axis;
  x_axis.normalize();
  Eigen::Matrix3d r;
  r.col(0) = x_axis;
  r.col(1) = axis.cross(x_axis);
  r.col(2) = axis;
  a.cam_from_root = Rigid3d(r, joint0);

  // Children in depth-first order: each one's parent is already placed.
  for (size_t l = 1; l < model.links.size(); ++l) {
    const Link& link = model.links[l];
    const std::string target = TargetJoint(model, static_cast<int>(l), init);
    if (target.empty()) {
      // A leaf with no named end has nothing to point at: it keeps its rest
      // orientation. A link with an end needs that end's pixel: guessing its
      // direction would start the tracker far from the image.
      if (!link.end_joint.empty() || !model.Children(static_cast<int>(l)).empty()) {
        pixel_of(link.end_joint.empty() ? model.links[model.Children(static_cast<int>(l))[0]].joint
                                        : link.end_joint);
      }
      continue;
    }
    const ModelPose partial = ForwardKinematics(model, a);
    const Rigid3d& cam_from_link = partial.cam_from_link[l];
    const Eigen::Vector3d joint = cam_from_link.translation;
    const double length =
        target == link.end_joint
            ? link.length
            : model.links[model.Children(static_cast<int>(l))[0]].joint_in_parent.norm();
    const Eigen::Vector2d n = camera.Undistort(pixel_of(target));
    const Eigen::Vector3d ray = Eigen::Vector3d(n.x(), n.y(), 1).normalized();
    // |s ray - joint| = length: s^2 - 2 s (ray . joint) + |joint|^2 - length^2 = 0.
    const double b = ray.dot(joint);
    const double disc = b * b - joint.squaredNorm() + length * length;
    double s = b;  // the ray passes too far: its nearest point
    if (disc > 0) {
      const double s1 = b - std::sqrt(disc), s2 = b + std::sqrt(disc);
      s = std::fabs(s1 * ray.z() - joint.z()) < std::fabs(s2 * ray.z() - joint.z()) ? s1 : s2;
    }
    const Eigen::Vector3d direction = (s * ray - joint).normalized();
    const Eigen::Matrix3d rest = cam_from_link.rotation;  // joint rotation still zero
    const Eigen::Matrix3d swung = Swing(rest.col(2), direction) * rest;
    a.joint_rotations[l] = RotationVectorFromMatrix(rest.transpose() * swung);
  }
  return a;
}

ModelTexture ProjectTexture(const Model& model, const Camera& camera, const ModelPose& pose,
                            const cv::Mat& image, int texture_size) {
  cv::Mat color = image;
  if (image.channels() == 1) cv::cvtColor(image, color, cv::COLOR_GRAY2BGR);
  const Renderer renderer(camera, kVisibilityRendering);
  cv::Mat depth, link_id;
  renderer.RenderDepth(model, pose, &depth, &link_id);

  ModelTexture result;
  for (size_t l = 0; l < model.links.size(); ++l) {
    cv::Mat texture(texture_size, texture_size, CV_8UC3, cv::Scalar(128, 128, 128));
    cv::Mat mask(texture_size, texture_size, CV_8U, cv::Scalar(0));
    const TriangleMesh& mesh = model.links[l].mesh;
    if (mesh.HasUvs()) {
      // Rasterise each triangle in UV space; a texel takes the image colour
      // where its surface point is visible in the first frame.
      for (const Eigen::Vector3i& tri : mesh.triangles) {
        Eigen::Vector2d t[3];
        for (int k = 0; k < 3; ++k) {
          t[k] = Eigen::Vector2d(mesh.uvs[tri[k]].x() * texture_size - 0.5,
                                 mesh.uvs[tri[k]].y() * texture_size - 0.5);
        }
        const double area =
            (t[1] - t[0]).x() * (t[2] - t[0]).y() - (t[1] - t[0]).y() * (t[2] - t[0]).x();
        if (std::fabs(area) < 1e-12) continue;
        const int x0 = std::max(0, int(std::ceil(std::min({t[0].x(), t[1].x(), t[2].x()}))));
        const int x1 =
            std::min(texture_size - 1, int(std::floor(std::max({t[0].x(), t[1].x(), t[2].x()}))));
        const int y0 = std::max(0, int(std::ceil(std::min({t[0].y(), t[1].y(), t[2].y()}))));
        const int y1 =
            std::min(texture_size - 1, int(std::floor(std::max({t[0].y(), t[1].y(), t[2].y()}))));
        for (int y = y0; y <= y1; ++y) {
          for (int x = x0; x <= x1; ++x) {
            const Eigen::Vector2d p(x, y);
            const double b1 =
                ((p - t[0]).x() * (t[2] - t[0]).y() - (p - t[0]).y() * (t[2] - t[0]).x()) / area;
            const double b2 =
                ((t[1] - t[0]).x() * (p - t[0]).y() - (t[1] - t[0]).y() * (p - t[0]).x()) / area;
            const double b0 = 1 - b1 - b2;
            if (b0 < -1e-9 || b1 < -1e-9 || b2 < -1e-9) continue;
            const Eigen::Vector3d point =
                pose.cam_from_link[l] * (b0 * mesh.vertices[tri[0]] + b1 * mesh.vertices[tri[1]] +
                                         b2 * mesh.vertices[tri[2]]);
            if (point.z() <= 0) continue;
            const Eigen::Vector2d px = camera.Project(point);
            const int u = int(std::lround(px.x())), v = int(std::lround(px.y()));
            if (u < 0 || v < 0 || u >= camera.width || v >= camera.height) continue;
            if (link_id.at<int>(v, u) != int(l) ||
                std::fabs(depth.at<float>(v, u) - point.z()) > 0.01) {
              continue;  // hidden in the first frame
            }
            cv::Mat patch;
            cv::getRectSubPix(color, cv::Size(1, 1), cv::Point2f(float(px.x()), float(px.y())),
                              patch);
            texture.at<cv::Vec3b>(y, x) = patch.at<cv::Vec3b>(0, 0);
            mask.at<uchar>(y, x) = 255;
          }
        }
      }
    }
    result.textures.push_back(texture);
    result.masks.push_back(mask);
  }
  return result;
}

}  // namespace mimic
