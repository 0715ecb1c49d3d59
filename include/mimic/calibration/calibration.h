// Calibrating a camera from views of a printed chessboard (OpenCV's calib3d): finding the board's
// inner corners, choosing the views of a camera or a video that add something, calibrating,
// refusing a poor result, and writing the camera file mimic reads. mimic-calibrate's logic; the
// app only parses its command line, prints and shows.
#pragma once

#include <atomic>
#include <functional>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "mimic/core/camera.h"
#include "mimic/io/frame_source.h"

namespace mimic {

struct Chessboard {
  int columns = 9;             // inner corners along a row (>= 2)
  int rows = 6;                // inner corners along a column (>= 2)
  double square_size = 0.025;  // metres
};

// "9x6" -> 9 columns, 6 rows. Strict: digits, 'x', digits, nothing else, each >= 2.
bool ParseBoardSize(const std::string& text, int* columns, int* rows);

// The board's inner corners in GREY (CV_8UC1), refined to a fraction of a pixel, row by row; empty
// when the whole board is not in sight. FAST (live previews) gives up quickly on frames without a
// board (cv::CALIB_CB_FAST_CHECK).
std::vector<cv::Point2f> FindChessboardCorners(const cv::Mat& grey, const Chessboard& board,
                                               bool fast = false);

// The inner corners on the board (z = 0), metres, in FindChessboardCorners' order.
std::vector<cv::Point3f> ChessboardPoints(const Chessboard& board);

struct CalibrationView {
  std::string name;  // the image's file name, or "frame N" of a camera
  cv::Size image_size;
  std::vector<cv::Point2f> corners;
};

struct CalibrationResult {
  Camera camera;                   // 5 distortion coefficients: k1 k2 p1 p2 k3
  double rms = 0;                  // reprojection error over every corner of every view, px
  std::vector<double> view_rms;    // the same per view, px
  std::vector<std::string> views;  // the views' names, in VIEWS' order
};

// Calibrates from VIEWS (cv::calibrateCamera) and measures the reprojection errors
// (cv::projectPoints). Throws mimic::Error when there are fewer than MIN_VIEWS views or one's
// image size differs from the first's (naming both).
CalibrationResult Calibrate(const std::vector<CalibrationView>& views, const Chessboard& board,
                            int min_views);
// Throws mimic::Error when result.rms is above MAX_RMS (px), naming the worst view.
void CheckReprojectionError(const CalibrationResult& result, double max_rms);

// Writes RESULT's camera to PATH (SaveCamera: atomically), with the board, the errors and the
// views' names.
void SaveCalibration(const CalibrationResult& result, const Chessboard& board,
                     const std::string& path);

// The mean distance between two sightings of BOARD's corners, px, in whichever of the orders
// findChessboardCorners may number one board in (from either end; turned by 90 degrees too when
// the board is square) brings them closest.
double BoardDisplacement(const std::vector<cv::Point2f>& a, const std::vector<cv::Point2f>& b,
                         const Chessboard& board);
// True when CORNERS are more than MIN_PX (BoardDisplacement) from every view in VIEWS: a new view
// that adds something.
bool BoardMoved(const std::vector<cv::Point2f>& corners, const std::vector<CalibrationView>& views,
                const Chessboard& board, double min_px);

struct CaptureOptions {
  // Views are chosen (a camera, a video): a frame showing the board becomes one on a key (space),
  // or by itself when the board is held still somewhere new. Otherwise (image files) every frame
  // that shows the board is a view.
  bool choose = false;
  bool fast = false;        // FindChessboardCorners' FAST (a camera's frames)
  int max_views = 15;       // choose: the capture ends with this many views
  bool automatic = true;    // choose: views are taken without a key too
  double min_move_px = 0;   // BoardMoved's threshold, px; 0: 5 % of the image diagonal
  double max_still_px = 2;  // held still: the board moved less than this since the frame before
  // False, with the offending option named in *WHY, when a value is out of range.
  bool IsValid(std::string* why = nullptr) const;
};

struct CaptureHooks {
  // After each frame is searched, with the board's CORNERS in it (empty: not found) and the views
  // so far; returns a key pressed in a preview window (-1: none). Space takes the frame as a view
  // when the board is in it, q or Esc ends the capture. May be empty.
  std::function<int(const Frame& frame, const std::vector<cv::Point2f>& corners,
                    const std::vector<CalibrationView>& views)>
      on_frame;
  // A frame that became views.back(); AUTOMATIC: taken because the board moved, not on a key.
  std::function<void(const std::vector<CalibrationView>& views, bool automatic)> on_view;
  // A frame that could not be read (the capture goes on).
  std::function<void(const Frame& frame, const std::string& why)> on_unreadable;
  const std::atomic<bool>* stop = nullptr;  // becomes true: the capture ends (a signal)
};

enum class CaptureEnd {
  kSourceEnded,  // no more frames (a camera: its fault, in CaptureResult::source_error)
  kEnoughViews,  // max_views chosen
  kUserQuit,     // q or Esc
  kStopped,      // *CaptureHooks::stop
};

struct CaptureResult {
  std::vector<CalibrationView> views;
  int frames = 0;  // read, unreadable ones included
  CaptureEnd end = CaptureEnd::kSourceEnded;
  std::string source_error;  // why the source ended, when it says
};

// Reads SOURCE to its end (or until OPTIONS or HOOKS end the capture), collecting the views of
// BOARD.
CaptureResult CaptureViews(FrameSource& source, const Chessboard& board,
                           const CaptureOptions& options, const CaptureHooks& hooks);

// IMAGE (grey or BGR) as BGR with the board's corners drawn (found: OpenCV's coloured rows,
// otherwise nothing), every view's corners as small dots (the coverage so far) and TEXT at the
// bottom: the preview window's picture.
cv::Mat DrawCalibrationPreview(const cv::Mat& image, const Chessboard& board,
                               const std::vector<cv::Point2f>& corners,
                               const std::vector<CalibrationView>& views, const std::string& text);

}  // namespace mimic
