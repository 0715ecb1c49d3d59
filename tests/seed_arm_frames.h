// What the tracker tests share: seed_arm's scenario, its grey frames as
// mimic-synth writes them (rendered once), its true pose and init data, the
// distance of an estimate's joints from the truth, pose equality, and a
// whole scenario tracked.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <opencv2/imgproc.hpp>
#include <string>
#include <utility>
#include <vector>

#include "mimic/synthetic/synthetic.h"
#include "mimic/tracking/tracker.h"

namespace mimic {

inline const std::string& SeedArmPath() {
  static const std::string path = std::string(MIMIC_DATA_DIR) + "/scenarios/seed_arm.yaml";
  return path;
}

inline const Scenario& SeedArm() {
  static const Scenario* scenario = new Scenario(LoadScenario(SeedArmPath()));
  return *scenario;
}

inline cv::Mat ToGrey(const cv::Mat& image) {
  if (image.channels() == 1) return image;
  cv::Mat grey;
  cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);  // as the frame sources convert
  return grey;
}

// Grey frame k of seed_arm exactly as mimic-synth writes it, rendered once.
inline const cv::Mat& SeedFrame(int k) {
  static std::map<int, cv::Mat>* cache = new std::map<int, cv::Mat>;
  auto it = cache->find(k);
  if (it == cache->end()) {
    const Scenario& s = SeedArm();
    const Renderer renderer(s.camera, s.render);
    it = cache->emplace(k, ToGrey(RenderScenarioFrame(s, renderer, k))).first;
  }
  return it->second;
}

inline ModelPose TruePose(const Scenario& s, int k) { return s.PoseAt(k); }

// What mimic-synth writes to init.yaml: frame 0's joint pixels and the
// scenario's link dimensions.
inline InitData TrueInit(const Scenario& s) {
  InitData init;
  for (const JointPosition& j : JointPositions(s.model, TruePose(s, 0))) {
    init.joint_pixels[j.name] = s.camera.Project(j.position_in_cam);
  }
  init.dimensions = s.dimensions;
  init.source_path = "true-init";
  return init;
}

// The largest distance of the first JOINTS joints (all: -1) from the truth.
inline double MaxJointError(const FrameEstimate& e, const std::vector<JointPosition>& truth,
                            int joints = -1) {
  EXPECT_EQ(e.joints.size(), truth.size());
  size_t n = std::min(e.joints.size(), truth.size());
  if (joints >= 0) n = std::min(n, size_t(joints));
  double worst = 0;
  for (size_t j = 0; j < n; ++j) {
    EXPECT_EQ(e.joints[j].name, truth[j].name);
    worst = std::max(worst, (e.joints[j].position_in_cam - truth[j].position_in_cam).norm());
  }
  return worst;
}

// Exactly the same pose, link by link.
inline bool SamePose(const ModelPose& a, const ModelPose& b) {
  if (a.cam_from_link.size() != b.cam_from_link.size()) return false;
  for (size_t l = 0; l < a.cam_from_link.size(); ++l) {
    if (a.cam_from_link[l].rotation != b.cam_from_link[l].rotation ||
        a.cam_from_link[l].translation != b.cam_from_link[l].translation) {
      return false;
    }
  }
  return true;
}

// Scenario S rendered and tracked from its true init with OPTIONS: the
// frames after the first that were ok, and the largest joint error over them all.
inline std::pair<int, double> TrackScenario(const Scenario& s, const TrackerOptions& options) {
  const std::vector<std::vector<JointPosition>> truth = ScenarioJointTrack(s);
  const Renderer renderer(s.camera, s.render);
  Tracker tracker(s.model, s.camera, options);
  tracker.Initialise(ToGrey(RenderScenarioFrame(s, renderer, 0)), TrueInit(s), 0);
  int ok = 0;
  double worst = 0;
  for (int k = 1; k < s.frames; ++k) {
    const FrameEstimate e =
        tracker.Track(ToGrey(RenderScenarioFrame(s, renderer, k)), k, k / s.fps);
    ok += e.status == TrackStatus::kOk;
    worst = std::max(worst, MaxJointError(e, truth[k]));
  }
  return {ok, worst};
}

}  // namespace mimic
