// The articulated model: an immutable tree of rigid links joined by
// spherical joints (Model), and the per-frame state of where each link is
// (ModelPose). Forward kinematics is a free function from one to the other.
//
// Link frame: origin at the link's proximal joint (the point where it hangs
// on its parent; for the root, its own first joint), +z along the limb to
// its distal end at z = length (see mesh.h).
#pragma once

#include <Eigen/Core>
#include <map>
#include <string>
#include <vector>

#include "mimic/core/geometry.h"
#include "mimic/model/mesh.h"

namespace mimic {

// Where a link's surface comes from: a mesh file (in link coordinates,
// scaled by `file_scale`) or a primitive built from the link's dimensions.
struct MeshSource {
  std::string file;  // absolute path; empty for a primitive
  double file_scale = 1.0;
  Primitive primitive;  // used when file is empty
};

struct Link {
  std::string name;
  int parent = -1;        // index into Model::links; -1 for the root
  std::string joint;      // name of the proximal joint, at the link origin
  std::string end_joint;  // name of the distal point at (0, 0, length); may be empty
  double length = 0;      // metres, > 0
  Eigen::Vector3d joint_in_parent = Eigen::Vector3d::Zero();
  // parent_from_link rotation when the articulation's joint rotation is zero.
  Eigen::Matrix3d rest_rotation = Eigen::Matrix3d::Identity();
  MeshSource mesh_source;
  TriangleMesh mesh;
};

struct Model {
  std::string name;
  std::vector<Link> links;  // depth-first: every parent before its children

  int LinkIndex(const std::string& name) const;  // -1 when absent
  std::vector<int> Children(int link) const;
  // Joint names in a fixed order: each link's proximal joint, then each
  // distal end that is no other link's joint.
  std::vector<std::string> JointNames() const;
};

// A person's measured link dimensions (metres); radii of 0 keep the model's.
struct LinkDimensions {
  double length = 0;
  double radius_proximal = 0;
  double radius_distal = 0;
};

// The most links a model file may have (an arm has 3 or 4, a whole body
// about 20): a chain can be no deeper.
constexpr int kMaxModelLinks = 256;

// Reads a model file (YAML, see README "Model file"). Mesh file paths are
// relative to the model file. Throws mimic::Error naming the file and field
// for an unknown parent, a cycle, a zero-length link, a missing mesh file,
// duplicate names, more than kMaxModelLinks links and malformed values.
Model LoadModel(const std::string& path);
// Writes a model file that LoadModel reads back to the same model.
void SaveModel(const Model& model, const std::string& path);

// Scales links to a person's dimensions: lengths (and the positions of the
// children's joints along the parent) and, for primitives, radii. Throws
// mimic::Error for an unknown link or a non-positive length.
Model ScaleModel(const Model& model, const std::map<std::string, LinkDimensions>& dimensions);
LinkDimensions DimensionsOf(const Link& link);

// Where every link is in one frame.
struct ModelPose {
  std::vector<Rigid3d> cam_from_link;  // one per link, same order as Model::links
};

// The generalised coordinates of the tree: the root's pose and every other
// link's rotation about its joint relative to its rest orientation on the
// parent (a rotation vector in the link's rest frame).
struct Articulation {
  Rigid3d cam_from_root;
  std::vector<Eigen::Vector3d> joint_rotations;  // one per link; the root's is unused
};

Articulation ZeroArticulation(const Model& model);
ModelPose ForwardKinematics(const Model& model, const Articulation& articulation);

struct JointPosition {
  std::string name;
  Eigen::Vector3d position_in_cam;
};
// Joint positions in the camera frame, in Model::JointNames() order.
std::vector<JointPosition> JointPositions(const Model& model, const ModelPose& pose);

}  // namespace mimic
