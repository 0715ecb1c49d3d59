// mimic-track SOURCE -o DIR: the Maximum-Likelihood tracker on a sequence
// folder, an image folder or pattern, or a video file. Writes joints.csv,
// motion.csv, poses.csv and stats.csv as frames finish.
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <memory>
#include <string>

#include <opencv2/core.hpp>

#include "mimic/command_stream.h"
#include "mimic/error.h"
#include "mimic/frame_source.h"
#include "mimic/initialize.h"
#include "mimic/model.h"
#include "mimic/robot.h"
#include "mimic/teleoperation.h"
#include "mimic/tracker.h"
#include "mimic/writers.h"

namespace {

constexpr char kUsage[] =
    "usage: mimic-track SOURCE -o DIR [options]\n"
    "  SOURCE: a sequence folder (camera.yaml, model.yaml, init.yaml, frames/), an image\n"
    "          folder, a pattern like frames/%06d.png, or a video file\n"
    "  -o DIR            output folder: joints.csv, motion.csv, poses.csv, stats.csv\n"
    "  --camera FILE     camera calibration (OpenCV YAML); default SOURCE/camera.yaml\n"
    "  --model FILE      articulated model; default SOURCE/model.yaml\n"
    "  --init FILE       first-frame joint pixels and link dimensions; default SOURCE/init.yaml\n"
    "  --overlay PATH    write the frames with the model drawn on them: a video (.avi, .mp4)\n"
    "                    or a folder (ending in /)\n"
    "  --max-frames N    stop after N frames\n"
    "  --levels N        image pyramid levels (default 2; 1 = no coarse-to-fine)\n"
    "  --no-prediction   start every frame from the last pose instead of predicting motion\n"
    "  --smoothing S     Gaussian blur of every frame before comparing, pixels (default 0.7; 0 = off)\n"
    "  --points N        observation points per link at most (default 2000)\n"
    "  --min-gradient G  smallest intensity gradient of a point, grey levels/px (default 5)\n"
    "  --noise-sigma S   camera noise for the error model, grey levels (default 1)\n"
    "  --shape-sigma S   model shape error for the error model, metres (default 0.0005)\n"
    "  --robot URDF      retarget the arm onto a robot's arm (Robonaut 2's right arm, or the\n"
    "                    bundled data/robots/mini_arm.urdf) and write robot_joints.csv\n"
    "  --send URL        send each frame's robot command as a JSON line to udp://HOST:PORT\n"
    "                    (HOST defaults to 127.0.0.1); lost frames hold the last good command\n"
    "  --quiet           no progress line\n"
    "Exit status: 0 done, 1 bad input or output, 2 bad command line, 130 interrupted.\n";

std::atomic<bool> g_stop{false};
extern "C" void OnSignal(int) { g_stop = true; }

int UsageError(const std::string& message) {
  std::fprintf(stderr, "mimic-track: %s\n%s", message.c_str(), kUsage);
  return 2;
}

bool ParseNumber(const char* text, double* value) {
  char* end = nullptr;
  *value = std::strtod(text, &end);
  return end != text && *end == '\0' && std::isfinite(*value);
}

struct Arguments {
  std::string source, output, camera, model, init, overlay, robot, send;
  int max_frames = -1;
  bool quiet = false;
  mimic::TrackerOptions options;
};

// Returns 0 when parsed, else the exit code (2) after printing why.
int Parse(int argc, char** argv, Arguments* a) {
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    auto text = [&](std::string* out) {
      if (i + 1 >= argc) return false;
      *out = argv[++i];
      return true;
    };
    auto number = [&](double* out) { return i + 1 < argc && ParseNumber(argv[++i], out); };
    double v = 0;
    if (arg == "-h" || arg == "--help") {
      std::printf("%s", kUsage);
      std::exit(0);
    } else if (arg == "-o" || arg == "--output") {
      if (!text(&a->output)) return UsageError("-o needs a folder");
    } else if (arg == "--camera") {
      if (!text(&a->camera)) return UsageError("--camera needs a file");
    } else if (arg == "--model") {
      if (!text(&a->model)) return UsageError("--model needs a file");
    } else if (arg == "--init") {
      if (!text(&a->init)) return UsageError("--init needs a file");
    } else if (arg == "--robot") {
      if (!text(&a->robot)) return UsageError("--robot needs a URDF file");
    } else if (arg == "--send") {
      if (!text(&a->send)) return UsageError("--send needs udp://HOST:PORT");
    } else if (arg == "--overlay") {
      if (!text(&a->overlay)) return UsageError("--overlay needs a path");
    } else if (arg == "--max-frames") {
      if (!number(&v) || v < 1 || v != std::floor(v)) return UsageError("--max-frames needs a positive integer");
      a->max_frames = static_cast<int>(v);
    } else if (arg == "--levels") {
      if (!number(&v) || v < 1 || v > 6 || v != std::floor(v)) return UsageError("--levels needs an integer in [1, 6]");
      a->options.pyramid_levels = static_cast<int>(v);
    } else if (arg == "--smoothing") {
      if (!number(&v) || v < 0 || v > 10) return UsageError("--smoothing needs a number in [0, 10]");
      a->options.smoothing_sigma = v;
    } else if (arg == "--no-prediction") {
      a->options.predict_motion = false;
    } else if (arg == "--points") {
      if (!number(&v) || v < 10 || v != std::floor(v)) return UsageError("--points needs an integer >= 10");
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
  if (a->source.empty()) return UsageError("no SOURCE given");
  if (a->output.empty()) return UsageError("no output folder given (-o DIR)");
  if (!a->send.empty() && a->robot.empty()) return UsageError("--send needs --robot URDF");
  // A missing SOURCE is bad input, not a usage mistake (patterns name no file).
  std::error_code ec;
  if (a->source.find('%') == std::string::npos && !std::filesystem::exists(a->source, ec)) {
    std::fprintf(stderr, "mimic-track: error: %s: no such file or folder\n", a->source.c_str());
    return 1;
  }
  const bool sequence = mimic::IsSequenceFolder(a->source);
  auto fill = [&](std::string* path, const char* name, const char* option) {
    if (!path->empty()) return true;
    if (!sequence) {
      UsageError(std::string(option) + " is needed: " + a->source + " is not a sequence folder");
      return false;
    }
    *path = a->source + "/" + name;
    return true;
  };
  if (!fill(&a->camera, "camera.yaml", "--camera") || !fill(&a->model, "model.yaml", "--model") ||
      !fill(&a->init, "init.yaml", "--init")) {
    return 2;
  }
  return 0;
}

void Progress(int done, int total, double seconds, const mimic::FrameEstimate& e) {
  const double fps = seconds > 0 ? done / seconds : 0;
  if (total > 0) {
    const double left = fps > 0 ? (total - done) / fps : 0;
    std::fprintf(stderr, "\rframe %d of %d, %.1f fps, %.0f s left, %s   ", done, total, fps, left,
                 mimic::TrackStatusName(e.status));
  } else {
    std::fprintf(stderr, "\rframe %d, %.1f fps, %s   ", done, fps, mimic::TrackStatusName(e.status));
  }
  std::fflush(stderr);
}

}  // namespace

int main(int argc, char** argv) {
  Arguments args;
  if (const int code = Parse(argc, argv, &args)) return code;
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  // The tracker is single-threaded by design (its speed figures are one
  // thread's); keep OpenCV's filters from spreading over other cores.
  cv::setNumThreads(1);

  int frames_done = 0, lost = 0, skipped = 0;
  try {
    const mimic::Camera camera = mimic::LoadCamera(args.camera);
    const mimic::InitData init = mimic::LoadInit(args.init);
    const mimic::Model model = mimic::ScaleModel(mimic::LoadModel(args.model), init.dimensions);
    std::unique_ptr<mimic::FrameSource> source = mimic::OpenFrameSource(args.source);

    mimic::Frame frame;
    std::string why;
    const mimic::FrameStatus first = source->Next(&frame, &why);
    if (first == mimic::FrameStatus::kEnd) throw mimic::Error(args.source + ": holds no frames");
    if (first == mimic::FrameStatus::kUnreadable) {
      throw mimic::Error("the first frame cannot be read: " + why);
    }
    if (frame.grey.cols != camera.width || frame.grey.rows != camera.height) {
      throw mimic::Error(frame.name + ": " + std::to_string(frame.grey.cols) + "x" +
                         std::to_string(frame.grey.rows) + " differs from " + args.camera + ": " +
                         std::to_string(camera.width) + "x" + std::to_string(camera.height));
    }

    mimic::Tracker tracker(model, camera, args.options);
    // The robot side: loaded before any output is written, so a bad URDF or
    // address costs nothing.
    std::unique_ptr<mimic::Robot> robot;
    std::unique_ptr<mimic::Teleoperator> teleoperator;
    std::unique_ptr<mimic::CommandSender> sender;
    if (!args.robot.empty()) {
      robot = std::make_unique<mimic::Robot>(mimic::LoadRobot(args.robot, /*load_meshes=*/false));
      teleoperator = std::make_unique<mimic::Teleoperator>(*robot, mimic::ArmOf(*robot, args.robot),
                                                           tracker.model());
    }
    if (!args.send.empty()) sender = std::make_unique<mimic::CommandSender>(args.send);
    mimic::TrackWriter writer(args.output, tracker.model(), camera);
    std::unique_ptr<mimic::RobotJointsWriter> robot_writer;
    if (teleoperator) robot_writer = std::make_unique<mimic::RobotJointsWriter>(args.output);
    std::unique_ptr<mimic::OverlayWriter> overlay;
    if (!args.overlay.empty()) {
      overlay = std::make_unique<mimic::OverlayWriter>(args.overlay, frame.color.size(), source->Fps());
    }
    auto emit = [&](const mimic::FrameEstimate& e, const cv::Mat& color) {
      writer.Write(e);
      if (teleoperator) {
        const mimic::Posture& posture = teleoperator->Update(e);
        robot_writer->Write(e.frame, posture);
        if (sender) sender->Send(e.frame, e.timestamp, mimic::TrackStatusName(e.status), posture);
      }
      ++frames_done;
      if (e.status == mimic::TrackStatus::kLost) ++lost;
      if (e.status == mimic::TrackStatus::kSkipped) ++skipped;
      if (overlay && !color.empty()) {
        overlay->Write(mimic::DrawOverlay(color, tracker.model(), camera, e.pose,
                                          "frame " + std::to_string(e.frame) + " " +
                                              mimic::TrackStatusName(e.status)));
      }
    };
    emit(tracker.Initialise(frame.grey, init, frame.timestamp), frame.color);

    const int total = args.max_frames > 0 && source->FrameCount() > 0
                          ? std::min(args.max_frames, source->FrameCount())
                          : (args.max_frames > 0 ? args.max_frames : source->FrameCount());
    const auto start = std::chrono::steady_clock::now();
    while (!g_stop && (args.max_frames < 0 || frames_done < args.max_frames)) {
      const mimic::FrameStatus status = source->Next(&frame, &why);
      if (status == mimic::FrameStatus::kEnd) break;
      mimic::FrameEstimate e;
      if (status == mimic::FrameStatus::kUnreadable) {
        std::fprintf(stderr, "%smimic-track: skipped: %s\n", args.quiet ? "" : "\n", why.c_str());
        e = tracker.Skip(frame.index, frame.timestamp, why);
        emit(e, cv::Mat());
      } else {
        e = tracker.Track(frame.grey, frame.index, frame.timestamp);
        emit(e, frame.color);
      }
      if (!args.quiet) {
        const double seconds =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        Progress(frames_done, total, seconds, e);
      }
    }
    if (!args.quiet) std::fprintf(stderr, "\n");
  } catch (const std::exception& e) {
    if (!args.quiet && frames_done > 0) std::fprintf(stderr, "\n");
    std::fprintf(stderr, "mimic-track: error: %s\n", e.what());
    return 1;
  }
  if (!args.quiet || g_stop) {
    std::fprintf(stderr, "mimic-track: %d frames%s -> %s (%d lost, %d skipped)\n", frames_done,
                 g_stop ? " before the interruption" : "", args.output.c_str(), lost, skipped);
  }
  return g_stop ? 130 : 0;
}
