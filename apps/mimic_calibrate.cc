// mimic-calibrate: a camera calibration from chessboard views, in the file mimic-track reads
// (calibrate_app.cc).
#include "calibrate_app.h"

int main(int argc, char** argv) { return mimic::RunCalibrate(argc, argv); }
