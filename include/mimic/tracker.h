// The seed's steps 4-6: the loop over frames and links. Each frame: build
// the image pyramid, predict every link's pose, decide which observation
// points are visible, then estimate the root's six motion parameters and,
// for each child in tree order, its translation from the spherical joint on
// the moved parent and its three rotation angles; move everything.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "mimic/camera.h"
#include "mimic/initialize.h"
#include "mimic/ml_estimator.h"
#include "mimic/model.h"
#include "mimic/observation_points.h"
#include "mimic/render.h"

namespace mimic {

struct TrackerOptions {
  ObservationOptions points;
  EstimatorOptions estimator;
  int pyramid_levels = 2;         // 1 = full resolution only
  double smoothing_sigma = 0.7;   // Gaussian blur of every frame, pixels (0 = none)
  bool predict_motion = true;     // start each frame from the last frame's motion
  int min_points = 20;            // per link; fewer and the frame is lost
  double lost_residual_rms = 30;  // grey levels; a larger RMS frame difference is lost
  double visibility_depth_tolerance = 0.01;  // metres between a point and the rendered surface
  bool IsValid(std::string* why = nullptr) const;
};

enum class TrackStatus { kOk, kLost, kSkipped };
const char* TrackStatusName(TrackStatus status);  // "ok", "lost", "skipped"

struct FrameEstimate {
  int frame = 0;
  double timestamp = 0;
  TrackStatus status = TrackStatus::kOk;
  std::string message;  // why it was lost or skipped
  ModelPose pose;
  // Per link, the seed's motion parameters from the previous frame: rotation
  // (rotation vector) about the link's joint as it was, then the joint's
  // translation.
  std::vector<LinkMotion> motion;
  std::vector<JointPosition> joints;
  // Effort and timing.
  int iterations = 0;
  int points = 0;
  double residual_rms = 0;
  double ms_total = 0, ms_pyramid = 0, ms_visibility = 0, ms_solve = 0;
  // Real time, filled in by whoever knows the source (the tracker does not):
  // when the frame was captured (Frame::capture_time; for files, when it was
  // read), the latency from then to this estimate, the frames dropped before
  // it.
  double capture_time = NAN;
  double latency_ms = NAN;
  int dropped_before = 0;
};

class Tracker {
 public:
  Tracker(const Model& model, const Camera& camera, const TrackerOptions& options);

  // Steps 1-3 on the first frame (8-bit grey), numbered FRAME: place the
  // model from the init data, texture it, select observation points. Throws
  // mimic::Error on a bad init (names the field) or when no link gets enough
  // points.
  FrameEstimate Initialise(const cv::Mat& grey, const InitData& init, double timestamp = 0,
                           int frame = 0);
  // Steps 4-6 on the next frame (8-bit grey, the camera's size).
  FrameEstimate Track(const cv::Mat& grey, int frame, double timestamp);
  // A frame that could not be read: the pose stays, the record says why.
  FrameEstimate Skip(int frame, double timestamp, const std::string& why);

  const Model& model() const { return model_; }
  const Camera& camera() const { return camera_; }
  const ModelPose& pose() const { return pose_; }
  const std::vector<ObservationPoint>& points() const { return points_; }
  const ModelTexture& texture() const { return texture_; }

 private:
  FrameEstimate Record(int frame, double timestamp, const ModelPose& previous) const;

  Model model_;
  Camera camera_;
  TrackerOptions options_;
  Renderer renderer_;
  ModelPose pose_;
  std::vector<LinkMotion> last_motion_;  // for the prediction
  // The frame numbers last_motion_ spans, so that the prediction scales with
  // the gap to the next frame (a live camera's drops make gaps uneven).
  int last_frame_ = 0, last_step_ = 1;
  std::vector<Eigen::Matrix<double, 6, 6>> covariance_;  // per link, of its last estimate
  std::vector<ObservationPoint> points_;
  std::vector<std::vector<int>> points_of_link_;
  ModelTexture texture_;
  cv::Mat depth_, link_id_;  // visibility buffers, reused so frames do not fault in new pages
};

}  // namespace mimic
