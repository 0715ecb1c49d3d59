// Synthetic scenarios: a model moving along a known trajectory in front of a
// camera, rendered to a sequence folder with its ground truth. Everything in
// mimic is tested against such sequences.
#pragma once

#include <Eigen/Core>
#include <atomic>
#include <map>
#include <string>
#include <vector>

#include "mimic/core/camera.h"
#include "mimic/model/model.h"
#include "mimic/model/render.h"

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

struct Scenario {
  std::string name;
  std::string source_path;  // the scenario file, for messages
  Model model;              // already scaled to `dimensions`
  std::map<std::string, LinkDimensions> dimensions;
  Camera camera;
  std::vector<LinkAppearance> appearance;  // one per link
  cv::Mat background;
  Trajectory trajectory;
  int frames = 100;
  double fps = 30;         // frame rate the sequence stands for
  double noise_sigma = 0;  // grey levels, per channel, per pixel
  unsigned seed = 1;
  bool color = true;  // false: frames are single-channel grey
  RenderOptions render;
};

// Reads a scenario file (YAML, see README "Scenario file"); paths inside are
// relative to it. Throws mimic::Error naming the file and the field.
Scenario LoadScenario(const std::string& path);

// Per-joint maxima over the sequence of the frame-to-frame displacement.
struct DisplacementStats {
  std::string joint;
  double max_3d = 0;     // metres
  double max_image = 0;  // pixels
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
