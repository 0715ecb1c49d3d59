// mimic-track: the tracker on files or a live camera (track_app.cc).
#include "track_app.h"

int main(int argc, char** argv) { return mimic::RunTrack(argc, argv); }
