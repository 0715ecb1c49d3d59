// Each command's whole program as a function of its command line: the
// executables in apps/ are one line that calls these; the camera tests call
// them with a fake camera behind the V4L2 seam. Exit codes as each
// command's --help says: 0 done, 1 bad input or output, 2 bad command line,
// 130 interrupted, and for mimic-track 3 and 4 for a camera that stopped or
// was disconnected.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "mimic/io/v4l2_camera.h"

namespace mimic {

// The V4L2 seam: what is a camera, which cameras exist, and the calls that
// reach them.
struct CameraHooks {
  std::shared_ptr<V4l2Device> device;                      // default SystemV4l2Device()
  std::function<std::vector<std::string>()> camera_paths;  // default VideoDevicePaths()
  std::function<bool(const std::string&)> is_camera;       // default IsCameraPath()

  // These hooks with every one not given set to its default.
  CameraHooks WithDefaults() const;
};

int RunTrackCommand(int argc, char** argv, const CameraHooks& hooks = {});
int RunCalibrateCommand(int argc, char** argv, const CameraHooks& hooks = {});
int RunSynthCommand(int argc, char** argv);
// Built with MIMIC_WITH_ROBOT only.
int RunRobotCommand(int argc, char** argv);

}  // namespace mimic
