// Re-acquisition by detection: each link's ORB keypoints from frames it was
// tracked well in (keyframes), with their position on the link, so that a
// lost link can be found again anywhere in a frame by matching descriptors
// and solving its pose from the matches (PnP inside RANSAC). The frame's
// intensity model then refines and checks the pose as on any other frame;
// this only says where to look. (Vacchetti, Lepetit and Fua's keyframes, as
// relocalisation.)
#pragma once

#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "mimic/core/camera.h"
#include "mimic/core/geometry.h"
#include "mimic/model/model.h"
#include "mimic/tracking/observation_points.h"

namespace mimic {

struct KeypointMapOptions {
  // ORB keypoints detected in a whole frame, at most. Many: ORB keeps the
  // strongest, and a textured background takes the first thousands (with
  // 5,000, 13 of seed_arm's 238 upper-arm keypoints were matched in their own
  // frame; with 20,000, all 238).
  int frame_features = 20000;
  // Per link: the first frame's keyframe is kept for good (its texture is
  // the model's), the newest of the others replace the oldest.
  int keyframes_per_link = 8;
  // A keypoint is taken on a link only this far (pixels) inside its
  // outline: ORB's patch (31 px) around it then shows mostly the link.
  int outline_margin_px = 6;
  double match_ratio = 0.8;  // Lowe's test: best match below this of the second best
  double ransac_reprojection_px = 4;
  int ransac_iterations = 300;
  int min_inliers = 12;  // matches that agree with a link's pose before it is believed
  // False, with the offending option named in *WHY, when a value is out of range.
  bool IsValid(std::string* why = nullptr) const;
};

// A link found in a frame by its keypoints: the pose, and how many matches agree.
struct LocatedLink {
  Rigid3d cam_from_link;
  int inliers = 0;
};

class KeypointMap {
 public:
  KeypointMap(const Camera& camera, const KeypointMapOptions& options);

  // A keyframe for every link marked in ADD: GREY's keypoints that VIEW (the
  // model rendered at POSE) shows on that link, in link coordinates. The
  // first keyframe of a link is kept for good.
  void AddKeyframe(const cv::Mat& grey, const ModelPose& pose, const VisibilityView& view,
                   const std::vector<bool>& add);
  // Each link's pose in GREY from its keypoints' matches; empty where fewer
  // than min_inliers agree (or the link has no keyframe).
  std::vector<std::optional<LocatedLink>> Locate(const cv::Mat& grey) const;

  // Keypoints held for LINK over all its keyframes.
  int Size(int link) const;

 private:
  struct Keyframe {
    cv::Mat descriptors;               // CV_8U, one ORB descriptor per row
    std::vector<cv::Point3f> in_link;  // parallel: the keypoint on the link
  };
  void Detect(const cv::Mat& grey, const cv::Mat& mask, std::vector<cv::KeyPoint>* keypoints,
              cv::Mat* descriptors) const;

  Camera camera_;
  KeypointMapOptions options_;
  std::vector<std::vector<Keyframe>> links_;  // per link, its keyframes, the first one first
};

}  // namespace mimic
