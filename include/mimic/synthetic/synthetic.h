// Synthetic scenarios: a model moving along a known trajectory in front of a
// camera, rendered to a sequence folder with its ground truth. Everything in
// mimic is tested against such sequences.
#pragma once

#include <Eigen/Core>
#include <atomic>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "mimic/core/camera.h"
#include "mimic/model/model.h"
#include "mimic/model/render.h"
#include "mimic/synthetic/image_effects.h"
#include "mimic/synthetic/motion_capture.h"

namespace mimic {

// A keyframe of the trajectory. Offsets are relative to the scenario's
// initial articulation: the root's translation (camera frame, metres) and,
// per link, a rotation vector (radians) applied in the link's own frame
// (for a child: about its joint, after its initial rotation on the parent).
struct Keyframe {
  int frame = 0;
  Eigen::Vector3d root_translation = Eigen::Vector3d::Zero();
  std::map<std::string, Eigen::Vector3d> rotations;
};

// A sinusoidal term added on top of the keyframes:
// amplitude * sin(2 pi frame / period + phase) on one axis of one target.
struct Oscillation {
  std::string target;  // "root" (its translation) or a link name (its rotation)
  int axis = 0;        // 0, 1, 2 = x, y, z
  double amplitude = 0;
  double period = 1;  // frames
  double phase = 0;   // radians
};

struct Trajectory {
  Articulation initial;             // frame 0 before any offset
  std::vector<Keyframe> keyframes;  // sorted by frame; interpolated by Catmull-Rom splines
  std::vector<Oscillation> oscillations;

  Articulation At(const Model& model, double frame) const;
};

// A scenario's `motion:` block: a motion-capture clip drives the links, seen
// by a camera at cam_from_world (its `camera_placement:`).
struct ScenarioMotion {
  MotionSource source;
  std::shared_ptr<const MotionClip> clip;
  Rigid3d cam_from_world;
  // Per link: its proximal joint's node and the constant rotation from that
  // node's frame to the link's (SampleMotion's), so a pose at any time is
  // the node's frame turned by it: cheap enough for every sub-frame.
  std::vector<std::string> link_nodes;
  std::vector<Eigen::Matrix3d> node_from_link;
};

struct Scenario {
  std::string name;
  std::string source_path;  // the scenario file, for messages
  Model model;              // already scaled to `dimensions`
  std::map<std::string, LinkDimensions> dimensions;
  Camera camera;
  std::vector<LinkAppearance> appearance;  // one per link
  cv::Mat background;
  Trajectory trajectory;                         // unless `motion` is set
  std::shared_ptr<const ScenarioMotion> motion;  // set: motion capture drives the links
  int frames = 100;
  double fps = 30;         // frame rate the sequence stands for
  double noise_sigma = 0;  // grey levels, per channel, per pixel
  unsigned seed = 1;
  bool color = true;     // false: frames are single-channel grey
  RenderOptions render;  // lambert_shading: the `shading:` effect
  // The other image effects, each off by default.
  IlluminationDrift illumination;
  MotionBlur motion_blur;
  std::shared_ptr<const BackgroundVideo> background_video;  // set: replaces `background`

  // Where every link is at FRAME (fractional between frames: motion blur's
  // sub-frame renders), from the trajectory or the motion capture.
  ModelPose PoseAt(double frame) const;
};

// Reads a scenario file (YAML, see README "Scenario file"); paths inside are
// relative to it. Throws mimic::Error naming the file and the field.
Scenario LoadScenario(const std::string& path);

// Per joint, the frame-to-frame displacement over the sequence: its
// largest, median and 95th percentile (linear interpolation between ranks,
// as numpy.percentile's default); 0 for a single frame.
struct DisplacementStats {
  std::string joint;
  double max_3d = 0, median_3d = 0, p95_3d = 0;           // metres
  double max_image = 0, median_image = 0, p95_image = 0;  // pixels
};

struct GenerationReport {
  std::string output_dir;
  int frames = 0;
  double seconds = 0;
  std::vector<DisplacementStats> displacement;
};

// Renders the scenario into a sequence folder (README "Sequence folder").
// The folder is written under a temporary name beside `output_dir` and
// renamed at the end, so a failed run leaves nothing that looks complete.
// An existing sequence folder at `output_dir` is replaced; any other
// existing path is refused. Deterministic: the same scenario and seed give
// byte-identical files.
// `cancel`, when given and set (e.g. by a signal handler), stops the run at
// the next frame: mimic::Error("interrupted"), the temporary folder removed.
GenerationReport GenerateSequence(const Scenario& scenario, const std::string& output_dir,
                                  const std::atomic<bool>* cancel = nullptr);

// One rendered frame, exactly as GenerateSequence writes it (CV_8UC1/3).
cv::Mat RenderScenarioFrame(const Scenario& scenario, const Renderer& renderer, int frame);

// Joint positions of every frame, without rendering.
std::vector<std::vector<JointPosition>> ScenarioJointTrack(const Scenario& scenario);
std::vector<DisplacementStats> MeasureDisplacement(
    const Camera& camera, const std::vector<std::vector<JointPosition>>& track);

}  // namespace mimic
