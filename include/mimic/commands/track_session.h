// One run of the tracker: a source (files or a camera) in; the CSV files,
// an overlay, a window, the robot's joints and its command stream out. The
// session owns what happens around the tracking step (tracker.h): reading
// the first frame (with retries for a camera), the click initialisation,
// the sinks, the progress line, and which exit code a fault earns.
// mimic-track builds its options from the command line and runs one.
#pragma once

#include <atomic>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "mimic/commands/commands.h"
#include "mimic/io/frame_source.h"
#include "mimic/io/live_source.h"
#include "mimic/io/v4l2_camera.h"
#include "mimic/teleop/command_safety.h"
#include "mimic/tracking/tracker.h"

namespace mimic {

struct TrackSessionOptions {
  std::string source;  // a sequence folder, an image folder or pattern, a video, or a camera
  std::string output;  // the folder for joints.csv, motion.csv, poses.csv, stats.csv
  // Paths, already resolved (data_files.h). `init` may be empty with init_click.
  std::string camera, model, init;
  bool init_click = false;  // the first frame's joints clicked in a window
  bool show = false;        // a live window with the model drawn over the image
  std::string overlay;      // a video file or a folder (ending in /) of drawn frames; "" none
  std::string robot;        // a URDF: retarget onto its arm and write robot_joints.csv; "" none
  // Where the robot's commands go (needs robot): udp://HOST:PORT (mimic's JSON
  // lines) or ros2:TOPIC (sensor_msgs/JointState over DDS); any number.
  std::vector<std::string> send;
  CommandSafetyOptions safety;  // speed limits and the lost-track policy of every stream
  int max_frames = -1;          // stop after this many frames; -1 all
  bool quiet = false;           // no progress line
  // A camera: the size (0: the calibration's), rate and silence to give up after.
  bool live = false;
  int width = 0, height = 0;
  double fps = 30, camera_timeout = 2;
  TrackerOptions tracker;
  // The camera's exposure (TrackerOptions::exposure) as given (--exposure);
  // when not, the source's if it states one (FrameSource::Exposure), else
  // tracker.exposure.
  std::optional<double> exposure;

  // False, with the offending option named in *WHY, when they cannot run.
  bool IsValid(std::string* why = nullptr) const;
};

// mimic-track's exit codes.
enum class TrackExit : int {
  kDone = 0,
  kBadInput = 1,
  kCameraStopped = 3,
  kCameraDisconnected = 4,
  kInterrupted = 130,
};

class TrackSession {
 public:
  // STOP is polled between frames (a signal handler sets it); it must
  // outlive the session.
  TrackSession(TrackSessionOptions options, const CameraHooks& hooks,
               const std::atomic<bool>& stop);
  // Tracks until the source ends, max_frames, a stop, the user closing the
  // window, or a fault, then says why on stderr (a one-line error naming the
  // file or field). Output written so far stays complete.
  TrackExit Run();

 private:
  // A camera is read through LatestFrameSource (its own thread; *LIVE and
  // *V4L2 are set), anything else directly. CAMERA is scaled to the size the
  // camera delivers when that differs from the calibration's at the same
  // aspect ratio.
  std::unique_ptr<FrameSource> OpenSource(Camera* camera, LatestFrameSource** live,
                                          const V4l2Camera** v4l2) const;

  TrackSessionOptions options_;
  CameraHooks hooks_;
  const std::atomic<bool>& stop_;
};

}  // namespace mimic
