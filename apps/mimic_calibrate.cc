// mimic-calibrate: a camera calibration from chessboard views (src/commands/calibrate_command.cc).
#include "mimic/commands/commands.h"

int main(int argc, char** argv) { return mimic::RunCalibrateCommand(argc, argv); }
