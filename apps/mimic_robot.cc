// mimic-robot: the robot simulation, fed by mimic-track --send or a robot_joints.csv
// (src/commands/robot_command.cc).
#include "mimic/commands/commands.h"

int main(int argc, char** argv) { return mimic::RunRobotCommand(argc, argv); }
