// The seed's steps 4-6: the loop over frames and links. Each frame: build
// the image pyramid, predict every link's pose, decide which observation
// points are visible, then estimate the root's six motion parameters and,
// for each child in tree order, its translation from the spherical joint on
// the moved parent and its three rotation angles; move everything, carrying
// each estimate's covariance to the next frame; check the result and record
// it.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "mimic/core/camera.h"
#include "mimic/model/model.h"
#include "mimic/model/render.h"
#include "mimic/tracking/image_pyramid.h"
#include "mimic/tracking/initialize.h"
#include "mimic/tracking/ml_estimator.h"
#include "mimic/tracking/observation_points.h"

namespace mimic {

struct TrackerOptions {
  ObservationOptions points;
  EstimatorOptions estimator;
  int pyramid_levels = 2;                    // 1 = full resolution only
  double smoothing_sigma = 0.7;              // Gaussian blur of every frame, pixels (0 = none)
  bool predict_motion = true;                // start each frame from the last frame's motion
  int min_points = 20;                       // per link; fewer and the frame is lost
  double lost_residual_rms = 30;             // grey levels; a larger RMS frame difference is lost
  double visibility_depth_tolerance = 0.01;  // metres between a point and the rendered surface
  // Observation points follow the surface: after a good frame, a link whose
  // visible points have fallen below this fraction of those it was last
  // given (it turned away) gets new ones, selected as in step 3 from this
  // frame at the estimated pose. 0: never (the first frame's points only).
  double refresh_fraction = 0.5;
  // ... and only when that link's estimate fits well: its RMS frame
  // difference below this (grey levels), so that a doubtful pose does not
  // become the new points' reference.
  double refresh_max_residual = 8;
  // False, with the offending option named in *WHY ("pyramid_levels must be
  // in [1, 6], got 0"; those of `points` and `estimator` as "points.NAME",
  // "estimator.NAME"), when a value is out of range.
  bool IsValid(std::string* why = nullptr) const;
};

enum class TrackStatus { kOk, kLost, kSkipped };
const char* TrackStatusName(TrackStatus status);  // "ok", "lost", "skipped"

// Why a frame was lost. The first link (in tree order) with a reason gives
// it, then the first joint; a pose that is not finite overrides them all.
// FrameEstimate::message says it in words, with the link or joint.
enum class LostReason {
  kNone,
  kTooFewPoints,  // "LINK: N observation points": fewer than min_points used
  kNotUsable,     // "LINK: " + the estimator's message (EstimateSummary::usable)
  kHighResidual,  // "LINK: residual R": RMS frame difference above lost_residual_rms
  kJointOutside,  // "joint 'NAME' left the image" (or went behind the camera)
  kNotFinite,     // "the estimate is not finite"
};

struct FrameEstimate {
  int frame = 0;
  double timestamp = 0;
  TrackStatus status = TrackStatus::kOk;
  LostReason lost_reason = LostReason::kNone;  // when status is kLost
  std::string message;  // why it was lost (lost_reason in words) or skipped: stats.csv's message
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

// The visibility test the tracker applies every frame at the predicted pose.
VisibilityTest TrackingVisibility(const TrackerOptions& options);

// Step 4 for one link: its observation points that are visible in `view`
// (the model rendered at the predicted pose, which puts the link at
// `seen_from`), as the estimator sees them from `start`, the pose the
// estimate starts at (a child's joint has moved with its parent). With
// `covariance`, of the link's last estimate of (rotation, translation) about
// its joint, each point's Sigma_P is that carried to the point; without, zero.
std::vector<PointObservation> VisibleObservations(
    const std::vector<ObservationPoint>& points, int link, const VisibilityView& view,
    const Camera& camera, const VisibilityTest& test, const Rigid3d& seen_from,
    const Rigid3d& start, const Eigen::Matrix<double, 6, 6>* covariance = nullptr);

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
  // Track's steps, in the order it takes them; TIMER_MS is the time column
  // (FrameEstimate::ms_*) a step is charged to.
  ImagePyramid BuildPyramid(const cv::Mat& grey, double* timer_ms) const;
  ModelPose Predict(int frame) const;
  void RenderVisibility(const ModelPose& predicted, double* timer_ms);
  Rigid3d StartOnParent(int link, const ModelPose& predicted) const;
  std::vector<PointObservation> GatherVisible(int link, const ModelPose& predicted,
                                              const Rigid3d& start, double* timer_ms) const;
  EstimateSummary Estimate(int link, const ImagePyramid& pyramid,
                           const std::vector<PointObservation>& observations, const Rigid3d& start,
                           LinkMotion* motion, double* timer_ms) const;
  Rigid3d Apply(int link, const LinkMotion& motion, const EstimateSummary& summary,
                const Rigid3d& start);
  void Check(const std::vector<EstimateSummary>& summaries, FrameEstimate* e) const;
  void Record(int frame, double timestamp, const ModelPose& previous,
              const std::vector<EstimateSummary>& summaries, FrameEstimate* e) const;
  void KeepForPrediction(const FrameEstimate& record);
  void RefreshPoints(const cv::Mat& grey, const std::vector<int>& visible,
                     const std::vector<EstimateSummary>& summaries, FrameEstimate* e);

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
  std::vector<int> given_points_;  // per link: how many points it was last given
  ModelTexture texture_;
  VisibilityView view_;  // reused, so that frames do not fault in new pages
};

}  // namespace mimic
