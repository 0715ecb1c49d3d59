// mimic-calibrate SOURCE -o FILE --board CxR --square M: a camera calibration from views of a
// printed chessboard, in image files, a video or live from a V4L2 camera, written as the camera
// file mimic-track reads (--camera). The work is the library's (calibration.h); this parses the
// command line, prints, shows the preview window and chooses the exit code.
#include "calibrate_app.h"

#include <CLI/CLI.hpp>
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

#include "mimic/calibration.h"
#include "mimic/data_files.h"
#include "mimic/display.h"
#include "mimic/error.h"
#include "mimic/frame_source.h"
#include "mimic/live_source.h"

namespace mimic {
namespace {

constexpr char kUsageLine[] =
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

constexpr int kParsed = -1;
constexpr int kExitInterrupted = 130;
constexpr char kWindow[] = "mimic-calibrate";
constexpr int kFileShowMs = 300;  // --show on image files: how long each one stays

std::atomic<bool> g_stop{false};
// The first signal asks for a clean stop; a second one ends the process at once.
extern "C" void OnSignal(int signal_number) {
  g_stop = true;
  std::signal(signal_number, SIG_DFL);
}

// --help: the usage line and what the command does first, then CLI11's option table.
class HelpFormatter : public CLI::Formatter {
 public:
  std::string make_description(const CLI::App*) const override { return ""; }
  std::string make_usage(const CLI::App*, std::string) const override {
    return std::string(kUsageLine) + kDescription;
  }
};

int UsageError(const std::string& message) {
  std::fprintf(stderr, "mimic-calibrate: %s\n%s(--help lists the options)\n", message.c_str(),
               kUsageLine);
  return 2;
}

// A finite number in (0, MAX], the whole text.
CLI::Validator PositiveNumber(double max) {
  return CLI::Validator(
      [max](std::string& text) {
        char* end = nullptr;
        const double value = std::strtod(text.c_str(), &end);
        if (end == text.c_str() || *end != '\0' || !std::isfinite(value) || value <= 0 ||
            value > max) {
          char range[64];
          std::snprintf(range, sizeof(range), "a number in (0, %g]", max);
          return "needs " + std::string(range) + ", not '" + text + "'";
        }
        return std::string();
      },
      "");
}

// An integer >= MIN; CLI11 itself refuses what is not an integer.
CLI::Validator AtLeast(int min) {
  return CLI::Validator(
      [min](std::string& text) {
        if (std::atoll(text.c_str()) >= min) return std::string();
        return "needs an integer >= " + std::to_string(min) + ", not '" + text + "'";
      },
      "");
}

CLI::Validator BoardSize() {
  return CLI::Validator(
      [](std::string& text) {
        int columns = 0, rows = 0;
        if (ParseBoardSize(text, &columns, &rows)) return std::string();
        return "needs the inner corners as COLUMNSxROWS, each >= 2 (e.g. 9x6), not '" + text + "'";
      },
      "");
}

// WIDTHxHEIGHT, digits only, each in [16, 16384].
bool ParseFrameSize(const std::string& text, int* width, int* height) {
  const size_t x = text.find('x');
  if (x == std::string::npos || x == 0 || x + 1 == text.size() || text.size() > 11) return false;
  int values[2] = {0, 0};
  const std::string parts[2] = {text.substr(0, x), text.substr(x + 1)};
  for (int i = 0; i < 2; ++i) {
    if (parts[i].size() > 5) return false;
    for (const char c : parts[i]) {
      if (c < '0' || c > '9') return false;
      values[i] = values[i] * 10 + (c - '0');
    }
    if (values[i] < 16 || values[i] > 16384) return false;
  }
  *width = values[0];
  *height = values[1];
  return true;
}

CLI::Validator FrameSize() {
  return CLI::Validator(
      [](std::string& text) {
        int width = 0, height = 0;
        if (ParseFrameSize(text, &width, &height)) return std::string();
        return "needs WIDTHxHEIGHT, e.g. 640x480, not '" + text + "'";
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

// kParsed when parsed, else the exit code after printing why (or the help).
int Parse(int argc, char** argv, const CalibrateHooks& hooks, Arguments* a) {
  CLI::App app("", "mimic-calibrate");
  app.formatter(std::make_shared<HelpFormatter>());
  app.footer(kExitStatus);
  app.set_version_flag("--version", VersionLine());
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
      ->check(PositiveNumber(1000));
  app.add_option("--min-views", a->min_views, "refuse with fewer views (default 5, at least 3)")
      ->type_name("N")
      ->check(AtLeast(3));
  app.add_option("--max-rms", a->max_rms,
                 "refuse above this RMS reprojection error, px (default 1)")
      ->type_name("PX")
      ->check(PositiveNumber(1e6));
  app.add_flag("--show", a->show,
               "a preview window (needs a display): q or Esc finishes, space takes a view");
  app.add_option("--views", a->views, "camera, video: stop after N views (default 15)")
      ->type_name("N")
      ->check(AtLeast(1));
  app.add_option("--fps", a->fps, "camera: the frame rate to ask for (default 30)")
      ->type_name("F")
      ->check(PositiveNumber(1000));
  app.add_option("--size", size, "camera: the frame size to ask for (default 640x480)")
      ->type_name("WxH")
      ->check(FrameSize());
  app.add_option("--camera-timeout", a->camera_timeout,
                 "camera: end the capture after S seconds without a frame (default 2)")
      ->type_name("S")
      ->check(PositiveNumber(3600));
  app.add_flag("-q,--quiet", a->quiet, "print only errors");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help, --version: printed, exit 0
    return UsageError(e.what());
  }
  ParseBoardSize(board, &a->board.columns, &a->board.rows);  // checked by BoardSize()
  if (!size.empty()) ParseFrameSize(size, &a->width, &a->height);
  a->live = hooks.is_camera(a->source);
  a->video = !a->live && IsVideoFile(a->source);
  if (!a->live && app.count("--fps") + app.count("--size") + app.count("--camera-timeout") > 0) {
    return UsageError("--fps, --size and --camera-timeout are for cameras; " + a->source +
                      " is not one");
  }
  if (!a->live && !a->video && app.count("--views") > 0) {
    return UsageError("--views is for cameras and videos; every image of " + a->source +
                      " that shows the board is a view");
  }
  if ((a->live || a->video) && a->views < a->min_views) {
    return UsageError("--views " + std::to_string(a->views) + " is below --min-views " +
                      std::to_string(a->min_views) + ": the calibration would be refused");
  }
  return kParsed;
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
std::unique_ptr<FrameSource> OpenSource(const Arguments& args, const CalibrateHooks& hooks,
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
  auto latest = std::make_unique<LatestFrameSource>(std::move(camera), &g_stop);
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

int RunCalibrate(int argc, char** argv, const CalibrateHooks& given_hooks) {
  CalibrateHooks hooks = given_hooks;
  if (!hooks.device) hooks.device = SystemV4l2Device();
  if (!hooks.is_camera) hooks.is_camera = IsCameraPath;
  Arguments args;
  const int parsed = Parse(argc, argv, hooks, &args);
  if (parsed != kParsed) return parsed;
  if (args.show) {
    const std::string missing = MissingDisplay();
    if (!missing.empty()) {
      std::fprintf(stderr, "mimic-calibrate: error: --show needs a window, but %s\n",
                   missing.c_str());
      return 1;
    }
  }
  g_stop = false;
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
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
    CaptureHooks capture;
    capture.stop = &g_stop;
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
      cv::imshow(kWindow, DrawCalibrationPreview(image, args.board, corners, views, text));
      const int key = cv::waitKey(choose ? 1 : kFileShowMs);
      // Closing the window is finishing, as q.
      if (cv::getWindowProperty(kWindow, cv::WND_PROP_VISIBLE) < 1) return 'q';
      return key < 0 ? -1 : key & 0xff;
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
    if (args.show) cv::namedWindow(kWindow, cv::WINDOW_AUTOSIZE | cv::WINDOW_GUI_NORMAL);
    const CaptureResult captured = CaptureViews(*source, args.board, options, capture);
    if (live != nullptr) live->Stop();
    if (args.show) cv::destroyWindow(kWindow);
    if (captured.end == CaptureEnd::kStopped && !args.live) {
      std::fprintf(stderr, "mimic-calibrate: interrupted; nothing written\n");
      return kExitInterrupted;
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
    if (g_stop && !args.live) {
      std::fprintf(stderr, "mimic-calibrate: interrupted; nothing written\n");
      return kExitInterrupted;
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
