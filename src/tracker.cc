#include "mimic/tracker.h"

#include <chrono>
#include <cmath>

#include "mimic/error.h"

namespace mimic {
namespace {

using Clock = std::chrono::steady_clock;
double MsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

// The 3x6 Jacobian of a point's position with respect to a link's
// (rotation, translation) about `center`, at zero motion.
Eigen::Matrix<double, 3, 6> PointJacobian(const Eigen::Vector3d& point, const Eigen::Vector3d& center) {
  Eigen::Matrix<double, 3, 6> j;
  j.leftCols(3) = -Hat(Eigen::Vector3d(point - center));
  j.rightCols(3) = Eigen::Matrix3d::Identity();
  return j;
}

}  // namespace

bool TrackerOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* what) {
    if (why) *why = what;
    return false;
  };
  if (!points.IsValid()) return fail("observation point options out of range");
  if (!estimator.IsValid()) return fail("estimator options out of range");
  if (pyramid_levels < 1 || pyramid_levels > 6) return fail("pyramid levels must be in [1, 6]");
  if (!(smoothing_sigma >= 0 && smoothing_sigma <= 10)) return fail("smoothing must be in [0, 10] px");
  if (min_points < 3) return fail("min points must be at least 3");
  if (!(lost_residual_rms > 0)) return fail("lost residual must be positive");
  if (!(visibility_depth_tolerance > 0)) return fail("visibility depth tolerance must be positive");
  return true;
}

const char* TrackStatusName(TrackStatus status) {
  switch (status) {
    case TrackStatus::kOk: return "ok";
    case TrackStatus::kLost: return "lost";
    case TrackStatus::kSkipped: return "skipped";
  }
  return "?";
}

Tracker::Tracker(const Model& model, const Camera& camera, const TrackerOptions& options)
    : model_(model), camera_(camera), options_(options), renderer_(camera, RenderOptions{1, 0.01}) {
  std::string why;
  if (!options.IsValid(&why)) throw Error("tracker options: " + why);
}

FrameEstimate Tracker::Record(int frame, double timestamp, const ModelPose& previous) const {
  FrameEstimate e;
  e.frame = frame;
  e.timestamp = timestamp;
  e.pose = pose_;
  e.joints = JointPositions(model_, pose_);
  e.motion.resize(model_.links.size());
  for (size_t l = 0; l < model_.links.size(); ++l) {
    const Rigid3d& before = previous.cam_from_link[l];
    const Rigid3d& after = pose_.cam_from_link[l];
    e.motion[l].rotation = RotationVectorFromMatrix(after.rotation * before.rotation.transpose());
    e.motion[l].translation = after.translation - before.translation;
  }
  return e;
}

FrameEstimate Tracker::Initialise(const cv::Mat& grey, const InitData& init, double timestamp,
                                  int frame) {
  const auto start = Clock::now();
  pose_ = ForwardKinematics(model_, InitialArticulation(model_, camera_, init));
  const ImagePyramid pyramid(grey, camera_, options_.pyramid_levels, /*with_gradients=*/true,
                             options_.smoothing_sigma);
  points_ = SelectObservationPoints(model_, pose_, pyramid, options_.points);
  points_of_link_.assign(model_.links.size(), {});
  for (size_t i = 0; i < points_.size(); ++i) points_of_link_[points_[i].link].push_back(int(i));
  for (size_t l = 0; l < model_.links.size(); ++l) {
    const int n = static_cast<int>(points_of_link_[l].size());
    if (n < options_.min_points) {
      throw Error("first frame: link '" + model_.links[l].name + "' has " + std::to_string(n) +
                  " observation points, fewer than " + std::to_string(options_.min_points) +
                  " (is it in view and textured? lower the gradient threshold?)");
    }
  }
  texture_ = ProjectTexture(model_, camera_, pose_, grey);
  last_motion_.assign(model_.links.size(), LinkMotion{});
  covariance_.assign(model_.links.size(), Eigen::Matrix<double, 6, 6>::Zero());
  last_frame_ = frame;
  last_step_ = 1;
  FrameEstimate e = Record(frame, timestamp, pose_);
  e.motion.assign(model_.links.size(), LinkMotion{});  // exactly zero, as the contract says
  e.points = static_cast<int>(points_.size());
  e.ms_total = MsSince(start);
  return e;
}

FrameEstimate Tracker::Skip(int frame, double timestamp, const std::string& why) {
  FrameEstimate e = Record(frame, timestamp, pose_);
  e.motion.assign(model_.links.size(), LinkMotion{});
  e.status = TrackStatus::kSkipped;
  e.message = why;
  // The next frame is two steps from the last one: predict nothing.
  last_motion_.assign(model_.links.size(), LinkMotion{});
  return e;
}

FrameEstimate Tracker::Track(const cv::Mat& grey, int frame, double timestamp) {
  const auto start = Clock::now();
  if (grey.cols != camera_.width || grey.rows != camera_.height || grey.type() != CV_8UC1) {
    return Skip(frame, timestamp,
                "frame is " + std::to_string(grey.cols) + "x" + std::to_string(grey.rows) +
                    ", the camera " + std::to_string(camera_.width) + "x" +
                    std::to_string(camera_.height));
  }
  const ImagePyramid pyramid(grey, camera_, options_.pyramid_levels, /*with_gradients=*/false,
                             options_.smoothing_sigma);
  const double ms_pyramid = MsSince(start);

  // Prediction: every link repeats its last motion, at the same speed over
  // however many frames have passed; children stay on their parent's joint.
  const ModelPose previous = pose_;
  ModelPose predicted = pose_;
  const double speed_up = frame > last_frame_ ? double(frame - last_frame_) / last_step_ : 1.0;
  for (size_t l = 0; l < model_.links.size(); ++l) {
    Rigid3d& p = predicted.cam_from_link[l];
    LinkMotion m = options_.predict_motion ? last_motion_[l] : LinkMotion{};
    m.rotation *= speed_up;
    m.translation *= speed_up;
    p.rotation = RotationFromVector(m.rotation) * p.rotation;
    const int parent = model_.links[l].parent;
    p.translation = parent < 0 ? Eigen::Vector3d(p.translation + m.translation)
                               : Eigen::Vector3d(predicted.cam_from_link[parent] *
                                                 model_.links[l].joint_in_parent);
  }
  const auto visibility_start = Clock::now();
  renderer_.RenderDepth(model_, predicted, &depth_, &link_id_);
  const cv::Mat& depth = depth_;
  const cv::Mat& link_id = link_id_;
  double ms_visibility = MsSince(visibility_start);

  FrameEstimate e;
  double ms_solve = 0;
  std::string lost;
  double sum2 = 0;
  const int margin = options_.points.silhouette_margin;
  for (size_t l = 0; l < model_.links.size(); ++l) {
    const Link& link = model_.links[l];
    // The child's translation follows from the spherical joint on its
    // already-moved parent; then only its rotation is estimated.
    Rigid3d current = predicted.cam_from_link[l];
    if (link.parent >= 0) current.translation = pose_.cam_from_link[link.parent] * link.joint_in_parent;
    const Eigen::Vector3d center = current.translation;

    const auto gather_start = Clock::now();
    std::vector<PointObservation> observations;
    const Rigid3d& seen_from = predicted.cam_from_link[l];
    for (int index : points_of_link_[l]) {
      const ObservationPoint& op = points_[index];
      // Visible in the predicted pose: on this link's rendered surface, not
      // near any outline, and facing the camera.
      const Eigen::Vector3d at = seen_from * op.point_in_link;
      if (at.z() <= 0) continue;
      const Eigen::Vector2d px = camera_.Project(at);
      const int u = static_cast<int>(std::lround(px.x())), v = static_cast<int>(std::lround(px.y()));
      if (u < margin || v < margin || u >= camera_.width - margin || v >= camera_.height - margin) continue;
      if (link_id.at<int>(v, u) != int(l)) continue;
      if (std::fabs(depth.at<float>(v, u) - at.z()) > options_.visibility_depth_tolerance) continue;
      if (margin > 0 && (link_id.at<int>(v - margin, u) != int(l) || link_id.at<int>(v + margin, u) != int(l) ||
                         link_id.at<int>(v, u - margin) != int(l) || link_id.at<int>(v, u + margin) != int(l))) {
        continue;
      }
      const Eigen::Vector3d normal = seen_from.rotation * op.normal_in_link;
      if (-normal.dot(at.normalized()) < options_.points.min_view_cosine) continue;

      PointObservation o;
      o.point = current * op.point_in_link;
      o.normal = current.rotation * op.normal_in_link;
      o.source = &op;
      if (options_.estimator.error_model.use_position_error) {
        const Eigen::Matrix<double, 3, 6> j = PointJacobian(o.point, center);
        o.position_covariance = j * covariance_[l] * j.transpose();
      }
      observations.push_back(o);
    }
    ms_visibility += MsSince(gather_start);

    const auto solve_start = Clock::now();
    LinkMotion motion;
    const bool root = link.parent < 0;
    const EstimateSummary summary =
        EstimateLinkMotion(pyramid, observations, center, root, options_.estimator, &motion);
    ms_solve += MsSince(solve_start);
    e.iterations += summary.iterations;
    e.points += summary.points;
    sum2 += summary.residual_rms * summary.residual_rms * summary.points;

    if (summary.points < options_.min_points) {
      if (lost.empty()) lost = link.name + ": " + std::to_string(summary.points) + " observation points";
    } else if (!summary.usable) {
      if (lost.empty()) lost = link.name + ": " + summary.message;
    } else if (summary.residual_rms > options_.lost_residual_rms) {
      if (lost.empty()) lost = link.name + ": residual " + std::to_string(summary.residual_rms);
    }
    if (summary.usable) {
      current.rotation = RotationFromVector(motion.rotation) * current.rotation;
      current.translation += motion.translation;
      covariance_[l] = summary.covariance;
      if (!root) {
        // The joint's own uncertainty comes from the parent.
        const Eigen::Matrix<double, 3, 6> j =
            PointJacobian(center, pose_.cam_from_link[link.parent].translation);
        covariance_[l].bottomRightCorner(3, 3) = j * covariance_[link.parent] * j.transpose();
      }
    }
    pose_.cam_from_link[l] = current;
  }

  for (const JointPosition& j : JointPositions(model_, pose_)) {
    if (!AllFinite(j.position_in_cam) || j.position_in_cam.z() <= 0 ||
        !camera_.Contains(camera_.Project(j.position_in_cam))) {
      if (lost.empty()) lost = "joint '" + j.name + "' left the image";
    }
  }
  bool finite = true;
  for (const Rigid3d& t : pose_.cam_from_link) finite = finite && t.rotation.allFinite() && t.translation.allFinite();
  if (!finite) lost = "the estimate is not finite";
  // A lost estimate is not trusted: the next frame starts from the last
  // good pose, and the record reports that pose, never garbage.
  if (!lost.empty()) pose_ = previous;

  const ModelPose before = previous;
  FrameEstimate record = Record(frame, timestamp, before);
  record.iterations = e.iterations;
  record.points = e.points;
  record.residual_rms = e.points > 0 ? std::sqrt(sum2 / e.points) : 0;
  record.status = lost.empty() ? TrackStatus::kOk : TrackStatus::kLost;
  record.message = lost;
  for (size_t l = 0; l < model_.links.size(); ++l) {
    last_motion_[l] = record.status == TrackStatus::kOk ? record.motion[l] : LinkMotion{};
  }
  if (frame > last_frame_) last_step_ = frame - last_frame_;
  last_frame_ = frame;
  record.ms_pyramid = ms_pyramid;
  record.ms_visibility = ms_visibility;
  record.ms_solve = ms_solve;
  record.ms_total = MsSince(start);
  return record;
}

}  // namespace mimic
