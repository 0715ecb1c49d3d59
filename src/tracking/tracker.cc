#include "mimic/tracking/tracker.h"

#include <cmath>

#include "core/text_format.h"
#include "mimic/core/check.h"
#include "mimic/core/error.h"
#include "mimic/core/timing.h"

namespace mimic {
namespace {

// Why the tracker cannot compare this frame at all; "" when it can.
std::string WrongFrame(const cv::Mat& grey, const Camera& camera) {
  if (grey.cols == camera.width && grey.rows == camera.height && grey.type() == CV_8UC1) return "";
  return "frame is " + std::to_string(grey.cols) + "x" + std::to_string(grey.rows) +
         ", the camera " + std::to_string(camera.width) + "x" + std::to_string(camera.height);
}

// A failed estimate is retried from other starts with at most this many
// Ceres iterations per level, on at most this many of its points.
constexpr int kSearchIterations = 8;
constexpr int kSearchPoints = 400;
constexpr double kFirstTypicalResidual = 3;  // sigma_n; see Initialise
// While lost, the prediction goes on with the last good motion for at most
// this many frames (Predict).
constexpr int kMaxExtrapolation = 10;
// A link's points are taken again from a frame whose blur path is this much
// shorter than its reference's: kSharperRatio x + kSharperMargin pixels.
constexpr double kSharperRatio = 2;
constexpr double kSharperMargin = 2;
// The blur is taken again from the estimated motion when its path over the
// exposure differs from the predicted one's by more than this, pixels.
constexpr double kBlurPolish = 0.2;

const TrackerOptions& Valid(const TrackerOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw Error("tracker options: " + why);
  return options;
}

bool SameRigid(const Rigid3d& x, const Rigid3d& y) {
  return (x.rotation - y.rotation).cwiseAbs().maxCoeff() < 1e-12 &&
         (x.translation - y.translation).cwiseAbs().maxCoeff() < 1e-12;
}

bool SamePose(const ModelPose& a, const ModelPose& b) {
  for (size_t l = 0; l < a.cam_from_link.size(); ++l) {
    if (!SameRigid(a.cam_from_link[l], b.cam_from_link[l])) return false;
  }
  return true;
}

}  // namespace

bool TrackerOptions::IsValid(std::string* why) const {
  std::string problem;
  if (!points.IsValid(&problem)) {
    problem = "points." + problem;
  } else if (!estimator.IsValid(&problem)) {
    problem = "estimator." + problem;
  } else if (pyramid_levels < 1 || pyramid_levels > kMaxPyramidLevels) {
    problem = "pyramid_levels must be in [1, 6], got " + std::to_string(pyramid_levels);
  } else if (max_pyramid_levels < pyramid_levels || max_pyramid_levels > kMaxPyramidLevels) {
    problem = "max_pyramid_levels must be in [pyramid_levels, 6] = [" +
              std::to_string(pyramid_levels) + ", 6], got " + std::to_string(max_pyramid_levels);
  } else if (!(level_basin_px > 0)) {
    problem =
        "level_basin_px must be a positive number of pixels, got " + FormatNumber(level_basin_px);
  } else if (!(retry_residual_rms > 0)) {
    problem = "retry_residual_rms must be a positive number of grey levels, got " +
              FormatNumber(retry_residual_rms);
  } else if (!(exposure >= 0 && exposure <= 1)) {
    problem = "exposure must be in [0, 1] of the frame interval, got " + FormatNumber(exposure);
  } else if (!(smoothing_sigma >= 0 && smoothing_sigma <= 10)) {
    problem = "smoothing_sigma must be in [0, 10] px, got " + FormatNumber(smoothing_sigma);
  } else if (min_points < 3) {
    problem = "min_points must be at least 3, got " + std::to_string(min_points);
  } else if (!(lost_residual_rms > 0)) {
    problem = "lost_residual_rms must be a positive number of grey levels, got " +
              FormatNumber(lost_residual_rms);
  } else if (!(lost_residual_ratio >= 1)) {
    problem = "lost_residual_ratio must be at least 1, got " + FormatNumber(lost_residual_ratio);
  } else if (!(recover_ratio >= 1)) {
    problem = "recover_ratio must be at least 1, got " + FormatNumber(recover_ratio);
  } else if (!(refresh_fraction >= 0 && refresh_fraction <= 1)) {
    problem = "refresh_fraction must be in [0, 1], got " + FormatNumber(refresh_fraction);
  } else if (!(refresh_max_residual > 0)) {
    problem = "refresh_max_residual must be a positive number of grey levels, got " +
              FormatNumber(refresh_max_residual);
  } else if (!keypoints.IsValid(&problem)) {
    problem = "keypoints." + problem;
  } else if (keyframe_interval < 1) {
    problem = "keyframe_interval must be at least 1, got " + std::to_string(keyframe_interval);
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
    case TrackStatus::kRecovered: return "recovered";
    case TrackStatus::kPartial: return "partial";
  }
  return "?";
}

bool TrackStatusNameIsGood(const std::string& name) {
  for (const TrackStatus status : {TrackStatus::kOk, TrackStatus::kLost, TrackStatus::kSkipped,
                                   TrackStatus::kRecovered, TrackStatus::kPartial}) {
    if (name == TrackStatusName(status)) return TrackStatusIsGood(status);
  }
  return false;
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
      const Eigen::Matrix<double, 3, 6> j = PointMotionJacobian(o.point, start.translation);
      o.position_covariance = j * *covariance * j.transpose();
    }
    observations.push_back(o);
  }
  return observations;
}

Tracker::Tracker(const Model& model, const Camera& camera, const TrackerOptions& options)
    : model_(model),
      camera_(camera),
      options_(Valid(options)),
      renderer_(camera, kVisibilityRendering),
      keypoints_(camera, options.keypoints) {}

// ---- Steps 1-3: the first frame ---------------------------------------------

FrameEstimate Tracker::Initialise(const cv::Mat& grey, const InitData& init, double timestamp,
                                  int frame) {
  const Stopwatch total;
  pose_ = ForwardKinematics(model_, InitialArticulation(model_, camera_, init));
  const ImagePyramid pyramid(grey, camera_, options_.max_pyramid_levels, /*with_gradients=*/true,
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
  awaiting_motion_ = points_.front().reference;  // the next frame tells its blur
  given_rotation_.clear();
  for (const Rigid3d& p : pose_.cam_from_link) given_rotation_.push_back(p.rotation);
  texture_ = ProjectTexture(model_, camera_, pose_, grey);
  last_motion_.assign(model_.links.size(), LinkMotion{});
  covariance_.assign(model_.links.size(), Eigen::Matrix<double, 6, 6>::Zero());
  illumination_.assign(model_.links.size(), Illumination{});
  // Until a frame has been tracked, a link's typical residual is taken as
  // kFirstTypicalResidual sigma_n, about twice what camera noise alone gives:
  // a first step that diverged still fits at a residual of 15 to 20.
  typical_residual_.assign(
      model_.links.size(),
      kFirstTypicalResidual * options_.estimator.error_model.camera_noise_sigma);
  lost_frames_ = 0;
  carried_.assign(model_.links.size(), false);
  last_frame_ = frame;
  last_step_ = 1;
  last_good_motion_ = last_motion_;
  last_good_frame_ = frame;
  last_good_step_ = 1;
  FrameEstimate e;
  keypoints_ = KeypointMap(camera_, options_.keypoints);
  frames_since_keyframe_ = 0;
  if (options_.relocalise) {
    AddKeyframes(grey, std::vector<bool>(model_.links.size(), true), &e.ms_visibility);
  }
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
  predicted_frames_ = std::max(1, FramesPredicted(frame));
  Chain chain = EstimateChain(pyramid, previous, predicted, &e);
  // The prediction can lead astray (a sudden stop, a turn): then the whole
  // chain again from where the arm was.
  if (chain.status == TrackStatus::kLost && !SamePose(predicted, previous)) {
    Chain still = EstimateChain(pyramid, previous, previous, &e);
    if (still.status != TrackStatus::kLost) chain = std::move(still);
  }
  // Lost for more than this frame: wherever the keypoints find the arm,
  // then where it was, each link turned as it was when its points were
  // given (all of them face the camera there; a pose the track drifted
  // into can show none).
  if (chain.status == TrackStatus::kLost && lost_frames_ > 0) {
    std::vector<ModelPose> starts;
    if (options_.relocalise) {
      if (std::optional<ModelPose> found = Relocalise(grey, previous, &e.ms_solve)) {
        starts.push_back(*found);
        starts.push_back(AsPointsWereGiven(*found, /*children_only=*/true));
      }
    }
    starts.push_back(AsPointsWereGiven(previous, /*children_only=*/false));
    for (const ModelPose& start : starts) {
      Chain there = EstimateChain(pyramid, start, start, &e);
      if (there.status != TrackStatus::kLost && PlausibleDistance(there.pose, previous)) {
        chain = std::move(there);
        break;
      }
    }
  }
  e.status = chain.status;
  e.lost_reason = chain.lost_reason;
  e.message = chain.message;
  const std::vector<EstimateSummary>& summaries = chain.summaries;
  if (e.status == TrackStatus::kLost) {
    // A lost estimate is not trusted: the next frame starts from the last
    // good pose, and the record reports that pose, never garbage.
    ++lost_frames_;
  } else {
    lost_frames_ = 0;
    pose_ = chain.pose;
    covariance_ = chain.covariance;
    illumination_ = chain.illumination;
    carried_ = chain.carried;
    KeepTypicalResidual(summaries, chain.carried);
    // The reference frame one interval back is this one: its blur is known.
    const bool consecutive = frame - last_frame_ == 1 && e.status != TrackStatus::kRecovered;
    if (awaiting_motion_ && consecutive) GiveReferenceMotion(awaiting_motion_, pose_);
    awaiting_motion_.reset();
    std::vector<bool> refreshed(model_.links.size(), false);
    RefreshPoints(grey, chain, consecutive ? &previous : nullptr, &e, &refreshed);
    // Not from a recovered frame: its depth is the least sure of all, and
    // keyframes keep their 3-D points for good.
    if (options_.relocalise && e.status != TrackStatus::kRecovered) {
      KeepKeyframes(grey, chain.carried, summaries, refreshed, &e);
    }
  }
  Record(frame, timestamp, previous, summaries, &e);
  KeepForPrediction(e);
  e.ms_total = total.ElapsedMs();
  return e;
}

// Steps 4-6 for every link from one predicted pose, parents before
// children, and the check of the result. The tracker's state is as it was
// on return: the chain holds what would become of it.
Tracker::Chain Tracker::EstimateChain(const ImagePyramid& pyramid, const ModelPose& previous,
                                      const ModelPose& predicted, FrameEstimate* e) {
  const ModelPose held = pose_;  // PREVIOUS may be a search's start, not the pose
  const std::vector<Eigen::Matrix<double, 6, 6>> covariance = covariance_;
  const std::vector<Illumination> illumination = illumination_;
  const int levels = LevelsFor(previous, predicted);
  RenderVisibility(predicted, &e->ms_visibility);
  Chain chain;
  const size_t links = model_.links.size();
  chain.summaries.resize(links);
  chain.visible.resize(links);
  chain.blur.resize(links);
  chain.carried.assign(links, false);
  std::vector<Attempt> attempts;
  for (int l = 0; l < static_cast<int>(links); ++l) {
    Attempt a = EstimateWithRetries(l, pyramid, previous, predicted, levels, e);
    const int parent = model_.links[l].parent;
    // A link carried on the last frame comes back with twice the points, so
    // that a few points coming into view do not flip it between partial and ok.
    const int needed = carried_[l] ? 2 * options_.min_points : options_.min_points;
    if (parent >= 0 && a.summary.PointsUsed() < needed && !chain.carried[parent]) {
      // Nothing (or too little) to see it by: it keeps its angle to its parent.
      chain.carried[l] = true;
      a.start = WithParentMotion(l, previous);
      a.summary.usable = false;
    }
    chain.visible[l] = a.visible;
    chain.blur[l] = a.blur;
    chain.summaries[l] = a.summary;
    pose_.cam_from_link[l] = Apply(l, a);
    attempts.push_back(std::move(a));
  }
  FrameEstimate check;
  Check(chain.summaries, chain.carried, &check);
  // The joint solve refines the decomposed chain, all of it (a carried link
  // has nothing to pull with), when it holds or only fits too poorly: the
  // decomposed order passes each joint's depth error down the chain, so that
  // far links misfit (a chain of 8 links through seed_arm's lens was lost at
  // frame 15 so, and is held now). From a lost chain the joint estimate must
  // fit as a recovery does (recover_ratio). Fitting every link at once, a
  // wrong pose can pass the checks all the same: on the robustness
  // benchmark's whole-body clips the joint solve misses far more losses
  // than the decomposed one, with this rescue or without (README).
  const bool whole = std::all_of(attempts.begin(), attempts.end(),
                                 [](const Attempt& a) { return a.summary.usable; });
  const bool rescue =
      check.status == TrackStatus::kLost && check.lost_reason == LostReason::kHighResidual;
  if (options_.chain_solve == ChainSolve::kJoint && links > 1 && whole &&
      (check.status != TrackStatus::kLost || rescue)) {
    const ScopedTimer timer(&e->ms_solve);
    if (SolveJointly(pyramid, illumination, &attempts)) {
      const ModelPose decomposed_pose = pose_;
      const auto decomposed_covariance = covariance_;
      const auto decomposed_illumination = illumination_;
      const std::vector<EstimateSummary> decomposed = chain.summaries;
      // Every link again from its start, parents first, as moved jointly.
      for (size_t l = 0; l < links; ++l) {
        chain.summaries[l] = attempts[l].summary;
        pose_.cam_from_link[l] = Apply(int(l), attempts[l]);
      }
      FrameEstimate joint;
      Check(chain.summaries, chain.carried, &joint);
      bool fits = true;
      for (size_t l = 0; rescue && l < links; ++l) {
        fits = fits &&
               chain.summaries[l].residual_rms <= ResidualLimit(int(l), options_.recover_ratio);
      }
      if (joint.status != TrackStatus::kLost && fits) {
        check = joint;
      } else {  // the decomposed estimate stands
        pose_ = decomposed_pose;
        covariance_ = decomposed_covariance;
        illumination_ = decomposed_illumination;
        chain.summaries = decomposed;
      }
    }
  }
  chain.status = check.status;
  chain.lost_reason = check.lost_reason;
  chain.message = check.message;
  chain.pose = pose_;
  chain.covariance = covariance_;
  chain.illumination = illumination_;
  pose_ = held;
  covariance_ = covariance;
  illumination_ = illumination;
  return chain;
}

// New observation points for the links that turned away from the camera,
// or whose reference is much more blurred than this frame (mixed along its
// own path to match, it would tell little along that path): selected on the
// surface seen now, with this frame's intensities and gradients as their
// reference; the link's old points are retired.
void Tracker::RefreshPoints(const cv::Mat& grey, const Chain& chain,
                            const ModelPose* one_frame_before, FrameEstimate* e,
                            std::vector<bool>* refreshed) {
  std::vector<bool> refresh(model_.links.size(), false);
  bool any = false;
  for (size_t l = 0; l < model_.links.size(); ++l) {
    if (chain.carried[l]) continue;  // its pose is a guess
    const BlurLengths& blur = chain.blur[l];
    const bool turned_away = chain.visible[l] < options_.refresh_fraction * given_points_[l];
    const bool sharper = blur.reference > kSharperRatio * blur.frame + kSharperMargin;
    refresh[l] =
        (turned_away || sharper) && chain.summaries[l].residual_rms < options_.refresh_max_residual;
    any = any || refresh[l];
  }
  if (!any) return;
  const ScopedTimer timer(&e->ms_visibility);
  const ImagePyramid pyramid(grey, camera_, options_.max_pyramid_levels, /*with_gradients=*/true,
                             options_.smoothing_sigma);
  std::vector<ObservationPoint> fresh =
      SelectObservationPoints(model_, pose_, pyramid, options_.points);
  if (!fresh.empty()) {
    if (one_frame_before) {
      GiveReferenceMotion(fresh.front().reference, *one_frame_before, &fresh);
    } else {
      awaiting_motion_ = fresh.front().reference;
    }
  }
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
    if (!refresh[l]) continue;
    given_points_[l] = count[l];
    given_rotation_[l] = pose_.cam_from_link[l].rotation;
    // The new points' reference is this frame: no change yet, and the
    // light is estimated again from how the link turns from here.
    illumination_[l] = Illumination{};
  }
  points_ = std::move(kept);
  if (refreshed) *refreshed = refresh;
}

void Tracker::GiveReferenceMotion(std::shared_ptr<const ReferenceFrame> reference,
                                  const ModelPose& one_frame_away,
                                  std::vector<ObservationPoint>* points) {
  auto moved = std::make_shared<ReferenceFrame>(*reference);  // the images are shared
  moved->one_frame_away = one_frame_away;
  for (ObservationPoint& p : points ? *points : points_) {
    if (p.reference == reference) p.reference = moved;
  }
}

ModelPose Tracker::AsPointsWereGiven(const ModelPose& previous, bool children_only) const {
  ModelPose turned = previous;
  for (size_t l = 0; l < model_.links.size(); ++l) {
    Rigid3d& p = turned.cam_from_link[l];
    const int parent = model_.links[l].parent;
    if (parent < 0 && children_only) continue;
    p.rotation = given_rotation_[l];
    if (parent >= 0) {
      p.translation = turned.cam_from_link[size_t(parent)] * model_.links[l].joint_in_parent;
    }
  }
  return turned;
}

// A re-acquired root within kMaxDistanceRatio of its last good distance from
// the camera: a link seen small fits about as well at twice the distance,
// and a person does not go there while the track is lost.
bool Tracker::PlausibleDistance(const ModelPose& found, const ModelPose& last_good) const {
  constexpr double kMaxDistanceRatio = 1.5;
  for (size_t l = 0; l < model_.links.size(); ++l) {
    if (model_.links[l].parent >= 0) continue;
    const double ratio =
        found.cam_from_link[l].translation.norm() / last_good.cam_from_link[l].translation.norm();
    if (!(ratio <= kMaxDistanceRatio && ratio >= 1 / kMaxDistanceRatio)) return false;
  }
  return true;
}

// Keyframes of the links marked in ADD, at the current pose.
void Tracker::AddKeyframes(const cv::Mat& grey, const std::vector<bool>& add, double* timer_ms) {
  const ScopedTimer timer(timer_ms);
  VisibilityView here;
  renderer_.RenderDepth(model_, pose_, &here.depth, &here.link_id);
  keypoints_.AddKeyframe(grey, pose_, here, add);
}

// A keyframe of every link that got new points (it shows another side now)
// and, every keyframe_interval good frames, of every link; only of links
// that fit as well as refreshed points must.
void Tracker::KeepKeyframes(const cv::Mat& grey, const std::vector<bool>& carried,
                            const std::vector<EstimateSummary>& summaries,
                            const std::vector<bool>& refreshed, FrameEstimate* e) {
  const bool due = ++frames_since_keyframe_ >= options_.keyframe_interval;
  std::vector<bool> add(model_.links.size(), false);
  bool any = false;
  for (size_t l = 0; l < model_.links.size(); ++l) {
    add[l] = (due || refreshed[l]) && !carried[l] && summaries[l].usable &&
             summaries[l].residual_rms < options_.refresh_max_residual;
    any = any || add[l];
  }
  if (due) frames_since_keyframe_ = 0;
  if (any) AddKeyframes(grey, add, &e->ms_visibility);
}

std::optional<ModelPose> Tracker::Relocalise(const cv::Mat& grey, const ModelPose& previous,
                                             double* timer_ms) const {
  const ScopedTimer timer(timer_ms);
  const std::vector<std::optional<LocatedLink>> located = keypoints_.Locate(grey);
  if (located.size() != model_.links.size()) return std::nullopt;
  ModelPose found = previous;
  for (size_t l = 0; l < model_.links.size(); ++l) {
    Rigid3d& p = found.cam_from_link[l];
    const int parent = model_.links[l].parent;
    if (parent < 0) {
      if (!located[l]) return std::nullopt;
      p = located[l]->cam_from_link;
      continue;
    }
    p = WithParentMotion(int(l), found.cam_from_link[size_t(parent)], previous);
    if (located[l]) p.rotation = located[l]->cam_from_link.rotation;
  }
  return found;
}

// The frame as the estimator compares it: smoothed, at every level, without
// gradients (only the first frame's are used).
ImagePyramid Tracker::BuildPyramid(const cv::Mat& grey, double* timer_ms) const {
  const ScopedTimer timer(timer_ms);
  return ImagePyramid(grey, camera_, options_.max_pyramid_levels, /*with_gradients=*/false,
                      options_.smoothing_sigma);
}

// Step 4, prediction: every link repeats its last motion, at the same speed
// over however many frames have passed; children stay on their parent's joint.
// While lost, the pose is the last good one and the motion its motion, for
// at most kMaxExtrapolation frames: a person goes on moving while the
// tracker cannot see them.
ModelPose Tracker::Predict(int frame) const {
  ModelPose predicted = pose_;
  const bool lost = lost_frames_ > 0;
  const int since = FramesPredicted(frame);
  const double speed_up =
      frame > last_frame_ ? double(since) / (lost ? last_good_step_ : last_step_) : 1.0;
  const std::vector<LinkMotion>& motion = lost ? last_good_motion_ : last_motion_;
  for (size_t l = 0; l < model_.links.size(); ++l) {
    Rigid3d& p = predicted.cam_from_link[l];
    LinkMotion m = options_.predict_motion ? motion[l] : LinkMotion{};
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

// The frame intervals Predict spans from pose_ to FRAME.
int Tracker::FramesPredicted(int frame) const {
  return lost_frames_ > 0 ? std::min(frame - last_good_frame_, kMaxExtrapolation)
                          : frame - last_frame_;
}

// Coarse-to-fine depth for this frame: the predicted image motion of the
// joints, halved at every coarser level, should be within level_basin_px at
// the coarsest.
int Tracker::LevelsFor(const ModelPose& previous, const ModelPose& predicted) const {
  const std::vector<JointPosition> before = JointPositions(model_, previous);
  const std::vector<JointPosition> after = JointPositions(model_, predicted);
  double pixels = 0;
  for (size_t j = 0; j < before.size(); ++j) {
    const Eigen::Vector3d& a = before[j].position_in_cam;
    const Eigen::Vector3d& b = after[j].position_in_cam;
    if (a.z() <= 0 || b.z() <= 0) continue;
    pixels = std::max(pixels, (camera_.Project(b) - camera_.Project(a)).norm());
  }
  int levels = options_.pyramid_levels;
  while (levels < options_.max_pyramid_levels &&
         pixels > options_.level_basin_px * double(1 << (levels - options_.pyramid_levels))) {
    ++levels;
  }
  return levels;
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
// rotation angles about its joint, from START over LEVELS pyramid levels.
// The points are those visible at the prediction, seen from START.
Tracker::Attempt Tracker::Estimate(int link, const ImagePyramid& pyramid,
                                   const ModelPose& predicted, const Rigid3d& start, int levels,
                                   bool quick, FrameEstimate* e, const Attempt* from) const {
  EstimatorOptions estimator = options_.estimator;
  // The joint solve re-weights the whole chain after this one (measured on
  // seed_arm: re-weighting here as well changed no error by 0.001 mm).
  if (options_.chain_solve == ChainSolve::kJoint) estimator.reweightings = 0;
  if (quick) {  // a search: few iterations, no re-weighting, a sample of the points
    estimator.reweightings = 0;
    estimator.max_iterations = std::min(estimator.max_iterations, kSearchIterations);
  }
  std::vector<PointObservation> gathered = GatherVisible(link, predicted, start, &e->ms_visibility);
  const bool blur = options_.exposure > 0;
  // The path over the exposure, per frame interval: the prediction's first.
  const double exposure = options_.exposure / predicted_frames_;
  const Rigid3d& before = pose_.cam_from_link[size_t(link)];
  const bool root = model_.links[link].parent < 0;
  // REFERENCE_MOVES: a reference whose own blur is not known yet moved as
  // this frame does (otherwise it is sharp).
  auto solve = [&](std::vector<PointObservation> seen, bool reference_moves) {
    Attempt a;
    a.start = start;
    a.illumination = illumination_[link];
    if (from) {  // go on from an earlier attempt's estimate
      a.motion = from->motion;
      a.illumination = from->illumination;
    }
    a.visible = static_cast<int>(seen.size());  // as the surface faces the camera
    if (blur) {
      a.blur = MotionBlurredReferences(&seen, link, before, predicted.cam_from_link[size_t(link)],
                                       exposure, options_.exposure, levels, reference_moves);
      KeepWithinOutline(&seen, link, view_, camera_, predicted.cam_from_link[size_t(link)]);
    }
    if (quick && seen.size() > size_t(kSearchPoints)) {  // an even sample of them
      const double stride = double(seen.size()) / kSearchPoints;
      std::vector<PointObservation> sample;
      for (int i = 0; i < kSearchPoints; ++i) sample.push_back(seen[size_t(i * stride)]);
      seen = std::move(sample);
    }
    const ScopedTimer timer(&e->ms_solve);
    a.summary = EstimateLinkMotion(pyramid, seen, start.translation,
                                   /*estimate_translation=*/root, estimator, &a.motion, levels,
                                   &a.illumination);
    const Rigid3d moved{RotationFromVector(a.motion.rotation) * start.rotation,
                        start.translation + a.motion.translation};
    if (blur && !quick && a.summary.usable &&
        PathChange(seen, predicted.cam_from_link[size_t(link)], moved) * exposure > kBlurPolish) {
      // The blur of the motion estimated, then the estimate again from there.
      a.blur = MotionBlurredReferences(&seen, link, before, moved, exposure, options_.exposure, 1,
                                       reference_moves);
      LinkMotion motion = a.motion;
      Illumination illumination = a.illumination;
      const EstimateSummary again = EstimateLinkMotion(pyramid, seen, start.translation, root,
                                                       estimator, &motion, 1, &illumination);
      if (again.usable) {
        const int iterations = a.summary.iterations + again.iterations;
        a.summary = again;
        a.summary.iterations = iterations;
        a.motion = motion;
        a.illumination = illumination;
      }
    }
    a.seen = std::move(seen);
    return a;
  };
  // A reference whose blur is not known yet (the first frame's, until the
  // next is tracked): sharp, or blurred as this frame is; the better fit.
  const bool unknown =
      blur && std::any_of(gathered.begin(), gathered.end(), [](const auto& o) {
        return o.source->reference && o.source->reference->one_frame_away.cam_from_link.empty();
      });
  if (!unknown) return solve(std::move(gathered), /*reference_moves=*/false);
  Attempt a = solve(gathered, /*reference_moves=*/false);
  Attempt moving = solve(std::move(gathered), /*reference_moves=*/true);
  if (moving.summary.usable &&
      (!a.summary.usable || moving.summary.residual_rms < a.summary.residual_rms)) {
    moving.summary.iterations += a.summary.iterations;
    a = std::move(moving);
  }
  return a;
}

// The largest distance in the image, pixels, between where A and B put
// a spread of the points.
double Tracker::PathChange(const std::vector<PointObservation>& seen, const Rigid3d& a,
                           const Rigid3d& b) const {
  double change = 0;
  const size_t stride = std::max<size_t>(1, seen.size() / 8);
  for (size_t i = 0; i < seen.size(); i += stride) {
    const Eigen::Vector3d& p = seen[i].source->point_in_link;
    change = std::max(change, (camera_.Project(a * p) - camera_.Project(b * p)).norm());
  }
  return change;
}

bool Tracker::TooFewPoints(const EstimateSummary& s) const {
  return s.PointsUsed() < options_.min_points;
}

// The largest RMS frame difference a link's estimate may have: the absolute
// limit, or RATIO times its typical residual when that is known. The typical
// is taken as at least twice the camera noise (the difference of two noisy
// images alone has RMS sqrt(2) sigma_n), so that a clean sequence does not
// make the bar too tight to pass.
double Tracker::ResidualLimit(int link, double ratio) const {
  const double typical = typical_residual_[link];
  if (!std::isfinite(typical)) return options_.lost_residual_rms;
  const double floor = 2 * options_.estimator.error_model.camera_noise_sigma;
  return std::min(options_.lost_residual_rms, ratio * std::max(typical, floor));
}

// Whether a link's estimate is worth retrying: Check would call it lost, or
// its residual is above retry_residual_rms.
bool Tracker::Failed(int link, const EstimateSummary& s) const {
  return !s.usable || TooFewPoints(s) || s.residual_rms > options_.retry_residual_rms ||
         s.residual_rms > ResidualLimit(link, ResidualRatio());
}

// Re-acquiring, an estimate must fit about as well as the link usually does.
double Tracker::ResidualRatio() const {
  return lost_frames_ > 0 ? options_.recover_ratio : options_.lost_residual_ratio;
}

// A child that rotates with its parent: its angle to the parent is kept.
Rigid3d Tracker::WithParentMotion(int link, const ModelPose& previous) const {
  return WithParentMotion(link, pose_.cam_from_link[size_t(model_.links[link].parent)], previous);
}

// ... its parent now at PARENT: the link on the parent's joint, at its angle
// to the parent in PREVIOUS.
Rigid3d Tracker::WithParentMotion(int link, const Rigid3d& parent,
                                  const ModelPose& previous) const {
  const Link& l = model_.links[link];
  return {parent.rotation * previous.cam_from_link[size_t(l.parent)].rotation.transpose() *
              previous.cam_from_link[link].rotation,
          parent * l.joint_in_parent};
}

void Tracker::KeepTypicalResidual(const std::vector<EstimateSummary>& summaries,
                                  const std::vector<bool>& carried) {
  constexpr double kWeight = 0.2;  // of the newest frame: a memory of about five frames
  for (size_t l = 0; l < summaries.size(); ++l) {
    if (carried[l] || !summaries[l].usable) continue;
    double& typical = typical_residual_[l];
    const double r = summaries[l].residual_rms;
    typical = std::isfinite(typical) ? (1 - kWeight) * typical + kWeight * r : r;
  }
}

// Step 5 with a wider basin: a failed estimate is tried again at full depth
// from the prediction, from no motion, and (a child) from its parent's
// motion; the usable one with the smallest residual wins.
Tracker::Attempt Tracker::EstimateWithRetries(int link, const ImagePyramid& pyramid,
                                              const ModelPose& previous, const ModelPose& predicted,
                                              int levels, FrameEstimate* e) const {
  const Rigid3d predicted_start = StartOnParent(link, predicted);
  // While lost, every start is a search; otherwise the prediction is
  // normally right and solved to the end at once.
  const bool searching = lost_frames_ > 0;
  Attempt best = Estimate(link, pyramid, predicted, predicted_start, levels, searching, e);
  if (!searching && !Failed(link, best.summary)) return best;
  const int deepest = options_.max_pyramid_levels;
  // (start, levels) in the order tried: the prediction at the other depths
  // (a coarse level can also lead astray; not while lost, when the
  // prediction is a guess), then the other starts at full depth.
  std::vector<std::pair<Rigid3d, int>> tries;
  for (int depth = options_.pyramid_levels; depth <= deepest; ++depth) {
    if (depth != levels && (lost_frames_ == 0 || depth == deepest)) {
      tries.emplace_back(predicted_start, depth);
    }
  }
  auto add = [&](const Rigid3d& start) {  // unless it is the prediction
    if (!SameRigid(start, predicted_start)) tries.emplace_back(start, deepest);
  };
  add(StartOnParent(link, previous));
  if (model_.links[link].parent >= 0) add(WithParentMotion(link, previous));
  auto acceptable = [this](const EstimateSummary& s) { return s.usable && !TooFewPoints(s); };
  // The search is quick; the winner is then solved to the end at full
  // resolution with all its points.
  int iterations = best.summary.iterations;
  bool searched = searching;
  for (const auto& [start, depth] : tries) {
    if (!Failed(link, best.summary)) break;
    Attempt a = Estimate(link, pyramid, predicted, start, depth, /*quick=*/true, e);
    iterations += a.summary.iterations;
    if (acceptable(a.summary) &&
        (!acceptable(best.summary) || a.summary.residual_rms < best.summary.residual_rms)) {
      best = std::move(a);
      searched = true;
    }
  }
  // Not when even the best is far from passing: the frame is lost anyway,
  // and a lost frame should cost little.
  const bool promising = acceptable(best.summary) &&
                         best.summary.residual_rms <= 2 * ResidualLimit(link, ResidualRatio());
  if (searched && promising) {
    Attempt polished = Estimate(link, pyramid, predicted, best.start, 1, /*quick=*/false, e, &best);
    iterations += polished.summary.iterations;
    if (acceptable(polished.summary)) best = std::move(polished);
  }
  best.summary.iterations = iterations;  // the effort of all the attempts
  return best;
}

// The decomposed estimates in ATTEMPTS again as one problem at full
// resolution, from where they ended, each link's joint carried by its
// parent's motion; each link's illumination from the last frame's
// (LAST_ILLUMINATION), as the decomposed solve's, and so its light's prior.
// Replaced when every link's joint estimate is usable; the effort is added
// to the root's.
bool Tracker::SolveJointly(const ImagePyramid& pyramid,
                           const std::vector<Illumination>& last_illumination,
                           std::vector<Attempt>* attempts) const {
  const size_t links = attempts->size();
  std::vector<ChainLink> chain(links);
  std::vector<Illumination> illumination = last_illumination;
  for (size_t l = 0; l < links; ++l) {
    const Attempt& a = (*attempts)[l];
    ChainLink& link = chain[l];
    link.points = &a.seen;
    link.parent = model_.links[l].parent;
    link.center = a.start.translation;
    if (link.parent >= 0) {
      link.joint_before_parent_motion =
          (*attempts)[size_t(link.parent)].start * model_.links[l].joint_in_parent;
    }
    link.motion = a.motion;
    link.illumination = &illumination[l];
  }
  EstimateChainMotion(pyramid, options_.estimator, /*levels=*/1, &chain);
  for (const ChainLink& link : chain) {
    if (!link.summary.usable) return false;
  }
  const int iterations = chain[0].summary.iterations;
  for (size_t l = 0; l < links; ++l) {
    Attempt& a = (*attempts)[l];
    const int before = a.summary.iterations;
    a.summary = chain[l].summary;
    a.summary.iterations = before + (l == 0 ? iterations : 0);
    a.motion = chain[l].motion;
    a.illumination = illumination[l];
    a.joint = true;
  }
  return true;
}

// Step 6: a usable estimate moves the link from its start; its covariance
// becomes the next frame's source of Sigma_P and its illumination the next
// frame's start. A child's joint, not estimated, takes its position
// uncertainty from the parent. Otherwise the link stays at its start and
// keeps its last covariance.
Rigid3d Tracker::Apply(int link, const Attempt& estimate) {
  const Rigid3d& start = estimate.start;
  if (!estimate.summary.usable) return start;
  Rigid3d moved = start;
  moved.rotation = RotationFromVector(estimate.motion.rotation) * start.rotation;
  moved.translation += estimate.motion.translation;
  covariance_[link] = estimate.summary.covariance;
  illumination_[link] = estimate.illumination;
  const int parent = model_.links[link].parent;
  if (parent >= 0 && !estimate.joint) {
    const Eigen::Matrix<double, 3, 6> j =
        PointMotionJacobian(start.translation, pose_.cam_from_link[parent].translation);
    covariance_[link].bottomRightCorner(3, 3) = j * covariance_[parent] * j.transpose();
  }
  return moved;
}

// Whether the moved pose is trusted: e's status, lost_reason and message
// (LostReason says which reason wins).
void Tracker::Check(const std::vector<EstimateSummary>& summaries, const std::vector<bool>& carried,
                    FrameEstimate* e) const {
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
  const double ratio = ResidualRatio();
  std::string partial;
  for (size_t l = 0; l < model_.links.size(); ++l) {
    const EstimateSummary& s = summaries[l];
    const std::string& name = model_.links[l].name;
    // Built only when said: Check runs on every frame.
    auto few = [&] { return name + ": " + std::to_string(s.PointsUsed()) + " observation points"; };
    if (carried[l]) {
      // Re-acquiring, every link must be seen: a link riding on its
      // parent checks nothing, and a root that fits alone can sit at
      // twice the distance, as small as the whole arm.
      if (lost_frames_ > 0) return lost(LostReason::kTooFewPoints, few());
      if (partial.empty()) partial = few();
      continue;
    }
    if (TooFewPoints(s)) return lost(LostReason::kTooFewPoints, few());
    if (!s.usable) return lost(LostReason::kNotUsable, name + ": " + s.message);
    if (s.residual_rms > options_.lost_residual_rms) {
      return lost(LostReason::kHighResidual, name + ": residual " + FormatNumber(s.residual_rms));
    }
    const double limit = ResidualLimit(static_cast<int>(l), ratio);
    if (s.residual_rms > limit) {
      return lost(LostReason::kHighResidual,
                  name + ": residual " + FormatNumber(s.residual_rms) + ", " +
                      FormatNumber(s.residual_rms / typical_residual_[l]) + " x its typical " +
                      FormatNumber(typical_residual_[l]));
    }
  }
  for (const JointPosition& j : JointPositions(model_, pose_)) {
    if (!AllFinite(j.position_in_cam) || j.position_in_cam.z() <= 0 ||
        !camera_.Contains(camera_.Project(j.position_in_cam))) {
      return lost(LostReason::kJointOutside, "joint '" + j.name + "' left the image");
    }
  }
  if (!partial.empty()) {
    e->status = TrackStatus::kPartial;
    e->message = partial;
  } else if (lost_frames_ > 0) {
    e->status = TrackStatus::kRecovered;
    e->message = "after " + std::to_string(lost_frames_) + " lost frames";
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
  e->joint_uncertainty = JointUncertainties(model_, camera_, pose_, covariance_);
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
  // A recovered frame's motion is from the last good pose, frames ago and
  // possibly far: not a speed.
  const bool no_speed = record.status == TrackStatus::kLost ||
                        record.status == TrackStatus::kSkipped ||
                        record.status == TrackStatus::kRecovered;
  for (size_t l = 0; l < model_.links.size(); ++l) {
    last_motion_[l] = no_speed ? LinkMotion{} : record.motion[l];
  }
  if (record.frame > last_frame_) last_step_ = record.frame - last_frame_;
  last_frame_ = record.frame;
  if (record.status != TrackStatus::kLost && record.status != TrackStatus::kSkipped) {
    last_good_motion_ = last_motion_;
    last_good_step_ = record.frame > last_good_frame_ ? record.frame - last_good_frame_ : 1;
    last_good_frame_ = record.frame;
  }
}

}  // namespace mimic
