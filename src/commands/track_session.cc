#include "mimic/commands/track_session.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <deque>
#include <exception>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <utility>

#include "core/text_format.h"
#include "mimic/core/error.h"
#include "mimic/core/timing.h"
#include "mimic/io/frame_source.h"
#include "mimic/io/live_source.h"
#include "mimic/io/writers.h"
#include "mimic/model/model.h"
#include "mimic/tracking/initialize.h"
#include "mimic/ui/click_init.h"
#include "mimic/ui/display.h"
#include "mimic/ui/window.h"
#if MIMIC_WITH_ROBOT
#include "mimic/robot/robot.h"
#include "mimic/teleop/command_safety.h"
#include "mimic/teleop/command_stream.h"
#include "mimic/teleop/ros2.h"
#include "mimic/teleop/teleoperation.h"
#endif

namespace mimic {
namespace {

// A camera's first frames may be corrupt (MJPEG cameras starting up).
constexpr int kFirstFrameTries = 30;

// What a window or overlay shows of a frame: its colour image, or its grey
// one when the camera was asked for grey only.
const cv::Mat& Shown(const Frame& frame) { return frame.color.empty() ? frame.grey : frame.color; }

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

TrackExit ExitFor(V4l2Fault fault) {
  return fault == V4l2Fault::kTimeout ? TrackExit::kCameraStopped : TrackExit::kCameraDisconnected;
}

// Where each frame's estimate goes: the CSV files, the robot's joints and
// command stream, the overlay and the window. Built before the first frame
// is tracked, so that a bad URDF or address costs nothing.
class Sinks {
 public:
  // OVERLAY_ERROR: where a failed write leaves the overlay video's own error.
  Sinks(const TrackSessionOptions& options, const Model& model, const Camera& camera,
        cv::Size frame_size, double fps, std::string* overlay_error)
      : model_(model),
        camera_(camera),
        overlay_error_(overlay_error),
        writer_(options.output, model, camera) {
#if MIMIC_WITH_ROBOT
    if (!options.robot.empty()) {
      robot_ = std::make_unique<Robot>(LoadRobot(options.robot, /*load_meshes=*/false));
      const RobotArm arm = ArmOf(*robot_, options.robot);
      teleoperator_ = std::make_unique<Teleoperator>(*robot_, arm, model);
      safety_ =
          std::make_unique<CommandSafety>(JointVelocityLimits(*robot_, arm.joints), options.safety);
      robot_writer_ = std::make_unique<RobotJointsWriter>(options.output);
    }
    for (const std::string& url : options.send) {
      if (IsRos2Url(url)) {
        ros2_.push_back(std::make_unique<Ros2JointStatePublisher>(url));
      } else {
        udp_.push_back(std::make_unique<CommandSender>(url));
      }
    }
#endif
    if (!options.overlay.empty()) {
      overlay_ = std::make_unique<OverlayWriter>(options.overlay, frame_size, fps);
    }
    if (options.show) window_ = std::make_unique<Window>("mimic");
  }

  // A warning per command stream some of whose commands could not be sent
  // (nobody listening, a receiver gone): tracking goes on regardless.
  void ReportFailedSends() const {
#if MIMIC_WITH_ROBOT
    auto report = [](int failed, int sent, const std::string& url) {
      if (failed > 0) {
        std::fprintf(stderr, "mimic-track: warning: %d of %d commands could not be sent to %s\n",
                     failed, sent, url.c_str());
      }
    };
    for (const auto& sender : udp_) report(sender->send_errors(), sender->sent(), sender->url());
    for (const auto& publisher : ros2_) {
      report(publisher->send_errors(), publisher->sent(), publisher->url());
    }
#endif
  }

  // Ends the overlay video, checking that it holds every frame (a full disk);
  // throws mimic::Error naming it otherwise.
  void Close() {
    if (overlay_) overlay_->Close();
  }

  // Writes E, tracked on FROM, everywhere; false when the user closed the window.
  bool Write(const FrameEstimate& e, const Frame& from) {
    try {
      return WriteAll(e, from);
    } catch (const Error&) {
      // A file that could not be written ends the run: the overlay video, which
      // says nothing of its own failed writes, is checked too (for its own line).
      if (overlay_) *overlay_error_ = overlay_->Finish();
      throw;
    }
  }

 private:
  bool WriteAll(const FrameEstimate& e, const Frame& from) {
    writer_.Write(e);
#if MIMIC_WITH_ROBOT
    if (teleoperator_) {
      const Posture& target = teleoperator_->Update(e);
      CommandFrame frame;
      frame.sequence = static_cast<uint64_t>(e.frame);
      frame.capture_time = e.timestamp;
      frame.stamp = from.capture_time + (WallClockNow() - MonotonicNow());  // on the system clock
      frame.status = TrackStatusName(e.status);
      frame.reason = e.message;
      const std::optional<RobotCommand> command = safety_->Next(frame, target);
      robot_writer_->Write(e.frame, safety_->commanded());
      if (command) {
        for (auto& sender : udp_) sender->Send(*command);
        for (auto& publisher : ros2_) publisher->Send(*command);
      }
    }
#endif
    const cv::Mat& image = Shown(from);
    if ((!overlay_ && !window_) || image.empty()) return true;
    const cv::Mat drawn =
        DrawOverlay(image, model_, camera_, e.pose,
                    "frame " + std::to_string(e.frame) + " " + TrackStatusName(e.status));
    if (overlay_) overlay_->Write(drawn);
    return !window_ || !window_->ShowAndPoll(drawn);
  }

  const Model& model_;
  const Camera& camera_;
  std::string* overlay_error_;
  TrackWriter writer_;
#if MIMIC_WITH_ROBOT
  std::unique_ptr<Robot> robot_;
  std::unique_ptr<Teleoperator> teleoperator_;
  std::unique_ptr<CommandSafety> safety_;
  std::unique_ptr<RobotJointsWriter> robot_writer_;
  std::vector<std::unique_ptr<CommandSender>> udp_;
  std::vector<std::unique_ptr<Ros2JointStatePublisher>> ros2_;
#endif
  std::unique_ptr<OverlayWriter> overlay_;
  std::unique_ptr<Window> window_;
};

}  // namespace

bool TrackSessionOptions::IsValid(std::string* why) const {
  std::string problem;
  if (source.empty()) {
    problem = "source is empty";
  } else if (output.empty()) {
    problem = "output is empty";
  } else if (camera.empty() || model.empty()) {
    problem = "camera and model are needed";
  } else if (init.empty() && !init_click) {
    problem = "init is needed without init_click";
  } else if (!send.empty() && robot.empty()) {
    problem = "send needs robot";
#if MIMIC_WITH_ROBOT
  } else if (!robot.empty() && !safety.IsValid(&problem)) {
    problem = "safety: " + problem;
#endif
  } else if (max_frames == 0 || max_frames < -1) {
    problem = "max_frames must be positive or -1, got " + std::to_string(max_frames);
  } else if (live && (width < 0 || height < 0 || !(fps > 0) || !(camera_timeout > 0))) {
    problem = "the camera's width, height, fps and camera_timeout must be positive";
  } else if (!tracker.IsValid(&problem)) {
    problem = "tracker: " + problem;
  } else if (exposure && !(*exposure >= 0 && *exposure <= 1)) {
    problem = "exposure must be in [0, 1] of the frame interval, got " + FormatNumber(*exposure);
  }
#if !MIMIC_WITH_ROBOT
  if (problem.empty() && !robot.empty())
    problem = "robot: mimic was built without MIMIC_WITH_ROBOT";
#endif
  if (why) *why = problem;
  return problem.empty();
}

TrackSession::TrackSession(TrackSessionOptions options, const CameraHooks& hooks,
                           const std::atomic<bool>& stop)
    : options_(std::move(options)), hooks_(hooks.WithDefaults()), stop_(stop) {}

std::unique_ptr<FrameSource> TrackSession::OpenSource(Camera* camera, LatestFrameSource** live,
                                                      const V4l2Camera** v4l2) const {
  const TrackSessionOptions& args = options_;
  if (!args.live) return OpenFrameSource(args.source);
  V4l2Options options;
  options.width = args.width > 0 ? args.width : camera->width;
  options.height = args.height > 0 ? args.height : camera->height;
  options.fps = args.fps;
  options.timeout_ms = static_cast<int>(std::lround(args.camera_timeout * 1000));
  options.color = !args.overlay.empty() || args.show || args.init_click;
  auto device = std::make_unique<V4l2Camera>(args.source, options, hooks_.device);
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
  auto latest = std::make_unique<LatestFrameSource>(std::move(device), &stop_);
  *live = latest.get();
  return latest;
}

TrackExit TrackSession::Run() {
  const TrackSessionOptions& args = options_;
  std::string invalid;
  if (!args.IsValid(&invalid)) {
    std::fprintf(stderr, "mimic-track: error: %s\n", invalid.c_str());
    return TrackExit::kBadInput;
  }
  if (args.show || args.init_click) {
    const std::string missing = MissingDisplay();
    if (!missing.empty()) {
      std::fprintf(stderr, "mimic-track: error: %s needs a window, but %s\n",
                   args.init_click ? "--init-click" : "--show", missing.c_str());
      return TrackExit::kBadInput;
    }
  }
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
  std::string overlay_error;  // the overlay video's, when another file's write ended the run
  // Why a camera ended, read once its thread is stopped; kNone unless it ended by itself.
  auto camera_fault = [&] {
    if (live != nullptr) live->Stop();
    return source_ended && v4l2 != nullptr ? v4l2->last_fault() : V4l2Fault::kNone;
  };
  try {
    Camera camera = LoadCamera(args.camera);
    InitData init;
    if (!args.init.empty()) init = LoadInit(args.init);
    const Model model = ScaleModel(LoadModel(args.model), init.dimensions);
    source = OpenSource(&camera, &live, &v4l2);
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
      if (stop_) {
        std::fprintf(stderr, "mimic-track: interrupted before the first frame; nothing written\n");
        return TrackExit::kInterrupted;
      }
      const V4l2Fault fault = camera_fault();
      if (fault != V4l2Fault::kNone) {
        std::fprintf(stderr, "mimic-track: error: %s\n", why.c_str());
        return ExitFor(fault);
      }
      throw Error(args.source + ": holds no frames");
    }
    if (first == FrameStatus::kUnreadable) {
      throw Error(live ? "the first " + std::to_string(kFirstFrameTries) +
                             " frames cannot be read: " + why
                       : "the first frame cannot be read: " + why);
    }
    // "000005.png: 320x240 differs from camera.yaml: 640x480"; "" when it does not.
    auto wrong_size = [&](const Frame& f) {
      if (f.grey.cols == camera.width && f.grey.rows == camera.height) return std::string();
      return f.name + ": " + std::to_string(f.grey.cols) + "x" + std::to_string(f.grey.rows) +
             " differs from " + args.camera + ": " + std::to_string(camera.width) + "x" +
             std::to_string(camera.height);
    };
    if (const std::string wrong = wrong_size(frame); !wrong.empty()) throw Error(wrong);
    if (std::isnan(frame.capture_time)) frame.capture_time = MonotonicNow();

    TrackerOptions options = args.tracker;
    if (args.exposure) {
      options.exposure = *args.exposure;
    } else if (std::isfinite(source->Exposure())) {
      options.exposure = source->Exposure();
    }
    Tracker tracker(model, camera, options);
    if (args.init_click && !ClickJoints(Shown(frame), tracker.model(), camera, &init, stop_)) {
      std::fprintf(stderr, "mimic-track: initialisation cancelled; nothing written\n");
      return stop_ ? TrackExit::kInterrupted : TrackExit::kBadInput;
    }
    Sinks sinks(args, tracker.model(), camera, frame.grey.size(), source->Fps(), &overlay_error);
    auto emit = [&](FrameEstimate e, const Frame& from) {
      e.capture_time = from.capture_time;
      e.latency_ms = (MonotonicNow() - from.capture_time) * 1e3;
      e.dropped_before = from.dropped_before;
      user_quit = !sinks.Write(e, from) || user_quit;
      ++frames_done;
      if (e.status == TrackStatus::kLost) ++lost;
      if (e.status == TrackStatus::kSkipped) ++skipped;
      return e;
    };
    emit(tracker.Initialise(frame.grey, init, frame.timestamp, frame.index), frame);

    const int total = args.max_frames > 0 && source->FrameCount() > 0
                          ? std::min(args.max_frames, source->FrameCount())
                          : (args.max_frames > 0 ? args.max_frames : source->FrameCount());
    const auto start = std::chrono::steady_clock::now();
    RateMeter rate;
    while (!stop_ && !user_quit && (args.max_frames < 0 || frames_done < args.max_frames)) {
      const FrameStatus status = source->Next(&frame, &why);
      if (status == FrameStatus::kEnd) {
        source_ended = !stop_;
        end_reason = why;
        break;
      }
      // Files have no capture time: the frame is captured when it is read. (The
      // frame is reused, so a file's would otherwise stay the first frame's.)
      if (!live || std::isnan(frame.capture_time)) frame.capture_time = MonotonicNow();
      FrameEstimate e;
      // A later frame of another size (an image folder's frames not all one size) is
      // skipped as an unreadable one is, and said so: the first frame's size is the camera's.
      if (status == FrameStatus::kOk) why = wrong_size(frame);
      if (status == FrameStatus::kUnreadable || !why.empty()) {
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
    sinks.ReportFailedSends();
    sinks.Close();
  } catch (const std::exception& e) {
    if (!args.quiet && frames_done > 0) std::fprintf(stderr, "\n");
    std::fprintf(stderr, "mimic-track: error: %s\n", e.what());
    if (!overlay_error.empty())
      std::fprintf(stderr, "mimic-track: error: %s\n", overlay_error.c_str());
    if (live != nullptr) live->Stop();
    return TrackExit::kBadInput;
  }
  const V4l2Fault fault = camera_fault();
  const std::string dropped =
      live ? ", " + std::to_string(live->dropped_total()) + " dropped" : std::string();
  if (!args.quiet || stop_ || fault != V4l2Fault::kNone) {
    std::fprintf(stderr, "mimic-track: %d frames%s -> %s (%d lost, %d skipped%s)\n", frames_done,
                 stop_ ? " before the interruption" : "", args.output.c_str(), lost, skipped,
                 dropped.c_str());
  }
  if (stop_) return TrackExit::kInterrupted;
  if (fault != V4l2Fault::kNone) {
    std::fprintf(stderr, "mimic-track: error: %s\n", end_reason.c_str());
    return ExitFor(fault);
  }
  return TrackExit::kDone;
}

}  // namespace mimic
