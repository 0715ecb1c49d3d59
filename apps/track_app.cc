// mimic-track SOURCE -o DIR: the Maximum-Likelihood tracker on a sequence
// folder, an image folder or pattern, a video file, or a live V4L2 camera.
// Writes joints.csv, motion.csv, poses.csv and stats.csv as frames finish.
#include "track_app.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <exception>
#include <filesystem>
#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/highgui.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

#include "mimic/click_init.h"
#include "mimic/command_stream.h"
#include "mimic/data_files.h"
#include "mimic/display.h"
#include "mimic/error.h"
#include "mimic/frame_source.h"
#include "mimic/initialize.h"
#include "mimic/live_source.h"
#include "mimic/model.h"
#include "mimic/robot.h"
#include "mimic/teleoperation.h"
#include "mimic/tracker.h"
#include "mimic/writers.h"

namespace mimic {
namespace {

constexpr char kUsage[] =
    "usage: mimic-track SOURCE -o DIR [options]\n"
    "       mimic-track --list-cameras\n"
    "  SOURCE: a sequence folder (camera.yaml, model.yaml, init.yaml, frames/), an image\n"
    "          folder, a pattern like frames/%06d.png, a video file, or a V4L2 camera\n"
    "          (a character device such as /dev/video0)\n"
    "  -o DIR            output folder: joints.csv, motion.csv, poses.csv, stats.csv\n"
    "  --camera FILE     camera calibration (OpenCV YAML, e.g. from mimic-calibrate); default\n"
    "                    SOURCE/camera.yaml; a bundled one by name: seed_640x480\n"
    "  --model FILE      articulated model; default SOURCE/model.yaml; a bundled one by name:\n"
    "                    right_arm, right_arm_hand\n"
    "  --init FILE       first-frame joint pixels and link dimensions; default SOURCE/init.yaml\n"
    "  --init-click      click the joints on the first frame instead (needs a display); link\n"
    "                    dimensions then come from --init FILE if given, else the model\n"
    "  --show            a live window with the model drawn over the image (needs a display;\n"
    "                    q or Esc in it ends the run)\n"
    "  --overlay PATH    write the frames with the model drawn on them: a video (.avi, .mp4)\n"
    "                    or a folder (ending in /)\n"
    "  --max-frames N    stop after N frames\n"
    "  --size WxH        camera: the frame size to ask for (default: the calibration's)\n"
    "  --fps F           camera: the frame rate to ask for (default 30)\n"
    "  --camera-timeout S  camera: give up after S seconds without a frame (default 2)\n"
    "  --list-cameras    list the V4L2 cameras with their formats, sizes and rates\n"
    "  --levels N        image pyramid levels (default 2; 1 = no coarse-to-fine)\n"
    "  --no-prediction   start every frame from the last pose instead of predicting motion\n"
    "  --smoothing S     Gaussian blur of every frame before comparing, pixels\n"
    "                    (default 0.7; 0 = off)\n"
    "  --points N        observation points per link at most (default 2000)\n"
    "  --min-gradient G  smallest intensity gradient of a point, grey levels/px (default 5)\n"
    "  --noise-sigma S   camera noise for the error model, grey levels (default 1)\n"
    "  --shape-sigma S   model shape error for the error model, metres (default 0.0005)\n"
    "  --robot URDF      retarget the arm onto a robot's arm and write robot_joints.csv:\n"
    "                    Robonaut 2's right arm (bundled: r2) or the bundled mini_arm\n"
    "  --send URL        send each frame's robot command as a JSON line to udp://HOST:PORT\n"
    "                    (HOST defaults to 127.0.0.1); lost frames hold the last good command\n"
    "  --quiet           no progress line\n"
    "  --version         the version and where the bundled data is\n"
    "Exit status: 0 done, 1 bad input or output, 2 bad command line, 3 the camera stopped\n"
    "delivering frames, 4 the camera was disconnected, 130 interrupted (Ctrl-C, SIGTERM).\n";

constexpr int kExitCameraStopped = 3;
constexpr int kExitCameraDisconnected = 4;
constexpr int kExitInterrupted = 130;
// A camera's first frames may be corrupt (MJPEG cameras starting up).
constexpr int kFirstFrameTries = 30;

std::atomic<bool> g_stop{false};
// The first signal asks for a clean stop; a second one ends the process at once.
extern "C" void OnSignal(int signal_number) {
  g_stop = true;
  std::signal(signal_number, SIG_DFL);
}

int UsageError(const std::string& message) {
  std::fprintf(stderr, "mimic-track: %s\n%s", message.c_str(), kUsage);
  return 2;
}

bool ParseNumber(const char* text, double* value) {
  char* end = nullptr;
  *value = std::strtod(text, &end);
  return end != text && *end == '\0' && std::isfinite(*value);
}

bool ParseSize(const std::string& text, int* width, int* height) {
  const size_t x = text.find('x');
  if (x == std::string::npos) return false;
  double w = 0, h = 0;
  if (!ParseNumber(text.substr(0, x).c_str(), &w) || !ParseNumber(text.substr(x + 1).c_str(), &h)) {
    return false;
  }
  if (w < 16 || h < 16 || w > 16384 || h > 16384 || w != std::floor(w) || h != std::floor(h)) {
    return false;
  }
  *width = static_cast<int>(w);
  *height = static_cast<int>(h);
  return true;
}

struct Arguments {
  std::string source, output, camera, model, init, overlay, robot, send;
  int max_frames = -1;
  bool quiet = false, list_cameras = false, init_click = false, show = false;
  bool live = false;            // SOURCE is a camera
  bool camera_options = false;  // --size, --fps or --camera-timeout given
  int width = 0, height = 0;    // camera size asked for; 0: the calibration's
  double fps = 30, camera_timeout = 2;
  TrackerOptions options;
};

// Returns 0 when parsed, else the exit code after printing why.
int Parse(int argc, char** argv, const TrackHooks& hooks, Arguments* a) {
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    auto text = [&](std::string* out) {
      if (i + 1 >= argc) return false;
      *out = argv[++i];
      return true;
    };
    auto number = [&](double* out) { return i + 1 < argc && ParseNumber(argv[++i], out); };
    double v = 0;
    std::string s;
    if (arg == "-h" || arg == "--help") {
      std::printf("%s", kUsage);
      std::exit(0);
    } else if (arg == "--version") {
      std::printf("%s\n", VersionLine().c_str());
      std::exit(0);
    } else if (arg == "-o" || arg == "--output") {
      if (!text(&a->output)) return UsageError("-o needs a folder");
    } else if (arg == "--camera") {
      if (!text(&a->camera)) return UsageError("--camera needs a file");
    } else if (arg == "--model") {
      if (!text(&a->model)) return UsageError("--model needs a file");
    } else if (arg == "--init") {
      if (!text(&a->init)) return UsageError("--init needs a file");
    } else if (arg == "--init-click") {
      a->init_click = true;
    } else if (arg == "--show") {
      a->show = true;
    } else if (arg == "--list-cameras") {
      a->list_cameras = true;
    } else if (arg == "--size") {
      if (!text(&s) || !ParseSize(s, &a->width, &a->height)) {
        return UsageError("--size needs WIDTHxHEIGHT, e.g. 640x480");
      }
      a->camera_options = true;
    } else if (arg == "--fps") {
      if (!number(&v) || v <= 0 || v > 1000) return UsageError("--fps needs a number in (0, 1000]");
      a->fps = v;
      a->camera_options = true;
    } else if (arg == "--camera-timeout") {
      if (!number(&v) || v <= 0 || v > 3600) {
        return UsageError("--camera-timeout needs seconds in (0, 3600]");
      }
      a->camera_timeout = v;
      a->camera_options = true;
    } else if (arg == "--robot") {
      if (!text(&a->robot)) return UsageError("--robot needs a URDF file");
    } else if (arg == "--send") {
      if (!text(&a->send)) return UsageError("--send needs udp://HOST:PORT");
    } else if (arg == "--overlay") {
      if (!text(&a->overlay)) return UsageError("--overlay needs a path");
    } else if (arg == "--max-frames") {
      if (!number(&v) || v < 1 || v != std::floor(v))
        return UsageError("--max-frames needs a positive integer");
      a->max_frames = static_cast<int>(v);
    } else if (arg == "--levels") {
      if (!number(&v) || v < 1 || v > 6 || v != std::floor(v))
        return UsageError("--levels needs an integer in [1, 6]");
      a->options.pyramid_levels = static_cast<int>(v);
    } else if (arg == "--smoothing") {
      if (!number(&v) || v < 0 || v > 10)
        return UsageError("--smoothing needs a number in [0, 10]");
      a->options.smoothing_sigma = v;
    } else if (arg == "--no-prediction") {
      a->options.predict_motion = false;
    } else if (arg == "--points") {
      if (!number(&v) || v < 10 || v != std::floor(v))
        return UsageError("--points needs an integer >= 10");
      a->options.points.max_points_per_link = static_cast<int>(v);
    } else if (arg == "--min-gradient") {
      if (!number(&v) || v < 0) return UsageError("--min-gradient needs a number >= 0");
      a->options.points.min_gradient = v;
    } else if (arg == "--noise-sigma") {
      if (!number(&v) || v <= 0) return UsageError("--noise-sigma needs a number > 0");
      a->options.estimator.error_model.camera_noise_sigma = v;
    } else if (arg == "--shape-sigma") {
      if (!number(&v) || v < 0) return UsageError("--shape-sigma needs a number >= 0");
      a->options.estimator.error_model.shape_sigma = v;
    } else if (arg == "--quiet" || arg == "-q") {
      a->quiet = true;
    } else if (!arg.empty() && arg[0] == '-') {
      return UsageError("unknown option " + arg);
    } else if (a->source.empty()) {
      a->source = arg;
    } else {
      return UsageError("more than one SOURCE given");
    }
  }
  if (a->list_cameras) return 0;
  if (a->source.empty()) return UsageError("no SOURCE given");
  if (a->output.empty()) return UsageError("no output folder given (-o DIR)");
  if (!a->send.empty() && a->robot.empty()) return UsageError("--send needs --robot URDF");
  a->live = hooks.is_camera(a->source);
  if (!a->live && a->camera_options) {
    return UsageError("--size, --fps and --camera-timeout are for cameras; " + a->source +
                      " is not one");
  }
  // A missing SOURCE is bad input, not a usage mistake (patterns name no file).
  std::error_code ec;
  if (!a->live && a->source.find('%') == std::string::npos &&
      !std::filesystem::exists(a->source, ec)) {
    std::fprintf(stderr, "mimic-track: error: %s: no such file or folder\n", a->source.c_str());
    return 1;
  }
  const bool sequence = !a->live && IsSequenceFolder(a->source);
  auto fill = [&](std::string* path, const char* name, const char* option) {
    if (!path->empty()) return true;
    if (!sequence) {
      UsageError(std::string(option) + " is needed: " + a->source + " is not a sequence folder");
      return false;
    }
    *path = a->source + "/" + name;
    return true;
  };
  if (!fill(&a->camera, "camera.yaml", "--camera") || !fill(&a->model, "model.yaml", "--model")) {
    return 2;
  }
  if (!a->init_click && !fill(&a->init, "init.yaml", "--init")) return 2;  // or --init-click
  a->camera = ResolveDataFile(DataKind::kCamera, a->camera);
  a->model = ResolveDataFile(DataKind::kModel, a->model);
  a->robot = ResolveDataFile(DataKind::kRobot, a->robot);
  return 0;
}

constexpr char kWindow[] = "mimic";

// What a window or overlay shows of a frame: its colour image, or its grey
// one when the camera was asked for grey only.
const cv::Mat& Shown(const Frame& frame) { return frame.color.empty() ? frame.grey : frame.color; }

struct ClickState {
  JointClicker* clicker;
  bool changed = true;
};

extern "C" void OnMouse(int event, int x, int y, int, void* data) {
  auto* state = static_cast<ClickState*>(data);
  if (event != cv::EVENT_LBUTTONDOWN) return;
  state->clicker->Click(x, y);
  state->changed = true;
}

// The first frame's joints, clicked; the model drawn at the clicked pose once
// they are all placed, so that a wrong click shows before tracking starts.
// Returns false when the user cancelled.
bool ClickJoints(const cv::Mat& image, const Model& model, const Camera& camera, InitData* init) {
  JointClicker clicker(InitJointNames(model));
  ClickState state{&clicker};
  // The pose the clicks give; false with why when they give none (two joints
  // on one pixel).
  auto place = [&](ModelPose* pose, std::string* why) {
    InitData clicked = *init;
    clicked.joint_pixels = clicker.Pixels();
    try {
      *pose = ForwardKinematics(model, InitialArticulation(model, camera, clicked));
      return true;
    } catch (const Error& e) {
      *why = e.what();
      return false;
    }
  };
  cv::namedWindow(kWindow, cv::WINDOW_AUTOSIZE | cv::WINDOW_GUI_NORMAL);
  cv::setMouseCallback(kWindow, OnMouse, &state);
  for (;;) {
    if (g_stop) return false;
    if (state.changed) {
      state.changed = false;
      cv::Mat shown = clicker.Draw(image);
      ModelPose pose;
      std::string why;
      if (clicker.Complete()) {
        if (place(&pose, &why)) {
          shown = clicker.Draw(DrawOverlay(image, model, camera, pose, ""));
        } else {
          cv::putText(shown, why + "; r: redo", {10, shown.rows - 12}, cv::FONT_HERSHEY_SIMPLEX,
                      0.5, {0, 0, 255}, 1, cv::LINE_AA);
        }
      }
      cv::imshow(kWindow, shown);
    }
    const int key = cv::waitKey(30);
    // Closing the window is cancelling.
    if (cv::getWindowProperty(kWindow, cv::WND_PROP_VISIBLE) < 1) return false;
    const JointClicker::Action action = clicker.Key(key);
    if (action == JointClicker::Action::kCancelled) return false;
    if (action == JointClicker::Action::kConfirmed) {
      // Checked now, not at the last drawing: a click may have come with the key.
      ModelPose pose;
      std::string why;
      if (place(&pose, &why)) {
        init->joint_pixels = clicker.Pixels();
        cv::destroyWindow(kWindow);
        return true;
      }
    }
    if (action != JointClicker::Action::kNone) state.changed = true;
  }
}

// fps over the last frames, not the whole run: a live figure.
class RateMeter {
 public:
  void Tick(double now) {
    times_.push_back(now);
    if (times_.size() > 30) times_.pop_front();
  }
  double Fps() const {
    if (times_.size() < 2) return 0;
    return (times_.size() - 1) / std::max(times_.back() - times_.front(), 1e-9);
  }

 private:
  std::deque<double> times_;
};

void Progress(int done, int total, double seconds, const FrameEstimate& e) {
  const double fps = seconds > 0 ? done / seconds : 0;
  if (total > 0) {
    const double left = fps > 0 ? (total - done) / fps : 0;
    std::fprintf(stderr, "\rframe %d of %d, %.1f fps, %.0f s left, %s   ", done, total, fps, left,
                 TrackStatusName(e.status));
  } else {
    std::fprintf(stderr, "\rframe %d, %.1f fps, %s   ", done, fps, TrackStatusName(e.status));
  }
  std::fflush(stderr);
}

void LiveProgress(const FrameEstimate& e, double fps, int64_t dropped_total) {
  std::fprintf(stderr,
               "\rframe %d, %.1f fps, latency %.0f ms, %d dropped before it (%lld in all), %s   ",
               e.frame, fps, e.latency_ms, e.dropped_before, static_cast<long long>(dropped_total),
               TrackStatusName(e.status));
  std::fflush(stderr);
}

// A calibration for WIDTH x HEIGHT at the same aspect ratio: the pinhole
// scaled (pixel centres at integer coordinates), distortion unchanged (it acts
// on normalised coordinates).
bool ScaleCalibration(int width, int height, Camera* camera) {
  if (static_cast<int64_t>(width) * camera->height !=
      static_cast<int64_t>(height) * camera->width) {
    return false;
  }
  const double s = static_cast<double>(width) / camera->width;
  camera->fx *= s;
  camera->fy *= s;
  camera->cx = (camera->cx + 0.5) * s - 0.5;
  camera->cy = (camera->cy + 0.5) * s - 0.5;
  camera->width = width;
  camera->height = height;
  return true;
}

// A camera is read through LatestFrameSource (its own thread; *LIVE and
// *V4L2 are set), anything else directly. CAMERA is scaled to the size the
// camera delivers when that differs from the calibration's at the same
// aspect ratio.
std::unique_ptr<FrameSource> OpenSource(const Arguments& args, const TrackHooks& hooks,
                                        Camera* camera, LatestFrameSource** live,
                                        const V4l2Camera** v4l2) {
  if (!args.live) return OpenFrameSource(args.source);
  V4l2Options options;
  options.width = args.width > 0 ? args.width : camera->width;
  options.height = args.height > 0 ? args.height : camera->height;
  options.fps = args.fps;
  options.timeout_ms = static_cast<int>(std::lround(args.camera_timeout * 1000));
  options.color = !args.overlay.empty() || args.show || args.init_click;
  auto device = std::make_unique<V4l2Camera>(args.source, options, hooks.device);
  const int calibrated_width = camera->width, calibrated_height = camera->height;
  if (device->width() != camera->width || device->height() != camera->height) {
    if (!ScaleCalibration(device->width(), device->height(), camera)) {
      throw Error(args.source + ": delivers " + std::to_string(device->width()) + "x" +
                  std::to_string(device->height()) + ", but " + args.camera +
                  " is calibrated for " + std::to_string(calibrated_width) + "x" +
                  std::to_string(calibrated_height) +
                  ", another aspect ratio (ask for a size with --size, or calibrate at this one)");
    }
    if (!args.quiet) {
      std::fprintf(
          stderr, "mimic-track: %s is calibrated for %dx%d: scaled to the camera's %dx%d\n",
          args.camera.c_str(), calibrated_width, calibrated_height, camera->width, camera->height);
    }
  }
  *v4l2 = device.get();
  auto latest = std::make_unique<LatestFrameSource>(std::move(device), &g_stop);
  *live = latest.get();
  return latest;
}

int ListCamerasCommand(const TrackHooks& hooks) {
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

int RunTrack(int argc, char** argv, const TrackHooks& given_hooks) {
  TrackHooks hooks = given_hooks;
  if (!hooks.device) hooks.device = SystemV4l2Device();
  if (!hooks.camera_paths) hooks.camera_paths = VideoDevicePaths;
  if (!hooks.is_camera) hooks.is_camera = IsCameraPath;
  Arguments args;
  if (const int code = Parse(argc, argv, hooks, &args)) return code;
  if (args.list_cameras) return ListCamerasCommand(hooks);
  if (args.show || args.init_click) {
    const std::string missing = MissingDisplay();
    if (!missing.empty()) {
      std::fprintf(stderr, "mimic-track: error: %s needs a window, but %s\n",
                   args.init_click ? "--init-click" : "--show", missing.c_str());
      return 1;
    }
  }
  g_stop = false;
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  // The tracker is single-threaded by design (its speed figures are one
  // thread's); keep OpenCV's filters from spreading over other cores.
  cv::setNumThreads(1);

  int frames_done = 0, lost = 0, skipped = 0;
  bool user_quit = false;
  LatestFrameSource* live = nullptr;
  const V4l2Camera* v4l2 = nullptr;
  std::unique_ptr<FrameSource> source;
  bool source_ended = false;  // Next() said kEnd: the camera's fault, if any, is final
  std::string end_reason;
  // Why a camera ended, read once its thread is stopped; kNone unless it ended by itself.
  auto camera_fault = [&] {
    if (live != nullptr) live->Stop();
    return source_ended && v4l2 != nullptr ? v4l2->last_fault() : V4l2Fault::kNone;
  };
  auto exit_code = [](V4l2Fault fault) {
    return fault == V4l2Fault::kTimeout ? kExitCameraStopped : kExitCameraDisconnected;
  };
  try {
    Camera camera = LoadCamera(args.camera);
    InitData init;
    if (!args.init.empty()) init = LoadInit(args.init);
    const Model model = ScaleModel(LoadModel(args.model), init.dimensions);
    source = OpenSource(args, hooks, &camera, &live, &v4l2);
    if (live && !args.quiet)
      std::fprintf(stderr, "mimic-track: %s\n", source->Description().c_str());

    // The first frame: a camera's first frames may be corrupt (MJPEG), so it
    // gets a few tries; a file's first frame must be readable.
    Frame frame;
    std::string why;
    FrameStatus first = source->Next(&frame, &why);
    for (int tries = 1; live && first == FrameStatus::kUnreadable && tries < kFirstFrameTries;
         ++tries) {
      first = source->Next(&frame, &why);
    }
    if (first == FrameStatus::kEnd) {
      source_ended = true;
      if (g_stop) {
        std::fprintf(stderr, "mimic-track: interrupted before the first frame; nothing written\n");
        return kExitInterrupted;
      }
      const V4l2Fault fault = camera_fault();
      if (fault != V4l2Fault::kNone) {
        std::fprintf(stderr, "mimic-track: error: %s\n", why.c_str());
        return exit_code(fault);
      }
      throw Error(args.source + ": holds no frames");
    }
    if (first == FrameStatus::kUnreadable) {
      throw Error(live ? "the first " + std::to_string(kFirstFrameTries) +
                             " frames cannot be read: " + why
                       : "the first frame cannot be read: " + why);
    }
    if (frame.grey.cols != camera.width || frame.grey.rows != camera.height) {
      throw Error(frame.name + ": " + std::to_string(frame.grey.cols) + "x" +
                  std::to_string(frame.grey.rows) + " differs from " + args.camera + ": " +
                  std::to_string(camera.width) + "x" + std::to_string(camera.height));
    }
    if (std::isnan(frame.capture_time)) frame.capture_time = MonotonicNow();

    Tracker tracker(model, camera, args.options);
    // The robot side: loaded before any output is written, so a bad URDF or
    // address costs nothing.
    std::unique_ptr<Robot> robot;
    std::unique_ptr<Teleoperator> teleoperator;
    std::unique_ptr<CommandSender> sender;
    if (!args.robot.empty()) {
      robot = std::make_unique<Robot>(LoadRobot(args.robot, /*load_meshes=*/false));
      teleoperator =
          std::make_unique<Teleoperator>(*robot, ArmOf(*robot, args.robot), tracker.model());
    }
    if (!args.send.empty()) sender = std::make_unique<CommandSender>(args.send);
    if (args.init_click && !ClickJoints(Shown(frame), tracker.model(), camera, &init)) {
      std::fprintf(stderr, "mimic-track: initialisation cancelled; nothing written\n");
      return g_stop ? kExitInterrupted : 1;
    }
    TrackWriter writer(args.output, tracker.model(), camera);
    std::unique_ptr<RobotJointsWriter> robot_writer;
    if (teleoperator) robot_writer = std::make_unique<RobotJointsWriter>(args.output);
    std::unique_ptr<OverlayWriter> overlay;
    if (!args.overlay.empty()) {
      overlay = std::make_unique<OverlayWriter>(args.overlay, frame.grey.size(), source->Fps());
    }
    if (args.show) cv::namedWindow(kWindow, cv::WINDOW_AUTOSIZE | cv::WINDOW_GUI_NORMAL);
    auto emit = [&](FrameEstimate e, const Frame& from) {
      e.capture_time = from.capture_time;
      e.latency_ms = (MonotonicNow() - from.capture_time) * 1e3;
      e.dropped_before = from.dropped_before;
      writer.Write(e);
      if (teleoperator) {
        const Posture& posture = teleoperator->Update(e);
        robot_writer->Write(e.frame, posture);
        if (sender) sender->Send(e.frame, e.timestamp, TrackStatusName(e.status), posture);
      }
      ++frames_done;
      if (e.status == TrackStatus::kLost) ++lost;
      if (e.status == TrackStatus::kSkipped) ++skipped;
      const cv::Mat& image = Shown(from);
      if ((overlay || args.show) && !image.empty()) {
        const cv::Mat drawn =
            DrawOverlay(image, tracker.model(), camera, e.pose,
                        "frame " + std::to_string(e.frame) + " " + TrackStatusName(e.status));
        if (overlay) overlay->Write(drawn);
        if (args.show) {
          cv::imshow(kWindow, drawn);
          const int key = cv::waitKey(1) & 0xff;
          // q, Esc or the window closed: the user is done.
          if (key == 'q' || key == 27 || cv::getWindowProperty(kWindow, cv::WND_PROP_VISIBLE) < 1) {
            user_quit = true;
          }
        }
      }
      return e;
    };
    emit(tracker.Initialise(frame.grey, init, frame.timestamp, frame.index), frame);

    const int total = args.max_frames > 0 && source->FrameCount() > 0
                          ? std::min(args.max_frames, source->FrameCount())
                          : (args.max_frames > 0 ? args.max_frames : source->FrameCount());
    const auto start = std::chrono::steady_clock::now();
    RateMeter rate;
    while (!g_stop && !user_quit && (args.max_frames < 0 || frames_done < args.max_frames)) {
      const FrameStatus status = source->Next(&frame, &why);
      if (status == FrameStatus::kEnd) {
        source_ended = !g_stop;
        end_reason = why;
        break;
      }
      if (std::isnan(frame.capture_time)) frame.capture_time = MonotonicNow();
      FrameEstimate e;
      if (status == FrameStatus::kUnreadable) {
        std::fprintf(stderr, "%smimic-track: skipped: %s\n", args.quiet ? "" : "\n", why.c_str());
        e = emit(tracker.Skip(frame.index, frame.timestamp, why), frame);
      } else {
        e = emit(tracker.Track(frame.grey, frame.index, frame.timestamp), frame);
      }
      if (args.quiet) continue;
      if (live) {
        rate.Tick(MonotonicNow());
        LiveProgress(e, rate.Fps(), live->dropped_total());
      } else {
        const double seconds =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        Progress(frames_done, total, seconds, e);
      }
    }
    if (!args.quiet) std::fprintf(stderr, "\n");
  } catch (const std::exception& e) {
    if (!args.quiet && frames_done > 0) std::fprintf(stderr, "\n");
    std::fprintf(stderr, "mimic-track: error: %s\n", e.what());
    if (live != nullptr) live->Stop();
    return 1;
  }
  const V4l2Fault fault = camera_fault();
  const std::string dropped =
      live ? ", " + std::to_string(live->dropped_total()) + " dropped" : std::string();
  if (!args.quiet || g_stop || fault != V4l2Fault::kNone) {
    std::fprintf(stderr, "mimic-track: %d frames%s -> %s (%d lost, %d skipped%s)\n", frames_done,
                 g_stop ? " before the interruption" : "", args.output.c_str(), lost, skipped,
                 dropped.c_str());
  }
  if (g_stop) return kExitInterrupted;
  if (fault != V4l2Fault::kNone) {
    std::fprintf(stderr, "mimic-track: error: %s\n", end_reason.c_str());
    return exit_code(fault);
  }
  return 0;
}

}  // namespace mimic
