// mimic-calibrate's whole program, as a function: the executable passes the system's V4L2 calls,
// the camera test a fake camera behind the same seam (as track_app.h does for mimic-track).
#pragma once

#include <functional>
#include <memory>
#include <string>

#include "mimic/v4l2_camera.h"

namespace mimic {

struct CalibrateHooks {
  std::shared_ptr<V4l2Device> device;  // default SystemV4l2Device()
  // Whether SOURCE is a camera. Default: IsCameraPath (v4l2_camera.h).
  std::function<bool(const std::string&)> is_camera;
};

int RunCalibrate(int argc, char** argv, const CalibrateHooks& hooks = {});

}  // namespace mimic
