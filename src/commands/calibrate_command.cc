// mimic-calibrate SOURCE -o FILE --board CxR --square M: a camera calibration from views of a
// printed chessboard, in image files, a video or live from a V4L2 camera, written as the camera
// file mimic-track reads (--camera). The work is the library's (calibration.h); this parses the
// command line, prints, shows the preview window and chooses the exit code.
#include <algorithm>
#include <atomic>
#include <cctype>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/highgui.hpp>
#include <string>
#include <vector>

#include "commands/command_line.h"
#include "mimic/calibration/calibration.h"
#include "mimic/commands/commands.h"
#include "mimic/core/data_files.h"
#include "mimic/core/error.h"
#include "mimic/io/frame_source.h"
#include "mimic/io/live_source.h"
#include "mimic/ui/display.h"
#include "mimic/ui/window.h"

namespace mimic {
namespace {

constexpr char kUsage[] =
    "usage: mimic-calibrate SOURCE -o FILE --board CxR --square M [options]\n";
constexpr char kDescription[] =
    "  Calibrates a camera from views of a printed chessboard and writes the camera file\n"
    "  mimic-track reads (--camera). SOURCE: an image folder, a pattern like img/%02d.png, a\n"
    "  video file, or a V4L2 camera (a character device such as /dev/video0). Every image that\n"
    "  shows the whole board is a view; from a camera or a video, a view is taken when the board\n"
    "  is held still somewhere new, or with space in the --show window.\n";
constexpr char kExitStatus[] =
    "Exit status: 0 written, 1 bad input or refused (nothing written), 2 bad command line,\n"
    "130 interrupted (Ctrl-C, SIGTERM) before images or a video were calibrated (nothing\n"
    "written; from a camera, Ctrl-C ends the capture and the views taken are calibrated).";

constexpr char kWindow[] = "mimic-calibrate";
constexpr int kFileShowMs = 300;  // --show on image files: how long each one stays

CLI::Validator BoardSize() {
  return CLI::Validator(
      [](std::string& text) {
        int columns = 0, rows = 0;
        if (ParseBoardSize(text, &columns, &rows)) return std::string();
        return "needs the inner corners as COLUMNSxROWS, each >= 2 (e.g. 9x6), not '" + text + "'";
      },
      "");
}

// A file that is not an image: OpenFrameSource reads it as a video.
bool IsVideoFile(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) return false;
  std::string extension = std::filesystem::path(path).extension().string();
  for (char& c : extension) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  for (const char* image : {".png", ".jpg", ".jpeg", ".bmp", ".pgm", ".ppm", ".tif", ".tiff"}) {
    if (extension == image) return false;
  }
  return true;
}

struct Arguments {
  std::string source, output;
  Chessboard board;
  int min_views = 5;
  double max_rms = 1.0;
  bool show = false, quiet = false;
  int views = 15;
  double fps = 30, camera_timeout = 2;
  int width = 640, height = 480;
  bool live = false;   // SOURCE is a camera
  bool video = false;  // SOURCE is a video file: its views are chosen, as a camera's
};

// True when parsed, else false with *EXIT_CODE after printing why (or the help).
bool Parse(int argc, char** argv, const CameraHooks& hooks, Arguments* a, int* exit_code) {
  commands::CommandLine line("mimic-calibrate", kUsage, kDescription, kExitStatus);
  CLI::App& app = line.app();
  std::string board, size;
  app.add_option("SOURCE", a->source, "images, a video or a camera (above)")
      ->required()
      ->type_name("");
  app.add_option("-o,--output", a->output, "the camera file to write (YAML)")
      ->required()
      ->type_name("FILE");
  app.add_option("--board", board, "the board's inner corners, COLUMNSxROWS (e.g. 9x6)")
      ->required()
      ->type_name("CxR")
      ->check(BoardSize());
  app.add_option("--square", a->board.square_size, "the side of a square, metres (e.g. 0.025)")
      ->required()
      ->type_name("M")
      ->check(commands::NumberIn(0, 1000, true));
  app.add_option("--min-views", a->min_views, "refuse with fewer views (default 5, at least 3)")
      ->type_name("N")
      ->check(commands::IntegerAtLeast(3));
  app.add_option("--max-rms", a->max_rms,
                 "refuse above this RMS reprojection error, px (default 1)")
      ->type_name("PX")
      ->check(commands::NumberIn(0, 1e6, true));
  app.add_flag("--show", a->show,
               "a preview window (needs a display): q or Esc finishes, space takes a view");
  app.add_option("--views", a->views, "camera, video: stop after N views (default 15)")
      ->type_name("N")
      ->check(commands::IntegerAtLeast(1));
  app.add_option("--fps", a->fps, "camera: the frame rate to ask for (default 30)")
      ->type_name("F")
      ->check(commands::NumberIn(0, 1000, true));
  app.add_option("--size", size, "camera: the frame size to ask for (default 640x480)")
      ->type_name("WxH")
      ->check(commands::FrameSize(16, 16384));
  app.add_option("--camera-timeout", a->camera_timeout,
                 "camera: end the capture after S seconds without a frame (default 2)")
      ->type_name("S")
      ->check(commands::NumberIn(0, 3600, true));
  app.add_flag("-q,--quiet", a->quiet, "print only errors");
  if (!line.Parse(argc, argv, exit_code)) return false;
  const auto usage_error = [&](const std::string& message) {
    *exit_code = line.UsageError(message);
    return false;
  };
  ParseBoardSize(board, &a->board.columns, &a->board.rows);  // checked by BoardSize()
  if (!size.empty()) commands::ParseFrameSize(size, 16, 16384, &a->width, &a->height);
  a->live = hooks.is_camera(a->source);
  a->video = !a->live && IsVideoFile(a->source);
  if (!a->live && app.count("--fps") + app.count("--size") + app.count("--camera-timeout") > 0) {
    return usage_error("--fps, --size and --camera-timeout are for cameras; " + a->source +
                       " is not one");
  }
  if (!a->live && !a->video && app.count("--views") > 0) {
    return usage_error("--views is for cameras and videos; every image of " + a->source +
                       " that shows the board is a view");
  }
  if ((a->live || a->video) && a->views < a->min_views) {
    return usage_error("--views " + std::to_string(a->views) + " is below --min-views " +
                       std::to_string(a->min_views) + ": the calibration would be refused");
  }
  return true;
}

// Refuses before any work an output that cannot be written: its folder missing, or a folder.
void CheckOutput(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::is_directory(path, ec)) throw Error(path + ": is a folder; -o needs a file name");
  const fs::path folder = fs::path(path).parent_path();
  if (!folder.empty() && !fs::is_directory(folder, ec)) {
    throw Error(path + ": no such folder " + folder.string());
  }
}

// A camera is read through LatestFrameSource (its own thread; *LIVE is set), anything else
// directly.
std::unique_ptr<FrameSource> OpenSource(const Arguments& args, const CameraHooks& hooks,
                                        LatestFrameSource** live) {
  if (!args.live) return OpenFrameSource(args.source);
  V4l2Options options;
  options.width = args.width;
  options.height = args.height;
  options.fps = args.fps;
  options.timeout_ms = static_cast<int>(std::lround(args.camera_timeout * 1000));
  options.color = args.show;
  auto camera = std::make_unique<V4l2Camera>(args.source, options, hooks.device);
  if (!args.quiet) std::fprintf(stderr, "mimic-calibrate: %s\n", camera->Description().c_str());
  auto latest = std::make_unique<LatestFrameSource>(std::move(camera), &commands::StopRequested());
  *live = latest.get();
  return latest;
}

void PrintCalibration(const CalibrationResult& result, const Chessboard& board, double seconds) {
  const Camera& c = result.camera;
  std::printf("calibrated from %zu views of %dx%d in %.1f s (%dx%d board, %g m squares)\n",
              result.views.size(), c.width, c.height, seconds, board.columns, board.rows,
              board.square_size);
  std::printf("RMS reprojection error: %.4f px\n", result.rms);
  std::printf("per-view errors (px):\n");
  int width = 0;
  for (const std::string& name : result.views) {
    width = std::max(width, static_cast<int>(name.size()));
  }
  for (size_t i = 0; i < result.views.size(); ++i) {
    std::printf("  %-*s %8.4f\n", width, result.views[i].c_str(), result.view_rms[i]);
  }
  std::printf("fx %.3f  fy %.3f  cx %.3f  cy %.3f (px)\n", c.fx, c.fy, c.cx, c.cy);
  std::printf("distortion k1 k2 p1 p2 k3: %.6g %.6g %.6g %.6g %.6g\n", c.distortion[0],
              c.distortion[1], c.distortion[2], c.distortion[3], c.distortion[4]);
}

}  // namespace

int RunCalibrateCommand(int argc, char** argv, const CameraHooks& given_hooks) {
  const CameraHooks hooks = given_hooks.WithDefaults();
  Arguments args;
  int exit_code = 0;
  if (!Parse(argc, argv, hooks, &args, &exit_code)) return exit_code;
  if (args.show) {
    const std::string missing = MissingDisplay();
    if (!missing.empty()) {
      std::fprintf(stderr, "mimic-calibrate: error: --show needs a window, but %s\n",
                   missing.c_str());
      return 1;
    }
  }
  commands::CatchStopSignals();
  const std::atomic<bool>& stop = commands::StopRequested();
  const auto start = std::chrono::steady_clock::now();
  const bool choose = args.live || args.video;

  LatestFrameSource* live = nullptr;
  std::unique_ptr<FrameSource> source;
  try {
    CheckOutput(args.output);
    source = OpenSource(args, hooks, &live);
    if (args.live && !args.quiet) {
      std::printf("taking %d views: hold the board still in a new place for each (%s)\n",
                  args.views, args.show ? "space takes one, q ends" : "Ctrl-C ends");
      std::fflush(stdout);
    } else if (args.video && !args.quiet) {
      std::printf("choosing up to %d views: frames with the board held still somewhere new\n",
                  args.views);
    }

    CaptureOptions options;
    options.choose = choose;
    options.fast = args.live;
    options.max_views = args.views;
    double taken_at = -1e9;  // when the last view was taken, for the preview's note
    std::unique_ptr<Window> window;
    if (args.show) window = std::make_unique<Window>(kWindow);
    CaptureHooks capture;
    capture.stop = &commands::StopRequested();
    capture.on_frame = [&](const Frame& frame, const std::vector<cv::Point2f>& corners,
                           const std::vector<CalibrationView>& views) -> int {
      if (!choose && !args.quiet) {
        std::printf("%s: %s\n", frame.name.c_str(), corners.empty() ? "no board" : "board found");
        std::fflush(stdout);
      }
      if (!args.show) return -1;
      std::string text;
      if (choose) {
        const char* state = "hold still somewhere new, or space";
        if (corners.empty()) state = "no board in sight";
        if (MonotonicNow() - taken_at < 1) state = "taken";
        text = std::to_string(views.size()) + " of " + std::to_string(args.views) +
               " views: " + state + "  (q: finish)";
      } else {
        text = frame.name + (corners.empty() ? ": no board" : ": board found") + "  (q: finish)";
      }
      const cv::Mat& image = frame.color.empty() ? frame.grey : frame.color;
      window->Show(DrawCalibrationPreview(image, args.board, corners, views, text));
      const int key = window->WaitKey(choose ? 1 : kFileShowMs);
      return key == Window::kClosed ? 'q' : key;  // closing the window is finishing, as q
    };
    capture.on_view = [&](const std::vector<CalibrationView>& views, bool automatic) {
      taken_at = MonotonicNow();
      if (!choose || args.quiet) return;
      std::printf("view %zu of %d: %s%s\n", views.size(), args.views, views.back().name.c_str(),
                  automatic ? "" : " (space)");
      std::fflush(stdout);
    };
    capture.on_unreadable = [&](const Frame& /*frame*/, const std::string& why) {
      if (args.live) return;  // a corrupt MJPEG frame: the next one comes soon
      std::fprintf(stderr, "mimic-calibrate: skipped: %s\n", why.c_str());
    };
    const CaptureResult captured = CaptureViews(*source, args.board, options, capture);
    if (live != nullptr) live->Stop();
    window.reset();
    if (captured.end == CaptureEnd::kStopped && !args.live) {
      std::fprintf(stderr, "mimic-calibrate: interrupted; nothing written\n");
      return commands::kExitInterrupted;
    }
    if (args.live && captured.end == CaptureEnd::kSourceEnded && !captured.source_error.empty()) {
      std::fprintf(stderr, "mimic-calibrate: %s; calibrating the %zu views taken\n",
                   captured.source_error.c_str(), captured.views.size());
    }
    if (args.live && captured.end == CaptureEnd::kStopped && !args.quiet) {
      std::fprintf(stderr, "mimic-calibrate: interrupted; calibrating the %zu views taken\n",
                   captured.views.size());
    }

    // Refusals name the source; they write nothing.
    auto refused = [&args](const Error& e) {
      return Error(args.source + ": " + e.what() + "; nothing written");
    };
    CalibrationResult result;
    try {
      result = Calibrate(captured.views, args.board, args.min_views);
    } catch (const Error& e) {
      throw refused(e);
    }
    if (stop && !args.live) {
      std::fprintf(stderr, "mimic-calibrate: interrupted; nothing written\n");
      return commands::kExitInterrupted;
    }
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (!args.quiet) PrintCalibration(result, args.board, seconds);
    std::fflush(stdout);
    try {
      CheckReprojectionError(result, args.max_rms);
    } catch (const Error& e) {
      throw refused(e);
    }
    SaveCalibration(result, args.board, args.output);
    if (!args.quiet) std::printf("wrote %s\n", args.output.c_str());
  } catch (const std::exception& e) {
    std::fflush(stdout);
    std::fprintf(stderr, "mimic-calibrate: error: %s\n", e.what());
    if (live != nullptr) live->Stop();
    return 1;
  }
  return 0;
}

}  // namespace mimic
