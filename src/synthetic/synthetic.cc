#include "mimic/synthetic/synthetic.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <mutex>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <set>
#include <sstream>
#include <thread>
#include <vector>

#include "core/image_header.h"
#include "core/yaml_io.h"
#include "mimic/core/check.h"
#include "mimic/core/error.h"
#include "mimic/csv_columns.h"
#include "mimic/io/writers.h"
#include "mimic/synthetic/camera_placement.h"
#include "mimic/tracking/initialize.h"
#include "mimic/tracking/ml_estimator.h"

namespace mimic {
namespace fs = std::filesystem;

namespace {

// Offsets of the trajectory as one vector per target: index 0 is the root's
// translation, index 1 + l is link l's rotation vector.
using Offsets = std::vector<Eigen::Vector3d>;

Offsets KeyframeOffsets(const Model& model, const Keyframe& key) {
  Offsets offsets(model.links.size() + 1, Eigen::Vector3d::Zero());
  offsets[0] = key.root_translation;
  for (const auto& [name, rotation] : key.rotations) {
    const int l = model.LinkIndex(name);
    MIMIC_CHECK(l >= 0);
    offsets[1 + l] = rotation;
  }
  return offsets;
}

// Cubic Hermite interpolation through the keyframes with Catmull-Rom
// tangents inside and zero tangents at the ends (the motion starts and ends
// at rest), clamped outside.
Offsets InterpolateKeyframes(const Model& model, const std::vector<Keyframe>& keys, double t) {
  const size_t targets = model.links.size() + 1;
  if (keys.empty()) return Offsets(targets, Eigen::Vector3d::Zero());
  if (t <= keys.front().frame) return KeyframeOffsets(model, keys.front());
  if (t >= keys.back().frame) return KeyframeOffsets(model, keys.back());
  size_t k = 0;
  while (k + 1 < keys.size() && keys[k + 1].frame <= t) ++k;
  const double t0 = keys[k].frame, t1 = keys[k + 1].frame;
  const double h = t1 - t0;
  const double s = (t - t0) / h;
  const Offsets p0 = KeyframeOffsets(model, keys[k]);
  const Offsets p1 = KeyframeOffsets(model, keys[k + 1]);
  Offsets m0(targets, Eigen::Vector3d::Zero()), m1(targets, Eigen::Vector3d::Zero());
  if (k > 0) {
    const Offsets prev = KeyframeOffsets(model, keys[k - 1]);
    for (size_t i = 0; i < targets; ++i) m0[i] = (p1[i] - prev[i]) / (t1 - keys[k - 1].frame) * h;
  }
  if (k + 2 < keys.size()) {
    const Offsets next = KeyframeOffsets(model, keys[k + 2]);
    for (size_t i = 0; i < targets; ++i) m1[i] = (next[i] - p0[i]) / (keys[k + 2].frame - t0) * h;
  }
  const double h00 = 2 * s * s * s - 3 * s * s + 1, h10 = s * s * s - 2 * s * s + s;
  const double h01 = -2 * s * s * s + 3 * s * s, h11 = s * s * s - s * s;
  Offsets out(targets);
  for (size_t i = 0; i < targets; ++i)
    out[i] = h00 * p0[i] + h10 * m0[i] + h01 * p1[i] + h11 * m1[i];
  return out;
}

// SplitMix64: a fixed, portable mixing of (seed, frame) into a stream seed,
// so every frame's noise is reproducible on its own.
uint64_t SplitMix64(uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

// Gaussian noise from std::mt19937_64 through Box-Muller, written out here
// because std::normal_distribution differs between standard libraries.
class GaussianNoise {
 public:
  explicit GaussianNoise(uint64_t seed) : state_(seed) {}
  double Next() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u1 = 0;
    do {
      u1 = Uniform();
    } while (u1 <= 0);
    const double u2 = Uniform();
    const double r = std::sqrt(-2.0 * std::log(u1));
    spare_ = r * std::sin(2 * M_PI * u2);
    has_spare_ = true;
    return r * std::cos(2 * M_PI * u2);
  }

 private:
  double Uniform() { return (SplitMix64(state_++) >> 11) * (1.0 / 9007199254740992.0); }
  uint64_t state_;
  double spare_ = 0;
  bool has_spare_ = false;
};

// Reads an image as the renderer's CV_32FC3, optionally resized, so that
// no frame pays for the conversion.
cv::Mat ReadImage(const yaml::Node& field, const std::string& base_dir, cv::Size size = {}) {
  const std::string path = yaml::ResolvePath(base_dir, field.String());
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) field.Fail("no such image " + path);
  std::ifstream in(path, std::ios::binary);
  const std::vector<unsigned char> bytes((std::istreambuf_iterator<char>(in)),
                                         std::istreambuf_iterator<char>());
  // Checked before the decoder allocates it whole, however small the result.
  if (const std::string why = CheckImageHeader(bytes.data(), bytes.size()); !why.empty()) {
    field.Fail(path + ": " + why);
  }
  cv::Mat image;
  try {
    image = cv::imdecode(bytes, cv::IMREAD_COLOR);
  } catch (const cv::Exception&) {
    image.release();
  }
  if (image.empty()) field.Fail("cannot read the image " + path);
  if (!size.empty() && image.size() != size) {
    cv::resize(image, image, size, 0, 0, cv::INTER_AREA);
  }
  image.convertTo(image, CV_32FC3);
  return image;
}

MotionSource ReadMotionSource(const yaml::Node& field, const std::string& base_dir) {
  MotionSource source;
  source.file = yaml::ResolvePath(base_dir, field["file"].String());
  const yaml::Node nodes = field["joint_nodes"];
  if (!nodes.Exists()) nodes.Fail("missing: the skeleton node of each model joint");
  for (const std::string& joint : nodes.Keys()) source.joint_nodes[joint] = nodes[joint].String();
  source.start = field["start"].Double(0.0);
  if (source.start < 0) field["start"].Fail("must not be negative");
  source.time_scale = field["time_scale"].Double(1.0);
  if (!(source.time_scale > 0)) field["time_scale"].Fail("must be positive");
  source.unit_scale = field["unit_scale"].Double();
  if (!(source.unit_scale > 0)) field["unit_scale"].Fail("must be positive");
  return source;
}

// cam_from_world for a motion-capture scenario: on the first frame's arm
// plane (camera_placement.h), or given.
Rigid3d PlaceCamera(const yaml::Node& field, const Scenario& s, const MotionTrack& track) {
  const std::string mode = field["mode"].String("arm_plane");
  if (mode == "explicit") {
    return Rigid3d::FromVectors(field["rotation"].Vector3(), field["translation"].Vector3());
  }
  if (mode != "arm_plane") field["mode"].Fail("must be arm_plane or explicit, not '" + mode + "'");
  ArmPlanePlacement options;
  options.arm_pixels = field["arm_pixels"].Double(options.arm_pixels);
  options.margin_pixels = field["margin_pixels"].Double(options.margin_pixels);
  std::string why;
  if (!options.IsValid(&why)) field.Fail(why);
  PlacementInput input;
  input.chain = track.joint_positions.front();
  input.joints = track.joint_positions;
  input.world_up = track.world_up;
  input.body = track.root_positions.front();
  for (const auto& [link, d] : s.dimensions) {
    input.limb_radius = std::max({input.limb_radius, d.radius_proximal, d.radius_distal});
  }
  try {
    return PlaceCameraOnArmPlane(s.camera, input, options);
  } catch (const Error& e) {
    field.Fail(e.what());
  }
}

// The image effects: illumination drift, shading, motion blur, a background video.
void ReadImageEffects(const yaml::Node& root, const std::string& base_dir, Scenario* s) {
  std::string why;
  if (const yaml::Node f = root["illumination"]; f.Exists()) {
    const yaml::Node gain = f["gain"], offset = f["offset"];
    if (gain.Exists()) {
      if (gain.Size() != 2) gain.Fail("needs [start, end]");
      s->illumination.gain_start = gain[0].Double();
      s->illumination.gain_end = gain[1].Double();
    }
    if (offset.Exists()) {
      if (offset.Size() != 2) offset.Fail("needs [start, end]");
      s->illumination.offset_start = offset[0].Double();
      s->illumination.offset_end = offset[1].Double();
    }
    if (!s->illumination.IsValid(&why)) f.Fail(why);
  }
  if (const yaml::Node f = root["shading"]; f.Exists()) {
    s->render.lambert_shading = true;
    s->render.ambient = f["ambient"].Double(s->render.ambient);
    if (!s->render.IsValid(&why)) f["ambient"].Fail(why);
  }
  if (const yaml::Node f = root["motion_blur"]; f.Exists()) {
    s->motion_blur.samples = f["samples"].Int();
    s->motion_blur.shutter = f["shutter"].Double();
    if (!s->motion_blur.IsValid(&why)) f.Fail(why);
  }
  if (const yaml::Node f = root["background_video"]; f.Exists()) {
    const std::string path = yaml::ResolvePath(base_dir, f.String());
    try {
      s->background_video =
          std::make_shared<BackgroundVideo>(path, cv::Size(s->camera.width, s->camera.height));
    } catch (const Error& e) {
      f.Fail(e.what());
    }
  }
}

// Renders and writes every frame, on as many threads as there are cores.
// Each frame depends only on (scenario, seed, frame), so the files are the
// same whatever the thread count.
void RenderFrames(const Scenario& scenario, const fs::path& frames_dir,
                  const std::atomic<bool>* cancel) {
  const Renderer renderer(scenario.camera, scenario.render);
  const std::vector<int> png_options = {cv::IMWRITE_PNG_COMPRESSION, 3};
  const int threads = std::max(1, std::min<int>(std::thread::hardware_concurrency(), 8));
  std::atomic<int> next{0};
  std::mutex error_mutex;
  std::exception_ptr error;
  auto work = [&] {
    try {
      for (int k = next++; k < scenario.frames; k = next++) {
        if (cancel && *cancel) throw Error("interrupted");
        const cv::Mat image = RenderScenarioFrame(scenario, renderer, k);
        char name[32];
        std::snprintf(name, sizeof name, "%06d.png", k);
        // Every failed write reported, with its reason (a full disk), the partial file removed.
        WriteImageFile((frames_dir / name).string(), image, png_options);
      }
    } catch (...) {
      std::lock_guard<std::mutex> lock(error_mutex);
      if (!error) error = std::current_exception();
      next = scenario.frames;  // the others stop at their next frame
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(work);
  work();
  for (std::thread& t : pool) t.join();
  if (error) std::rethrow_exception(error);
}

// The P-th percentile of VALUES (0 when empty), interpolating linearly
// between ranks as numpy.percentile does by default.
double Percentile(std::vector<double> values, double p) {
  if (values.empty()) return 0;
  std::sort(values.begin(), values.end());
  const double rank = p / 100 * (values.size() - 1);
  const size_t below = static_cast<size_t>(std::floor(rank));
  const size_t above = std::min(below + 1, values.size() - 1);
  return values[below] + (rank - below) * (values[above] - values[below]);
}

// Only what mimic-synth itself wrote may be replaced: a recorded folder with
// a camera.yaml and frames/ of its own has no sequence.yaml and ground_truth/.
bool LooksLikeSequence(const fs::path& dir) {
  std::error_code ec;
  return fs::is_regular_file(dir / "sequence.yaml", ec) &&
         fs::is_directory(dir / "ground_truth", ec) && fs::is_directory(dir / "frames", ec);
}

}  // namespace

Articulation Trajectory::At(const Model& model, double frame) const {
  Offsets offsets = InterpolateKeyframes(model, keyframes, frame);
  for (const Oscillation& o : oscillations) {
    const int target = o.target == "root" ? 0 : 1 + model.LinkIndex(o.target);
    offsets[target][o.axis] += o.amplitude * std::sin(2 * M_PI * frame / o.period + o.phase);
  }
  Articulation a = initial;
  a.cam_from_root.translation += offsets[0];
  for (size_t l = 0; l < model.links.size(); ++l) {
    const Eigen::Matrix3d offset = RotationFromVector(offsets[1 + l]);
    if (model.links[l].parent < 0) {
      a.cam_from_root.rotation = initial.cam_from_root.rotation * offset;
    } else {
      a.joint_rotations[l] =
          RotationVectorFromMatrix(RotationFromVector(initial.joint_rotations[l]) * offset);
    }
  }
  return a;
}

Scenario LoadScenario(const std::string& path) {
  cv::FileStorage storage = yaml::OpenForRead(path);
  const yaml::Node root = yaml::Root(storage, path);
  const std::string base_dir = yaml::DirectoryOf(path);

  Scenario s;
  s.source_path = path;
  s.name = root["name"].String(fs::path(path).stem().string());
  const yaml::Node model_field = root["model"];
  // The model's and the camera's own errors name their files; the field
  // says which line of the scenario named them.
  const Model model = [&] {
    const std::string model_path = yaml::ResolvePath(base_dir, model_field.String());
    try {
      return LoadModel(model_path);
    } catch (const Error& e) {
      model_field.Fail(e.what());
    }
  }();
  s.frames = root["frames"].Int(s.frames);
  if (s.frames < 1 || s.frames > 1000000) root["frames"].Fail("must be in [1, 1000000]");
  s.fps = root["fps"].Double(s.fps);
  if (!(s.fps > 0)) root["fps"].Fail("must be positive");

  // Motion capture: the skeleton gives the link lengths, so it is read first.
  const yaml::Node motion_field = root["motion"];
  MotionTrack track;
  if (motion_field.Exists()) {
    if (root["trajectory"].Exists())
      motion_field.Fail("give either trajectory or motion, not both");
    auto motion = std::make_shared<ScenarioMotion>();
    motion->source = ReadMotionSource(motion_field, base_dir);
    try {
      motion->clip = std::make_shared<MotionClip>(MotionClip::Load(motion->source.file));
      track = SampleMotion(*motion->clip, motion->source, model, s.frames, s.fps);
      for (const Link& link : model.links) {
        const std::string& node = motion->source.joint_nodes.at(link.joint);
        const Rigid3d world_from_node = motion->clip->WorldFromNode(node, track.times[0]);
        motion->link_nodes.push_back(node);
        motion->node_from_link.push_back(
            world_from_node.rotation.transpose() *
            track.world_from_link[0][motion->link_nodes.size() - 1].rotation);
      }
    } catch (const Error& e) {
      motion_field.Fail(e.what());
    }
    s.motion = motion;
  }

  const yaml::Node dims = root["dimensions"];
  if (dims.Exists()) {
    for (int i = 0; i < dims.Size(); ++i) {
      const yaml::Node d = dims[i];
      const std::string link = d["link"].String();
      const int index = model.LinkIndex(link);
      if (index < 0) d["link"].Fail("unknown link '" + link + "'");
      LinkDimensions value = DimensionsOf(model.links[index]);
      if (s.motion) {
        if (d["length"].Exists())
          d["length"].Fail("comes from the motion's skeleton; give radii only");
        value.length = track.link_lengths[index];
      } else {
        value.length = d["length"].Double();
      }
      value.radius_proximal = d["radius_proximal"].Double(value.radius_proximal);
      value.radius_distal = d["radius_distal"].Double(value.radius_distal);
      if (!(value.length > 0)) d["length"].Fail("must be positive");
      if (value.radius_proximal < 0) d["radius_proximal"].Fail("must not be negative");
      if (value.radius_distal < 0) d["radius_distal"].Fail("must not be negative");
      s.dimensions[link] = value;
    }
  }
  if (s.motion) {  // every link as long as its bone
    for (size_t l = 0; l < model.links.size(); ++l) {
      LinkDimensions value = DimensionsOf(model.links[l]);
      value.length = track.link_lengths[l];
      s.dimensions.emplace(model.links[l].name, value);
    }
  }
  s.model = ScaleModel(model, s.dimensions);
  for (const Link& link : s.model.links) s.dimensions.emplace(link.name, DimensionsOf(link));

  const yaml::Node camera_field = root["camera"];
  const std::string camera_path = yaml::ResolvePath(base_dir, camera_field.String());
  try {
    s.camera = LoadCamera(camera_path);
  } catch (const Error& e) {
    camera_field.Fail(e.what());
  }
  const yaml::Node placement = root["camera_placement"];
  if (s.motion) {
    auto motion = std::make_shared<ScenarioMotion>(*s.motion);
    motion->cam_from_world = PlaceCamera(placement, s, track);
    s.motion = motion;
  } else if (placement.Exists()) {
    placement.Fail("is for motion capture; a trajectory is already in the camera frame");
  }

  s.appearance.resize(s.model.links.size());
  const yaml::Node appearance = root["appearance"];
  if (appearance.Exists()) {
    for (int i = 0; i < appearance.Size(); ++i) {
      const yaml::Node a = appearance[i];
      const std::string link = a["link"].String();
      const int index = s.model.LinkIndex(link);
      if (index < 0) a["link"].Fail("unknown link '" + link + "'");
      if (a["texture"].Exists()) s.appearance[index].texture = ReadImage(a["texture"], base_dir);
      if (a["color"].Exists()) {
        const Eigen::Vector3d bgr = a["color"].Vector3();
        s.appearance[index].color = cv::Scalar(bgr.x(), bgr.y(), bgr.z());
      }
    }
  }
  if (root["background"].Exists()) {
    s.background = ReadImage(root["background"], base_dir, {s.camera.width, s.camera.height});
  }

  s.noise_sigma = root["noise_sigma"].Double(0.0);
  if (s.noise_sigma < 0) root["noise_sigma"].Fail("must not be negative");
  const int seed = root["seed"].Int(1);
  if (seed < 0) root["seed"].Fail("must not be negative");
  s.seed = static_cast<unsigned>(seed);
  s.color = root["color"].Int(1) != 0;
  s.render.supersampling = root["supersampling"].Int(s.render.supersampling);
  if (!s.render.IsValid()) root["supersampling"].Fail("must be in [1, 16]");

  ReadImageEffects(root, base_dir, &s);
  if (s.motion) return s;
  const yaml::Node t = root["trajectory"];
  if (!t.Exists()) t.Fail("missing (or give motion:)");
  Trajectory& trajectory = s.trajectory;
  trajectory.initial = ZeroArticulation(s.model);
  trajectory.initial.cam_from_root =
      Rigid3d::FromVectors(t["root_rotation"].Vector3(), t["root_position"].Vector3());
  const yaml::Node initial = t["initial_rotations"];
  for (const std::string& link : initial.Keys()) {
    const int index = s.model.LinkIndex(link);
    if (index < 0) initial[link].Fail("unknown link");
    if (index == 0) initial[link].Fail("the root's initial rotation is root_rotation");
    trajectory.initial.joint_rotations[index] = initial[link].Vector3();
  }
  const yaml::Node keys = t["keyframes"];
  if (keys.Exists()) {
    for (int i = 0; i < keys.Size(); ++i) {
      const yaml::Node k = keys[i];
      Keyframe key;
      key.frame = k["frame"].Int();
      if (!trajectory.keyframes.empty() && key.frame <= trajectory.keyframes.back().frame) {
        k["frame"].Fail("keyframes must be in increasing frame order");
      }
      key.root_translation = k["root_translation"].Vector3(Eigen::Vector3d::Zero());
      const yaml::Node rotations = k["rotations"];
      for (const std::string& link : rotations.Keys()) {
        if (s.model.LinkIndex(link) < 0) rotations[link].Fail("unknown link");
        key.rotations[link] = rotations[link].Vector3();
      }
      trajectory.keyframes.push_back(key);
    }
  }
  const yaml::Node oscillations = t["oscillations"];
  if (oscillations.Exists()) {
    for (int i = 0; i < oscillations.Size(); ++i) {
      const yaml::Node o = oscillations[i];
      Oscillation osc;
      osc.target = o["target"].String();
      if (osc.target != "root" && s.model.LinkIndex(osc.target) < 0) {
        o["target"].Fail("unknown target '" + osc.target + "' (root or a link name)");
      }
      osc.axis = o["axis"].Int();
      if (osc.axis < 0 || osc.axis > 2) o["axis"].Fail("must be 0, 1 or 2");
      osc.amplitude = o["amplitude"].Double();
      osc.period = o["period"].Double();
      if (!(osc.period > 0)) o["period"].Fail("must be positive");
      osc.phase = o["phase"].Double(0.0);
      trajectory.oscillations.push_back(osc);
    }
  }
  return s;
}

ModelPose Scenario::PoseAt(double frame) const {
  if (!motion) return ForwardKinematics(model, trajectory.At(model, frame));
  // The clip at this frame's time, held at its ends (motion blur's first and
  // last sub-frames may reach past them).
  const MotionSource& source = motion->source;
  const double t =
      std::clamp(source.start + frame * source.time_scale / fps, 0.0, motion->clip->duration());
  ModelPose pose;
  for (size_t l = 0; l < model.links.size(); ++l) {
    const Rigid3d world_from_node = motion->clip->WorldFromNode(motion->link_nodes[l], t);
    const Rigid3d world_from_link(world_from_node.rotation * motion->node_from_link[l],
                                  source.unit_scale * world_from_node.translation);
    pose.cam_from_link.push_back(motion->cam_from_world * world_from_link);
  }
  return pose;
}

cv::Mat RenderScenarioFrame(const Scenario& scenario, const Renderer& renderer, int frame) {
  const cv::Mat background =
      scenario.background_video ? scenario.background_video->Frame(frame) : scenario.background;
  std::vector<cv::Mat> renders;
  for (const double t : scenario.motion_blur.SampleTimes(frame)) {
    renders.push_back(
        renderer.Render(scenario.model, scenario.PoseAt(t), scenario.appearance, background).image);
  }
  cv::Mat image = renders.size() == 1 ? renders[0] : AverageImages(renders);
  if (scenario.illumination.Active()) {
    ApplyIllumination(&image, scenario.illumination.GainAt(frame, scenario.frames),
                      scenario.illumination.OffsetAt(frame, scenario.frames));
  }
  if (!scenario.color) cv::cvtColor(image, image, cv::COLOR_BGR2GRAY);
  if (scenario.noise_sigma > 0) {
    GaussianNoise noise(SplitMix64(uint64_t(scenario.seed) * 0x100000001b3ULL + uint64_t(frame)));
    float* data = image.ptr<float>();
    const size_t count = image.total() * image.channels();
    for (size_t i = 0; i < count; ++i) data[i] += float(scenario.noise_sigma * noise.Next());
  }
  cv::Mat frame8;
  image.convertTo(frame8, CV_8U);  // rounds to nearest and saturates
  return frame8;
}

std::vector<std::vector<JointPosition>> ScenarioJointTrack(const Scenario& scenario) {
  std::vector<std::vector<JointPosition>> track;
  for (int k = 0; k < scenario.frames; ++k) {
    track.push_back(JointPositions(scenario.model, scenario.PoseAt(k)));
  }
  return track;
}

std::vector<DisplacementStats> MeasureDisplacement(
    const Camera& camera, const std::vector<std::vector<JointPosition>>& track) {
  std::vector<DisplacementStats> stats;
  if (track.empty()) return stats;
  for (size_t j = 0; j < track[0].size(); ++j) {
    std::vector<double> steps_3d, steps_image;
    for (size_t k = 1; k < track.size(); ++k) {
      const Eigen::Vector3d& a = track[k - 1][j].position_in_cam;
      const Eigen::Vector3d& b = track[k][j].position_in_cam;
      steps_3d.push_back((b - a).norm());
      steps_image.push_back((camera.Project(b) - camera.Project(a)).norm());
    }
    DisplacementStats d;
    d.joint = track[0][j].name;
    d.max_3d = Percentile(steps_3d, 100);
    d.median_3d = Percentile(steps_3d, 50);
    d.p95_3d = Percentile(steps_3d, 95);
    d.max_image = Percentile(steps_image, 100);
    d.median_image = Percentile(steps_image, 50);
    d.p95_image = Percentile(steps_image, 95);
    stats.push_back(d);
  }
  return stats;
}

GenerationReport GenerateSequence(const Scenario& scenario, const std::string& output_dir,
                                  const std::atomic<bool>* cancel) {
  const auto start = std::chrono::steady_clock::now();
  fs::path out = fs::path(output_dir).lexically_normal();
  if (out.filename().empty()) out = out.parent_path();  // "DIR/" names DIR
  if (out.empty()) throw Error("'" + output_dir + "': not a folder name");
  std::error_code ec;
  if (fs::exists(out, ec) && !LooksLikeSequence(out)) {
    throw Error(output_dir + ": exists and is not a sequence folder; refusing to replace it");
  }
  const fs::path parent = out.has_parent_path() ? out.parent_path() : fs::path(".");
  fs::create_directories(parent, ec);
  const fs::path temp = parent / (out.filename().string() + ".partial-" + std::to_string(getpid()));
  fs::remove_all(temp, ec);
  if (!fs::create_directories(temp / "frames", ec) ||
      !fs::create_directories(temp / "ground_truth", ec)) {
    throw Error(output_dir + ": cannot create " + temp.string() + " (" + ec.message() + ")");
  }

  GenerationReport report;
  report.output_dir = output_dir;
  report.frames = scenario.frames;
  try {
    const Model& model = scenario.model;
    SaveCamera(scenario.camera, (temp / "camera.yaml").string());
    SaveModel(model, (temp / "model.yaml").string());

    // The tracker's input for the first frame: joint pixels and dimensions.
    const std::vector<std::vector<JointPosition>> track = ScenarioJointTrack(scenario);
    InitData init;
    for (const JointPosition& j : track[0]) {
      init.joint_pixels[j.name] = scenario.camera.Project(j.position_in_cam);
    }
    for (const Link& link : model.links) init.dimensions[link.name] = DimensionsOf(link);
    SaveInit(init, (temp / "init.yaml").string());
    {
      yaml::Writer meta((temp / "sequence.yaml").string());
      // The exposure the tracker models motion blur with (a camera's shutter).
      const double exposure = scenario.motion_blur.Active() ? scenario.motion_blur.shutter : 0.0;
      meta.fs() << "name" << scenario.name << "frames" << scenario.frames << "fps" << scenario.fps
                << "exposure" << exposure << "noise_sigma" << scenario.noise_sigma << "seed"
                << int(scenario.seed) << "color" << int(scenario.color) << "frame_pattern"
                << "frames/%06d.png";
      meta.Close();
    }

    // The columns it knows: no uncertainty columns (the tracker's). Written a
    // frame at a time, each write checked (a full disk names the file).
    CsvFile joints((temp / "ground_truth" / "joints.csv").string(),
                   GroundTruthJointsHeader().c_str());
    CsvFile poses((temp / "ground_truth" / "poses.csv").string(), CsvColumns("poses.csv"));
    CsvFile motion((temp / "ground_truth" / "motion.csv").string(), CsvColumns("motion.csv"));
    auto append = [](CsvFile* file, const std::ostringstream& rows) {
      std::string why;
      if (!file->Append(rows.str(), &why))
        throw Error(file->path() + ": cannot be written (" + why + ")");
      file->Commit();
    };

    ModelPose previous;
    for (int k = 0; k < scenario.frames; ++k) {
      const ModelPose pose = scenario.PoseAt(k);
      std::ostringstream joint_rows, pose_rows, motion_rows;
      // Projected whatever the depth; the tracker's rows have NaN behind the camera.
      for (const JointPosition& j : track[k]) {
        WriteJointRow(joint_rows, k, j.name, j.position_in_cam,
                      scenario.camera.Project(j.position_in_cam));
      }
      WritePoseRows(pose_rows, k, model, pose);
      std::vector<LinkMotion> moved(model.links.size());  // frame 0: all zeros
      if (k > 0) {
        for (size_t l = 0; l < model.links.size(); ++l) {
          moved[l] = MotionBetween(previous.cam_from_link[l], pose.cam_from_link[l]);
        }
      }
      WriteMotionRows(motion_rows, k, model, moved);
      append(&joints, joint_rows);
      append(&poses, pose_rows);
      append(&motion, motion_rows);
      previous = pose;
    }
    RenderFrames(scenario, temp / "frames", cancel);
    report.displacement = MeasureDisplacement(scenario.camera, track);
  } catch (const Error& e) {
    fs::remove_all(temp, ec);
    // The file as it would have been named: the unfinished folder is gone.
    std::string message = e.what();
    const std::string partial = temp.string(), final_name = out.string();
    for (size_t at = message.find(partial); at != std::string::npos;
         at = message.find(partial, at + final_name.size())) {
      message.replace(at, partial.size(), final_name);
    }
    if (message == "interrupted") throw;
    throw Error(message + "; nothing written (the unfinished folder is removed)");
  } catch (...) {
    fs::remove_all(temp, ec);
    throw;
  }

  // Swap the finished folder in. An old sequence is moved aside first and
  // deleted only once the new one is in place; it comes back if that fails.
  std::error_code ignored;
  fs::path old;
  if (fs::exists(out, ec)) {
    old = parent / (out.filename().string() + ".old-" + std::to_string(getpid()));
    fs::rename(out, old, ec);
    if (ec) {
      const std::string why = ec.message();
      fs::remove_all(temp, ignored);
      throw Error(output_dir + ": cannot replace the existing folder (" + why + ")");
    }
  }
  fs::rename(temp, out, ec);
  if (ec) {
    const std::string why = ec.message();
    fs::remove_all(temp, ignored);
    if (!old.empty()) fs::rename(old, out, ignored);
    throw Error(output_dir + ": cannot rename " + temp.string() + " (" + why + ")");
  }
  if (!old.empty()) fs::remove_all(old, ignored);
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return report;
}

}  // namespace mimic
