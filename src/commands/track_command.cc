// mimic-track SOURCE -o DIR: the command line of a tracking session
// (track_session.h), and --list-cameras.
#include <cstdio>
#include <filesystem>
#include <string>
#include <tuple>
#include <vector>

#include "commands/command_line.h"
#include "mimic/commands/commands.h"
#include "mimic/commands/track_session.h"
#include "mimic/core/data_files.h"
#include "mimic/io/frame_source.h"

namespace mimic {
namespace {

constexpr char kUsage[] =
    "usage: mimic-track SOURCE -o DIR [options]\n"
    "       mimic-track --list-cameras\n";
constexpr char kDescription[] =
    "  Tracks the arm of the model through SOURCE with the Maximum-Likelihood method and writes\n"
    "  joints.csv, motion.csv, poses.csv and stats.csv to DIR as frames finish. SOURCE: a\n"
    "  sequence folder (camera.yaml, model.yaml, init.yaml, frames/), an image folder, a\n"
    "  pattern like frames/%06d.png, a video file, or a V4L2 camera (a character device such\n"
    "  as /dev/video0).\n";
constexpr char kExitStatus[] =
    "Exit status: 0 done, 1 bad input or output, 2 bad command line, 3 the camera stopped\n"
    "delivering frames, 4 the camera was disconnected, 130 interrupted (Ctrl-C, SIGTERM).";

int ListCamerasCommand(const CameraHooks& hooks) {
  const std::vector<std::string> paths = hooks.camera_paths();
  if (paths.empty()) {
    std::fprintf(stderr, "mimic-track: no cameras found (no /dev/video* device)\n");
    return 1;
  }
  for (const std::string& line : ListCameras(*hooks.device, paths))
    std::printf("%s\n", line.c_str());
  return 0;
}

}  // namespace

int RunTrackCommand(int argc, char** argv, const CameraHooks& given_hooks) {
  const CameraHooks hooks = given_hooks.WithDefaults();
  commands::CommandLine line("mimic-track", kUsage, kDescription, kExitStatus);
  CLI::App& app = line.app();
  TrackSessionOptions o;
  TrackerOptions& t = o.tracker;
  std::string size;
  bool list_cameras = false, no_prediction = false;
  app.add_option("SOURCE", o.source, "files or a camera (above)")->type_name("");
  app.add_option("-o,--output", o.output,
                 "output folder: joints.csv, motion.csv, poses.csv, "
                 "stats.csv")
      ->type_name("DIR");
  app.add_option("--camera", o.camera,
                 "camera calibration (OpenCV YAML, e.g. from mimic-calibrate); default "
                 "SOURCE/camera.yaml; a bundled one by name: seed_640x480")
      ->type_name("FILE");
  app.add_option("--model", o.model,
                 "articulated model; default SOURCE/model.yaml; a bundled one by name: "
                 "right_arm, right_arm_hand")
      ->type_name("FILE");
  app.add_option("--init", o.init,
                 "first-frame joint pixels and link dimensions; default SOURCE/init.yaml")
      ->type_name("FILE");
  app.add_flag("--init-click", o.init_click,
               "click the joints on the first frame instead (needs a display); link dimensions "
               "then come from --init FILE if given, else the model");
  app.add_flag("--show", o.show,
               "a live window with the model drawn over the image (needs a display; q or Esc "
               "in it ends the run)");
  app.add_option("--overlay", o.overlay,
                 "write the frames with the model drawn on them: a video (.avi, .mp4) or a "
                 "folder (ending in /)")
      ->type_name("PATH");
  app.add_option("--max-frames", o.max_frames, "stop after N frames")
      ->type_name("N")
      ->check(commands::IntegerAtLeast(1));
  CLI::Option* size_option = app.add_option("--size", size,
                                            "camera: the frame size to ask for (default: the "
                                            "calibration's)")
                                 ->type_name("WxH")
                                 ->check(commands::FrameSize(16, 16384));
  CLI::Option* fps = app.add_option("--fps", o.fps,
                                    "camera: the frame rate to ask for (default "
                                    "30)")
                         ->type_name("F")
                         ->check(commands::NumberIn(0, 1000, /*min_open=*/true));
  CLI::Option* timeout =
      app.add_option("--camera-timeout", o.camera_timeout,
                     "camera: give up after S seconds without a frame (default 2)")
          ->type_name("S")
          ->check(commands::NumberIn(0, 3600, /*min_open=*/true));
  app.add_flag("--list-cameras", list_cameras,
               "list the V4L2 cameras with their formats, sizes and rates");
  CLI::Option* levels =
      app.add_option("--levels", t.pyramid_levels,
                     "image pyramid levels for small motion (default 2; 1 = no coarse-to-fine)")
          ->type_name("N")
          ->check(commands::IntegerIn(1, 6));
  CLI::Option* max_levels =
      app.add_option("--max-levels", t.max_pyramid_levels,
                     "image pyramid levels at most, for large predicted motion and retries "
                     "(default 4, at least --levels)")
          ->type_name("N")
          ->check(commands::IntegerIn(1, 6));
  app.add_option("--level-basin", t.level_basin_px,
                 "predicted motion that --levels bridges, pixels; one level more per doubling "
                 "(default 16)")
      ->type_name("PX")
      ->check(commands::NumberIn(0, 1e6, /*min_open=*/true));
  app.add_option("--retry-residual", t.retry_residual_rms,
                 "retry a link's estimate from other starts above this RMS frame difference, "
                 "grey levels (default 15)")
      ->type_name("R")
      ->check(commands::NumberIn(0, 1e6, /*min_open=*/true));
  app.add_flag("--no-prediction", no_prediction,
               "start every frame from the last pose instead of predicting motion");
  bool no_illumination = false;
  app.add_flag("--no-illumination", no_illumination,
               "assume constant brightness (the seed's likelihood) instead of estimating each "
               "link's gain, bias and shading");
  bool no_shading = false;
  app.add_flag("--no-shading", no_shading,
               "estimate gain and bias only, not the shading of surfaces that turn");
  std::string after_hold = "resend";
  bool no_relocalise = false;
  app.add_flag("--no-relocalise", no_relocalise,
               "while lost, search only around the last good pose, not for each link's "
               "keypoints anywhere in the frame");
  app.add_option("--light-prior", t.estimator.light_prior_sigma,
                 "how much shading to allow where the data do not demand it: the prior's sigma "
                 "of each light component, in ambients (default 0.5)")
      ->type_name("S")
      ->check(commands::NumberIn(0, 1e6, /*min_open=*/true));
  app.add_option("--light-change", t.estimator.light_change_sigma,
                 "how fast the light may change: the prior's sigma of each component from one "
                 "frame to the next, in ambients (default 0.3)")
      ->type_name("S")
      ->check(commands::NumberIn(0, 1e6, /*min_open=*/true));
  app.add_option("--huber", t.estimator.huber_threshold,
                 "robust loss: Huber's beyond this many sigmas (default 2; 0 = off, the seed's "
                 "Gaussian likelihood)")
      ->type_name("K")
      ->check(commands::NumberIn(0, 1e6));
  std::string chain_solve = "decomposed";
  app.add_option("--solve", chain_solve,
                 "how each frame's chain is solved: decomposed (the default: the seed's order, "
                 "root first, each child on its parent's estimate) or joint (then all links as "
                 "one problem, each joint on its parent: more accurate in depth, more missed "
                 "losses on real motion)")
      ->type_name("decomposed|joint")
      ->check(CLI::IsMember({"decomposed", "joint"}));
  app.add_option("--exposure", o.exposure,
                 "the camera's exposure, a fraction of the frame interval (0.5: a 180-degree "
                 "shutter), for motion blur in the likelihood (default: a sequence folder's "
                 "sequence.yaml exposure, else 0: sharp frames)")
      ->type_name("F")
      ->check(commands::NumberIn(0, 1));
  app.add_option("--smoothing", t.smoothing_sigma,
                 "Gaussian blur of every frame before comparing, pixels (default 0.7; 0 = off)")
      ->type_name("S")
      ->check(commands::NumberIn(0, 10));
  app.add_option("--points", t.points.max_points_per_link,
                 "observation points per link at most (default 2000)")
      ->type_name("N")
      ->check(commands::IntegerAtLeast(10));
  app.add_option("--min-gradient", t.points.min_gradient,
                 "smallest intensity gradient of a point, grey levels/px (default 5)")
      ->type_name("G")
      ->check(commands::NumberIn(0, 1e6));
  app.add_option("--noise-sigma", t.estimator.error_model.camera_noise_sigma,
                 "camera noise for the error model, grey levels (default 1)")
      ->type_name("S")
      ->check(commands::NumberIn(0, 1e6, /*min_open=*/true));
  app.add_option("--shape-sigma", t.estimator.error_model.shape_sigma,
                 "model shape error for the error model, metres (default 0.0005)")
      ->type_name("S")
      ->check(commands::NumberIn(0, 1e6));
#if MIMIC_WITH_ROBOT
  CLI::Option* robot =
      app.add_option("--robot", o.robot,
                     "retarget the arm onto a robot's arm and write robot_joints.csv: Robonaut "
                     "2's right arm (bundled: r2) or the bundled mini_arm")
          ->type_name("URDF");
  app.add_option("--send", o.send,
                 "send each frame's robot command to URL, repeatable: udp://HOST:PORT (a JSON "
                 "line; HOST defaults to 127.0.0.1) or ros2:TOPIC (sensor_msgs/JointState over "
                 "DDS, domain ROS_DOMAIN_ID)")
      ->type_name("URL")
      ->needs(robot);
  app.add_option("--max-joint-speed", o.safety.max_velocity,
                 "limit every joint's commanded speed to this or the URDF's velocity limit, "
                 "whichever is lower, rad/s (default 2)")
      ->type_name("RAD_S")
      ->check(commands::NumberIn(0, 1e3, /*min_open=*/true))
      ->needs(robot);
  app.add_option("--max-joint-acceleration", o.safety.max_acceleration,
                 "limit every joint's commanded acceleration, rad/s^2 (default 0: no limit)")
      ->type_name("RAD_S2")
      ->check(commands::NumberIn(0, 1e6))
      ->needs(robot);
  app.add_option("--hold-time", o.safety.hold_time,
                 "while the track is lost, resend the last command with new stamps for S "
                 "seconds (default 0.5)")
      ->type_name("S")
      ->check(commands::NumberIn(0, 3600))
      ->needs(robot);
  app.add_option("--after-hold", after_hold,
                 "after the hold time: resend the last good command with its old stamp, so a "
                 "receiver's staleness timeout acts (resend, the default), or send nothing "
                 "(silent)")
      ->type_name("resend|silent")
      ->check(CLI::IsMember({"resend", "silent"}))
      ->needs(robot);
#endif
  app.add_flag("-q,--quiet", o.quiet, "no progress line");
  int exit_code = 0;
  if (!line.Parse(argc, argv, &exit_code)) return exit_code;
  t.relocalise = !no_relocalise;
  t.chain_solve = chain_solve == "joint" ? ChainSolve::kJoint : ChainSolve::kDecomposed;
  o.safety.resend_stale = after_hold == "resend";
  if (list_cameras) return ListCamerasCommand(hooks);
  t.predict_motion = !no_prediction;
  t.estimator.estimate_illumination = !no_illumination;
  t.estimator.estimate_shading = !no_shading;
  // --levels 5 alone asks for at least 5: the deepest follows.
  if (levels->count() && !max_levels->count()) {
    t.max_pyramid_levels = std::max(t.max_pyramid_levels, t.pyramid_levels);
  }
  if (o.source.empty()) return line.UsageError("no SOURCE given");
  if (o.output.empty()) return line.UsageError("no output folder given (-o DIR)");
  if (!size.empty()) commands::ParseFrameSize(size, 16, 16384, &o.width, &o.height);
  o.live = hooks.is_camera(o.source);
  if (!o.live && (size_option->count() + fps->count() + timeout->count()) > 0) {
    return line.UsageError("--size, --fps and --camera-timeout are for cameras; " + o.source +
                           " is not one");
  }
  // A missing SOURCE is bad input, not a usage mistake (patterns name no file).
  std::error_code ec;
  if (!o.live && o.source.find('%') == std::string::npos &&
      !std::filesystem::exists(o.source, ec)) {
    line.Error(o.source + ": no such file or folder");
    return 1;
  }
  const bool sequence = !o.live && IsSequenceFolder(o.source);
  // The sequence folder's own files unless given.
  for (auto [path, name, option] : {std::make_tuple(&o.camera, "camera.yaml", "--camera"),
                                    std::make_tuple(&o.model, "model.yaml", "--model"),
                                    std::make_tuple(&o.init, "init.yaml", "--init")}) {
    if (!path->empty() || (path == &o.init && o.init_click)) continue;
    if (!sequence) {
      return line.UsageError(std::string(option) + " is needed: " + o.source +
                             " is not a sequence folder");
    }
    *path = o.source + "/" + name;
  }
  o.camera = ResolveDataFile(DataKind::kCamera, o.camera);
  o.model = ResolveDataFile(DataKind::kModel, o.model);
  if (!o.robot.empty()) o.robot = ResolveDataFile(DataKind::kRobot, o.robot);
  commands::CatchStopSignals();
  return static_cast<int>(TrackSession(o, hooks, commands::StopRequested()).Run());
}

CameraHooks CameraHooks::WithDefaults() const {
  CameraHooks hooks = *this;
  if (!hooks.device) hooks.device = SystemV4l2Device();
  if (!hooks.camera_paths) hooks.camera_paths = VideoDevicePaths;
  if (!hooks.is_camera) hooks.is_camera = IsCameraPath;
  return hooks;
}

}  // namespace mimic
