// Keeping the track through what a real camera does to it, on frames of
// seed_arm rendered here with known ground truth: a step in brightness, a
// large first step, a link covered by something else for a few frames, a
// child link that turns its observation points away, the arm elsewhere after
// a gap. Each test also runs
// (or names) the case with the behaviour it is about switched off.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <ostream>
#include <string>
#include <vector>

#include "mimic/synthetic/synthetic.h"
#include "mimic/tracking/tracker.h"
#include "seed_arm_frames.h"

namespace mimic {

// GoogleTest prints a status and a reason by name ("lost"), not as bytes.
static void PrintTo(TrackStatus status, std::ostream* os) { *os << TrackStatusName(status); }
static void PrintTo(LostReason reason, std::ostream* os) {
  const char* names[] = {"none",          "too few points", "not usable",
                         "high residual", "joint outside",  "not finite"};
  const int i = static_cast<int>(reason);
  *os << (i >= 0 && i < 6 ? names[i] : "?");
}

namespace {

const std::vector<std::vector<JointPosition>>& SeedTruth() {
  static const auto* truth =
      new std::vector<std::vector<JointPosition>>(ScenarioJointTrack(SeedArm()));
  return *truth;
}

bool FinitePose(const FrameEstimate& e) {
  bool finite = true;
  for (const Rigid3d& t : e.pose.cam_from_link) {
    finite = finite && t.rotation.allFinite() && t.translation.allFinite();
  }
  for (const JointPosition& j : e.joints) finite = finite && j.position_in_cam.allFinite();
  return finite;
}

bool StartsWith(const std::string& s, const std::string& start) { return s.rfind(start, 0) == 0; }

bool EndsWith(const std::string& s, const std::string& end) {
  return s.size() >= end.size() && s.compare(s.size() - end.size(), end.size(), end) == 0;
}

std::string Mm(double metres) { return std::to_string(metres * 1e3); }

// Initialises on seed_arm's frame 0 and tracks frames 1..LAST, frame k being
// FRAME(k). Element k of the result is frame k's estimate.
template <typename FrameOf>
std::vector<FrameEstimate> TrackSeedArm(const TrackerOptions& options, int last, FrameOf frame) {
  const Scenario& s = SeedArm();
  Tracker tracker(s.model, s.camera, options);
  std::vector<FrameEstimate> estimates;
  estimates.push_back(tracker.Initialise(SeedFrame(0), TrueInit(s), 0));
  for (int k = 1; k <= last; ++k) estimates.push_back(tracker.Track(frame(k), k, k / s.fps));
  return estimates;
}

std::string Describe(const FrameEstimate& e) {
  return "frame " + std::to_string(e.frame) + " " + TrackStatusName(e.status) + " '" + e.message +
         "'";
}

// ---- 1. A step in brightness -----------------------------------------------------

// Every grey value times GAIN, saturated at 255 (as a camera's auto exposure
// stepping up would clip).
cv::Mat Scaled(const cv::Mat& grey, double gain) {
  cv::Mat out;
  grey.convertTo(out, CV_8U, gain);  // saturate_cast
  return out;
}

// From frame kGainStep on, every frame is 20 % brighter. 1.2 rather than 0.8:
// the brighter step is the harder one, since it saturates. Measured: 2.9 %
// of the observation points (reference above 255 / 1.2) clip, and 30 % of
// the frame (most of it the pale building behind the arm). The tracker
// absorbs it anyway, so there is no need to fall back to the 0.8 step,
// which clips nothing.
constexpr int kGainStep = 6;
constexpr int kGainLast = 15;
constexpr double kGain = 1.2;

cv::Mat GainStepFrame(int k) { return k >= kGainStep ? Scaled(SeedFrame(k), kGain) : SeedFrame(k); }

TEST(KeepTrack, AGainStepOfTwentyPercentIsAbsorbed) {
  const Scenario& s = SeedArm();
  const auto& truth = SeedTruth();
  {
    Tracker tracker(s.model, s.camera, TrackerOptions{});
    tracker.Initialise(SeedFrame(0), TrueInit(s));
    int clipped = 0;
    for (const ObservationPoint& p : tracker.points()) clipped += kGain * p.intensity[0] > 255;
    RecordProperty("clipped_points_percent",
                   std::to_string(100.0 * clipped / double(tracker.points().size())));
    RecordProperty("clipped_frame_percent",
                   std::to_string(100.0 * cv::countNonZero(SeedFrame(0) > 255 / kGain) /
                                  double(SeedFrame(0).total())));
  }

  const std::vector<FrameEstimate> with = TrackSeedArm(TrackerOptions{}, kGainLast, GainStepFrame);
  double worst = 0;
  for (int k = 1; k <= kGainLast; ++k) {
    SCOPED_TRACE(Describe(with[k]));
    EXPECT_EQ(with[k].status, TrackStatus::kOk);
    worst = std::max(worst, MaxJointError(with[k], truth[k]));
  }
  // 0.97 mm measured over frames 1-15.
  EXPECT_LT(worst, 2e-3);
  RecordProperty("max_joint_error_mm", Mm(worst));

  // The seed's likelihood (gain 1, bias 0) sees a 20 % brighter arm as a
  // frame difference of 20-40 grey levels everywhere: the step's frame and
  // every one after it are lost (measured: all ten, residual ~34, and never
  // re-acquired since the brightness stays).
  TrackerOptions without_illumination;
  without_illumination.estimator.estimate_illumination = false;
  const std::vector<FrameEstimate> without =
      TrackSeedArm(without_illumination, kGainLast, GainStepFrame);
  for (int k = 1; k < kGainStep; ++k) {
    EXPECT_EQ(without[k].status, TrackStatus::kOk) << Describe(without[k]);
  }
  int lost = 0;
  for (int k = kGainStep; k <= kGainLast; ++k) {
    EXPECT_EQ(without[k].status, TrackStatus::kLost) << Describe(without[k]);
    lost += without[k].status == TrackStatus::kLost;
  }
  RecordProperty("without_illumination_lost_frames", lost);
}

// ---- 2. A large first step ---------------------------------------------------------

// seed_arm's frame 9 given right after frame 0: the first step, so there is no
// motion to predict from, and the tracker starts from frame 0's pose. The
// elbow moved 20.5 px, the wrist 64 px. The first estimate, at two levels
// (nothing predicted to deepen it), fails; the retries at more levels
// converge. Measured: the default converges for every first step up to
// frame 16 (elbow 32 px, wrist 104 px) within 1.4 mm, two fixed levels lose
// every one from frame 7 (wrist 51 px) on.
constexpr int kFarFrame = 9;

TEST(KeepTrack, AFirstStepOfTwentyPixelsConvergesWithDefaultOptions) {
  const Scenario& s = SeedArm();
  const auto& truth = SeedTruth();
  double largest = 0;
  for (size_t j = 0; j < truth[0].size(); ++j) {
    const double px = (s.camera.Project(truth[kFarFrame][j].position_in_cam) -
                       s.camera.Project(truth[0][j].position_in_cam))
                          .norm();
    RecordProperty(truth[0][j].name + "_displacement_px", std::to_string(px));
    largest = std::max(largest, px);
  }
  ASSERT_GE(largest, 20.0);

  auto first_step = [&](const TrackerOptions& options) {
    Tracker tracker(s.model, s.camera, options);
    tracker.Initialise(SeedFrame(0), TrueInit(s), 0);
    return tracker.Track(SeedFrame(kFarFrame), 1, 1 / s.fps);
  };
  const FrameEstimate deep = first_step(TrackerOptions{});
  EXPECT_EQ(deep.status, TrackStatus::kOk) << Describe(deep);
  const double error = MaxJointError(deep, truth[kFarFrame]);
  EXPECT_LT(error, 3e-3);  // 1.2 mm measured
  RecordProperty("max_joint_error_mm", Mm(error));

  // The old fixed depth, two levels: the forearm does not converge (measured:
  // lost, the pose left at frame 0's, 159 mm off).
  TrackerOptions fixed;
  fixed.pyramid_levels = fixed.max_pyramid_levels = 2;
  const FrameEstimate shallow = first_step(fixed);
  const double shallow_error = MaxJointError(shallow, truth[kFarFrame]);
  EXPECT_TRUE(shallow.status == TrackStatus::kLost || shallow_error > 20e-3)
      << Describe(shallow) << ", " << Mm(shallow_error) << " mm off";
  RecordProperty("two_levels_status", TrackStatusName(shallow.status));
  RecordProperty("two_levels_max_joint_error_mm", Mm(shallow_error));
}

// ---- 3. A link covered for a few frames -----------------------------------------

constexpr int kCoverFirst = 6, kCoverLast = 8;  // covered frames
constexpr int kCoverEnd = 15;                   // last frame tracked

// A part of an unrelated photograph (the circuit board, in grey, stretched
// to the frame) pasted over the forearm of frame k: a band along it from a
// quarter of its length (clear of the upper arm at the elbow) to beyond the
// wrist, as wide as the forearm at the elbow and 4 px more on each side.
cv::Mat CoveredFrame(int k) {
  static const cv::Mat* patch = [] {
    cv::Mat image = cv::imread(std::string(MIMIC_DATA_DIR) + "/textures/circuit_board.jpg",
                               cv::IMREAD_GRAYSCALE);
    cv::resize(image, image, SeedFrame(0).size());
    return new cv::Mat(image);
  }();
  if (k < kCoverFirst || k > kCoverLast) return SeedFrame(k);
  const Scenario& s = SeedArm();
  const std::vector<JointPosition>& joints = SeedTruth()[k];
  const Eigen::Vector2d elbow = s.camera.Project(joints[1].position_in_cam);
  const Eigen::Vector2d wrist = s.camera.Project(joints[2].position_in_cam);
  const Eigen::Vector2d along = (wrist - elbow).normalized(), across(-along.y(), along.x());
  const double half_width =
      s.dimensions.at("forearm").radius_proximal * s.camera.fx / joints[1].position_in_cam.z() + 4;
  const Eigen::Vector2d from = elbow + 0.25 * (wrist - elbow), to = wrist + half_width * along;
  std::vector<cv::Point> band;
  for (const Eigen::Vector2d& p :
       {Eigen::Vector2d(from + half_width * across), Eigen::Vector2d(to + half_width * across),
        Eigen::Vector2d(to - half_width * across), Eigen::Vector2d(from - half_width * across)}) {
    band.emplace_back(int(std::lround(p.x())), int(std::lround(p.y())));
  }
  cv::Mat mask = cv::Mat::zeros(SeedFrame(k).size(), CV_8U);
  cv::fillConvexPoly(mask, band, 255);
  cv::Mat covered = SeedFrame(k).clone();
  patch->copyTo(covered, mask);
  return covered;
}

TEST(KeepTrack, ACoveredLinkIsLostAndTrackingResumesWhenUncovered) {
  const auto& truth = SeedTruth();
  const std::vector<FrameEstimate> e = TrackSeedArm(TrackerOptions{}, kCoverEnd, CoveredFrame);
  for (int k = 1; k < kCoverFirst; ++k) {
    EXPECT_EQ(e[k].status, TrackStatus::kOk) << Describe(e[k]);
  }
  // Covered: lost, for the forearm, and the pose reported is the last good
  // one. (Measured: "forearm: residual 26.3, 13.6 x its typical 1.93": under
  // the absolute limit of 30, caught by the forearm's typical residual.)
  for (int k = kCoverFirst; k <= kCoverLast; ++k) {
    SCOPED_TRACE(Describe(e[k]));
    EXPECT_EQ(e[k].status, TrackStatus::kLost);
    EXPECT_EQ(e[k].lost_reason, LostReason::kHighResidual);
    EXPECT_TRUE(StartsWith(e[k].message, "forearm: "));
    EXPECT_TRUE(FinitePose(e[k]));
    EXPECT_TRUE(SamePose(e[k].pose, e[kCoverFirst - 1].pose));
  }
  RecordProperty("covered_message", e[kCoverFirst].message);
  // Uncovered: still lost for at most two frames, then recovered once (the
  // first uncovered frame, measured), then ok, all within 2 mm (0.97 mm
  // measured).
  int k = kCoverLast + 1;
  while (k <= kCoverLast + 2 && e[k].status == TrackStatus::kLost) ++k;
  ASSERT_LE(k, kCoverEnd);
  EXPECT_EQ(e[k].status, TrackStatus::kRecovered) << Describe(e[k]);
  EXPECT_EQ(e[k].message, "after " + std::to_string(k - kCoverFirst) + " lost frames");
  RecordProperty("recovered_frame", k);
  double worst = 0;
  for (int j = k; j <= kCoverEnd; ++j) {
    SCOPED_TRACE(Describe(e[j]));
    if (j > k) {
      EXPECT_EQ(e[j].status, TrackStatus::kOk);
    }
    worst = std::max(worst, MaxJointError(e[j], truth[j]));
  }
  EXPECT_LT(worst, 2e-3);
  RecordProperty("max_joint_error_after_recovery_mm", Mm(worst));

  // Without the bar of the typical residual (only the absolute 30 grey
  // levels left) the covered forearm passes as ok (measured: all three
  // frames, up to 77 mm off).
  TrackerOptions absolute_only;
  absolute_only.lost_residual_ratio = absolute_only.recover_ratio = 1e6;
  const std::vector<FrameEstimate> lax = TrackSeedArm(absolute_only, kCoverLast, CoveredFrame);
  int passed = 0;
  double lax_worst = 0;
  for (int j = kCoverFirst; j <= kCoverLast; ++j) {
    passed += lax[j].status != TrackStatus::kLost;
    lax_worst = std::max(lax_worst, MaxJointError(lax[j], truth[j]));
  }
  EXPECT_GT(passed, 0);
  RecordProperty("absolute_limit_only_covered_frames_not_lost", passed);
  RecordProperty("absolute_limit_only_max_joint_error_mm", Mm(lax_worst));
}

// ---- 4. A child link with no visible points -------------------------------------

// seed_arm's shoulder and upper arm moving as in the scenario, the elbow's
// angle still, the forearm rolling half a turn about its own axis over 45
// frames. With refresh_fraction = 0 the forearm keeps its first frame's
// points, which turn away from the camera: by frame 25 (about 100 degrees of
// roll) fewer than min_points are visible.
Scenario RollingForearmOnAMovingArm() {
  Scenario s = SeedArm();
  std::vector<Oscillation> kept;
  for (const Oscillation& o : s.trajectory.oscillations) {
    if (o.target != "forearm") kept.push_back(o);
  }
  s.trajectory.oscillations = kept;
  Keyframe start, end;
  start.frame = 0;
  end.frame = 45;
  end.rotations["forearm"] = Eigen::Vector3d(0, 0, M_PI);
  s.trajectory.keyframes = {start, end};
  s.frames = 46;
  return s;
}

TEST(KeepTrack, AChildWithNoVisiblePointsIsPartialAndItsParentIsTracked) {
  const Scenario s = RollingForearmOnAMovingArm();
  const std::vector<std::vector<JointPosition>> truth = ScenarioJointTrack(s);
  const Renderer renderer(s.camera, s.render);
  TrackerOptions options;
  options.refresh_fraction = 0;
  Tracker tracker(s.model, s.camera, options);
  tracker.Initialise(ToGrey(RenderScenarioFrame(s, renderer, 0)), TrueInit(s), 0);
  const int upper_arm_joints = 2;  // shoulder, elbow
  const int forearm = 1, upper_arm = 0;
  ASSERT_EQ(s.model.links[forearm].name, "forearm");
  ASSERT_EQ(s.model.links[forearm].parent, upper_arm);

  int partial = 0, first_partial = -1, first_not_ok = -1, lost = 0;
  double worst_parent = 0, worst_joint = 0;
  std::vector<FrameEstimate> e(1);
  for (int k = 1; k < s.frames; ++k) {
    e.push_back(tracker.Track(ToGrey(RenderScenarioFrame(s, renderer, k)), k, k / s.fps));
    const FrameEstimate& f = e.back();
    SCOPED_TRACE(Describe(f));
    EXPECT_NE(f.status, TrackStatus::kLost);
    lost += f.status == TrackStatus::kLost;
    EXPECT_TRUE(FinitePose(f));
    if (first_not_ok < 0 && f.status != TrackStatus::kOk) first_not_ok = k;
    if (f.status == TrackStatus::kPartial) {
      ++partial;
      if (first_partial < 0) first_partial = k;
      // The forearm named, with its count of points.
      EXPECT_EQ(f.lost_reason, LostReason::kNone);
      EXPECT_TRUE(StartsWith(f.message, "forearm: ")) << f.message;
      EXPECT_TRUE(EndsWith(f.message, " observation points")) << f.message;
      EXPECT_FALSE(TrackStatusIsGood(f.status));
      // Carried: it keeps its angle to the upper arm from one partial frame to the next.
      const FrameEstimate& before = e[k - 1];
      if (before.status == TrackStatus::kPartial) {
        const Eigen::Matrix3d angle = f.pose.cam_from_link[upper_arm].rotation.transpose() *
                                      f.pose.cam_from_link[forearm].rotation;
        const Eigen::Matrix3d angle_before =
            before.pose.cam_from_link[upper_arm].rotation.transpose() *
            before.pose.cam_from_link[forearm].rotation;
        EXPECT_LT((angle - angle_before).norm(), 1e-9);
      }
    }
    // From the first frame that is not ok on (the first the forearm could
    // not be seen by), the upper arm is still tracked: its joints within
    // 2 mm (0.56 mm measured).
    if (first_not_ok >= 0) {
      worst_parent = std::max(worst_parent, MaxJointError(f, truth[k], upper_arm_joints));
      worst_joint = std::max(worst_joint, MaxJointError(f, truth[k]));
    }
  }
  // Measured: partial from frame 25 to the end, 21 frames: the 20-odd points
  // visible again at frame 26 do not flip the forearm back to ok (a carried
  // link comes back with twice min_points; without that, frame 26 was ok
  // and 13.4 mm off).
  EXPECT_EQ(partial, s.frames - first_partial);
  EXPECT_GE(partial, 10);
  EXPECT_GE(first_partial, 15);
  EXPECT_EQ(first_not_ok, first_partial);
  EXPECT_LT(worst_parent, 2e-3);
  RecordProperty("partial_frames", partial);
  RecordProperty("first_partial_frame", first_partial);
  RecordProperty("lost_frames", lost);
  RecordProperty("max_upper_arm_joint_error_mm", Mm(worst_parent));
  // Not asserted: the wrist is where the forearm's last estimate put it
  // (5.0 mm off, measured).
  RecordProperty("max_joint_error_mm", Mm(worst_joint));
}

// ---- 5. Shading as a link turns -------------------------------------------------

// The same arm lit from the camera (Lambert, ambient 0.3, as the benchmark's
// real_fx_shading): as the forearm rolls, each of its points faces the
// light at another angle and its intensity changes by up to a third,
// smoothly over the surface, which a gain and a bias for the whole link
// cannot take up.
constexpr int kShadedFrames = 24;  // 96 degrees of roll, before the forearm turns away

Scenario ShadedRollingForearm() {
  Scenario s = RollingForearmOnAMovingArm();
  s.render.lambert_shading = true;
  s.render.ambient = 0.3;
  s.frames = kShadedFrames + 1;
  return s;
}

TEST(KeepTrack, ShadingOfATurningLinkIsAbsorbed) {
  const auto [ok, worst] = TrackScenario(ShadedRollingForearm(), TrackerOptions{});
  EXPECT_EQ(ok, kShadedFrames);
  EXPECT_LT(worst, 3e-3);  // 1.85 mm measured
  RecordProperty("ok_frames", ok);
  RecordProperty("max_joint_error_mm", Mm(worst));

  TrackerOptions gain_and_bias_only;
  gain_and_bias_only.estimator.estimate_shading = false;
  const auto [ok_without, worst_without] =
      TrackScenario(ShadedRollingForearm(), gain_and_bias_only);
  // Measured: 4 of 24 frames ok, the rest lost (the forearm's residual
  // more than twice its typical).
  EXPECT_LT(ok_without, kShadedFrames / 2);
  RecordProperty("without_shading_ok_frames", ok_without);
  RecordProperty("without_shading_max_joint_error_mm", Mm(worst_without));  // lost ones too
}

// ---- 6. The arm elsewhere after a gap --------------------------------------------

// Frames 1..kJumpAt-1 are seed_arm's; from kJumpAt on, frame k shows seed_arm's
// frame k + kJumpFrames, as if the camera had stalled for 80 frames (2.7 s):
// the shoulder is 110 px and the wrist 300 px from where they were, the
// upper arm turned by about 60 degrees in the image.
constexpr int kJumpAt = 40, kJumpFrames = 80, kJumpLast = 70;

const cv::Mat& JumpFrame(int k) { return SeedFrame(k < kJumpAt ? k : k + kJumpFrames); }

TEST(KeepTrack, TheArmElsewhereAfterAGapIsFoundByItsKeypoints) {
  const auto& truth = SeedTruth();
  const std::vector<FrameEstimate> e = TrackSeedArm(TrackerOptions{}, kJumpLast, JumpFrame);
  EXPECT_EQ(e[kJumpAt - 1].status, TrackStatus::kOk) << Describe(e[kJumpAt - 1]);
  EXPECT_EQ(e[kJumpAt].status, TrackStatus::kLost) << Describe(e[kJumpAt]);
  // Measured: the upper arm is found by its keypoints from the second lost
  // frame on, the forearm (turned and foreshortened) not; the whole arm is
  // recovered after 15 lost frames, then within 1.4 mm.
  int k = kJumpAt;
  while (k < kJumpAt + 20 && e[k].status == TrackStatus::kLost) ++k;
  ASSERT_EQ(e[k].status, TrackStatus::kRecovered) << Describe(e[k]);
  RecordProperty("lost_frames", k - kJumpAt);
  double worst = 0;
  for (int j = k; j <= kJumpLast; ++j) {
    SCOPED_TRACE(Describe(e[j]));
    if (j > k) {
      EXPECT_EQ(e[j].status, TrackStatus::kOk);
    }
    worst = std::max(worst, MaxJointError(e[j], truth[j + kJumpFrames]));
  }
  EXPECT_LT(worst, 2e-3);  // 1.4 mm measured
  RecordProperty("max_joint_error_after_recovery_mm", Mm(worst));

  // Searching only around the last good pose, the track stays lost (for 80
  // frames, measured, until the arm comes back near it).
  TrackerOptions nearby;
  nearby.relocalise = false;
  const std::vector<FrameEstimate> near = TrackSeedArm(nearby, kJumpLast, JumpFrame);
  for (int j = kJumpAt; j <= kJumpLast; ++j) {
    EXPECT_EQ(near[j].status, TrackStatus::kLost) << Describe(near[j]);
  }
}

// ---- 7. Motion blur --------------------------------------------------------------

// seed_arm twice as fast, every frame exposed for half the frame interval
// (16 renders averaged, a pixel or less apart; the benchmark's shutter):
// each point's path over the exposure is half its motion in a frame, up to
// 7.7 px at the wrist (15.4 px per frame at the start), the first frame's
// blurred too.
constexpr int kBlurredFrames = 40;

Scenario BlurredFastSeedArm() {
  Scenario s = SeedArm();
  for (Oscillation& o : s.trajectory.oscillations) o.period /= 2;
  s.motion_blur.samples = 16;
  s.motion_blur.shutter = 0.5;
  s.frames = kBlurredFrames + 1;
  return s;
}

struct BlurredRun {
  int ok = 0;
  double worst = 0, mean_error = 0, mean_residual = 0;  // metres, metres, grey levels
};

BlurredRun TrackBlurred(const Scenario& s, double exposure) {
  const std::vector<std::vector<JointPosition>> truth = ScenarioJointTrack(s);
  const Renderer renderer(s.camera, s.render);
  TrackerOptions options;
  options.exposure = exposure;
  Tracker tracker(s.model, s.camera, options);
  tracker.Initialise(ToGrey(RenderScenarioFrame(s, renderer, 0)), TrueInit(s), 0);
  BlurredRun run;
  for (int k = 1; k < s.frames; ++k) {
    const FrameEstimate e =
        tracker.Track(ToGrey(RenderScenarioFrame(s, renderer, k)), k, k / s.fps);
    run.ok += e.status == TrackStatus::kOk;
    const double error = MaxJointError(e, truth[k]);
    run.worst = std::max(run.worst, error);
    run.mean_error += error / (s.frames - 1);
    run.mean_residual += e.residual_rms / (s.frames - 1);
  }
  return run;
}

TEST(KeepTrack, MotionBlurWithAKnownExposureIsModelled) {
  const Scenario s = BlurredFastSeedArm();
  const BlurredRun blur = TrackBlurred(s, 0.5), sharp = TrackBlurred(s, 0);
  RecordProperty("ok_frames", blur.ok);
  RecordProperty("max_joint_error_mm", Mm(blur.worst));
  RecordProperty("mean_joint_error_mm", Mm(blur.mean_error));
  RecordProperty("mean_residual", std::to_string(blur.mean_residual));
  RecordProperty("sharp_model_ok_frames", sharp.ok);
  RecordProperty("sharp_model_mean_joint_error_mm", Mm(sharp.mean_error));
  RecordProperty("sharp_model_mean_residual", std::to_string(sharp.mean_residual));
  // Measured: every frame ok, 1.05 mm mean (1.82 at most) and a residual
  // of 1.04 grey levels; comparing sharp references with blurred frames,
  // 1.14 mm and a residual three times that (3.12), growing with the blur.
  EXPECT_EQ(blur.ok, kBlurredFrames);
  EXPECT_LT(blur.mean_error, 1.5e-3);
  EXPECT_LT(blur.mean_residual, 1.5);
  EXPECT_GT(sharp.mean_residual, 2 * blur.mean_residual);
}

}  // namespace
}  // namespace mimic
