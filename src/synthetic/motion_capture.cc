#include "mimic/synthetic/motion_capture.h"

#include <assimp/anim.h>
#include <assimp/metadata.h>
#include <assimp/scene.h>

#include <algorithm>
#include <assimp/Importer.hpp>
#include <cmath>
#include <filesystem>
#include <functional>
#include <set>

#include "core/text_format.h"
#include "mimic/core/error.h"

namespace mimic {
namespace {

// A node's frame without its scale; false when it is scaled or sheared.
bool RigidFromMatrix(const aiMatrix4x4& m, Rigid3d* rigid) {
  Eigen::Matrix3d r;
  r << m.a1, m.a2, m.a3, m.b1, m.b2, m.b3, m.c1, m.c2, m.c3;
  // Float matrices are orthonormal to ~1e-7; a unit's scale is far off.
  if (!((r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < 1e-5) ||
      !(r.determinant() > 0)) {
    return false;
  }
  rigid->rotation = Eigen::Quaterniond(r).normalized().toRotationMatrix();
  rigid->translation = Eigen::Vector3d(m.a4, m.b4, m.c4);
  return true;
}

// The index of the segment [times[i], times[i+1]] holding T and the fraction
// along it; T outside the keys clamps to the first or last key (fraction 0).
void Bracket(const std::vector<double>& times, double t, size_t* i, double* fraction) {
  *fraction = 0;
  if (times.size() < 2 || t <= times.front()) {
    *i = 0;
    return;
  }
  if (t >= times.back()) {
    *i = times.size() - 1;
    return;
  }
  *i = static_cast<size_t>(std::upper_bound(times.begin(), times.end(), t) - times.begin()) - 1;
  *fraction = (t - times[*i]) / (times[*i + 1] - times[*i]);
}

// The up axis from FBX-style metadata (UpAxis 0/1/2, UpAxisSign +-1).
Eigen::Vector3d UpAxis(const aiScene& scene) {
  Eigen::Vector3d up = Eigen::Vector3d::UnitY();
  if (scene.mMetaData == nullptr) return up;
  int axis = 1, sign = 1;
  if (!scene.mMetaData->Get(std::string("UpAxis"), axis) || axis < 0 || axis > 2) return up;
  if (!scene.mMetaData->Get(std::string("UpAxisSign"), sign)) sign = 1;
  up = Eigen::Vector3d::Zero();
  up[axis] = sign < 0 ? -1.0 : 1.0;
  return up;
}

}  // namespace

MotionClip MotionClip::Load(const std::string& path) {
  std::error_code error;
  if (!std::filesystem::exists(path, error)) throw Error(path + ": no such file");
  if (!std::filesystem::is_regular_file(path, error)) throw Error(path + ": not a regular file");

  Assimp::Importer importer;
  // No skeleton mesh: only the nodes and the animation are used. No
  // post-processing: none of it touches nodes or keys that we need.
  importer.SetPropertyInteger(AI_CONFIG_IMPORT_NO_SKELETON_MESHES, 1);
  const aiScene* scene = importer.ReadFile(path, 0);
  if (scene == nullptr || scene->mRootNode == nullptr) {
    throw Error(path + ": assimp cannot read it (" + OneLine(importer.GetErrorString()) + ")");
  }
  if (scene->mNumAnimations == 0 || scene->mAnimations[0] == nullptr ||
      scene->mAnimations[0]->mNumChannels == 0) {
    throw Error(path + ": no animation");
  }
  const aiAnimation& animation = *scene->mAnimations[0];
  // Key times are in ticks. assimp's BVH importer puts key k at tick k and
  // sets mTicksPerSecond = 1 / Frame Time (read as float); a file that gives
  // no rate (0) cannot be placed in time.
  const double ticks_per_second = animation.mTicksPerSecond;
  if (!(ticks_per_second > 0 && std::isfinite(ticks_per_second))) {
    throw Error(path + ": the animation has no frame rate (ticks per second " +
                FormatNumber(ticks_per_second) + "; a BVH's Frame Time must be positive)");
  }

  MotionClip clip;
  clip.path_ = path;
  clip.world_up_ = UpAxis(*scene);
  std::function<void(const aiNode*, int)> add = [&](const aiNode* ai_node, int parent) {
    Node node;
    node.name = ai_node->mName.C_Str();
    node.parent = parent;
    if (!RigidFromMatrix(ai_node->mTransformation, &node.rest)) {
      throw Error(path + ": node '" + node.name +
                  "' is scaled; only rigid skeletons are supported");
    }
    const int index = static_cast<int>(clip.nodes_.size());
    clip.nodes_.push_back(node);
    clip.index_.emplace(node.name, index);
    ++clip.name_count_[node.name];
    for (unsigned c = 0; c < ai_node->mNumChildren; ++c) add(ai_node->mChildren[c], index);
  };
  add(scene->mRootNode, -1);

  std::set<double> ticks;
  for (unsigned c = 0; c < animation.mNumChannels; ++c) {
    const aiNodeAnim* ai_channel = animation.mChannels[c];
    if (ai_channel == nullptr) continue;
    const std::string name = ai_channel->mNodeName.C_Str();
    const auto found = clip.index_.find(name);
    if (found == clip.index_.end()) {
      throw Error(path + ": the animation moves node '" + name + "', which is not in the skeleton");
    }
    Channel channel;
    for (unsigned k = 0; k < ai_channel->mNumPositionKeys; ++k) {
      const aiVectorKey& key = ai_channel->mPositionKeys[k];
      ticks.insert(key.mTime);
      channel.position_times.push_back(key.mTime);
      channel.positions.emplace_back(key.mValue.x, key.mValue.y, key.mValue.z);
    }
    for (unsigned k = 0; k < ai_channel->mNumRotationKeys; ++k) {
      const aiQuatKey& key = ai_channel->mRotationKeys[k];
      ticks.insert(key.mTime);
      channel.rotation_times.push_back(key.mTime);
      // Float quaternions are unit to ~1e-7 only.
      channel.rotations.push_back(
          Eigen::Quaterniond(key.mValue.w, key.mValue.x, key.mValue.y, key.mValue.z).normalized());
    }
    for (unsigned k = 0; k < ai_channel->mNumScalingKeys; ++k) {
      const aiVector3D& s = ai_channel->mScalingKeys[k].mValue;
      if (!((Eigen::Vector3d(s.x, s.y, s.z) - Eigen::Vector3d::Ones()).cwiseAbs().maxCoeff() <
            1e-5)) {
        throw Error(path + ": the animation scales node '" + name +
                    "'; only rigid skeletons are supported");
      }
    }
    clip.nodes_[found->second].channel = static_cast<int>(clip.channels_.size());
    clip.channels_.push_back(std::move(channel));
  }
  if (ticks.empty()) throw Error(path + ": no animation");

  // Seconds from the first key. Keys must rise for interpolation.
  const double first_tick = *ticks.begin();
  const auto seconds = [&](double tick) { return (tick - first_tick) / ticks_per_second; };
  for (Channel& channel : clip.channels_) {
    for (std::vector<double>* times : {&channel.position_times, &channel.rotation_times}) {
      for (double& t : *times) t = seconds(t);
      if (!std::is_sorted(times->begin(), times->end())) {
        throw Error(path + ": the animation's keys are not in time order");
      }
    }
  }
  for (double tick : ticks) clip.key_times_.push_back(seconds(tick));
  clip.duration_ = clip.key_times_.back();
  size_t most_keys = 0;
  for (const Channel& channel : clip.channels_) {
    most_keys = std::max({most_keys, channel.position_times.size(), channel.rotation_times.size()});
  }
  clip.key_interval_ =
      most_keys >= 2 ? clip.duration_ / static_cast<double>(most_keys - 1) : 1.0 / ticks_per_second;
  // The topmost animated node; depth-first order puts it first among them.
  clip.root_ = 0;
  for (size_t i = 0; i < clip.nodes_.size(); ++i) {
    if (clip.nodes_[i].channel >= 0) {
      clip.root_ = static_cast<int>(i);
      break;
    }
  }
  return clip;
}

std::vector<std::string> MotionClip::NodeNames() const {
  std::vector<std::string> names;
  for (const Node& node : nodes_) names.push_back(node.name);
  return names;
}

int MotionClip::NodeIndex(const std::string& name) const {
  const auto found = index_.find(name);
  if (found == index_.end()) throw Error(path_ + ": no node '" + name + "'");
  if (name_count_.at(name) > 1) {
    throw Error(path_ + ": node name '" + name + "' is not unique in the skeleton");
  }
  return found->second;
}

std::string MotionClip::ParentOf(const std::string& node) const {
  const int parent = nodes_[NodeIndex(node)].parent;
  return parent < 0 ? std::string() : nodes_[parent].name;
}

Rigid3d MotionClip::LocalAt(const Node& node, double clip_time) const {
  if (node.channel < 0) return node.rest;
  const Channel& channel = channels_[node.channel];
  Rigid3d local = node.rest;
  size_t i = 0;
  double f = 0;
  if (!channel.positions.empty()) {
    Bracket(channel.position_times, clip_time, &i, &f);
    local.translation = channel.positions[i];
    if (f != 0) local.translation += f * (channel.positions[i + 1] - channel.positions[i]);
  }
  if (!channel.rotations.empty()) {
    Bracket(channel.rotation_times, clip_time, &i, &f);
    // Eigen's slerp takes the shorter arc, whatever the keys' signs.
    const Eigen::Quaterniond q =
        f == 0 ? channel.rotations[i] : channel.rotations[i].slerp(f, channel.rotations[i + 1]);
    local.rotation = q.toRotationMatrix();
  }
  return local;
}

Rigid3d MotionClip::WorldFromNode(const std::string& node, double t) const {
  const int index = NodeIndex(node);
  const double clip_time = std::clamp(t, 0.0, duration_);
  Rigid3d world = LocalAt(nodes_[index], clip_time);
  for (int p = nodes_[index].parent; p >= 0; p = nodes_[p].parent) {
    world = LocalAt(nodes_[p], clip_time) * world;
  }
  return world;
}

MotionTrack SampleMotion(const MotionClip& clip, const MotionSource& source, const Model& model,
                         int frames, double fps) {
  const std::string& file = clip.path();
  const auto fail = [&](const std::string& field, const std::string& what) {
    throw Error(file + ": " + field + ": " + what);
  };
  const auto require_positive = [&](const std::string& field, double value) {
    if (!(value > 0 && std::isfinite(value)))
      fail(field, "must be positive, got " + FormatNumber(value));
  };
  if (frames <= 0) fail("frames", "must be positive, got " + std::to_string(frames));
  require_positive("fps", fps);
  require_positive("time_scale", source.time_scale);
  require_positive("unit_scale", source.unit_scale);
  if (!(source.start >= 0 && std::isfinite(source.start))) {
    fail("start", "must be >= 0 seconds, got " + FormatNumber(source.start));
  }

  // Every model joint has a node, every entry names a model joint and a node.
  const std::vector<std::string> joints = model.JointNames();
  for (const auto& [joint, node] : source.joint_nodes) {
    if (std::find(joints.begin(), joints.end(), joint) == joints.end()) {
      fail("joint_nodes." + joint, "the model '" + model.name + "' has no joint '" + joint + "'");
    }
    if (!clip.HasNode(node)) fail("joint_nodes." + joint, "no node '" + node + "' in the skeleton");
  }
  for (const std::string& joint : joints) {
    if (!source.joint_nodes.count(joint)) {
      fail("joint_nodes", "no node for the model's joint '" + joint + "'");
    }
  }

  // Time: frame f at start + f * time_scale / fps, all inside the clip.
  const double step = source.time_scale / fps;
  const double end = clip.duration();
  const double slack = 1e-9 * std::max(1.0, end);  // rounding in the products
  if (source.start > end + slack) {
    fail("start",
         FormatNumber(source.start) + " s is past the clip's end (" + FormatNumber(end) + " s)");
  }
  const double last = source.start + (frames - 1) * step;
  if (last > end + slack) {
    const int fit = static_cast<int>(std::floor((end - source.start) / step + 1e-9)) + 1;
    fail("frames", std::to_string(frames) + " frames at " + FormatNumber(fps) +
                       " fps (time_scale " + FormatNumber(source.time_scale) + ") from " +
                       FormatNumber(source.start) + " s run past the clip's end (" +
                       FormatNumber(end) + " s); " + std::to_string(fit) + " fit");
  }

  // Bones: the distal node's offset in the proximal node's frame, the same
  // at every key (between keys it then stays: lerp and slerp of equal
  // values), gives the link's length and its constant rotation.
  const size_t n = model.links.size();
  std::vector<std::string> proximal(n), distal(n);
  std::vector<Eigen::Matrix3d> node_from_link(n);
  MotionTrack track;
  track.link_lengths.resize(n);
  for (size_t l = 0; l < n; ++l) {
    const Link& link = model.links[l];
    std::string end_joint = link.end_joint;
    if (end_joint.empty()) {
      const std::vector<int> children = model.Children(static_cast<int>(l));
      if (children.empty()) {
        fail("joint_nodes", "the model's link '" + link.name + "' has no distal joint");
      }
      end_joint = model.links[children.front()].joint;
    }
    proximal[l] = source.joint_nodes.at(link.joint);
    distal[l] = source.joint_nodes.at(end_joint);
    const std::string bone =
        "the bone '" + proximal[l] + "' -> '" + distal[l] + "' (link '" + link.name + "')";
    const auto offset_at = [&](double t) {
      return (clip.WorldFromNode(proximal[l], t).Inverse() * clip.WorldFromNode(distal[l], t))
          .translation;
    };
    const Eigen::Vector3d offset = offset_at(0);
    const double length = offset.norm();
    if (!(length > 0)) fail("joint_nodes", bone + " has zero length");
    double moved = 0;
    for (double t : clip.key_times()) moved = std::max(moved, (offset_at(t) - offset).norm());
    if (moved > 1e-9 * length) {
      fail("joint_nodes", bone + " is not rigid: '" + distal[l] + "' moves by " +
                              FormatNumber(moved) + " file units in the frame of '" + proximal[l] +
                              "' (length " + FormatNumber(length) + ")");
    }
    track.link_lengths[l] = length * source.unit_scale;
    // The rotation taking +z to the bone's direction: link to node.
    node_from_link[l] =
        Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), offset / length)
            .toRotationMatrix();
  }

  track.joint_names = joints;
  track.root_node = clip.root_node();
  track.world_up = clip.world_up().normalized();
  const double s = source.unit_scale;
  for (int f = 0; f < frames; ++f) {
    // (f * time_scale) / fps: time_scale 0.5 at frame 2k gives time_scale 1's frame k exactly.
    const double t = std::min(source.start + (f * source.time_scale) / fps, end);
    track.times.push_back(t);
    std::vector<Rigid3d> links(n);
    for (size_t l = 0; l < n; ++l) {
      const Rigid3d world_from_node = clip.WorldFromNode(proximal[l], t);
      links[l] =
          Rigid3d(world_from_node.rotation * node_from_link[l], s * world_from_node.translation);
    }
    track.world_from_link.push_back(std::move(links));
    std::vector<Eigen::Vector3d> positions;
    for (const std::string& joint : joints) {
      positions.push_back(s * clip.WorldFromNode(source.joint_nodes.at(joint), t).translation);
    }
    track.joint_positions.push_back(std::move(positions));
    track.root_positions.push_back(s * clip.WorldFromNode(track.root_node, t).translation);
  }
  return track;
}

}  // namespace mimic
