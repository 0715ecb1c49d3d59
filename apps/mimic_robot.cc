// mimic-robot: the robot simulation, fed by mimic-track --send or a robot_joints.csv
// (src/commands/robot_command.cc).
#include <csignal>

#include "mimic/commands/commands.h"

int main(int argc, char** argv) {
  // Past a file-size limit (ulimit -f) a write would kill the process with SIGXFSZ; ignored, it
  // fails with EFBIG, and the error names the file (and how many frames a video holds).
  std::signal(SIGXFSZ, SIG_IGN);
  return mimic::RunRobotCommand(argc, argv);
}
