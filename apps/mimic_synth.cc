// mimic-synth: renders a synthetic scenario into a sequence folder with ground truth
// (src/commands/synth_command.cc).
#include <csignal>

#include "mimic/commands/commands.h"

int main(int argc, char** argv) {
  // Past a file-size limit (ulimit -f) a write would kill the process with SIGXFSZ, leaving its
  // unfinished folder behind; ignored, it fails with EFBIG, and the error names the file.
  std::signal(SIGXFSZ, SIG_IGN);
  return mimic::RunSynthCommand(argc, argv);
}
