// mimic-track: the tracker on files or a live camera (src/commands/track_command.cc).
#include "mimic/commands/commands.h"

int main(int argc, char** argv) { return mimic::RunTrackCommand(argc, argv); }
