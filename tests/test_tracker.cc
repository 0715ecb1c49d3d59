// The tracker's steps on synthetic frames rendered here from seed_arm (and
// reach_hand): initialisation from true joint pixels, observation point
// selection, tracking against the ground truth, bad frames, and the CSV
// writer. Frames are rendered once and shared, which keeps the file fast.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <opencv2/imgproc.hpp>
#include <set>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include "mimic/core/error.h"
#include "mimic/io/writers.h"
#include "mimic/synthetic/synthetic.h"
#include "mimic/tracking/initialize.h"
#include "mimic/tracking/observation_points.h"
#include "mimic/tracking/tracker.h"
#include "seed_arm_frames.h"

namespace mimic {
namespace {

namespace fs = std::filesystem;

const std::string kReachHand = std::string(MIMIC_DATA_DIR) + "/scenarios/reach_hand.yaml";
constexpr int kTrackedFrames = 30;

std::string TempDir(const std::string& name) {
  const fs::path dir = fs::path(MIMIC_TEST_TMP_DIR) / "tracker" / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir.string();
}

void WriteText(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
}

std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

template <typename F>
std::string ErrorOf(F&& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no mimic::Error)";
}

bool FiniteEstimate(const FrameEstimate& e) {
  bool finite = std::isfinite(e.residual_rms) && std::isfinite(e.timestamp);
  for (const Rigid3d& t : e.pose.cam_from_link) {
    finite = finite && t.rotation.allFinite() && t.translation.allFinite();
  }
  for (const LinkMotion& m : e.motion) {
    finite = finite && m.rotation.allFinite() && m.translation.allFinite();
  }
  for (const JointPosition& j : e.joints) finite = finite && j.position_in_cam.allFinite();
  return finite;
}

// ---- 1. Initialisation ------------------------------------------------------

void ExpectInitialPoseIsTheTruth(const Scenario& s) {
  const ModelPose truth = TruePose(s, 0);
  const ModelPose pose =
      ForwardKinematics(s.model, InitialArticulation(s.model, s.camera, TrueInit(s)));
  const std::vector<JointPosition> expected = JointPositions(s.model, truth);
  const std::vector<JointPosition> got = JointPositions(s.model, pose);
  ASSERT_EQ(got.size(), expected.size());
  for (size_t j = 0; j < got.size(); ++j) {
    EXPECT_LT((got[j].position_in_cam - expected[j].position_in_cam).norm(), 1e-6)
        << s.name << ": " << got[j].name;
  }
  // Parallel to the image plane with the roll at the default: the whole pose,
  // not only the joints, is the scenario's (to the 7 digits of its rotation
  // vectors, which put the root's x axis on the optical axis).
  for (size_t l = 0; l < s.model.links.size(); ++l) {
    EXPECT_LT((pose.cam_from_link[l].rotation - truth.cam_from_link[l].rotation).norm(), 1e-5)
        << s.name << ": " << s.model.links[l].name;
  }
}

TEST(Initialise, TrueJointPixelsGiveTheTruePoseOfSeedArm) {
  ExpectInitialPoseIsTheTruth(SeedArm());
}

TEST(Initialise, TrueJointPixelsGiveTheTruePoseOfReachHand) {
  ExpectInitialPoseIsTheTruth(LoadScenario(kReachHand));
}

TEST(Initialise, MissingJointPixelNamesTheJoint) {
  const Scenario& s = SeedArm();
  for (const std::string joint : {"shoulder", "elbow"}) {
    InitData init = TrueInit(s);
    init.joint_pixels.erase(joint);
    const std::string message = ErrorOf([&] { InitialArticulation(s.model, s.camera, init); });
    EXPECT_NE(message.find("true-init"), std::string::npos) << message;
    EXPECT_NE(message.find("'" + joint + "'"), std::string::npos) << message;
  }
}

// A link whose end joint has no pixel would start at its rest orientation,
// far from the image: refused, naming the joint.
TEST(Initialise, MissingEndJointPixelNamesTheJoint) {
  const Scenario& s = SeedArm();
  InitData init = TrueInit(s);
  init.joint_pixels.erase("wrist");
  const std::string message = ErrorOf([&] { InitialArticulation(s.model, s.camera, init); });
  EXPECT_NE(message.find("'wrist'"), std::string::npos) << message;
}

TEST(Initialise, NonFiniteJointPixelNamesTheJoint) {
  const Scenario& s = SeedArm();
  InitData init = TrueInit(s);
  init.joint_pixels["wrist"].x() = NAN;
  const std::string message = ErrorOf([&] { InitialArticulation(s.model, s.camera, init); });
  EXPECT_NE(message.find("wrist"), std::string::npos) << message;
}

TEST(Initialise, CoincidentRootJointsAreRefused) {
  const Scenario& s = SeedArm();
  InitData init = TrueInit(s);
  init.joint_pixels["elbow"] = init.joint_pixels["shoulder"];
  const std::string message = ErrorOf([&] { InitialArticulation(s.model, s.camera, init); });
  EXPECT_NE(message.find("same image position"), std::string::npos) << message;
  EXPECT_NE(message.find("shoulder"), std::string::npos) << message;
}

TEST(Initialise, SaveAndLoadRoundTrip) {
  InitData init = TrueInit(SeedArm());
  init.dimensions["forearm"].radius_distal = 0;  // optional: not written, read back as 0
  const std::string path = TempDir("init_round_trip") + "/init.yaml";
  SaveInit(init, path);
  const InitData back = LoadInit(path);
  EXPECT_EQ(back.source_path, path);
  ASSERT_EQ(back.joint_pixels.size(), init.joint_pixels.size());
  for (const auto& [name, uv] : init.joint_pixels) {
    ASSERT_EQ(back.joint_pixels.count(name), 1u) << name;
    EXPECT_EQ(back.joint_pixels.at(name), uv) << name;
  }
  ASSERT_EQ(back.dimensions.size(), init.dimensions.size());
  for (const auto& [name, d] : init.dimensions) {
    ASSERT_EQ(back.dimensions.count(name), 1u) << name;
    EXPECT_EQ(back.dimensions.at(name).length, d.length) << name;
    EXPECT_EQ(back.dimensions.at(name).radius_proximal, d.radius_proximal) << name;
    EXPECT_EQ(back.dimensions.at(name).radius_distal, d.radius_distal) << name;
  }
}

TEST(Initialise, LoadInitNamesTheFileAndTheField) {
  const std::string dir = TempDir("init_errors");
  const std::string head = "%YAML:1.0\n---\njoints:\n";
  const std::string shoulder = "  - { name: shoulder, u: 230.1, v: 117.9 }\n";
  struct Case {
    std::string name, text, fragment;
  };
  const Case cases[] = {
      {"malformed", head + "  - { name: shoulder, u: [ 230.1\n", "not valid YAML"},
      {"nan", head + shoulder + "  - { name: elbow, u: .nan, v: 238.2 }\n", "joints[1].u"},
      {"not_a_number", head + "  - { name: shoulder, u: left, v: 1 }\n", "joints[0].u"},
      {"no_joints", "%YAML:1.0\n---\nlinks: []\n", "joints"},
      {"duplicate", head + shoulder + shoulder, "joints[1].name"},
      {"zero_length", head + shoulder + "links:\n  - { name: upper_arm, length: 0 }\n",
       "links[0].length"},
  };
  for (const Case& c : cases) {
    const std::string path = dir + "/" + c.name + ".yaml";
    WriteText(path, c.text);
    const std::string message = ErrorOf([&] { LoadInit(path); });
    EXPECT_EQ(message.rfind(path + ": ", 0), 0u) << c.name << ": " << message;
    EXPECT_NE(message.find(c.fragment), std::string::npos) << c.name << ": " << message;
    EXPECT_EQ(message.find('\n'), std::string::npos) << c.name << ": " << message;
  }
  const std::string missing = dir + "/no_such_init.yaml";
  EXPECT_EQ(ErrorOf([&] { LoadInit(missing); }), missing + ": no such file");
}

// ---- 2. Observation points ---------------------------------------------------

// Distance of a link-frame point from a capsule's surface. The capsule is the
// convex hull of its two end spheres, i.e. the union of the spheres whose
// centre and radius are interpolated along [0, length]; |p - c(s)| - r(s) is
// convex in s, so a ternary search finds its minimum, the signed distance.
double CapsuleSurfaceDistance(const Eigen::Vector3d& p, const Primitive& capsule) {
  auto f = [&](double s) {
    return (p - Eigen::Vector3d(0, 0, s * capsule.length)).norm() -
           (capsule.radius_proximal + s * (capsule.radius_distal - capsule.radius_proximal));
  };
  double lo = 0, hi = 1;
  for (int i = 0; i < 100; ++i) {
    const double a = lo + (hi - lo) / 3, b = hi - (hi - lo) / 3;
    if (f(a) < f(b)) {
      hi = b;
    } else {
      lo = a;
    }
  }
  return f(0.5 * (lo + hi));
}

struct SelectionFixture {
  const Scenario& s = SeedArm();
  TrackerOptions options;  // the tracker's defaults for the pyramid and the points
  ModelPose pose = TruePose(s, 0);
  ImagePyramid pyramid{SeedFrame(0), s.camera, options.pyramid_levels, true,
                       options.smoothing_sigma};
};

TEST(ObservationPoints, LieOnTheVisibleSurfaceAwayFromOutlines) {
  const SelectionFixture f;
  const ObservationOptions& o = f.options.points;
  const std::vector<ObservationPoint> points =
      SelectObservationPoints(f.s.model, f.pose, f.pyramid, o);
  cv::Mat depth, link_id;
  Renderer(f.s.camera, kVisibilityRendering).RenderDepth(f.s.model, f.pose, &depth, &link_id);
  const VisibilityView view{depth, link_id};

  std::vector<int> count(f.s.model.links.size(), 0);
  std::set<std::tuple<int, int, int>> cells;
  for (const ObservationPoint& p : points) {
    ASSERT_GE(p.link, 0);
    ASSERT_LT(p.link, int(f.s.model.links.size()));
    ++count[p.link];
    ASSERT_EQ(p.intensity.size(), size_t(f.options.pyramid_levels));
    ASSERT_EQ(p.gradient.size(), size_t(f.options.pyramid_levels));

    const Link& link = f.s.model.links[p.link];
    ASSERT_EQ(link.mesh_source.primitive.type, PrimitiveType::kCapsule);
    EXPECT_LT(std::fabs(CapsuleSurfaceDistance(p.point_in_link, link.mesh_source.primitive)), 1e-3);
    EXPECT_NEAR(p.normal_in_link.norm(), 1.0, 1e-9);

    // Visible there in the rendered first frame.
    const Eigen::Vector3d in_cam = f.pose.cam_from_link[p.link] * p.point_in_link;
    const Eigen::Vector2d px = f.s.camera.Project(in_cam);
    const int u = int(std::lround(px.x())), v = int(std::lround(px.y()));
    ASSERT_TRUE(f.s.camera.Contains(px));
    EXPECT_EQ(link_id.at<int>(v, u), p.link);
    EXPECT_LT(std::fabs(depth.at<float>(v, u) - in_cam.z()), 1e-3);
    // Facing the camera.
    const Eigen::Vector3d normal = f.pose.cam_from_link[p.link].rotation * p.normal_in_link;
    EXPECT_GE(-normal.dot(in_cam.normalized()), o.min_view_cosine - 1e-9);
    // So visible by the test the tracker applies to every frame.
    EXPECT_TRUE(IsVisible(view, f.s.camera, p.link, in_cam, normal, TrackingVisibility(f.options)))
        << "at " << u << "," << v;

    // Not within the margin of any outline: the whole square shows this link.
    const int m = o.silhouette_margin;
    for (int dv = -m; dv <= m; ++dv) {
      for (int du = -m; du <= m; ++du) {
        ASSERT_EQ(link_id.at<int>(v + dv, u + du), p.link) << "at " << u << "," << v;
      }
    }
    // A strong gradient, and at most one point per cell.
    EXPECT_GE(p.gradient[0].norm(), o.min_gradient - 1e-4);
    EXPECT_TRUE(cells.insert({p.link, u / o.cell_size, v / o.cell_size}).second)
        << "two points in one cell at " << u << "," << v;

    // Level 0 is the smoothed first frame at the point; level 1 the pyrDown
    // of it at half the pixel position.
    EXPECT_NEAR(p.intensity[0], f.pyramid.image(0).at<float>(v, u), 1e-3);
    EXPECT_NEAR(p.gradient[0].x(), f.pyramid.gradient_x(0).at<float>(v, u), 1e-3);
    EXPECT_NEAR(p.intensity[1], SampleBilinear(f.pyramid.image(1), px / 2), 1e-3);
  }
  for (size_t l = 0; l < count.size(); ++l) {
    EXPECT_GE(count[l], f.options.min_points) << f.s.model.links[l].name;
    EXPECT_LE(count[l], o.max_points_per_link) << f.s.model.links[l].name;
  }
}

TEST(ObservationPoints, LevelZeroIsTheSmoothedFirstFrame) {
  const SelectionFixture f;
  cv::Mat expected;
  SeedFrame(0).convertTo(expected, CV_32F);
  cv::GaussianBlur(expected, expected, cv::Size(), f.options.smoothing_sigma);
  EXPECT_LT(cv::norm(expected, f.pyramid.image(0), cv::NORM_INF), 1e-3);
  const ImagePyramid sharp(SeedFrame(0), f.s.camera, 1, false, 0);
  cv::Mat raw;
  SeedFrame(0).convertTo(raw, CV_32F);
  EXPECT_EQ(cv::norm(raw, sharp.image(0), cv::NORM_INF), 0);
}

TEST(ObservationPoints, TheCapKeepsTheStrongestPoints) {
  const SelectionFixture f;
  ObservationOptions capped = f.options.points;
  capped.max_points_per_link = 50;
  const std::vector<ObservationPoint> all =
      SelectObservationPoints(f.s.model, f.pose, f.pyramid, f.options.points);
  const std::vector<ObservationPoint> few =
      SelectObservationPoints(f.s.model, f.pose, f.pyramid, capped);
  // Per link, the capped selection is the first 50 of the full one (which is
  // in order of decreasing gradient).
  for (size_t l = 0; l < f.s.model.links.size(); ++l) {
    std::vector<const ObservationPoint*> a, b;
    for (const ObservationPoint& p : all) {
      if (p.link == int(l)) a.push_back(&p);
    }
    for (const ObservationPoint& p : few) {
      if (p.link == int(l)) b.push_back(&p);
    }
    ASSERT_GT(a.size(), 50u);
    ASSERT_EQ(b.size(), 50u);
    for (size_t i = 0; i < b.size(); ++i) {
      EXPECT_EQ(b[i]->point_in_link, a[i]->point_in_link) << "link " << l << " point " << i;
      if (i > 0) {
        EXPECT_LE(b[i]->gradient[0].norm(), b[i - 1]->gradient[0].norm() + 1e-4);
      }
    }
  }
}

// IsVisible on a hand-made view: link 0 everywhere at 1 m, seen by a
// 640x480 camera; the point is on that surface, facing the camera.
struct VisibilityFixture {
  Camera camera;
  VisibilityView view;
  VisibilityTest test;  // margin 2, the tracker's
  VisibilityFixture() {
    camera.width = 640;
    camera.height = 480;
    camera.fx = camera.fy = 500;
    camera.cx = 319.5;
    camera.cy = 239.5;
    view.depth = cv::Mat(480, 640, CV_32F, cv::Scalar(1.0f));
    view.link_id = cv::Mat(480, 640, CV_32S, cv::Scalar(0));
  }
  // The point on the surface seen at pixel (u, v).
  Eigen::Vector3d At(int u, int v) const { return camera.Unproject(Eigen::Vector2d(u, v), 1.0); }
  bool Visible(int u, int v, const VisibilityTest& t) const {
    return IsVisible(view, camera, 0, At(u, v), Eigen::Vector3d(0, 0, -1), t);
  }
};

TEST(Visibility, OnTheLinksSurfaceFacingTheCamera) {
  VisibilityFixture f;
  EXPECT_TRUE(f.Visible(320, 240, f.test));
  EXPECT_FALSE(IsVisible(f.view, f.camera, 1, f.At(320, 240), {0, 0, -1}, f.test));  // another link
  // Hidden: the rendered surface is 2 cm in front of the point.
  EXPECT_FALSE(IsVisible(f.view, f.camera, 0, 1.02 * f.At(320, 240), {0, 0, -1}, f.test));
  EXPECT_TRUE(IsVisible(f.view, f.camera, 0, 1.005 * f.At(320, 240), {0, 0, -1}, f.test));
  // Turned away: 80 degrees from the line of sight is below the cosine of 0.25.
  const Eigen::Vector3d oblique(std::sin(1.4), 0, -std::cos(1.4));
  EXPECT_FALSE(IsVisible(f.view, f.camera, 0, f.At(320, 240), oblique, f.test));
  EXPECT_FALSE(IsVisible(f.view, f.camera, 0, -f.At(320, 240), {0, 0, 1}, f.test));  // behind
}

TEST(Visibility, ReadsTheFourPixelsAtTheMargin) {
  VisibilityFixture f;
  f.view.link_id.at<int>(240, 322) = -1;  // two pixels to the right
  EXPECT_FALSE(f.Visible(320, 240, f.test));
  f.view.link_id.at<int>(240, 322) = 0;
  f.view.link_id.at<int>(242, 322) = -1;  // the diagonal is not read (selection's erosion is)
  EXPECT_TRUE(f.Visible(320, 240, f.test));
}

TEST(Visibility, TheImageEdgeIsAnOutlineOnlyForTheTracker) {
  VisibilityFixture f;
  VisibilityTest selection = f.test;
  selection.image_edge_is_outline = false;
  for (const auto& [u, v] : {std::pair{1, 240}, std::pair{320, 478}, std::pair{638, 1}}) {
    EXPECT_FALSE(f.Visible(u, v, f.test)) << u << "," << v;
    EXPECT_TRUE(f.Visible(u, v, selection)) << u << "," << v;
  }
  EXPECT_TRUE(f.Visible(2, 240, f.test));
  EXPECT_FALSE(f.Visible(640, 240, selection));  // outside the image
}

// ---- 3. Tracking seed_arm ----------------------------------------------------

TEST(Tracker, FollowsSeedArmWithinTwoMillimetres) {
  const Scenario& s = SeedArm();
  const std::vector<std::vector<JointPosition>> truth = ScenarioJointTrack(s);
  Tracker tracker(s.model, s.camera, TrackerOptions{});
  const double dt = 1.0 / s.fps;

  std::vector<FrameEstimate> estimates;
  estimates.push_back(tracker.Initialise(SeedFrame(0), TrueInit(s), 0));
  for (int k = 1; k < kTrackedFrames; ++k) {
    estimates.push_back(tracker.Track(SeedFrame(k), k, k * dt));
  }
  double worst = 0;
  for (int k = 0; k < kTrackedFrames; ++k) {
    const FrameEstimate& e = estimates[k];
    SCOPED_TRACE("frame " + std::to_string(k));
    EXPECT_EQ(e.status, TrackStatus::kOk) << e.message;
    EXPECT_EQ(e.lost_reason, LostReason::kNone);
    EXPECT_EQ(e.frame, k);
    EXPECT_DOUBLE_EQ(e.timestamp, k * dt);
    EXPECT_TRUE(FiniteEstimate(e));
    EXPECT_GE(e.points, 2 * TrackerOptions{}.min_points);
    worst = std::max(worst, MaxJointError(e, truth[k]));
    ASSERT_EQ(e.pose.cam_from_link.size(), s.model.links.size());
    ASSERT_EQ(e.motion.size(), s.model.links.size());
    for (size_t l = 0; l < s.model.links.size(); ++l) {
      const Rigid3d& now = e.pose.cam_from_link[l];
      // The record's motion is the pose difference: about the joint as it
      // was, dR = R_k R_{k-1}^T, then dt = t_k - t_{k-1}; zero at frame 0.
      const Rigid3d& before = k > 0 ? estimates[k - 1].pose.cam_from_link[l] : now;
      EXPECT_LT((e.motion[l].translation - (now.translation - before.translation)).norm(), 1e-12);
      EXPECT_LT(
          (RotationFromVector(e.motion[l].rotation) - now.rotation * before.rotation.transpose())
              .norm(),
          1e-9);
      // Spherical joints: every child hangs exactly on its parent.
      const Link& link = s.model.links[l];
      if (link.parent >= 0) {
        EXPECT_LT(
            (now.translation - e.pose.cam_from_link[link.parent] * link.joint_in_parent).norm(),
            1e-9)
            << link.name;
      }
      EXPECT_LT((now.rotation.transpose() * now.rotation - Eigen::Matrix3d::Identity()).norm(),
                1e-9);
    }
  }
  EXPECT_LT(worst, 2e-3);
  RecordProperty("max_joint_error_mm", std::to_string(worst * 1e3));
}

// seed_arm still but for the forearm rolling half a turn about its own axis
// over 90 frames: the surface the first frame saw turns away.
Scenario RollingForearm() {
  Scenario s = SeedArm();
  s.trajectory.oscillations.clear();
  Keyframe start, end;
  start.frame = 0;
  end.frame = 90;
  end.rotations["forearm"] = Eigen::Vector3d(0, 0, M_PI);
  s.trajectory.keyframes = {start, end};
  s.frames = 91;
  return s;
}

TEST(Tracker, PointsFollowALinkThatTurnsHalfAboutItsAxis) {
  const auto [ok, worst] = TrackScenario(RollingForearm(), TrackerOptions{});
  EXPECT_EQ(ok, 90);
  // 3.2 mm measured: the refreshed references carry the pose's error.
  EXPECT_LT(worst, 6e-3);
  RecordProperty("max_joint_error_mm", std::to_string(worst * 1e3));
  // Without the refresh the first frame's points turn away and the track is lost.
  TrackerOptions first_points_only;
  first_points_only.refresh_fraction = 0;
  const auto [ok_without, worst_without] = TrackScenario(RollingForearm(), first_points_only);
  EXPECT_LT(ok_without, 90);
  RecordProperty("without_refresh_ok_frames", std::to_string(ok_without));
  RecordProperty("without_refresh_max_joint_error_mm", std::to_string(worst_without * 1e3));
}

// ---- 4. Bad frames -------------------------------------------------------------

// A tracker initialised on frame 0 and run to frame `last`.
Tracker TrackedTo(int last) {
  const Scenario& s = SeedArm();
  Tracker tracker(s.model, s.camera, TrackerOptions{});
  tracker.Initialise(SeedFrame(0), TrueInit(s));
  for (int k = 1; k <= last; ++k) {
    const FrameEstimate e = tracker.Track(SeedFrame(k), k, k / s.fps);
    EXPECT_EQ(e.status, TrackStatus::kOk) << "frame " << k << ": " << e.message;
  }
  return tracker;
}

// A lost frame's reason and its message (stats.csv's) say the same thing.
void ExpectReasonInWords(const FrameEstimate& e) {
  SCOPED_TRACE("message '" + e.message + "'");
  ASSERT_EQ(e.status, TrackStatus::kLost);
  const std::string& m = e.message;
  auto ends_with = [&m](const std::string& end) {
    return m.size() >= end.size() && m.compare(m.size() - end.size(), end.size(), end) == 0;
  };
  switch (e.lost_reason) {
    case LostReason::kNone: ADD_FAILURE() << "lost without a reason"; break;
    case LostReason::kTooFewPoints: EXPECT_TRUE(ends_with(" observation points")); break;
    case LostReason::kNotUsable: EXPECT_NE(m.find(": "), std::string::npos); break;
    case LostReason::kHighResidual: EXPECT_NE(m.find(": residual "), std::string::npos); break;
    case LostReason::kJointOutside:
      EXPECT_EQ(m.rfind("joint '", 0), 0u);
      EXPECT_TRUE(ends_with("' left the image"));
      break;
    case LostReason::kNotFinite: EXPECT_EQ(m, "the estimate is not finite"); break;
  }
}

// A live camera drops frames: the prediction keeps each link's speed over
// the gap, so the estimate after a gap of three starts nearer and converges
// sooner than when the gap is not known (the frame numbered as the next).
TEST(Tracker, PredictionScalesWithTheFrameGap) {
  const Scenario& s = SeedArm();
  const std::vector<std::vector<JointPosition>> truth = ScenarioJointTrack(s);
  const int last = 20, gap = 3;
  Tracker known = TrackedTo(last), unknown = TrackedTo(last);
  const int k = last + gap;
  const FrameEstimate with_gap = known.Track(SeedFrame(k), k, k / s.fps);
  const FrameEstimate without = unknown.Track(SeedFrame(k), last + 1, k / s.fps);
  ASSERT_EQ(with_gap.status, TrackStatus::kOk) << with_gap.message;
  ASSERT_EQ(without.status, TrackStatus::kOk) << without.message;
  RecordProperty("iterations_with_gap", with_gap.iterations);
  RecordProperty("iterations_without", without.iterations);
  EXPECT_LT(with_gap.iterations, without.iterations);
  EXPECT_LT(MaxJointError(with_gap, truth[k]), 2e-3);
}

TEST(Tracker, WrongFramesAreSkippedAndTrackingGoesOn) {
  const Scenario& s = SeedArm();
  const std::vector<std::vector<JointPosition>> truth = ScenarioJointTrack(s);
  Tracker tracker = TrackedTo(2);
  const ModelPose before = tracker.pose();

  const FrameEstimate small = tracker.Track(cv::Mat(240, 320, CV_8UC1, cv::Scalar(90)), 3, 0.1);
  EXPECT_EQ(small.status, TrackStatus::kSkipped);
  EXPECT_EQ(small.frame, 3);
  EXPECT_NE(small.message.find("320x240"), std::string::npos) << small.message;
  EXPECT_NE(small.message.find("640x480"), std::string::npos) << small.message;
  EXPECT_TRUE(SamePose(tracker.pose(), before));
  EXPECT_TRUE(SamePose(small.pose, before));

  // The right size but colour: not the tracker's format either.
  cv::Mat colour;
  cv::cvtColor(SeedFrame(4), colour, cv::COLOR_GRAY2BGR);
  const FrameEstimate wrong_type = tracker.Track(colour, 4, 4 / s.fps);
  EXPECT_EQ(wrong_type.status, TrackStatus::kSkipped);
  EXPECT_FALSE(wrong_type.message.empty());
  EXPECT_TRUE(SamePose(tracker.pose(), before));

  // Three frames on from the last tracked one (and no prediction after a
  // skip): still tracked.
  for (int k = 5; k <= 8; ++k) {
    const FrameEstimate e = tracker.Track(SeedFrame(k), k, k / s.fps);
    EXPECT_EQ(e.status, TrackStatus::kOk) << "frame " << k << ": " << e.message;
    EXPECT_LT(MaxJointError(e, truth[k]), 2e-3) << "frame " << k;
  }
}

TEST(Tracker, SkipKeepsThePoseAndRecordsWhy) {
  Tracker tracker = TrackedTo(2);
  const ModelPose before = tracker.pose();
  const FrameEstimate e = tracker.Skip(3, 0.1, "000003.png: cannot be decoded");
  EXPECT_EQ(e.status, TrackStatus::kSkipped);
  EXPECT_STREQ(TrackStatusName(e.status), "skipped");
  EXPECT_EQ(e.frame, 3);
  EXPECT_EQ(e.timestamp, 0.1);
  EXPECT_EQ(e.message, "000003.png: cannot be decoded");
  EXPECT_TRUE(SamePose(tracker.pose(), before));
  EXPECT_TRUE(SamePose(e.pose, before));
  for (const LinkMotion& m : e.motion) {
    EXPECT_LT(m.rotation.norm(), 1e-12);
    EXPECT_EQ(m.translation, Eigen::Vector3d::Zero());
  }
  EXPECT_EQ(e.joints.size(), 3u);
}

TEST(Tracker, ArmOutOfTheImageIsLostWithFiniteValues) {
  Scenario moved = SeedArm();
  moved.trajectory.initial.cam_from_root.translation.x() += 2.0;  // far outside the view
  const cv::Mat empty = ToGrey(RenderScenarioFrame(moved, Renderer(moved.camera, moved.render), 3));
  Tracker tracker = TrackedTo(2);
  const FrameEstimate e = tracker.Track(empty, 3, 0.1);
  EXPECT_EQ(e.status, TrackStatus::kLost);
  EXPECT_FALSE(e.message.empty());
  // The frame shows only the background where the arm is predicted.
  EXPECT_EQ(e.lost_reason, LostReason::kHighResidual);
  ExpectReasonInWords(e);
  EXPECT_TRUE(FiniteEstimate(e));
  EXPECT_TRUE(SamePose(e.pose, tracker.pose()));
  // A lost frame predicts nothing, and the next frames run without crashing.
  for (int k = 4; k <= 5; ++k) {
    const FrameEstimate next = tracker.Track(empty, k, k / 30.0);
    EXPECT_TRUE(FiniteEstimate(next)) << "frame " << k;
    EXPECT_EQ(next.status, TrackStatus::kLost) << "frame " << k;
    ExpectReasonInWords(next);
  }
}

TEST(Tracker, ConstantGreyFrameIsLostWithFiniteValues) {
  Tracker tracker = TrackedTo(2);
  const FrameEstimate e = tracker.Track(cv::Mat(480, 640, CV_8UC1, cv::Scalar(128)), 3, 0.1);
  // No gradient anywhere: nothing matches the points' intensities, or (the
  // coarse levels' free bias fits a uniform frame anywhere) the estimate
  // wanders until its points leave the image.
  EXPECT_EQ(e.status, TrackStatus::kLost) << e.message;
  EXPECT_TRUE(e.lost_reason == LostReason::kHighResidual ||
              e.lost_reason == LostReason::kTooFewPoints)
      << e.message;
  ExpectReasonInWords(e);
  EXPECT_TRUE(FiniteEstimate(e));
}

// The first image projected onto the model gives back the scenario's own
// texture where the surface was visible: the UV mapping and the visibility
// test agree with the renderer's.
TEST(Initialise, ProjectedTextureMatchesTheScenariosTexture) {
  const Scenario& s = SeedArm();
  const Renderer renderer(s.camera, s.render);
  const cv::Mat first = RenderScenarioFrame(s, renderer, 0);
  const int size = 128;
  const ModelTexture projected = ProjectTexture(s.model, s.camera, TruePose(s, 0), first, size);
  ASSERT_EQ(projected.textures.size(), s.model.links.size());
  for (size_t l = 0; l < s.model.links.size(); ++l) {
    const cv::Mat& mask = projected.masks[l];
    // About the front half of a limb faces the camera.
    const double seen = cv::countNonZero(mask) / double(mask.total());
    EXPECT_GT(seen, 0.25) << s.model.links[l].name;
    EXPECT_LT(seen, 0.75) << s.model.links[l].name;
    cv::Mat truth, truth8;
    cv::resize(s.appearance[l].texture, truth, {size, size}, 0, 0, cv::INTER_AREA);
    truth.convertTo(truth8, CV_8UC3);
    // Compare smoothly varying averages: texel-exact agreement is not to be
    // had through a camera that samples the surface at its own resolution.
    cv::Mat a, b;
    cv::GaussianBlur(projected.textures[l], a, {0, 0}, 3);
    cv::GaussianBlur(truth8, b, {0, 0}, 3);
    cv::Mat inner;
    cv::erode(mask, inner, cv::getStructuringElement(cv::MORPH_RECT, {15, 15}));
    ASSERT_GT(cv::countNonZero(inner), 100) << s.model.links[l].name;
    cv::Mat diff;
    cv::absdiff(a, b, diff);
    const cv::Scalar mean_difference = cv::mean(diff, inner);
    EXPECT_LT((mean_difference[0] + mean_difference[1] + mean_difference[2]) / 3, 12.0)
        << s.model.links[l].name;
    // A wrong mapping (the texture shifted half way round) does not agree.
    cv::Mat rolled;
    cv::hconcat(b.colRange(size / 2, size), b.colRange(0, size / 2), rolled);
    cv::absdiff(a, rolled, diff);
    const cv::Scalar wrong = cv::mean(diff, inner);
    EXPECT_GT((wrong[0] + wrong[1] + wrong[2]) / 3,
              (mean_difference[0] + mean_difference[1] + mean_difference[2]) / 3 + 5)
        << s.model.links[l].name;
  }
}

TEST(Tracker, InitialiseRefusesAFirstFrameWithoutTexture) {
  const Scenario& s = SeedArm();
  Tracker tracker(s.model, s.camera, TrackerOptions{});
  const std::string message = ErrorOf(
      [&] { tracker.Initialise(cv::Mat(480, 640, CV_8UC1, cv::Scalar(128)), TrueInit(s)); });
  EXPECT_NE(message.find("'upper_arm' has 0 observation points"), std::string::npos) << message;
}

// What consumers act on (the command sender goes by the name): ok and
// recovered, by enum and by name alike, and nothing that is not a status.
TEST(TrackStatus, GoodByEnumAndByName) {
  for (const TrackStatus status : {TrackStatus::kOk, TrackStatus::kLost, TrackStatus::kSkipped,
                                   TrackStatus::kRecovered, TrackStatus::kPartial}) {
    const bool good = status == TrackStatus::kOk || status == TrackStatus::kRecovered;
    EXPECT_EQ(TrackStatusIsGood(status), good) << TrackStatusName(status);
    EXPECT_EQ(TrackStatusNameIsGood(TrackStatusName(status)), good) << TrackStatusName(status);
  }
  EXPECT_FALSE(TrackStatusNameIsGood(""));
  EXPECT_FALSE(TrackStatusNameIsGood("OK"));
  EXPECT_FALSE(TrackStatusNameIsGood("?"));
}

TEST(TrackerOptions, OutOfRangeOptionsAreNamed) {
  struct Case {
    void (*spoil)(TrackerOptions*);
    const char* why;
  };
  const Case cases[] = {
      {[](TrackerOptions* o) { o->pyramid_levels = 0; }, "pyramid_levels must be in [1, 6], got 0"},
      {[](TrackerOptions* o) { o->pyramid_levels = 7; }, "pyramid_levels must be in [1, 6], got 7"},
      {[](TrackerOptions* o) { o->smoothing_sigma = 10.5; },
       "smoothing_sigma must be in [0, 10] px, got 10.5"},
      {[](TrackerOptions* o) { o->min_points = 2; }, "min_points must be at least 3, got 2"},
      {[](TrackerOptions* o) { o->lost_residual_rms = 0; },
       "lost_residual_rms must be a positive number of grey levels, got 0"},
      {[](TrackerOptions* o) { o->visibility_depth_tolerance = -0.01; },
       "visibility_depth_tolerance must be a positive number of metres, got -0.01"},
      {[](TrackerOptions* o) { o->points.min_gradient = -1; },
       "points.min_gradient must be >= 0 grey levels per pixel, got -1"},
      {[](TrackerOptions* o) { o->points.max_points_per_link = 0; },
       "points.max_points_per_link must be positive, got 0"},
      {[](TrackerOptions* o) { o->points.cell_size = 0; },
       "points.cell_size must be at least 1 pixel, got 0"},
      {[](TrackerOptions* o) { o->points.silhouette_margin = -1; },
       "points.silhouette_margin must be >= 0 pixels, got -1"},
      {[](TrackerOptions* o) { o->points.min_view_cosine = 1; },
       "points.min_view_cosine must be in [0, 1), got 1"},
      {[](TrackerOptions* o) { o->estimator.max_iterations = 0; },
       "estimator.max_iterations must be positive, got 0"},
      {[](TrackerOptions* o) { o->estimator.error_model.shape_sigma = -1; },
       "estimator.error_model.shape_sigma must be >= 0 m, got -1"},
  };
  std::string why = "untouched";
  EXPECT_TRUE(TrackerOptions{}.IsValid(&why));
  EXPECT_EQ(why, "");
  for (const Case& c : cases) {
    TrackerOptions options;
    c.spoil(&options);
    EXPECT_FALSE(options.IsValid()) << c.why;
    EXPECT_FALSE(options.IsValid(&why)) << c.why;
    EXPECT_EQ(why, c.why);
  }
  // The tracker refuses them in the same words.
  const Scenario& s = SeedArm();
  TrackerOptions bad;
  bad.pyramid_levels = 0;
  EXPECT_EQ(ErrorOf([&] { Tracker tracker(s.model, s.camera, bad); }),
            "tracker options: pyramid_levels must be in [1, 6], got 0");
}

// ---- 5. TrackWriter ---------------------------------------------------------------

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

std::vector<std::string> Fields(const std::string& line) {
  std::vector<std::string> fields;
  std::istringstream in(line);
  for (std::string field; std::getline(in, field, ',');) fields.push_back(field);
  if (!line.empty() && line.back() == ',') fields.push_back("");
  return fields;
}

TEST(TrackWriter, WritesOneCompleteRowPerFrameAndKeyAtOnce) {
  const Scenario& s = SeedArm();
  const std::string dir = TempDir("writer") + "/out";  // created by the writer
  TrackWriter writer(dir, s.model, s.camera);
  const std::map<std::string, const char*> headers = {{"joints.csv", kJointsHeader},
                                                      {"motion.csv", kMotionHeader},
                                                      {"poses.csv", kPosesHeader},
                                                      {"stats.csv", kStatsHeader}};
  for (const auto& [name, header] : headers) {
    EXPECT_EQ(ReadText(dir + "/" + name), std::string(header) + "\n") << name;
  }
  EXPECT_EQ(std::string(kStatsHeader),
            "frame,status,timestamp,ms,ms_pyramid,ms_visibility,ms_solve,iterations,points,"
            "residual_rms,capture_time,latency_ms,dropped,message");

  const size_t joints = s.model.JointNames().size(), links = s.model.links.size();
  const TrackStatus statuses[] = {TrackStatus::kOk, TrackStatus::kLost, TrackStatus::kSkipped};
  for (int k = 0; k < 3; ++k) {
    FrameEstimate e;
    e.frame = k;
    e.timestamp = k / s.fps;
    e.status = statuses[k];
    e.message = k == 0 ? "" : "why, with a comma\nand a newline";
    e.pose = TruePose(s, k);
    e.joints = JointPositions(s.model, e.pose);
    for (size_t j = 0; j < e.joints.size(); ++j) {
      JointUncertainty u;
      u.sigma = Eigen::Vector3d(0.001, 0.002, 0.004) * double(1 + j + k);
      u.sigma_px = 0.5 * double(1 + j + k);
      e.joint_uncertainty.push_back(u);
    }
    e.motion.assign(links, LinkMotion{});
    e.motion[0].translation = Eigen::Vector3d(0.001 * k, -0.002, 0.003);
    e.motion[1].rotation = Eigen::Vector3d(0.01, 0.02 * k, -0.03);
    e.iterations = 7;
    e.points = 1234;
    e.residual_rms = 1.5;
    if (k > 0) {  // frame 0 as from a file: no capture time
      e.capture_time = 100 + k * 0.25;
      e.latency_ms = 12.5;
      e.dropped_before = k;
    }
    writer.Write(e);

    // Read back while the writer is alive: everything of frame k is there.
    const std::map<std::string, size_t> rows = {
        {"joints.csv", joints}, {"motion.csv", links}, {"poses.csv", links}, {"stats.csv", 1}};
    for (const auto& [name, per_frame] : rows) {
      SCOPED_TRACE(name + " after frame " + std::to_string(k));
      const std::string text = ReadText(dir + "/" + name);
      ASSERT_FALSE(text.empty());
      EXPECT_EQ(text.back(), '\n');
      const std::vector<std::string> lines = Lines(text);
      ASSERT_EQ(lines.size(), 1 + per_frame * (k + 1));
      EXPECT_EQ(lines[0], headers.at(name));
      const size_t columns = Fields(lines[0]).size();
      for (size_t i = 1; i < lines.size(); ++i) {
        const std::vector<std::string> f = Fields(lines[i]);
        ASSERT_EQ(f.size(), columns) << lines[i];
        EXPECT_EQ(std::stoi(f[0]), int((i - 1) / per_frame)) << lines[i];
      }
    }
    // The values of frame k's rows.
    const std::vector<std::string> joint_lines = Lines(ReadText(dir + "/joints.csv"));
    for (size_t j = 0; j < joints; ++j) {
      const std::vector<std::string> f = Fields(joint_lines[1 + k * joints + j]);
      const Eigen::Vector3d& p = e.joints[j].position_in_cam;
      const Eigen::Vector2d uv = s.camera.Project(p);
      EXPECT_EQ(f[1], e.joints[j].name);
      EXPECT_NEAR(std::stod(f[2]), p.x(), 1e-8);
      EXPECT_NEAR(std::stod(f[3]), p.y(), 1e-8);
      EXPECT_NEAR(std::stod(f[4]), p.z(), 1e-8);
      EXPECT_NEAR(std::stod(f[5]), uv.x(), 1e-5);
      EXPECT_NEAR(std::stod(f[6]), uv.y(), 1e-5);
      const JointUncertainty& u = e.joint_uncertainty[j];
      EXPECT_NEAR(std::stod(f[7]), u.sigma.x(), 1e-12);
      EXPECT_NEAR(std::stod(f[8]), u.sigma.y(), 1e-12);
      EXPECT_NEAR(std::stod(f[9]), u.sigma.z(), 1e-12);
      EXPECT_NEAR(std::stod(f[10]), u.sigma_px, 1e-9);
    }
    const std::vector<std::string> pose_lines = Lines(ReadText(dir + "/poses.csv"));
    const std::vector<std::string> motion_lines = Lines(ReadText(dir + "/motion.csv"));
    for (size_t l = 0; l < links; ++l) {
      const std::vector<std::string> f = Fields(pose_lines[1 + k * links + l]);
      EXPECT_EQ(f[1], s.model.links[l].name);
      const Eigen::Vector3d t(std::stod(f[2]), std::stod(f[3]), std::stod(f[4]));
      const Eigen::Vector3d r(std::stod(f[5]), std::stod(f[6]), std::stod(f[7]));
      EXPECT_LT((t - e.pose.cam_from_link[l].translation).norm(), 1e-8);
      EXPECT_LT((RotationFromVector(r) - e.pose.cam_from_link[l].rotation).norm(), 1e-8);
      const std::vector<std::string> m = Fields(motion_lines[1 + k * links + l]);
      EXPECT_EQ(m[1], s.model.links[l].name);
      const Eigen::Vector3d dt(std::stod(m[2]), std::stod(m[3]), std::stod(m[4]));
      const Eigen::Vector3d dr(std::stod(m[5]), std::stod(m[6]), std::stod(m[7]));
      EXPECT_LT((dt - e.motion[l].translation).norm(), 1e-12);
      EXPECT_LT((dr - e.motion[l].rotation).norm(), 1e-12);
    }
    const std::vector<std::string> stats = Fields(Lines(ReadText(dir + "/stats.csv")).back());
    EXPECT_EQ(stats[1], TrackStatusName(e.status));
    EXPECT_NEAR(std::stod(stats[2]), e.timestamp, 1e-9);
    EXPECT_EQ(stats[7], "7");
    EXPECT_EQ(stats[8], "1234");
    EXPECT_NEAR(std::stod(stats[9]), 1.5, 1e-9);
    EXPECT_EQ(stats[10], k == 0 ? "nan" : std::to_string(100 + k * 0.25));
    EXPECT_EQ(stats[11], k == 0 ? "nan" : "12.500");
    EXPECT_EQ(stats[12], std::to_string(e.dropped_before));
    // The message is one field: commas and newlines become ';'.
    EXPECT_EQ(stats[13], k == 0 ? "" : "why; with a comma;and a newline");
  }
}

TEST(TrackWriter, AnUnwritableFolderIsNamed) {
  const Scenario& s = SeedArm();
  const std::string file = TempDir("writer_bad") + "/a_file";
  WriteText(file, "not a folder");
  const std::string message = ErrorOf([&] { TrackWriter(file + "/out", s.model, s.camera); });
  EXPECT_NE(message.find(file + "/out"), std::string::npos) << message;
}

}  // namespace
}  // namespace mimic
