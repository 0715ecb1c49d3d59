#include "mimic/tracking/tracker.h"

#include <cmath>

#include "core/text_format.h"
#include "mimic/core/check.h"
#include "mimic/core/error.h"
#include "mimic/core/timing.h"

namespace mimic {
namespace {

// The 3x6 Jacobian of a point's position with respect to a link's
// (rotation, translation) about `center`, at zero motion.
Eigen::Matrix<double, 3, 6> PointJacobian(const Eigen::Vector3d& point,
                                          const Eigen::Vector3d& center) {
  Eigen::Matrix<double, 3, 6> j;
  j.leftCols(3) = -Hat(Eigen::Vector3d(point - center));
  j.rightCols(3) = Eigen::Matrix3d::Identity();
  return j;
}

// Why the tracker cannot compare this frame at all; "" when it can.
std::string WrongFrame(const cv::Mat& grey, const Camera& camera) {
  if (grey.cols == camera.width && grey.rows == camera.height && grey.type() == CV_8UC1) return "";
  return "frame is " + std::to_string(grey.cols) + "x" + std::to_string(grey.rows) +
         ", the camera " + std::to_string(camera.width) + "x" + std::to_string(camera.height);
}

}  // namespace

bool TrackerOptions::IsValid(std::string* why) const {
  std::string problem;
  if (!points.IsValid(&problem)) {
    problem = "points." + problem;
  } else if (!estimator.IsValid(&problem)) {
    problem = "estimator." + problem;
  } else if (pyramid_levels < 1 || pyramid_levels > 6) {
    problem = "pyramid_levels must be in [1, 6], got " + std::to_string(pyramid_levels);
  } else if (!(smoothing_sigma >= 0 && smoothing_sigma <= 10)) {
    problem = "smoothing_sigma must be in [0, 10] px, got " + FormatNumber(smoothing_sigma);
  } else if (min_points < 3) {
    problem = "min_points must be at least 3, got " + std::to_string(min_points);
  } else if (!(lost_residual_rms > 0)) {
    problem = "lost_residual_rms must be a positive number of grey levels, got " +
              FormatNumber(lost_residual_rms);
  } else if (!(refresh_fraction >= 0 && refresh_fraction <= 1)) {
    problem = "refresh_fraction must be in [0, 1], got " + FormatNumber(refresh_fraction);
  } else if (!(refresh_max_residual > 0)) {
    problem = "refresh_max_residual must be a positive number of grey levels, got " +
              FormatNumber(refresh_max_residual);
  } else if (!(visibility_depth_tolerance > 0)) {
    problem = "visibility_depth_tolerance must be a positive number of metres, got " +
              FormatNumber(visibility_depth_tolerance);
  }
  if (why) *why = problem;
  return problem.empty();
}

const char* TrackStatusName(TrackStatus status) {
  switch (status) {
    case TrackStatus::kOk: return "ok";
    case TrackStatus::kLost: return "lost";
    case TrackStatus::kSkipped: return "skipped";
  }
  return "?";
}

VisibilityTest TrackingVisibility(const TrackerOptions& options) {
  VisibilityTest test;
  test.silhouette_margin = options.points.silhouette_margin;
  test.min_view_cosine = options.points.min_view_cosine;
  test.depth_tolerance = options.visibility_depth_tolerance;
  test.image_edge_is_outline = true;
  return test;
}

std::vector<PointObservation> VisibleObservations(const std::vector<ObservationPoint>& points,
                                                  int link, const VisibilityView& view,
                                                  const Camera& camera, const VisibilityTest& test,
                                                  const Rigid3d& seen_from, const Rigid3d& start,
                                                  const Eigen::Matrix<double, 6, 6>* covariance) {
  std::vector<PointObservation> observations;
  for (const ObservationPoint& op : points) {
    if (op.link != link) continue;
    const Eigen::Vector3d at = seen_from * op.point_in_link;
    const Eigen::Vector3d normal = seen_from.rotation * op.normal_in_link;
    if (!IsVisible(view, camera, link, at, normal, test)) continue;

    PointObservation o;
    o.point = start * op.point_in_link;
    o.normal = start.rotation * op.normal_in_link;
    o.source = &op;
    if (covariance) {
      const Eigen::Matrix<double, 3, 6> j = PointJacobian(o.point, start.translation);
      o.position_covariance = j * *covariance * j.transpose();
    }
    observations.push_back(o);
  }
  return observations;
}

Tracker::Tracker(const Model& model, const Camera& camera, const TrackerOptions& options)
    : model_(model), camera_(camera), options_(options), renderer_(camera, kVisibilityRendering) {
  std::string why;
  if (!options.IsValid(&why)) throw Error("tracker options: " + why);
}

// ---- Steps 1-3: the first frame ---------------------------------------------

FrameEstimate Tracker::Initialise(const cv::Mat& grey, const InitData& init, double timestamp,
                                  int frame) {
  const Stopwatch total;
  pose_ = ForwardKinematics(model_, InitialArticulation(model_, camera_, init));
  const ImagePyramid pyramid(grey, camera_, options_.pyramid_levels, /*with_gradients=*/true,
                             options_.smoothing_sigma);
  points_ = SelectObservationPoints(model_, pose_, pyramid, options_.points);
  std::vector<int> count(model_.links.size(), 0);
  for (const ObservationPoint& p : points_) ++count[p.link];
  for (size_t l = 0; l < model_.links.size(); ++l) {
    if (count[l] < options_.min_points) {
      throw Error("first frame: link '" + model_.links[l].name + "' has " +
                  std::to_string(count[l]) + " observation points, fewer than " +
                  std::to_string(options_.min_points) +
                  " (is it in view and textured? lower the gradient threshold?)");
    }
  }
  given_points_ = count;
  texture_ = ProjectTexture(model_, camera_, pose_, grey);
  last_motion_.assign(model_.links.size(), LinkMotion{});
  covariance_.assign(model_.links.size(), Eigen::Matrix<double, 6, 6>::Zero());
  last_frame_ = frame;
  last_step_ = 1;
  FrameEstimate e;
  Record(frame, timestamp, pose_, {}, &e);
  e.motion.assign(model_.links.size(), LinkMotion{});  // exactly zero, as the contract says
  e.points = static_cast<int>(points_.size());
  e.ms_total = total.ElapsedMs();
  return e;
}

FrameEstimate Tracker::Skip(int frame, double timestamp, const std::string& why) {
  FrameEstimate e;
  Record(frame, timestamp, pose_, {}, &e);
  e.motion.assign(model_.links.size(), LinkMotion{});
  e.status = TrackStatus::kSkipped;
  e.message = why;
  // The next frame is two steps from the last one: predict nothing.
  last_motion_.assign(model_.links.size(), LinkMotion{});
  return e;
}

// ---- Steps 4-6: every frame after the first ------------------------------------

FrameEstimate Tracker::Track(const cv::Mat& grey, int frame, double timestamp) {
  const Stopwatch total;
  if (const std::string wrong = WrongFrame(grey, camera_); !wrong.empty()) {
    return Skip(frame, timestamp, wrong);
  }
  MIMIC_CHECK(pose_.cam_from_link.size() == model_.links.size());  // Initialise came first
  FrameEstimate e;  // the record; each step charges its time to it
  const ImagePyramid pyramid = BuildPyramid(grey, &e.ms_pyramid);
  const ModelPose previous = pose_;
  const ModelPose predicted = Predict(frame);
  RenderVisibility(predicted, &e.ms_visibility);
  std::vector<EstimateSummary> summaries(model_.links.size());
  std::vector<int> visible(model_.links.size());
  for (int l = 0; l < static_cast<int>(model_.links.size()); ++l) {  // parents before children
    const Rigid3d start = StartOnParent(l, predicted);
    const std::vector<PointObservation> seen = GatherVisible(l, predicted, start, &e.ms_visibility);
    visible[l] = static_cast<int>(seen.size());
    LinkMotion motion;
    summaries[l] = Estimate(l, pyramid, seen, start, &motion, &e.ms_solve);
    pose_.cam_from_link[l] = Apply(l, motion, summaries[l], start);
  }
  Check(summaries, &e);
  // A lost estimate is not trusted: the next frame starts from the last good
  // pose, and the record reports that pose, never garbage.
  if (e.status == TrackStatus::kLost) pose_ = previous;
  if (e.status == TrackStatus::kOk) RefreshPoints(grey, visible, summaries, &e);
  Record(frame, timestamp, previous, summaries, &e);
  KeepForPrediction(e);
  e.ms_total = total.ElapsedMs();
  return e;
}

// New observation points for the links that turned away from the camera:
// selected on the surface seen now, with this frame's intensities and
// gradients as their reference; the link's old points are retired.
void Tracker::RefreshPoints(const cv::Mat& grey, const std::vector<int>& visible,
                            const std::vector<EstimateSummary>& summaries, FrameEstimate* e) {
  std::vector<bool> refresh(model_.links.size(), false);
  bool any = false;
  for (size_t l = 0; l < model_.links.size(); ++l) {
    refresh[l] = visible[l] < options_.refresh_fraction * given_points_[l] &&
                 summaries[l].residual_rms < options_.refresh_max_residual;
    any = any || refresh[l];
  }
  if (!any) return;
  const ScopedTimer timer(&e->ms_visibility);
  const ImagePyramid pyramid(grey, camera_, options_.pyramid_levels, /*with_gradients=*/true,
                             options_.smoothing_sigma);
  std::vector<ObservationPoint> fresh =
      SelectObservationPoints(model_, pose_, pyramid, options_.points);
  std::vector<ObservationPoint> kept;
  for (ObservationPoint& p : points_) {
    if (!refresh[p.link]) kept.push_back(std::move(p));
  }
  std::vector<int> count(model_.links.size(), 0);
  for (ObservationPoint& p : fresh) {
    if (refresh[p.link]) {
      ++count[p.link];
      kept.push_back(std::move(p));
    }
  }
  for (size_t l = 0; l < model_.links.size(); ++l) {
    if (refresh[l]) given_points_[l] = count[l];
  }
  points_ = std::move(kept);
}

// The frame as the estimator compares it: smoothed, at every level, without
// gradients (only the first frame's are used).
ImagePyramid Tracker::BuildPyramid(const cv::Mat& grey, double* timer_ms) const {
  const ScopedTimer timer(timer_ms);
  return ImagePyramid(grey, camera_, options_.pyramid_levels, /*with_gradients=*/false,
                      options_.smoothing_sigma);
}

// Step 4, prediction: every link repeats its last motion, at the same speed
// over however many frames have passed; children stay on their parent's joint.
ModelPose Tracker::Predict(int frame) const {
  ModelPose predicted = pose_;
  const double speed_up = frame > last_frame_ ? double(frame - last_frame_) / last_step_ : 1.0;
  for (size_t l = 0; l < model_.links.size(); ++l) {
    Rigid3d& p = predicted.cam_from_link[l];
    LinkMotion m = options_.predict_motion ? last_motion_[l] : LinkMotion{};
    m.rotation *= speed_up;
    m.translation *= speed_up;
    p.rotation = RotationFromVector(m.rotation) * p.rotation;
    const int parent = model_.links[l].parent;
    p.translation =
        parent < 0
            ? Eigen::Vector3d(p.translation + m.translation)
            : Eigen::Vector3d(predicted.cam_from_link[parent] * model_.links[l].joint_in_parent);
  }
  return predicted;
}

// Step 4, visibility: the model's depth and links at the prediction.
void Tracker::RenderVisibility(const ModelPose& predicted, double* timer_ms) {
  const ScopedTimer timer(timer_ms);
  renderer_.RenderDepth(model_, predicted, &view_.depth, &view_.link_id);
}

// The child's translation follows from the spherical joint on its
// already-moved parent; then only its rotation is estimated. The root starts
// at its prediction.
Rigid3d Tracker::StartOnParent(int link, const ModelPose& predicted) const {
  Rigid3d start = predicted.cam_from_link[link];
  const Link& l = model_.links[link];
  if (l.parent >= 0) start.translation = pose_.cam_from_link[l.parent] * l.joint_in_parent;
  return start;
}

// Step 4 for one link: the points visible at the prediction, seen from the
// start, with the last estimate's covariance carried to them.
std::vector<PointObservation> Tracker::GatherVisible(int link, const ModelPose& predicted,
                                                     const Rigid3d& start, double* timer_ms) const {
  const ScopedTimer timer(timer_ms);
  const bool position_error = options_.estimator.error_model.use_position_error;
  return VisibleObservations(points_, link, view_, camera_, TrackingVisibility(options_),
                             predicted.cam_from_link[link], start,
                             position_error ? &covariance_[link] : nullptr);
}

// Step 5: the root's six motion parameters about its joint, a child's three
// rotation angles about its joint.
EstimateSummary Tracker::Estimate(int link, const ImagePyramid& pyramid,
                                  const std::vector<PointObservation>& observations,
                                  const Rigid3d& start, LinkMotion* motion,
                                  double* timer_ms) const {
  const ScopedTimer timer(timer_ms);
  const bool root = model_.links[link].parent < 0;
  return EstimateLinkMotion(pyramid, observations, start.translation,
                            /*estimate_translation=*/root, options_.estimator, motion);
}

// Step 6: a usable estimate moves the link from its start and its covariance
// becomes the next frame's source of Sigma_P; a child's joint, not estimated,
// takes its position uncertainty from the parent. Otherwise the link stays
// at its start and keeps its last covariance.
Rigid3d Tracker::Apply(int link, const LinkMotion& motion, const EstimateSummary& summary,
                       const Rigid3d& start) {
  if (!summary.usable) return start;
  Rigid3d moved = start;
  moved.rotation = RotationFromVector(motion.rotation) * start.rotation;
  moved.translation += motion.translation;
  covariance_[link] = summary.covariance;
  const int parent = model_.links[link].parent;
  if (parent >= 0) {
    const Eigen::Matrix<double, 3, 6> j =
        PointJacobian(start.translation, pose_.cam_from_link[parent].translation);
    covariance_[link].bottomRightCorner(3, 3) = j * covariance_[parent] * j.transpose();
  }
  return moved;
}

// Whether the moved pose is trusted: e's status, lost_reason and message
// (LostReason says which reason wins).
void Tracker::Check(const std::vector<EstimateSummary>& summaries, FrameEstimate* e) const {
  auto lost = [e](LostReason reason, std::string why) {
    e->status = TrackStatus::kLost;
    e->lost_reason = reason;
    e->message = std::move(why);
  };
  for (const Rigid3d& t : pose_.cam_from_link) {
    if (!t.rotation.allFinite() || !t.translation.allFinite()) {
      return lost(LostReason::kNotFinite, "the estimate is not finite");
    }
  }
  for (size_t l = 0; l < model_.links.size(); ++l) {
    const EstimateSummary& s = summaries[l];
    const std::string& name = model_.links[l].name;
    if (s.PointsUsed() < options_.min_points) {
      return lost(LostReason::kTooFewPoints,
                  name + ": " + std::to_string(s.PointsUsed()) + " observation points");
    }
    if (!s.usable) return lost(LostReason::kNotUsable, name + ": " + s.message);
    if (s.residual_rms > options_.lost_residual_rms) {
      return lost(LostReason::kHighResidual, name + ": residual " + std::to_string(s.residual_rms));
    }
  }
  for (const JointPosition& j : JointPositions(model_, pose_)) {
    if (!AllFinite(j.position_in_cam) || j.position_in_cam.z() <= 0 ||
        !camera_.Contains(camera_.Project(j.position_in_cam))) {
      return lost(LostReason::kJointOutside, "joint '" + j.name + "' left the image");
    }
  }
}

// The pose, its joints and its motion from PREVIOUS, and the effort of the
// estimates (none for the first frame or a skipped one).
void Tracker::Record(int frame, double timestamp, const ModelPose& previous,
                     const std::vector<EstimateSummary>& summaries, FrameEstimate* e) const {
  e->frame = frame;
  e->timestamp = timestamp;
  e->pose = pose_;
  e->joints = JointPositions(model_, pose_);
  e->motion.resize(model_.links.size());
  for (size_t l = 0; l < model_.links.size(); ++l) {
    e->motion[l] = MotionBetween(previous.cam_from_link[l], pose_.cam_from_link[l]);
  }
  int iterations = 0, points = 0;
  double sum2 = 0;
  for (const EstimateSummary& s : summaries) {
    iterations += s.iterations;
    points += s.PointsUsed();
    sum2 += s.residual_rms * s.residual_rms * s.PointsUsed();
  }
  e->iterations = iterations;
  e->points = points;
  e->residual_rms = points > 0 ? std::sqrt(sum2 / points) : 0;
}

// The next frame's prediction repeats this one's motion, unless it was lost.
void Tracker::KeepForPrediction(const FrameEstimate& record) {
  for (size_t l = 0; l < model_.links.size(); ++l) {
    last_motion_[l] = record.status == TrackStatus::kOk ? record.motion[l] : LinkMotion{};
  }
  if (record.frame > last_frame_) last_step_ = record.frame - last_frame_;
  last_frame_ = record.frame;
}

}  // namespace mimic
