// mimic-robot: the robot simulation. Listens on the command stream that
// mimic-track --send writes (or reads a robot_joints.csv) and renders the
// robot at every commanded posture in a coronal and a sagittal view, to a
// video or an image folder, and live with --show.
#include <cstdio>
#include <exception>
#include <memory>
#include <string>

#include "commands/command_line.h"
#include "mimic/commands/commands.h"
#include "mimic/core/data_files.h"
#include "mimic/core/error.h"
#include "mimic/io/writers.h"
#include "mimic/robot/robot.h"
#include "mimic/robot/robot_view.h"
#include "mimic/teleop/command_stream.h"
#include "mimic/teleop/ros2.h"
#include "mimic/teleop/teleoperation.h"
#include "mimic/ui/display.h"
#include "mimic/ui/window.h"

namespace mimic {
namespace {

constexpr char kUsage[] =
    "usage: mimic-robot [--robot URDF]\n"
    "                   (--listen udp://HOST:PORT | --listen ros2:TOPIC | --csv robot_joints.csv)\n"
    "                   [-o VIDEO_OR_FOLDER/] [--show] [--size WxH] [--timeout S]\n"
    "                   [--max-frames N]\n";
constexpr char kDescription[] =
    "  Renders the robot at every posture mimic-track --robot commands, received with\n"
    "  --send or read from its robot_joints.csv, in a coronal and a sagittal view.\n"
    "  ros2:TOPIC subscribes to sensor_msgs/JointState over DDS (domain ROS_DOMAIN_ID):\n"
    "  mimic-track --send ros2:TOPIC, or any ROS 2 publisher of joint states.\n";
constexpr char kExitStatus[] =
    "Exit status: 0 done, 1 bad input or output, 2 bad command line, 130 interrupted.";

}  // namespace

int RunRobotCommand(int argc, char** argv) {
  commands::CommandLine line("mimic-robot", kUsage, kDescription, kExitStatus);
  CLI::App& app = line.app();
  std::string urdf = "r2", listen, csv, output, size = "480x480";
  bool show = false;
  int max_frames = -1;
  double timeout = 5;
  app.add_option("--robot", urdf,
                 "the robot: a URDF file, or a bundled one by name, r2 (Robonaut 2, the "
                 "default) or mini_arm")
      ->type_name("URDF");
  CLI::Option* listen_option =
      app.add_option("--listen", listen,
                     "receive mimic-track --send commands: udp://HOST:PORT (HOST defaults to "
                     "127.0.0.1) or ros2:TOPIC (sensor_msgs/JointState over DDS)")
          ->type_name("URL");
  CLI::Option* csv_option =
      app.add_option("--csv", csv, "replay a robot_joints.csv instead")->type_name("FILE");
  listen_option->excludes(csv_option);
  app.add_option("-o,--output", output,
                 "write the views: a video (.avi, .mp4) or a folder (ending in /)")
      ->type_name("PATH");
  app.add_flag("--show", show, "a live window (needs a display)");
  app.add_option("--size", size, "size of each of the two views (default 480x480)")
      ->type_name("WxH")
      ->check(commands::FrameSize(64, 4096));
  app.add_option("--timeout", timeout,
                 "stop listening after S seconds without a command (default 5)")
      ->type_name("S")
      ->check(commands::NumberIn(0, 3600, /*min_open=*/true));
  app.add_option("--max-frames", max_frames, "stop after N postures")
      ->type_name("N")
      ->check(commands::IntegerAtLeast(1));
  int exit_code = 0;
  if (!line.Parse(argc, argv, &exit_code)) return exit_code;
  if (listen.empty() && csv.empty()) return line.UsageError("give either --listen or --csv");
  if (output.empty() && !show) return line.UsageError("nothing to do: give -o PATH and/or --show");
  int width = 0, height = 0;
  commands::ParseFrameSize(size, 64, 4096, &width, &height);  // checked by FrameSize()
  urdf = ResolveDataFile(DataKind::kRobot, urdf);
  if (show && !MissingDisplay().empty()) {
    line.Error("--show needs a window, but " + MissingDisplay());
    return 1;
  }
  commands::CatchStopSignals();
  std::atomic<bool>& stop = commands::StopRequested();

  int rendered = 0;
  try {
    const Robot robot = LoadRobot(urdf);
    const RobotView view(robot, ArmOf(robot, urdf), {width, height});
    std::unique_ptr<OverlayWriter> writer;
    if (!output.empty()) {
      writer = std::make_unique<OverlayWriter>(output, cv::Size(2 * width, height), 30);
    }
    std::unique_ptr<Window> window;
    if (show) window = std::make_unique<Window>("mimic-robot");
    auto draw = [&](const Posture& posture, const std::string& caption) {
      const cv::Mat image = view.Render(posture, caption);
      if (writer) writer->Write(image);
      if (window && window->ShowAndPoll(image)) stop = true;  // q, Esc, closed
      ++rendered;
    };
    if (!csv.empty()) {
      for (const auto& [frame, posture] : ReadRobotJoints(csv)) {
        if (stop || (max_frames > 0 && rendered >= max_frames)) break;
        draw(posture, "frame " + std::to_string(frame));
      }
    } else {
      // One of the two transports; `receive` reads the next command from it.
      std::unique_ptr<CommandReceiver> udp;
      std::unique_ptr<Ros2JointStateSubscriber> ros2;
      if (IsRos2Url(listen)) {
        ros2 = std::make_unique<Ros2JointStateSubscriber>(listen);
        std::fprintf(stderr, "mimic-robot: listening on %s\n", listen.c_str());
      } else {
        udp = std::make_unique<CommandReceiver>(listen);
        std::fprintf(stderr, "mimic-robot: listening on port %d\n", udp->port());
      }
      auto receive = [&](RobotCommand* command, std::string* error) {
        return ros2 ? ros2->Receive(command, timeout, error)
                    : udp->Receive(command, timeout, error);
      };
      while (!stop && (max_frames < 0 || rendered < max_frames)) {
        RobotCommand command;
        std::string error;
        if (!receive(&command, &error)) {
          if (error.rfind("timed out", 0) == 0) break;  // no command for a while: the stream ended
          std::fprintf(stderr, "mimic-robot: ignored a malformed command: %s\n", error.c_str());
          continue;
        }
        draw(command.joints, "#" + std::to_string(command.sequence) + " " + command.status +
                                 (command.held ? " (held)" : ""));
      }
    }
    if (writer) writer->Close();  // a video the disk cut short is an error
  } catch (const std::exception& e) {
    line.Error(e.what());
    return 1;
  }
  std::fprintf(stderr, "mimic-robot: %d postures rendered%s\n", rendered,
               output.empty() ? "" : (" -> " + output).c_str());
  return stop ? commands::kExitInterrupted : 0;
}

}  // namespace mimic
