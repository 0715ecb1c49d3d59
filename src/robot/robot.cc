#include "mimic/robot/robot.h"

#include <console_bridge/console.h>
#include <urdf_parser/urdf_parser.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <mutex>
#include <sstream>
#include <tuple>
#include <utility>

#include "core/markup_checks.h"
#include "core/text_format.h"
#include "mimic/core/error.h"

namespace mimic {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// ---------------------------------------------------------------------------
// Reading the URDF

// urdfdom says why it refuses a file only through console_bridge: keep its
// first error for the one-line message, and keep its chatter off stderr.
class LogCapture : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char* /*file*/,
           int /*line*/) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_ERROR && first_error.empty()) {
      first_error = text;
    }
  }
  std::string first_error;
};

urdf::ModelInterfaceSharedPtr ParseUrdf(const std::string& path) {
  std::error_code error;
  if (!std::filesystem::exists(path, error)) throw Error(path + ": no such file");
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  if (!in || text.str().empty()) throw Error(path + ": cannot read it");
  // TinyXML, under urdfdom, recurses once per element nesting: 100,000 levels
  // in 700 kB overflowed the stack. A URDF nests 5 deep.
  if (const std::string why = CheckXmlNesting(text.str()); !why.empty()) {
    throw Error(path + ": " + why);
  }

  // The output handler is global: one parse at a time swaps it.
  static std::mutex mutex;
  const std::lock_guard<std::mutex> lock(mutex);
  console_bridge::OutputHandler* const previous = console_bridge::getOutputHandler();
  LogCapture capture;
  console_bridge::useOutputHandler(&capture);
  urdf::ModelInterfaceSharedPtr model;
  std::string why;
  try {
    model = urdf::parseURDF(text.str());
  } catch (const std::exception& e) {  // parseURDF catches most, not all
    why = e.what();
  }
  console_bridge::useOutputHandler(previous);
  if (!model) {
    if (why.empty()) why = capture.first_error.empty() ? "unknown error" : capture.first_error;
    throw Error(path + ": not a valid URDF: " + OneLine(why));
  }
  return model;
}

Rigid3d ToRigid(const urdf::Pose& pose, const std::string& where) {
  // urdfdom stores the rpy as the quaternion of Rz(yaw) Ry(pitch) Rx(roll).
  const Eigen::Quaterniond q(pose.rotation.w, pose.rotation.x, pose.rotation.y, pose.rotation.z);
  const Eigen::Vector3d t(pose.position.x, pose.position.y, pose.position.z);
  if (!q.coeffs().allFinite() || !t.allFinite() || q.norm() < 1e-9) {
    throw Error(where + ": origin is not finite");
  }
  return Rigid3d(q.normalized().toRotationMatrix(), t);
}

// `package://PKG/rest` is `<urdf folder>/rest`: the layout of
// data/robots/r2, which ships its package's folder as the URDF's folder.
std::string ResolveMesh(const std::string& name, const std::filesystem::path& urdf_dir) {
  const std::string package = "package://", file = "file://";
  if (name.rfind(package, 0) == 0) {
    const size_t slash = name.find('/', package.size());
    const std::string rest = slash == std::string::npos ? "" : name.substr(slash + 1);
    return (urdf_dir / rest).lexically_normal().string();
  }
  if (name.rfind(file, 0) == 0) return name.substr(file.size());
  const std::filesystem::path p(name);
  return (p.is_absolute() ? p : (urdf_dir / p)).lexically_normal().string();
}

void Shift(double dz, TriangleMesh* mesh) {
  for (Eigen::Vector3d& v : mesh->vertices) v.z() += dz;
}

// An axis-aligned box centred on the origin: four vertices per face so the
// normals are the faces'.
TriangleMesh MakeBox(const Eigen::Vector3d& size) {
  TriangleMesh mesh;
  const Eigen::Vector3d h = 0.5 * size;
  for (int axis = 0; axis < 3; ++axis) {
    for (const double sign : {1.0, -1.0}) {
      Eigen::Vector3d n = Eigen::Vector3d::Zero();
      n[axis] = sign;
      // u x v = n, so (0, 1, 2), (0, 2, 3) are counter-clockwise from outside.
      Eigen::Vector3d u = Eigen::Vector3d::Zero(), v = Eigen::Vector3d::Zero();
      u[(axis + 1) % 3] = 1;
      v[(axis + 2) % 3] = 1;
      if (sign < 0) std::swap(u, v);
      const Eigen::Vector3d c = n.cwiseProduct(h);
      const Eigen::Vector3d du = u.cwiseProduct(h), dv = v.cwiseProduct(h);
      const int base = static_cast<int>(mesh.vertices.size());
      const double corners[4][2] = {{-1, -1}, {1, -1}, {1, 1}, {-1, 1}};
      for (const auto& k : corners) {
        mesh.vertices.push_back(c + k[0] * du + k[1] * dv);
        mesh.normals.push_back(n);
        mesh.uvs.emplace_back(0.5 * (k[0] + 1), 0.5 * (k[1] + 1));
      }
      mesh.triangles.emplace_back(base, base + 1, base + 2);
      mesh.triangles.emplace_back(base, base + 2, base + 3);
    }
  }
  return mesh;
}

bool Positive(double x) { return std::isfinite(x) && x > 0; }

// A visual's mesh. Cylinders and spheres are the limb primitives, centred as
// URDF centres them (a cylinder's axis is z, from -length/2 to +length/2).
TriangleMesh VisualMesh(const urdf::Geometry& geometry, const std::filesystem::path& urdf_dir,
                        const std::string& where, std::map<std::string, TriangleMesh>* cache,
                        std::string* mesh_file) {
  switch (geometry.type) {
    case urdf::Geometry::BOX: {
      const auto& box = static_cast<const urdf::Box&>(geometry);
      const Eigen::Vector3d size(box.dim.x, box.dim.y, box.dim.z);
      if (!Positive(size.minCoeff())) throw Error(where + ": box size must be positive");
      return MakeBox(size);
    }
    case urdf::Geometry::CYLINDER: {
      const auto& cylinder = static_cast<const urdf::Cylinder&>(geometry);
      if (!Positive(cylinder.length) || !Positive(cylinder.radius)) {
        throw Error(where + ": cylinder length and radius must be positive");
      }
      TriangleMesh mesh = MakeTruncatedCone(cylinder.length, cylinder.radius, cylinder.radius);
      Shift(-0.5 * cylinder.length, &mesh);
      return mesh;
    }
    case urdf::Geometry::SPHERE: {
      const double r = static_cast<const urdf::Sphere&>(geometry).radius;
      if (!Positive(r)) throw Error(where + ": sphere radius must be positive");
      TriangleMesh mesh = MakeEllipsoid(2 * r, r, r);
      Shift(-r, &mesh);
      return mesh;
    }
    case urdf::Geometry::MESH: {
      const auto& file = static_cast<const urdf::Mesh&>(geometry);
      *mesh_file = ResolveMesh(file.filename, urdf_dir);
      // Absent files are tolerated: R2's description names leg meshes that
      // its distribution leaves out, and the rest of the robot is still
      // worth showing. A file that exists but does not load is an error.
      std::error_code error;
      if (!std::filesystem::exists(*mesh_file, error)) return {};
      auto it = cache->find(*mesh_file);
      if (it == cache->end()) {
        try {
          it = cache->emplace(*mesh_file, LoadMesh(*mesh_file)).first;
        } catch (const Error& e) {
          throw Error(where + ": " + e.what());
        }
      }
      TriangleMesh mesh = it->second;
      const Eigen::Vector3d scale(file.scale.x, file.scale.y, file.scale.z);
      if (!scale.allFinite() || scale.cwiseAbs().minCoeff() == 0) {
        throw Error(where + ": mesh scale must be finite and non-zero");
      }
      if (scale != Eigen::Vector3d::Ones()) mesh.Scale(scale);
      return mesh;
    }
  }
  return {};
}

RobotJoint ToJoint(const urdf::Joint& joint, const std::string& where) {
  RobotJoint out;
  out.name = joint.name;
  out.parent_link = joint.parent_link_name;
  out.child_link = joint.child_link_name;
  out.parent_from_joint = ToRigid(joint.parent_to_joint_origin_transform, where);
  out.revolute = joint.type == urdf::Joint::REVOLUTE || joint.type == urdf::Joint::CONTINUOUS;
  if (!out.revolute) return out;  // prismatic, planar, floating: held fixed
  const Eigen::Vector3d axis(joint.axis.x, joint.axis.y, joint.axis.z);
  if (!axis.allFinite() || axis.norm() < 1e-12) throw Error(where + ": axis is zero");
  out.axis = axis.normalized();
  // urdfdom reads an absent velocity as 0: no limit given.
  if (joint.limits && joint.limits->velocity > 0) out.max_velocity = joint.limits->velocity;
  if (joint.type == urdf::Joint::CONTINUOUS) {
    out.lower = -kInf;
    out.upper = kInf;
    return out;
  }
  if (!joint.limits) throw Error(where + ": a revolute joint needs <limit>");
  out.lower = joint.limits->lower;
  out.upper = joint.limits->upper;
  if (std::isnan(out.lower) || std::isnan(out.upper) || out.lower > out.upper) {
    throw Error(where + ": limit lower must not exceed upper");
  }
  return out;
}

}  // namespace

int Robot::JointIndex(const std::string& joint_name) const {
  for (size_t i = 0; i < joints.size(); ++i) {
    if (joints[i].name == joint_name) return static_cast<int>(i);
  }
  return -1;
}

Robot LoadRobot(const std::string& urdf_path, bool load_meshes) {
  const urdf::ModelInterfaceSharedPtr model = ParseUrdf(urdf_path);
  const std::filesystem::path urdf_dir = std::filesystem::path(urdf_path).parent_path();
  Robot robot;
  robot.name = model->getName();
  const urdf::LinkConstSharedPtr root = model->getRoot();
  if (!root) throw Error(urdf_path + ": has no root link");
  // Before the walk below, which recurses once per link of the deepest chain.
  for (const auto& [what, count] :
       {std::pair<const char*, size_t>{"links", model->links_.size()},
        std::pair<const char*, size_t>{"joints", model->joints_.size()}}) {
    if (count > static_cast<size_t>(kMaxRobotLinks)) {
      throw Error(urdf_path + ": " + std::to_string(count) + " " + what + ", more than " +
                  std::to_string(kMaxRobotLinks));
    }
  }
  robot.root_link = root->name;

  std::map<std::string, TriangleMesh> cache;  // R2's 20 fingers share 3 files
  // Depth first from the root, so that parents come before children.
  std::function<void(const urdf::Link&)> visit = [&](const urdf::Link& link) {
    for (size_t v = 0; v < link.visual_array.size(); ++v) {
      const urdf::Visual& visual = *link.visual_array[v];
      if (!visual.geometry) continue;
      const std::string where =
          urdf_path + ": link '" + link.name + "' visual " + std::to_string(v);
      RobotVisual out;
      out.link = link.name;
      out.link_from_visual = ToRigid(visual.origin, where);
      if (load_meshes || visual.geometry->type != urdf::Geometry::MESH) {
        out.mesh = VisualMesh(*visual.geometry, urdf_dir, where, &cache, &out.mesh_file);
      } else {
        out.mesh_file =
            ResolveMesh(static_cast<const urdf::Mesh&>(*visual.geometry).filename, urdf_dir);
      }
      // A texture-only material has urdfdom's default black: keep ours.
      if (const urdf::MaterialSharedPtr& m = visual.material) {
        const urdf::Color& c = m->color;
        if (m->texture_filename.empty() || c.r > 0 || c.g > 0 || c.b > 0) {
          out.color = Eigen::Vector3d(c.b, c.g, c.r);
        }
      }
      robot.visuals.push_back(std::move(out));
    }
    for (const urdf::JointSharedPtr& joint : link.child_joints) {
      robot.joints.push_back(ToJoint(*joint, urdf_path + ": joint '" + joint->name + "'"));
      const urdf::LinkConstSharedPtr child = model->getLink(joint->child_link_name);
      if (child) visit(*child);
    }
  };
  visit(*root);
  return robot;
}

std::map<std::string, Rigid3d> RobotForwardKinematics(const Robot& robot, const Posture& posture) {
  std::map<std::string, Rigid3d> base_from_link;
  base_from_link[robot.root_link] = Rigid3d();
  for (const RobotJoint& joint : robot.joints) {
    const auto parent = base_from_link.find(joint.parent_link);
    if (parent == base_from_link.end()) {
      throw Error("robot '" + robot.name + "': joint '" + joint.name +
                  "' comes before its parent link '" + joint.parent_link + "'");
    }
    Rigid3d base_from_child = parent->second * joint.parent_from_joint;
    if (joint.revolute) {
      const auto angle = posture.find(joint.name);
      if (angle != posture.end() && angle->second != 0) {
        base_from_child.rotation *= Eigen::AngleAxisd(angle->second, joint.axis).toRotationMatrix();
      }
    }
    base_from_link[joint.child_link] = base_from_child;
  }
  return base_from_link;
}

// Links checked against r2.urdf.xml (tests/test_robot.cc): right_shoulder_pitch's
// origin is where j0, j1 and j2's axes meet; right_elbow's is on j3's axis,
// 0.359 m from it; right_wrist_pitch's is on j4's and j5's axes, 0.361 m
// from the elbow, j6's 6.5 mm away. R2's elbow is offset 5.4 cm from the limb
// axes, so these bones are 8.6 degrees off the links' z axes, and the bones
// are in line at right/j3 = -0.30, not at 0.
RobotArm Robonaut2RightArm() {
  RobotArm arm;
  for (int i = 0; i < 7; ++i) arm.joints.push_back("right/j" + std::to_string(i));
  arm.shoulder_link = "right_shoulder_pitch";
  arm.elbow_link = "right_elbow";
  arm.wrist_link = "right_wrist_pitch";
  arm.base_from_body = Eigen::Vector3d(1, -1, -1).asDiagonal();
  return arm;
}

RobotArm MiniArm() {
  RobotArm arm;
  arm.joints = {"right/shoulder_roll", "right/shoulder_pitch", "right/shoulder_yaw", "right/elbow",
                "right/wrist_roll",    "right/wrist_pitch",    "right/wrist_yaw"};
  arm.shoulder_link = "right_shoulder_roll_link";
  arm.elbow_link = "right_elbow_link";
  arm.wrist_link = "right_wrist_link";
  return arm;
}

}  // namespace mimic
