// The tracker's cost per 640x480 frame, on one thread (cv::setNumThreads(1), as mimic-track runs
// it). Every figure is thread CPU time (Google Benchmark's CPU column and the counters: the
// default, UseRealTime off), so another process on a shared machine changes it little; the Time
// column is wall-clock.
//
// Per step, on seed_arm (data/scenarios/seed_arm.yaml, rendered by tests/seed_arm_frames.h), frames
// 1 to kFrames - 1 in turn with the default TrackerOptions. A first run of the tracker over those
// frames (untimed, done once) gives each frame the pose the tracker predicted for it (its
// Predict: the last pose moved by the last motion), the pyramid depth it chose (its LevelsFor)
// and its observation points; the steps are then timed alone, from that state:
//   BM_SeedPyramid    ImagePyramid of the frame: the Gaussian smoothing and the levels, without
//       gradients (Tracker::BuildPyramid).
//   BM_SeedVisibility Renderer::RenderDepth of the model at the prediction into a reused
//       VisibilityView (Tracker::RenderVisibility).
//   BM_SeedGather     VisibleObservations for every link at that view, with a covariance carried
//       to every point (the tracker's use_position_error); `points` is how many are visible.
//   BM_SeedSolve      EstimateLinkMotion for every link in the seed's order, the root's six
//       parameters from the prediction, each child's rotation on its moved parent, at the chosen
//       depth, the illumination carried from frame to frame; the gathering of each link's points
//       (the step above) is not timed. One solve per link: the tracker's retries (a failed
//       estimate, a lost frame) are not here; its covariance is a stand-in's, so the iterations
//       can differ a little from the tracker's own.
//   BM_SeedTrack/joint:J  the whole frame, Tracker::Track, decomposed (J = 0) or joint (1): all
//       of the above, the prediction, the checks,
//       the refresh of points and the keyframes). Its ms_pyramid, ms_visibility and ms_solve
//       counters are the tracker's own split (FrameEstimate::ms_*, wall-clock steady_clock, mean
//       per frame): its visibility includes the gathering.
// Scaling, Tracker::Track per frame on generated chains (equal textured cylinders, each a child
// of the previous, laid out in a plane parallel to the image; every link moves a little every
// frame). The chain benchmarks set estimator.huber_threshold = 2 (Huber's loss at 2 sigma, the
// estimator's coming default), otherwise default options:
//   BM_ChainLinks/links:N/joint:J   chains of N = 2, 4, 8, 16 links, 80 x 40 px each (a meander
//       of rows of four links around the image centre), solved decomposed (J = 0) or jointly (J =
//       1, TrackerOptions::chain_solve), seen through a long lens: seed_arm's camera with four
//       times its focal length (a 17-degree field of view) and the chain 4 m away, so that the
//       image, its motion and the points are those of 80 x 40 px links at 1 m through the seed's
//       lens. time_per_link is the frame's time over N; `iterations` the solver's steps a frame
//       (the joint solve's cost grows with them: the longer the chain, the weaker its depth and
//       the more steps it takes). Why the long lens: the decomposed solve estimates each child's
//       rotation on its parent's estimated end and never corrects the parent from the child, so
//       the depth error of a joint (the depth of a link parallel to the image is seen only
//       through perspective) is passed down the chain, and a link turned away from the image
//       centre fits a joint that is too near by tilting, doubling the error at its end. Through
//       the seed's lens, with 8 and 16 links at 1 m, joints far along the chain are 1 to 10 mm
//       out in depth after one frame (even with only the root moving), which under that
//       perspective is 0.2 to 1 px of misfit, 2.4 to 9 times the link's typical residual (at
//       their true joints the links fit at 0.4 to 1.1 grey levels): 8 links are lost at frame
//       15, 16 at frame 1 or 3. The joint solve holds 8 (BM_ChainSeedLens).
//       A long lens makes those depth errors all but invisible in the image (they remain, up
//       to 12 mm), which is what tracking in the image needs; it is a scene where the weakness
//       does not bite, and where both solves can be timed.
//   BM_ChainSeedLens/links:N   the chains of N = 2, 4, 8 links through the seed's lens at 1 m,
//       the joint solve.
//   BM_ChainBudget/P  a 4-link chain of 240 x 100 px links (0.8 m away, the seed's lens) with at
//       most P = 500, 1000, 2000 or 4000 observation points per link
//       (ObservationOptions::max_points_per_link): time_per_1k_points is the frame's time per
//       1000 points the estimates rest on.
// `points` is FrameEstimate::points, the points per frame the estimates rest on (mean over the
// timed frames). Every Track must be `ok`: a lost, partial or recovered frame ends the benchmark
// with an error (ctest's FAIL_REGULAR_EXPRESSION "ERROR OCCURRED" catches it).
//
// The tracker keeps state, so every iteration tracks the next frame of a sequence of kFrames
// frames; at its end the tracker is initialised again on frame 0 (timer paused, as for rendering
// a frame the first time it is needed). One frame per iteration: time_per_frame (and the CPU
// column, in ms) is per frame. Run, e.g.:
//   taskset -c 1 bench_tracker --benchmark_repetitions=3 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <utility>
#include <vector>

#include "mimic/core/error.h"
#include "mimic/core/geometry.h"
#include "mimic/model/mesh.h"
#include "mimic/model/model.h"
#include "mimic/model/render.h"
#include "mimic/synthetic/synthetic.h"
#include "mimic/tracking/image_pyramid.h"
#include "mimic/tracking/ml_estimator.h"
#include "mimic/tracking/observation_points.h"
#include "mimic/tracking/tracker.h"
#include "seed_arm_frames.h"

namespace mimic {
namespace {

// Frames in every sequence: frame 0 initialises, 1 to kFrames - 1 are tracked.
constexpr int kFrames = 24;

// Seconds per iteration (= per frame) of thread CPU time, printed with an SI prefix
// ("time_per_frame=7.9ms"); PER > 1 divides it further (per link).
benchmark::Counter TimePer(double per = 1) {
  return benchmark::Counter(
      per, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

// Whether frame K's estimate is a good one; if not, the benchmark stops with why.
bool Tracked(benchmark::State& state, const FrameEstimate& e, int k) {
  if (e.status == TrackStatus::kOk) return true;
  const std::string why =
      "frame " + std::to_string(k) + " " + TrackStatusName(e.status) + ": " + e.message;
  state.SkipWithError(why.c_str());
  return false;
}

// Tracker::Initialise, or the benchmark stops with why.
bool Initialised(benchmark::State& state, Tracker* tracker, const cv::Mat& first,
                 const InitData& init) {
  try {
    tracker->Initialise(first, init, 0, 0);
    return true;
  } catch (const Error& e) {
    const std::string why = std::string("initialise: ") + e.what();
    state.SkipWithError(why.c_str());
    return false;
  }
}

// ---- Per step on seed_arm -----------------------------------------------------------

// What the tracker had in hand when it began frame k.
struct SeedStep {
  ModelPose predicted;
  int levels = 0;
  std::vector<ObservationPoint> points;
};

// As Tracker::Predict for a frame right after a good one: each link repeats its last motion,
// each child on its parent's (predicted) joint.
ModelPose PredictedPose(const Model& model, const ModelPose& pose,
                        const std::vector<LinkMotion>& motion) {
  ModelPose predicted = pose;
  for (size_t l = 0; l < model.links.size(); ++l) {
    Rigid3d& p = predicted.cam_from_link[l];
    p.rotation = RotationFromVector(motion[l].rotation) * p.rotation;
    const int parent = model.links[l].parent;
    p.translation = parent < 0 ? Eigen::Vector3d(p.translation + motion[l].translation)
                               : Eigen::Vector3d(predicted.cam_from_link[size_t(parent)] *
                                                 model.links[l].joint_in_parent);
  }
  return predicted;
}

// As Tracker::LevelsFor: more levels for a larger predicted image motion of the joints.
int LevelsFor(const Model& model, const Camera& camera, const TrackerOptions& options,
              const ModelPose& previous, const ModelPose& predicted) {
  const std::vector<JointPosition> before = JointPositions(model, previous);
  const std::vector<JointPosition> after = JointPositions(model, predicted);
  double pixels = 0;
  for (size_t j = 0; j < before.size(); ++j) {
    pixels = std::max(pixels, (camera.Project(after[j].position_in_cam) -
                               camera.Project(before[j].position_in_cam))
                                  .norm());
  }
  int levels = options.pyramid_levels;
  while (levels < options.max_pyramid_levels &&
         pixels > options.level_basin_px * double(1 << (levels - options.pyramid_levels))) {
    ++levels;
  }
  return levels;
}

// The untimed first run over seed_arm's frames, extended as far as a benchmark asks.
class SeedRun {
 public:
  static SeedRun& Get() {
    static SeedRun* run = new SeedRun;
    return *run;
  }

  const TrackerOptions& options() const { return options_; }
  const Scenario& scenario() const { return SeedArm(); }
  // Frame K's step (1 <= K < kFrames); nullptr, with *ERROR, if the first run lost a frame.
  const SeedStep* Step(int k, std::string* error) {
    while (int(steps_.size()) <= k && error_.empty()) Extend();
    *error = error_;
    return error_.empty() ? &steps_[size_t(k)] : nullptr;
  }

 private:
  SeedRun() : tracker_(SeedArm().model, SeedArm().camera, options_) {
    tracker_.Initialise(SeedFrame(0), TrueInit(SeedArm()), 0, 0);
    motion_.assign(SeedArm().model.links.size(), LinkMotion{});
    steps_.resize(1);  // frame 0 has none
  }
  void Extend() {
    const Scenario& s = SeedArm();
    const int k = int(steps_.size());
    SeedStep step;
    step.predicted = PredictedPose(s.model, tracker_.pose(), motion_);
    step.levels = LevelsFor(s.model, s.camera, options_, tracker_.pose(), step.predicted);
    step.points = tracker_.points();
    const FrameEstimate e = tracker_.Track(SeedFrame(k), k, k / s.fps);
    if (e.status != TrackStatus::kOk) {
      error_ = "seed_arm's first run: frame " + std::to_string(k) + " " +
               TrackStatusName(e.status) + ": " + e.message;
      return;
    }
    motion_ = e.motion;
    steps_.push_back(std::move(step));
  }

  TrackerOptions options_;
  Tracker tracker_;
  std::vector<LinkMotion> motion_;
  std::vector<SeedStep> steps_;
  std::string error_;
};

// The frames 1 .. kFrames - 1 in turn.
int NextFrame(int k) { return k + 1 < kFrames ? k + 1 : 1; }

// Step K of the first run, rendering and tracking it untimed when it is new.
const SeedStep* StepFor(benchmark::State& state, int k) {
  std::string error;
  state.PauseTiming();
  const SeedStep* step = SeedRun::Get().Step(k, &error);
  (void)SeedFrame(k);
  state.ResumeTiming();
  if (!step) state.SkipWithError(error.c_str());
  return step;
}

void BM_SeedPyramid(benchmark::State& state) {
  const SeedRun& run = SeedRun::Get();
  const TrackerOptions& options = run.options();
  int k = 1;
  for (auto _ : state) {
    if (!StepFor(state, k)) break;
    const ImagePyramid pyramid(SeedFrame(k), run.scenario().camera, options.max_pyramid_levels,
                               /*with_gradients=*/false, options.smoothing_sigma);
    benchmark::DoNotOptimize(pyramid.image(pyramid.levels() - 1).data);
    k = NextFrame(k);
  }
  state.counters["time_per_frame"] = TimePer();
}
BENCHMARK(BM_SeedPyramid)->Unit(benchmark::kMillisecond);

void BM_SeedVisibility(benchmark::State& state) {
  const Scenario& s = SeedRun::Get().scenario();
  const Renderer renderer(s.camera, kVisibilityRendering);
  VisibilityView view;  // reused, as the tracker's
  int k = 1;
  for (auto _ : state) {
    const SeedStep* step = StepFor(state, k);
    if (!step) break;
    renderer.RenderDepth(s.model, step->predicted, &view.depth, &view.link_id);
    benchmark::DoNotOptimize(view.depth.data);
    benchmark::ClobberMemory();
    k = NextFrame(k);
  }
  state.counters["time_per_frame"] = TimePer();
}
BENCHMARK(BM_SeedVisibility)->Unit(benchmark::kMillisecond);

// A covariance of (rotation, translation) as a link's last estimate leaves it, about 1 mrad and
// 1 mm: VisibleObservations carries it to every point.
Eigen::Matrix<double, 6, 6> StandInCovariance() {
  return Eigen::Matrix<double, 6, 6>::Identity() * 1e-6;
}

void BM_SeedGather(benchmark::State& state) {
  SeedRun& run = SeedRun::Get();
  const Scenario& s = run.scenario();
  const Renderer renderer(s.camera, kVisibilityRendering);
  const VisibilityTest test = TrackingVisibility(run.options());
  const Eigen::Matrix<double, 6, 6> covariance = StandInCovariance();
  VisibilityView view;
  int k = 1;
  double points = 0;
  for (auto _ : state) {
    const SeedStep* step = StepFor(state, k);
    if (!step) break;
    state.PauseTiming();
    renderer.RenderDepth(s.model, step->predicted, &view.depth, &view.link_id);
    state.ResumeTiming();
    for (size_t l = 0; l < s.model.links.size(); ++l) {
      const Rigid3d& at = step->predicted.cam_from_link[l];
      const std::vector<PointObservation> seen =
          VisibleObservations(step->points, int(l), view, s.camera, test, at, at, &covariance);
      points += double(seen.size());
      benchmark::DoNotOptimize(seen.data());
    }
    k = NextFrame(k);
  }
  state.counters["time_per_frame"] = TimePer();
  state.counters["points"] = benchmark::Counter(points, benchmark::Counter::kAvgIterations);
}
BENCHMARK(BM_SeedGather)->Unit(benchmark::kMillisecond);

void BM_SeedSolve(benchmark::State& state) {
  SeedRun& run = SeedRun::Get();
  const Scenario& s = run.scenario();
  const TrackerOptions& options = run.options();
  const Renderer renderer(s.camera, kVisibilityRendering);
  const VisibilityTest test = TrackingVisibility(options);
  const Eigen::Matrix<double, 6, 6> covariance = StandInCovariance();
  const size_t links = s.model.links.size();
  std::vector<Illumination> illumination(links);
  VisibilityView view;
  int k = 1;
  double points = 0, iterations = 0;
  for (auto _ : state) {
    const SeedStep* step = StepFor(state, k);
    if (!step) break;
    state.PauseTiming();
    if (k == 1) illumination.assign(links, Illumination{});  // as after Initialise
    const ImagePyramid pyramid(SeedFrame(k), s.camera, options.max_pyramid_levels,
                               /*with_gradients=*/false, options.smoothing_sigma);
    renderer.RenderDepth(s.model, step->predicted, &view.depth, &view.link_id);
    state.ResumeTiming();
    std::vector<Rigid3d> moved(links);
    bool failed = false;
    for (size_t l = 0; l < links && !failed; ++l) {
      state.PauseTiming();
      const Link& link = s.model.links[l];
      Rigid3d start = step->predicted.cam_from_link[l];
      if (link.parent >= 0) start.translation = moved[size_t(link.parent)] * link.joint_in_parent;
      const std::vector<PointObservation> seen =
          VisibleObservations(step->points, int(l), view, s.camera, test,
                              step->predicted.cam_from_link[l], start, &covariance);
      state.ResumeTiming();
      LinkMotion motion;
      const EstimateSummary summary = EstimateLinkMotion(
          pyramid, seen, start.translation, /*estimate_translation=*/
          link.parent < 0, options.estimator, &motion, step->levels, &illumination[l]);
      if (!summary.usable || summary.PointsUsed() < options.min_points ||
          summary.residual_rms > options.retry_residual_rms) {
        const std::string why = "frame " + std::to_string(k) + " " + link.name +
                                ": the solve failed (" + summary.message + ", residual " +
                                std::to_string(summary.residual_rms) + ")";
        state.SkipWithError(why.c_str());
        failed = true;
      }
      moved[l] = {RotationFromVector(motion.rotation) * start.rotation,
                  start.translation + motion.translation};
      points += summary.PointsUsed();
      iterations += summary.iterations;
    }
    if (failed) break;
    k = NextFrame(k);
  }
  state.counters["time_per_frame"] = TimePer();
  state.counters["points"] = benchmark::Counter(points, benchmark::Counter::kAvgIterations);
  state.counters["iterations"] = benchmark::Counter(iterations, benchmark::Counter::kAvgIterations);
}
BENCHMARK(BM_SeedSolve)->Unit(benchmark::kMillisecond);

// Tracks frames of SEQUENCE (frame K, rendered on demand) one per iteration, initialising again
// at its end; the counters every Track benchmark reports.
template <typename FrameFn>
void TrackSequence(benchmark::State& state, const Model& model, const Camera& camera,
                   const TrackerOptions& options, const InitData& init, double fps, FrameFn frame) {
  Tracker tracker(model, camera, options);
  if (!Initialised(state, &tracker, frame(0), init)) return;
  int k = 1;
  double points = 0, iterations = 0, ms_pyramid = 0, ms_visibility = 0, ms_solve = 0;
  for (auto _ : state) {
    state.PauseTiming();
    if (k == kFrames) {
      if (!Initialised(state, &tracker, frame(0), init)) break;
      k = 1;
    }
    const cv::Mat& grey = frame(k);
    state.ResumeTiming();
    const FrameEstimate e = tracker.Track(grey, k, k / fps);
    if (!Tracked(state, e, k)) break;
    points += e.points;
    iterations += e.iterations;
    ms_pyramid += e.ms_pyramid;
    ms_visibility += e.ms_visibility;
    ms_solve += e.ms_solve;
    ++k;
  }
  const double links = double(model.links.size());
  state.counters["links"] = links;
  state.counters["time_per_frame"] = TimePer();
  state.counters["time_per_link"] = TimePer(links);
  state.counters["points"] = benchmark::Counter(points, benchmark::Counter::kAvgIterations);
  state.counters["iterations"] = benchmark::Counter(iterations, benchmark::Counter::kAvgIterations);
  state.counters["time_per_1k_points"] =
      benchmark::Counter(points / 1000, benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  const auto average = benchmark::Counter::kAvgIterations;
  state.counters["ms_pyramid"] = benchmark::Counter(ms_pyramid, average);
  state.counters["ms_visibility"] = benchmark::Counter(ms_visibility, average);
  state.counters["ms_solve"] = benchmark::Counter(ms_solve, average);
}

// The /0 and /1 of BM_SeedTrack and BM_ChainLinks: the chain solved decomposed or jointly
// (TrackerOptions::chain_solve).
ChainSolve SolveArgument(const benchmark::State& state, int index) {
  return state.range(index) ? ChainSolve::kJoint : ChainSolve::kDecomposed;
}

void BM_SeedTrack(benchmark::State& state) {
  const Scenario& s = SeedArm();
  TrackerOptions options;
  options.chain_solve = SolveArgument(state, 0);
  TrackSequence(state, s.model, s.camera, options, TrueInit(s), s.fps,
                [](int k) -> const cv::Mat& { return SeedFrame(k); });
}
BENCHMARK(BM_SeedTrack)->ArgName("joint")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// ---- Scaling: generated chains --------------------------------------------------------

// A chain in a plane parallel to the image at DEPTH: link i runs from the end of link i - 1
// along DIRECTIONS[i] (unit, image axes), each LINK_PX long and 2 RADIUS_PX wide in the image,
// seen by seed_arm's camera with its focal length times FOCAL_SCALE.
struct ChainLayout {
  std::vector<Eigen::Vector2d> directions;
  Eigen::Vector2d start_px;
  double link_px = 0, radius_px = 0, depth = 1;
  double focal_scale = 1;
  double texture_blur = 0;  // Gaussian sigma, texels (Texture)
};

// Rows of four links, right, down, left, down, right ...: 16 links fill 320 x 240 px. Through a
// lens of four times the seed's focal length, 4 m away (see BM_ChainLinks), or SEED_LENS: the
// seed's own, 1 m away (the same image).
ChainLayout Meander(int links, bool seed_lens = false) {
  ChainLayout layout;
  for (int i = 0; i < links; ++i) {
    const int row = i / 5;
    if (i % 5 == 4) {
      layout.directions.emplace_back(0, 1);
    } else {
      layout.directions.emplace_back(row % 2 == 0 ? 1 : -1, 0);
    }
  }
  layout.start_px = {160, 120};
  layout.link_px = 80;
  layout.radius_px = 20;
  layout.depth = seed_lens ? 1.0 : 4.0;
  layout.focal_scale = seed_lens ? 1 : 4;
  layout.texture_blur = 1.5;
  return layout;
}

// Four big links: right, right, down, left (480 x 240 px).
ChainLayout BigFour() {
  ChainLayout layout;
  layout.directions = {{1, 0}, {1, 0}, {0, 1}, {-1, 0}};
  layout.start_px = {80, 120};
  layout.link_px = 240;
  layout.radius_px = 50;
  layout.depth = 0.8;
  return layout;
}

// The link frame of a limb along image direction D in a plane parallel to the image: +z along
// it, +x along the optical axis, as InitialArticulation places a link (its default roll).
Eigen::Matrix3d LinkRotation(const Eigen::Vector2d& d) {
  Eigen::Matrix3d r;
  const Eigen::Vector3d z(d.x(), d.y(), 0), x(0, 0, 1);
  r.col(0) = x;
  r.col(1) = z.cross(x);
  r.col(2) = z;
  return r;
}

cv::Mat Texture(const std::string& name, double blur) {
  cv::Mat image = cv::imread(std::string(MIMIC_DATA_DIR) + "/textures/" + name, cv::IMREAD_COLOR);
  if (image.empty()) throw Error("cannot read the texture " + name);
  image.convertTo(image, CV_32FC3);  // as LoadScenario keeps textures
  // Band-limited for small links: mapped onto an 80 x 40 px link a 256-texel texture is minified
  // two to three times, and its finest detail would alias (a residual of its own).
  if (blur > 0) cv::GaussianBlur(image, image, cv::Size(0, 0), blur);
  return image;
}

// A scenario of LAYOUT's chain of equal cylinders, seed_arm's camera and background, textures
// from data/textures in turn, every link turning a little in and out of the image plane and about
// its own axis, the root moving sideways: periods of kFrames frames.
Scenario ChainScenario(const ChainLayout& layout) {
  const Scenario& seed = SeedArm();
  Camera camera = seed.camera;
  camera.fx *= layout.focal_scale;
  camera.fy *= layout.focal_scale;
  const int links = int(layout.directions.size());
  const double length = layout.link_px * layout.depth / camera.fx;
  const double radius = layout.radius_px * layout.depth / camera.fx;
  std::vector<cv::Mat> textures;
  for (const char* name : {"fabric_floral.jpg", "circuit_board.jpg", "fruits.jpg",
                           "starry_night.jpg", "fabric_floral_b.jpg", "fur.jpg"}) {
    textures.push_back(Texture(name, layout.texture_blur));
  }
  Scenario s;
  s.name = "chain" + std::to_string(links) + "_" + std::to_string(int(layout.link_px)) + "px";
  s.source_path = s.name;
  s.model.name = s.name;
  Articulation initial;
  std::vector<Eigen::Matrix3d> rotations;
  for (int i = 0; i < links; ++i) {
    Link link;
    link.name = "link" + std::to_string(i);
    link.parent = i - 1;
    link.joint = "joint" + std::to_string(i);
    link.end_joint = "joint" + std::to_string(i + 1);
    link.length = length;
    if (i > 0) link.joint_in_parent = Eigen::Vector3d(0, 0, length);
    // A link that turns from its parent's direction starts its cylinder a radius (and a few
    // pixels) from the joint: otherwise the two cylinders overlap at the corner, at about the
    // same depth, and which one is seen there flips with the smallest motion.
    const bool turns = i > 0 && layout.directions[size_t(i)] != layout.directions[size_t(i - 1)];
    const double gap = turns ? (layout.radius_px + 5) * layout.depth / camera.fx : 0;
    link.mesh_source.primitive = {
        PrimitiveType::kTruncatedCone, length - gap, radius, radius, 48, 32};
    link.mesh = MakePrimitive(link.mesh_source.primitive);
    for (Eigen::Vector3d& v : link.mesh.vertices) v.z() += gap;
    s.model.links.push_back(link);
    s.dimensions[link.name] = DimensionsOf(link);
    LinkAppearance appearance;
    appearance.texture = textures[size_t(i) % textures.size()];
    s.appearance.push_back(appearance);
    rotations.push_back(LinkRotation(layout.directions[size_t(i)]));
    initial.joint_rotations.push_back(
        i == 0 ? Eigen::Vector3d::Zero()
               : RotationVectorFromMatrix(rotations[size_t(i - 1)].transpose() *
                                          rotations[size_t(i)]));
  }
  const Eigen::Vector2d& p = layout.start_px;
  initial.cam_from_root = {
      rotations[0], Eigen::Vector3d((p.x() - camera.cx) / camera.fx * layout.depth,
                                    (p.y() - camera.cy) / camera.fy * layout.depth, layout.depth)};
  s.trajectory.initial = initial;
  const double period = kFrames;
  s.trajectory.oscillations.push_back({"root", 0, 0.006 * layout.depth, period, 0});
  s.trajectory.oscillations.push_back({"root", 1, 0.004 * layout.depth, period, 1.0});
  for (int i = 0; i < links; ++i) {
    const std::string& name = s.model.links[size_t(i)].name;
    const double sign = i % 2 == 0 ? 1 : -1;  // in and out of the plane: zero at frame 0
    s.trajectory.oscillations.push_back({name, 0, 0.03, period, 0.9 * i});  // in the image plane
    s.trajectory.oscillations.push_back({name, 1, sign * 0.03, period, 0});
    s.trajectory.oscillations.push_back({name, 2, sign * 0.05, period, 0});  // about its axis
  }
  s.camera = camera;
  s.background = seed.background;
  s.frames = kFrames;
  s.fps = seed.fps;
  s.noise_sigma = seed.noise_sigma;
  s.seed = seed.seed;
  s.color = false;
  s.render = seed.render;
  return s;
}

// A generated chain's scenario and its frames, rendered as they are first asked for.
class Chain {
 public:
  explicit Chain(const ChainLayout& layout)
      : scenario_(ChainScenario(layout)),
        renderer_(scenario_.camera, scenario_.render),
        init_(TrueInit(scenario_)) {}
  const Scenario& scenario() const { return scenario_; }
  const InitData& init() const { return init_; }
  const cv::Mat& Frame(int k) {
    auto it = frames_.find(k);
    if (it == frames_.end()) {
      it = frames_.emplace(k, ToGrey(RenderScenarioFrame(scenario_, renderer_, k))).first;
    }
    return it->second;
  }

 private:
  Scenario scenario_;
  Renderer renderer_;
  InitData init_;
  std::map<int, cv::Mat> frames_;
};

Chain& MeanderChain(int links, bool seed_lens = false) {
  static std::map<std::pair<int, bool>, std::unique_ptr<Chain>> chains;
  std::unique_ptr<Chain>& chain = chains[{links, seed_lens}];
  if (!chain) chain = std::make_unique<Chain>(Meander(links, seed_lens));
  return *chain;
}

Chain& BigFourChain() {
  static Chain* chain = new Chain(BigFour());
  return *chain;
}

void TrackChain(benchmark::State& state, Chain& chain, const TrackerOptions& options) {
  const Scenario& s = chain.scenario();
  TrackSequence(state, s.model, s.camera, options, chain.init(), s.fps,
                [&chain](int k) -> const cv::Mat& { return chain.Frame(k); });
}

// The options of the chain benchmarks: the defaults with Huber's loss at 2 sigma.
TrackerOptions ChainOptions() {
  TrackerOptions options;
  options.estimator.huber_threshold = 2;
  return options;
}

void BM_ChainLinks(benchmark::State& state) {
  TrackerOptions options = ChainOptions();
  options.chain_solve = SolveArgument(state, 1);
  TrackChain(state, MeanderChain(int(state.range(0))), options);
}
BENCHMARK(BM_ChainLinks)
    ->ArgNames({"links", "joint"})
    ->ArgsProduct({{2, 4, 8, 16}, {0, 1}})
    ->Unit(benchmark::kMillisecond);

// The same chains through the seed's lens, 1 m away, with the joint solve: held over every
// frame up to 8 links (the decomposed solve loses 8 links at frame 15).
void BM_ChainSeedLens(benchmark::State& state) {
  TrackerOptions options = ChainOptions();
  options.chain_solve = ChainSolve::kJoint;
  TrackChain(state, MeanderChain(int(state.range(0)), /*seed_lens=*/true), options);
}
BENCHMARK(BM_ChainSeedLens)
    ->ArgName("links")
    ->Arg(2)
    ->Arg(4)
    ->Arg(8)
    ->Unit(benchmark::kMillisecond);

void BM_ChainBudget(benchmark::State& state) {
  TrackerOptions options = ChainOptions();
  options.points.max_points_per_link = int(state.range(0));
  TrackChain(state, BigFourChain(), options);
}
BENCHMARK(BM_ChainBudget)->Arg(500)->Arg(1000)->Arg(2000)->Arg(4000)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace mimic

int main(int argc, char** argv) {
  cv::setNumThreads(1);  // one thread, as mimic-track runs the tracker
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
