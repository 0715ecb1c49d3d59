// Motion capture as a trajectory source: a clip (BVH, or any animated file
// assimp reads) read through assimp, and a model's links driven by it.
//
// Units. A clip is in the file's units; MotionSource::unit_scale turns them
// into metres. BVH stores no unit. Measured on the clips Debian ships in
// /usr/share/assimp/models/BVH: the CMU conversions (01_01, 01_03) keep the
// ASF's `length 0.45` unit, 1/0.45 inch, so unit_scale = 0.0254 / 0.45 =
// 0.056444 (upper arm RightArm->RightForeArm 5.2419 units = 0.296 m,
// shoulders 6.5 units = 0.37 m apart, head top 26.6 units = 1.50 m above the
// toes in the T-pose); Boxing_Toes is in centimetres, unit_scale = 0.01
// (upper arm 25.59 = 0.256 m, head top 170 above the toes at frame 0).
//
// Precision. assimp stores keys in float (ai_real) and builds a BVH key's
// rotation in float: ~1e-7 rad per key, positions to ~1e-7 relative.
// WorldFromNode composes in double, so a world frame is as exact as the
// float keys allow, no better (CMU hands: within 1e-6 rad and 1e-6 of their
// distance from the origin of an exact reading of the file).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <map>
#include <string>
#include <vector>

#include "mimic/core/geometry.h"
#include "mimic/model/model.h"

namespace mimic {

// A motion-capture clip: the skeleton's node hierarchy and its animation
// (the file's first, when it has several).
class MotionClip {
 public:
  // Throws mimic::Error naming the file for a missing or unreadable file
  // ("PATH: no such file", "PATH: assimp cannot read it (...)"), a file
  // without animation ("PATH: no animation"), an animation without a tick
  // rate, and scaled (non-rigid) node frames.
  static MotionClip Load(const std::string& path);

  const std::string& path() const { return path_; }
  double duration() const { return duration_; }          // seconds, first key to last
  double key_interval() const { return key_interval_; }  // seconds: 1 / the clip's frame rate
  // Every key's time (seconds from the clip's start), sorted, once each.
  const std::vector<double>& key_times() const { return key_times_; }
  // The topmost animated node (BVH: the ROOT, e.g. Hips).
  const std::string& root_node() const { return nodes_[root_].name; }
  // The skeleton's up axis, unit: the file's UpAxis metadata when it has
  // one, else +Y (BVH's and assimp's convention).
  const Eigen::Vector3d& world_up() const { return world_up_; }

  bool HasNode(const std::string& name) const { return index_.count(name) > 0; }
  // Depth-first, parents first. BVH joints keep their names; an End Site
  // becomes "EndSite_<its joint>".
  std::vector<std::string> NodeNames() const;
  // Empty for the hierarchy's root. Throws Error naming the node when absent.
  std::string ParentOf(const std::string& node) const;

  // The node's frame in the skeleton's world frame at time T (seconds from
  // the clip's start, clamped into [0, duration]), in the file's units.
  // Between keys rotations are slerped (shortest arc), positions
  // interpolated linearly; nodes without an animation channel keep their
  // file transform. Throws Error naming the node and file when absent.
  Rigid3d WorldFromNode(const std::string& node, double t) const;

 private:
  MotionClip() = default;  // only Load makes one: a clip always has nodes

  struct Node {
    std::string name;
    int parent = -1;
    Rigid3d rest;      // the node's transform in its parent without animation
    int channel = -1;  // index into channels_, -1 for none
  };
  // One node's keys; times in seconds from the clip's start.
  struct Channel {
    std::vector<double> position_times;
    std::vector<Eigen::Vector3d> positions;
    std::vector<double> rotation_times;
    std::vector<Eigen::Quaterniond> rotations;
  };

  int NodeIndex(const std::string& name) const;
  Rigid3d LocalAt(const Node& node, double clip_time) const;

  std::string path_;
  std::vector<Node> nodes_;  // depth-first, parents first
  std::vector<Channel> channels_;
  std::map<std::string, int> index_;  // the first node of each name, as assimp's FindNode
  std::map<std::string, int> name_count_;
  std::vector<double> key_times_;
  double duration_ = 0;
  double key_interval_ = 0;
  int root_ = 0;
  Eigen::Vector3d world_up_ = Eigen::Vector3d::UnitY();
};

// What a scenario's `motion:` block says. SampleMotion's messages name the
// clip's path; `file` is what the caller loads.
struct MotionSource {
  std::string file;  // absolute path
  // Model joint name -> skeleton node, e.g. shoulder -> RightArm,
  // elbow -> RightForeArm, wrist -> RightHand (CMU).
  std::map<std::string, std::string> joint_nodes;
  double start = 0;       // seconds into the clip
  double time_scale = 1;  // clip seconds per real second: 0.5 plays the motion at half speed
  double unit_scale = 1;  // file units -> metres: CMU 0.0254 / 0.45, Boxing_Toes 0.01 (see above)
};

// A model's links driven by a clip, in the skeleton's world frame, metres.
struct MotionTrack {
  std::vector<double> times;         // [frame]: clip seconds
  std::vector<double> link_lengths;  // [link], Model::links order: the skeleton's bones
  // [frame][link]: the link frame of model.h: origin at the proximal joint's
  // node, +z towards the distal joint's node, the twist of the proximal
  // node's frame.
  std::vector<std::vector<Rigid3d>> world_from_link;
  std::vector<std::string> joint_names;                       // Model::JointNames()
  std::vector<std::vector<Eigen::Vector3d>> joint_positions;  // [frame][joint]
  std::string root_node;                                      // MotionClip::root_node()
  std::vector<Eigen::Vector3d> root_positions;                // [frame]
  Eigen::Vector3d world_up = Eigen::Vector3d::UnitY();        // unit
};

// Samples FRAMES frames at FPS: frame f shows the clip at
// SOURCE.start + f * SOURCE.time_scale / FPS seconds. A link's rotation is
// its proximal node's world rotation times a constant rotation (the minimal
// one taking the bone's direction in that node's frame to +z); its distal
// node must sit at a fixed offset in the proximal node's frame over the whole
// clip (1e-9 relative), which is its length. The distal joint is
// Link::end_joint, else the first child link's joint.
// Throws mimic::Error "FILE: FIELD: what" (FILE the clip, FIELD one of
// SOURCE's or frames/fps) for: a joint the model lacks or a node the
// skeleton lacks (joint_nodes.elbow), a model joint without a node, a link
// without a distal joint, a bone that is not rigid or has zero length
// (naming both nodes), a start past the end, frames running past the end
// (saying how many fit), non-positive frames, fps or scales.
MotionTrack SampleMotion(const MotionClip& clip, const MotionSource& source, const Model& model,
                         int frames, double fps);

}  // namespace mimic
