// mimic-synth: renders a synthetic scenario into a sequence folder with ground truth
// (src/commands/synth_command.cc).
#include "mimic/commands/commands.h"

int main(int argc, char** argv) { return mimic::RunSynthCommand(argc, argv); }
