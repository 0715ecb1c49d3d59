// mimic-robot: the robot simulation. Listens on the command stream that
// mimic-track --send writes (or reads a robot_joints.csv) and renders the
// robot at every commanded posture in a coronal and a sagittal view, to a
// video or an image folder, and live with --show.
#include <atomic>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <opencv2/highgui.hpp>
#include <string>

#include "mimic/command_stream.h"
#include "mimic/data_files.h"
#include "mimic/display.h"
#include "mimic/error.h"
#include "mimic/robot.h"
#include "mimic/robot_view.h"
#include "mimic/teleoperation.h"
#include "mimic/writers.h"

namespace {

constexpr char kUsage[] =
    "usage: mimic-robot [--robot URDF] (--listen udp://HOST:PORT | --csv robot_joints.csv)\n"
    "                   [-o VIDEO_OR_FOLDER/] [--show] [--size WxH] [--timeout S]\n"
    "                   [--max-frames N]\n"
    "  --robot URDF      the robot: a URDF file, or a bundled one by name, r2 (Robonaut 2,\n"
    "                    the default) or mini_arm\n"
    "  --listen URL      receive mimic-track --send commands (HOST defaults to 127.0.0.1)\n"
    "  --csv FILE        replay a robot_joints.csv instead\n"
    "  -o PATH           write the views: a video (.avi, .mp4) or a folder (ending in /)\n"
    "  --show            a live window (needs a display)\n"
    "  --size WxH        size of each of the two views (default 480x480)\n"
    "  --timeout S       stop listening after S seconds without a command (default 5)\n"
    "  --max-frames N    stop after N postures\n"
    "  --version         the version and where the bundled data is\n"
    "Exit status: 0 done, 1 bad input or output, 2 bad command line, 130 interrupted.\n";

std::atomic<bool> g_stop{false};
extern "C" void OnSignal(int) { g_stop = true; }

int UsageError(const std::string& message) {
  std::fprintf(stderr, "mimic-robot: %s\n%s", message.c_str(), kUsage);
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  std::string urdf = "r2", listen, csv, output;
  bool show = false;
  int width = 480, height = 480, max_frames = -1;
  double timeout = 5;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    auto text = [&](std::string* out) {
      if (i + 1 >= argc) return false;
      *out = argv[++i];
      return true;
    };
    std::string value;
    if (arg == "-h" || arg == "--help") {
      std::printf("%s", kUsage);
      return 0;
    } else if (arg == "--version") {
      std::printf("%s\n", mimic::VersionLine().c_str());
      return 0;
    } else if (arg == "--robot") {
      if (!text(&urdf)) return UsageError("--robot needs a URDF file");
    } else if (arg == "--listen") {
      if (!text(&listen)) return UsageError("--listen needs udp://HOST:PORT");
    } else if (arg == "--csv") {
      if (!text(&csv)) return UsageError("--csv needs a file");
    } else if (arg == "-o" || arg == "--output") {
      if (!text(&output)) return UsageError("-o needs a path");
    } else if (arg == "--show") {
      show = true;
    } else if (arg == "--size") {
      if (!text(&value) || std::sscanf(value.c_str(), "%dx%d", &width, &height) != 2 ||
          width < 64 || height < 64 || width > 4096 || height > 4096) {
        return UsageError("--size needs WxH, each in [64, 4096]");
      }
    } else if (arg == "--timeout") {
      if (!text(&value) || !(std::atof(value.c_str()) > 0))
        return UsageError("--timeout needs seconds > 0");
      timeout = std::atof(value.c_str());
    } else if (arg == "--max-frames") {
      if (!text(&value) || std::atoi(value.c_str()) < 1)
        return UsageError("--max-frames needs N >= 1");
      max_frames = std::atoi(value.c_str());
    } else {
      return UsageError("unknown argument " + arg);
    }
  }
  urdf = mimic::ResolveDataFile(mimic::DataKind::kRobot, urdf);
  if (listen.empty() == csv.empty()) return UsageError("give either --listen or --csv");
  if (output.empty() && !show) return UsageError("nothing to do: give -o PATH and/or --show");
  if (show && !mimic::MissingDisplay().empty()) {
    std::fprintf(stderr, "mimic-robot: error: --show needs a window, but %s\n",
                 mimic::MissingDisplay().c_str());
    return 1;
  }
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);

  int rendered = 0;
  try {
    const mimic::Robot robot = mimic::LoadRobot(urdf);
    const mimic::RobotView view(robot, mimic::ArmOf(robot, urdf), {width, height});
    std::unique_ptr<mimic::OverlayWriter> writer;
    if (!output.empty()) {
      writer = std::make_unique<mimic::OverlayWriter>(output, cv::Size(2 * width, height), 30);
    }
    auto draw = [&](const mimic::Posture& posture, const std::string& caption) {
      const cv::Mat image = view.Render(posture, caption);
      if (writer) writer->Write(image);
      if (show) {
        cv::imshow("mimic-robot", image);
        if (cv::waitKey(1) == 27) g_stop = true;  // Esc
      }
      ++rendered;
    };
    if (!csv.empty()) {
      for (const auto& [frame, posture] : mimic::ReadRobotJoints(csv)) {
        if (g_stop || (max_frames > 0 && rendered >= max_frames)) break;
        draw(posture, "frame " + std::to_string(frame));
      }
    } else {
      mimic::CommandReceiver receiver(listen);
      std::fprintf(stderr, "mimic-robot: listening on port %d\n", receiver.port());
      while (!g_stop && (max_frames < 0 || rendered < max_frames)) {
        mimic::RobotCommand command;
        std::string error;
        if (!receiver.Receive(&command, timeout, &error)) {
          if (error.rfind("timed out", 0) == 0) break;  // no command for a while: the stream ended
          std::fprintf(stderr, "mimic-robot: ignored a malformed command: %s\n", error.c_str());
          continue;
        }
        draw(command.joints, "#" + std::to_string(command.sequence) + " " + command.status +
                                 (command.held ? " (held)" : ""));
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "mimic-robot: error: %s\n", e.what());
    return 1;
  }
  std::fprintf(stderr, "mimic-robot: %d postures rendered%s\n", rendered,
               output.empty() ? "" : (" -> " + output).c_str());
  return g_stop ? 130 : 0;
}
