// mimic-calibrate with a fake camera behind the V4L2 seam, for tests/e2e/test_calibrate_cli.py: no
// camera exists on the test machines.
//
//   fake_camera_calibrate [--frames DIR] [--hold N] [--fps F] [--stop-after N] -- ARGS
//
// ARGS are mimic-calibrate's.
//
// The fake plays the images of DIR (grey, in name order; a blank 640x480 frame without DIR), each
// held for N frames (a board held still), on the real clock at --fps, then goes quiet after
// --stop-after frames. Its path is /dev/video0.
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "fake_v4l2_device.h"
#include "mimic/commands/commands.h"
#include "mimic/core/error.h"
#include "mimic/io/frame_source.h"

namespace {

int Usage(const std::string& why) {
  std::fprintf(stderr,
               "fake_camera_calibrate: %s\nusage: fake_camera_calibrate [--frames DIR] [--hold N] "
               "[--fps F] [--stop-after N] -- MIMIC-CALIBRATE ARGS\n",
               why.c_str());
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  mimic::testing::FakeCameraConfig config;
  config.real_time = true;
  config.width = 640;
  config.height = 480;
  std::string frames;
  int hold = 1;
  int i = 1;
  for (; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--") {
      ++i;
      break;
    }
    if (i + 1 >= argc) return Usage(arg + " needs a value");
    const std::string value = argv[++i];
    if (arg == "--frames") {
      frames = value;
    } else if (arg == "--hold") {
      hold = std::atoi(value.c_str());
    } else if (arg == "--fps") {
      config.fps = std::atof(value.c_str());
    } else if (arg == "--stop-after") {
      config.stop_after = std::atoi(value.c_str());
    } else {
      return Usage("unknown option " + arg);
    }
  }
  if (!(config.fps > 0)) return Usage("--fps must be > 0");
  if (hold < 1) return Usage("--hold must be >= 1");
  std::vector<cv::Mat> images;
  if (!frames.empty()) {
    try {
      auto source = mimic::OpenFrameSource(frames);
      mimic::Frame frame;
      while (source->Next(&frame) == mimic::FrameStatus::kOk) images.push_back(frame.grey);
    } catch (const mimic::Error& e) {
      std::fprintf(stderr, "fake_camera_calibrate: %s\n", e.what());
      return 2;
    }
    if (images.empty()) return Usage(frames + ": no frames");
    config.width = images[0].cols;
    config.height = images[0].rows;
  } else {
    images.push_back(cv::Mat(config.height, config.width, CV_8UC1, cv::Scalar(128)));
  }
  for (const cv::Mat& image : images) config.frames.insert(config.frames.end(), hold, image);

  mimic::CameraHooks hooks;
  hooks.device = std::make_shared<mimic::testing::FakeV4l2Device>(config);
  const std::string path = config.path;
  hooks.is_camera = [path](const std::string& source) {
    return source == path || source.rfind("/dev/video", 0) == 0;
  };
  std::vector<char*> calibrate_argv = {argv[0]};
  for (; i < argc; ++i) calibrate_argv.push_back(argv[i]);
  return mimic::RunCalibrateCommand(static_cast<int>(calibrate_argv.size()), calibrate_argv.data(),
                                    hooks);
}
