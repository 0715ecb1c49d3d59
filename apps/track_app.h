// mimic-track's whole program, as a function: the executable passes the
// system's V4L2 calls, the camera tests a fake camera behind the same seam.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "mimic/v4l2_camera.h"

namespace mimic {

struct TrackHooks {
  std::shared_ptr<V4l2Device> device;                      // default SystemV4l2Device()
  std::function<std::vector<std::string>()> camera_paths;  // default VideoDevicePaths()
  // Whether SOURCE is a camera. Default: IsCameraPath (v4l2_camera.h).
  std::function<bool(const std::string&)> is_camera;
};

int RunTrack(int argc, char** argv, const TrackHooks& hooks = {});

}  // namespace mimic
