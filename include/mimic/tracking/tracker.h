// The seed's steps 4-6: the loop over frames and links. Each frame: build
// the image pyramid, predict every link's pose, decide which observation
// points are visible, then estimate the root's six motion parameters and,
// for each child in tree order, its translation from the spherical joint on
// the moved parent and its three rotation angles (then, as an option, the
// whole chain as one problem: ChainSolve); move everything, carrying
// each estimate's covariance to the next frame; check the result and record
// it.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "mimic/core/camera.h"
#include "mimic/model/model.h"
#include "mimic/model/render.h"
#include "mimic/tracking/image_pyramid.h"
#include "mimic/tracking/initialize.h"
#include "mimic/tracking/joint_uncertainty.h"
#include "mimic/tracking/keypoint_map.h"
#include "mimic/tracking/ml_estimator.h"
#include "mimic/tracking/motion_blur.h"
#include "mimic/tracking/observation_points.h"

namespace mimic {

// The seed's decomposed order estimates the root, then each child with its
// joint fixed where its parent's estimate put it (EstimateLinkMotion);
// kJoint goes on from there with one problem for the whole chain at full
// resolution (EstimateChainMotion), each joint carried by its parent, so
// that every link's points pull on the links above it.
enum class ChainSolve { kDecomposed, kJoint };

struct TrackerOptions {
  ObservationOptions points;
  EstimatorOptions estimator;
  // Coarse to fine, the depth chosen per frame from the predicted motion:
  // pyramid_levels when it is small (1 = full resolution only), one level
  // more for every doubling of the predicted image motion beyond
  // level_basin_px, at most max_pyramid_levels. A link whose estimate
  // fails is retried at the other depths (retry_residual_rms).
  int pyramid_levels = 2;
  int max_pyramid_levels = 4;
  double level_basin_px = 16;  // predicted motion, pixels, that pyramid_levels bridges
  // A link's estimate has failed, and is retried (the prediction at the
  // other depths; no motion and its parent's motion at full depth), when it is
  // not usable, rests on fewer than min_points points or its RMS frame
  // difference is above this (grey levels) or the loss bar below. The best
  // by residual is kept.
  double retry_residual_rms = 15;
  double smoothing_sigma = 0.7;  // Gaussian blur of every frame, pixels (0 = none)
  bool predict_motion = true;    // start each frame from the last frame's motion
  // The camera's exposure, a fraction of the frame interval (0.5: a
  // 180-degree shutter): each point is compared with its reference blurred
  // along its path over the exposure (motion_blur.h), from the predicted
  // motion, then again from the estimated one. 0: sharp frames (the seed's).
  double exposure = 0;
  // Per link. Fewer: the frame is lost (the root) or partial (a child, which
  // then needs twice as many to be estimated again).
  int min_points = 20;
  double lost_residual_rms = 30;  // grey levels; a larger RMS frame difference is lost
  // ... and so is one above this multiple of the link's typical residual (a
  // running mean over its good frames): what fits well depends on texture,
  // noise and blur. Re-acquiring after a loss, the bar is recover_ratio.
  double lost_residual_ratio = 2;
  double recover_ratio = 1.5;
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
  // Re-acquisition anywhere in the frame: each link's keypoints are kept
  // from the first frame and, every keyframe_interval good frames and when
  // its points are refreshed, from frames where it fits as well as that;
  // while lost, the links found by them are where the search starts.
  bool relocalise = true;
  KeypointMapOptions keypoints;
  int keyframe_interval = 30;
  // How a frame's chain is solved (ChainSolve). Decomposed: the joint solve
  // is more accurate on the synthetic benchmarks but misses far more losses
  // on the real-motion one (README, The joint solve).
  ChainSolve chain_solve = ChainSolve::kDecomposed;
  // False, with the offending option named in *WHY ("pyramid_levels must be
  // in [1, 6], got 0"; those of `points` and `estimator` as "points.NAME",
  // "estimator.NAME"), when a value is out of range.
  bool IsValid(std::string* why = nullptr) const;
};

// What a frame's pose is worth (stats.csv's status):
//   ok         every link estimated and checked: a pose to act on;
//   recovered  the same, on the first frame after a loss: the track was
//              re-acquired (around the last good pose, or where the
//              links' keypoints are found);
//   partial    the links that could be estimated are, but a child link had
//              too few visible points (turned away, hidden) and rides on its
//              parent, keeping its last angle to it: a best guess, not to act on
//              (never while lost: re-acquiring needs every link);
//   lost       the estimate failed; the pose is the last trusted one, and the
//              next frames search around it and for the links' keypoints;
//   skipped    the frame could not be compared (unreadable, wrong size).
// Consumers act on ok and recovered (TrackStatusIsGood) and hold otherwise.
enum class TrackStatus { kOk, kLost, kSkipped, kRecovered, kPartial };
const char* TrackStatusName(TrackStatus status);  // "ok", "lost", "skipped", ...
inline bool TrackStatusIsGood(TrackStatus status) {
  return status == TrackStatus::kOk || status == TrackStatus::kRecovered;
}
// The same of a status by name (stats.csv's, a command's); false for a name
// that is no status.
bool TrackStatusNameIsGood(const std::string& name);

// Why a frame was lost. The first link (in tree order) with a reason gives
// it, then the first joint; a pose that is not finite overrides them all.
// FrameEstimate::message says it in words, with the link or joint.
enum class LostReason {
  kNone,
  kTooFewPoints,  // "LINK: N observation points": fewer than min_points used (the root;
                  // a child with too few is carried: kPartial, the same message;
                  // while lost a carried child is lost too)
  kNotUsable,     // "LINK: " + the estimator's message (EstimateSummary::usable)
  kHighResidual,  // "LINK: residual R": RMS frame difference above lost_residual_rms
                  // ("LINK: residual R, N x its typical T": above lost_residual_ratio)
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
  // Parallel to joints: the pose's covariance carried to each joint (the
  // first frame's and a lost frame's are those of the last estimates).
  std::vector<JointUncertainty> joint_uncertainty;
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
  int FramesPredicted(int frame) const;
  // One estimate of the whole chain from one predicted pose, checked.
  struct Chain {
    ModelPose pose;
    std::vector<Eigen::Matrix<double, 6, 6>> covariance;
    std::vector<Illumination> illumination;
    std::vector<EstimateSummary> summaries;
    std::vector<int> visible;       // per link, observation points visible at the prediction
    std::vector<BlurLengths> blur;  // per link, with motion blur modelled
    std::vector<bool> carried;      // per link, riding on its parent (too few points)
    TrackStatus status = TrackStatus::kOk;
    LostReason lost_reason = LostReason::kNone;
    std::string message;
  };
  Chain EstimateChain(const ImagePyramid& pyramid, const ModelPose& previous,
                      const ModelPose& predicted, FrameEstimate* e);
  void RenderVisibility(const ModelPose& predicted, double* timer_ms);
  Rigid3d StartOnParent(int link, const ModelPose& predicted) const;
  int LevelsFor(const ModelPose& previous, const ModelPose& predicted) const;
  std::vector<PointObservation> GatherVisible(int link, const ModelPose& predicted,
                                              const Rigid3d& start, double* timer_ms) const;
  // One estimate of a link's motion from one start.
  struct Attempt {
    Rigid3d start;
    LinkMotion motion;
    Illumination illumination;
    EstimateSummary summary;
    int visible = 0;  // observation points visible at the prediction
    BlurLengths blur;
    std::vector<PointObservation> seen;  // the points the estimate rests on, seen from start
    bool joint = false;  // estimated with the whole chain: the covariance is the chain's marginal
  };
  // The joint solve of ATTEMPTS (one per link, each usable), in place.
  bool SolveJointly(const ImagePyramid& pyramid, const std::vector<Illumination>& last_illumination,
                    std::vector<Attempt>* attempts) const;
  Attempt Estimate(int link, const ImagePyramid& pyramid, const ModelPose& predicted,
                   const Rigid3d& start, int levels, bool quick, FrameEstimate* e,
                   const Attempt* from = nullptr) const;
  bool Failed(int link, const EstimateSummary& summary) const;
  Rigid3d WithParentMotion(int link, const ModelPose& previous) const;
  Rigid3d WithParentMotion(int link, const Rigid3d& parent, const ModelPose& previous) const;
  Attempt EstimateWithRetries(int link, const ImagePyramid& pyramid, const ModelPose& previous,
                              const ModelPose& predicted, int levels, FrameEstimate* e) const;
  Rigid3d Apply(int link, const Attempt& estimate);
  double PathChange(const std::vector<PointObservation>& seen, const Rigid3d& a,
                    const Rigid3d& b) const;
  bool TooFewPoints(const EstimateSummary& summary) const;
  double ResidualLimit(int link, double ratio) const;
  double ResidualRatio() const;
  void Check(const std::vector<EstimateSummary>& summaries, const std::vector<bool>& carried,
             FrameEstimate* e) const;
  void KeepTypicalResidual(const std::vector<EstimateSummary>& summaries,
                           const std::vector<bool>& carried);
  void Record(int frame, double timestamp, const ModelPose& previous,
              const std::vector<EstimateSummary>& summaries, FrameEstimate* e) const;
  void KeepForPrediction(const FrameEstimate& record);
  // The links marked in *REFRESHED (optional) got new points.
  // ONE_FRAME_BEFORE, the pose a frame interval earlier, if known, is the new
  // references' (ReferenceFrame::one_frame_away).
  void RefreshPoints(const cv::Mat& grey, const Chain& chain, const ModelPose* one_frame_before,
                     FrameEstimate* e, std::vector<bool>* refreshed);
  // The points of REFERENCE (in POINTS, default points_) get a copy of it
  // with ONE_FRAME_AWAY.
  void GiveReferenceMotion(
      std::shared_ptr<const ReferenceFrame> reference,  // a copy: POINTS hold it
      const ModelPose& one_frame_away, std::vector<ObservationPoint>* points = nullptr);
  void AddKeyframes(const cv::Mat& grey, const std::vector<bool>& add, double* timer_ms);
  void KeepKeyframes(const cv::Mat& grey, const std::vector<bool>& carried,
                     const std::vector<EstimateSummary>& summaries,
                     const std::vector<bool>& refreshed, FrameEstimate* e);
  // PREVIOUS with every link (CHILDREN_ONLY: every child) turned as it was
  // when its points were given, each child on its parent's joint.
  ModelPose AsPointsWereGiven(const ModelPose& previous, bool children_only) const;
  // Whether FOUND's roots are about as far from the camera as in LAST_GOOD.
  bool PlausibleDistance(const ModelPose& found, const ModelPose& last_good) const;
  // The pose the keypoints put the chain at (a child not found keeps its
  // angle to its parent in PREVIOUS); empty when the root is not found.
  std::optional<ModelPose> Relocalise(const cv::Mat& grey, const ModelPose& previous,
                                      double* timer_ms) const;

  Model model_;
  Camera camera_;
  TrackerOptions options_;
  Renderer renderer_;
  ModelPose pose_;
  std::vector<LinkMotion> last_motion_;  // for the prediction
  // The frame numbers last_motion_ spans, so that the prediction scales with
  // the gap to the next frame (a live camera's drops make gaps uneven).
  int last_frame_ = 0, last_step_ = 1;
  // Frame intervals between pose_ and this frame's prediction (Predict's).
  int predicted_frames_ = 1;
  // The same of the last frame that was not lost: while lost, the
  // prediction goes on with that motion from the last good pose.
  std::vector<LinkMotion> last_good_motion_;
  int last_good_frame_ = 0, last_good_step_ = 1;
  std::vector<Eigen::Matrix<double, 6, 6>> covariance_;  // per link, of its last estimate
  std::vector<Illumination> illumination_;  // per link: this frame against its points' reference
  // Per link: the running mean of its residual over good frames (Initialise seeds it).
  std::vector<double> typical_residual_;
  int lost_frames_ = 0;        // consecutive lost frames before this one
  std::vector<bool> carried_;  // per link: carried on the last frame not lost
  std::vector<ObservationPoint> points_;
  // Points' reference whose one_frame_away the next good frame gives.
  std::shared_ptr<const ReferenceFrame> awaiting_motion_;
  std::vector<int> given_points_;                // per link: how many points it was last given
  std::vector<Eigen::Matrix3d> given_rotation_;  // ... and its rotation then
  ModelTexture texture_;
  KeypointMap keypoints_;
  int frames_since_keyframe_ = 0;
  VisibilityView view_;  // reused, so that frames do not fault in new pages
};

}  // namespace mimic
