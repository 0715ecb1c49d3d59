#include "mimic/model/model.h"

#include <algorithm>
#include <filesystem>
#include <functional>
#include <set>

#include "core/yaml_io.h"
#include "mimic/core/check.h"
#include "mimic/core/error.h"

namespace mimic {

int Model::LinkIndex(const std::string& name) const {
  for (size_t i = 0; i < links.size(); ++i) {
    if (links[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

std::vector<int> Model::Children(int link) const {
  std::vector<int> children;
  for (size_t i = 0; i < links.size(); ++i) {
    if (links[i].parent == link) children.push_back(static_cast<int>(i));
  }
  return children;
}

std::vector<std::string> Model::JointNames() const {
  std::vector<std::string> names;
  std::set<std::string> proximal;
  for (const Link& link : links) {
    names.push_back(link.joint);
    proximal.insert(link.joint);
  }
  for (const Link& link : links) {
    if (!link.end_joint.empty() && !proximal.count(link.end_joint)) names.push_back(link.end_joint);
  }
  return names;
}

namespace {

struct RawLink {
  Link link;
  std::string parent_name;
  bool has_joint_in_parent = false;
  yaml::Node node;
};

void BuildMesh(Link* link, const yaml::Node& where) {
  if (link->mesh_source.file.empty()) {
    link->mesh_source.primitive.length = link->length;
    link->mesh = MakePrimitive(link->mesh_source.primitive);
    return;
  }
  try {
    link->mesh = LoadMesh(link->mesh_source.file);
  } catch (const Error& e) {
    where.Fail(e.what());
  }
  if (link->mesh_source.file_scale != 1.0) {
    link->mesh.Scale(Eigen::Vector3d::Constant(link->mesh_source.file_scale));
  }
}

MeshSource ReadMeshSource(const yaml::Node& mesh, const std::string& base_dir, double length) {
  MeshSource source;
  if (!mesh.Exists()) mesh.Fail("missing (give a file or a primitive)");
  const yaml::Node file = mesh["file"];
  if (file.Exists()) {
    source.file = yaml::ResolvePath(base_dir, file.String());
    std::error_code ec;
    if (!std::filesystem::is_regular_file(source.file, ec)) {
      file.Fail("no such mesh file " + source.file);
    }
    source.file_scale = mesh["scale"].Double(1.0);
    if (!(source.file_scale > 0)) mesh["scale"].Fail("must be positive");
    return source;
  }
  const yaml::Node type = mesh["primitive"];
  if (!type.Exists()) mesh.Fail("needs either file or primitive");
  if (!ParsePrimitiveType(type.String(), &source.primitive.type)) {
    type.Fail("unknown primitive '" + type.String() + "' (truncated_cone, capsule or ellipsoid)");
  }
  Primitive& p = source.primitive;
  p.length = length;
  p.radius_proximal = mesh["radius_proximal"].Double();
  p.radius_distal = mesh["radius_distal"].Double(p.radius_proximal);
  p.segments = mesh["segments"].Int(p.segments);
  p.rings = mesh["rings"].Int(p.rings);
  if (!(p.radius_proximal > 0)) mesh["radius_proximal"].Fail("must be positive");
  if (!(p.radius_distal > 0)) mesh["radius_distal"].Fail("must be positive");
  if (p.segments < 3 || p.segments > 4096) mesh["segments"].Fail("must be in [3, 4096]");
  if (p.rings < 1 || p.rings > 4096) mesh["rings"].Fail("must be in [1, 4096]");
  return source;
}

}  // namespace

Model LoadModel(const std::string& path) {
  cv::FileStorage storage = yaml::OpenForRead(path);
  const yaml::Node root = yaml::Root(storage, path);
  const std::string base_dir = yaml::DirectoryOf(path);

  Model model;
  model.name = root["name"].String("model");
  const yaml::Node links = root["links"];
  const int count = links.Size();
  if (count == 0) links.Fail("needs at least one link");
  // Before anything is allocated per link: resolving the parents takes
  // count^2 steps and the depth-first order below recurses once per link of
  // the deepest chain, which can be no deeper than the count.
  if (count > kMaxModelLinks) {
    links.Fail(std::to_string(count) + " links, more than " + std::to_string(kMaxModelLinks));
  }

  // A 130-byte file asking for one capsule of 4096 x 4096 took 20 s and over
  // 2 GB; the whole model's primitives are kept to what a tracker can render.
  constexpr long long kMaxPrimitiveVertices = 1LL << 22;
  long long primitive_vertices = 0;
  std::vector<RawLink> raw(count);
  std::set<std::string> link_names;
  std::set<std::string> joint_names;
  for (int i = 0; i < count; ++i) {
    const yaml::Node node = links[i];
    RawLink& r = raw[i];
    r.node = node;
    Link& link = r.link;
    link.name = node["name"].String();
    if (link.name.empty()) node["name"].Fail("must not be empty");
    if (!link_names.insert(link.name).second)
      node["name"].Fail("duplicate link '" + link.name + "'");
    r.parent_name = node["parent"].String("");
    link.joint = node["joint"].String();
    if (link.joint.empty()) node["joint"].Fail("must not be empty");
    if (!joint_names.insert(link.joint).second) {
      node["joint"].Fail("joint '" + link.joint + "' is already another link's joint");
    }
    link.end_joint = node["end"].String("");
    link.length = node["length"].Double();
    if (!(link.length > 0)) node["length"].Fail("must be positive (a zero-length link)");
    r.has_joint_in_parent = node["joint_in_parent"].Exists();
    link.joint_in_parent = node["joint_in_parent"].Vector3(Eigen::Vector3d::Zero());
    link.rest_rotation = RotationFromVector(node["rest_rotation"].Vector3(Eigen::Vector3d::Zero()));
    link.mesh_source = ReadMeshSource(node["mesh"], base_dir, link.length);
    if (link.mesh_source.file.empty()) {
      // Every primitive has at most (segments + 1) x (rings + segments + 3)
      // vertices (the capsule's caps add about segments / 2 rows each).
      const Primitive& p = link.mesh_source.primitive;
      primitive_vertices += static_cast<long long>(p.segments + 1) * (p.rings + p.segments + 3);
      if (primitive_vertices > kMaxPrimitiveVertices) {
        node["mesh"].Fail("the primitives need up to " + std::to_string(primitive_vertices) +
                          " vertices, more than " + std::to_string(kMaxPrimitiveVertices) +
                          " (fewer segments or rings)");
      }
    }
  }

  // Resolve parents, find the root, refuse cycles.
  std::vector<int> parent(count, -1);
  int root_index = -1;
  for (int i = 0; i < count; ++i) {
    if (raw[i].parent_name.empty()) {
      if (root_index >= 0) {
        raw[i].node["parent"].Fail("missing: only one root link is allowed ('" +
                                   raw[root_index].link.name + "' is one)");
      }
      root_index = i;
      continue;
    }
    for (int j = 0; j < count; ++j) {
      if (raw[j].link.name == raw[i].parent_name) parent[i] = j;
    }
    if (parent[i] < 0) raw[i].node["parent"].Fail("unknown parent '" + raw[i].parent_name + "'");
    if (parent[i] == i) raw[i].node["parent"].Fail("a link cannot be its own parent");
  }
  for (int i = 0; i < count; ++i) {
    int steps = 0;
    for (int j = i; j >= 0; j = parent[j]) {
      if (++steps > count) raw[i].node["parent"].Fail("the parents form a cycle");
    }
  }
  if (root_index < 0) links.Fail("no root link (one link must have no parent)");

  // Depth-first order, children in file order.
  std::vector<int> order;
  std::function<void(int)> visit = [&](int i) {
    order.push_back(i);
    for (int j = 0; j < count; ++j) {
      if (parent[j] == i) visit(j);
    }
  };
  visit(root_index);
  std::vector<int> new_index(count, -1);
  for (int k = 0; k < count; ++k) new_index[order[k]] = k;

  for (int k = 0; k < count; ++k) {
    RawLink& r = raw[order[k]];
    Link link = r.link;
    link.parent = parent[order[k]] < 0 ? -1 : new_index[parent[order[k]]];
    if (link.parent >= 0 && !r.has_joint_in_parent) {
      link.joint_in_parent = Eigen::Vector3d(0, 0, raw[parent[order[k]]].link.length);
    }
    BuildMesh(&link, r.node["mesh"]);
    model.links.push_back(std::move(link));
  }
  return model;
}

void SaveModel(const Model& model, const std::string& path) {
  yaml::Writer writer(path);
  cv::FileStorage& fs = writer.fs();
  fs << "name" << model.name;
  fs << "links"
     << "[";
  for (const Link& link : model.links) {
    fs << "{";
    fs << "name" << link.name;
    if (link.parent >= 0) fs << "parent" << model.links[link.parent].name;
    fs << "joint" << link.joint;
    if (!link.end_joint.empty()) fs << "end" << link.end_joint;
    fs << "length" << link.length;
    if (link.parent >= 0) {
      fs << "joint_in_parent"
         << std::vector<double>(link.joint_in_parent.data(), link.joint_in_parent.data() + 3);
    }
    const Eigen::Vector3d rest = RotationVectorFromMatrix(link.rest_rotation);
    if (rest.norm() > 0) fs << "rest_rotation" << std::vector<double>(rest.data(), rest.data() + 3);
    fs << "mesh"
       << "{";
    if (!link.mesh_source.file.empty()) {
      fs << "file" << std::filesystem::absolute(link.mesh_source.file).string();
      fs << "scale" << link.mesh_source.file_scale;
    } else {
      const Primitive& p = link.mesh_source.primitive;
      fs << "primitive" << PrimitiveTypeName(p.type);
      fs << "radius_proximal" << p.radius_proximal;
      fs << "radius_distal" << p.radius_distal;
      fs << "segments" << p.segments;
      fs << "rings" << p.rings;
    }
    fs << "}";
    fs << "}";
  }
  fs << "]";
  writer.Close();
}

LinkDimensions DimensionsOf(const Link& link) {
  LinkDimensions d;
  d.length = link.length;
  if (link.mesh_source.file.empty()) {
    d.radius_proximal = link.mesh_source.primitive.radius_proximal;
    d.radius_distal = link.mesh_source.primitive.radius_distal;
  }
  return d;
}

Model ScaleModel(const Model& model, const std::map<std::string, LinkDimensions>& dimensions) {
  Model scaled = model;
  for (const auto& [name, dims] : dimensions) {
    const int index = scaled.LinkIndex(name);
    if (index < 0) throw Error("dimensions: unknown link '" + name + "'");
    if (!(dims.length > 0)) throw Error("dimensions: " + name + ".length: must be positive");
    if (dims.radius_proximal < 0 || dims.radius_distal < 0) {
      throw Error("dimensions: " + name + ": radii must not be negative");
    }
    Link& link = scaled.links[index];
    const double ratio = dims.length / link.length;
    link.length = dims.length;
    for (int child : scaled.Children(index)) scaled.links[child].joint_in_parent.z() *= ratio;
    if (link.mesh_source.file.empty()) {
      Primitive& p = link.mesh_source.primitive;
      p.length = dims.length;
      if (dims.radius_proximal > 0) p.radius_proximal = dims.radius_proximal;
      if (dims.radius_distal > 0) p.radius_distal = dims.radius_distal;
      link.mesh = MakePrimitive(p);
    } else {
      link.mesh.Scale(Eigen::Vector3d(1, 1, ratio));
    }
  }
  return scaled;
}

Articulation ZeroArticulation(const Model& model) {
  Articulation a;
  a.joint_rotations.assign(model.links.size(), Eigen::Vector3d::Zero());
  return a;
}

ModelPose ForwardKinematics(const Model& model, const Articulation& articulation) {
  MIMIC_CHECK(articulation.joint_rotations.size() == model.links.size());
  ModelPose pose;
  pose.cam_from_link.resize(model.links.size());
  for (size_t i = 0; i < model.links.size(); ++i) {
    const Link& link = model.links[i];
    if (link.parent < 0) {
      pose.cam_from_link[i] = articulation.cam_from_root;
      continue;
    }
    const Rigid3d parent_from_link(
        link.rest_rotation * RotationFromVector(articulation.joint_rotations[i]),
        link.joint_in_parent);
    pose.cam_from_link[i] = pose.cam_from_link[link.parent] * parent_from_link;
  }
  return pose;
}

std::vector<JointPosition> JointPositions(const Model& model, const ModelPose& pose) {
  std::vector<JointPosition> joints;
  std::set<std::string> proximal;
  for (size_t i = 0; i < model.links.size(); ++i) {
    joints.push_back({model.links[i].joint, pose.cam_from_link[i].translation});
    proximal.insert(model.links[i].joint);
  }
  for (size_t i = 0; i < model.links.size(); ++i) {
    const Link& link = model.links[i];
    if (link.end_joint.empty() || proximal.count(link.end_joint)) continue;
    joints.push_back({link.end_joint, pose.cam_from_link[i] * Eigen::Vector3d(0, 0, link.length)});
  }
  return joints;
}

}  // namespace mimic
