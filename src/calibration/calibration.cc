#include "mimic/calibration/calibration.h"

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <functional>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "core/text_format.h"
#include "mimic/core/check.h"
#include "mimic/core/error.h"

namespace mimic {
namespace {

std::string Px(double value) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.3f", value);
  return text;
}

std::string SizeText(const cv::Size& size) {
  return std::to_string(size.width) + "x" + std::to_string(size.height);
}

std::string BoardText(const Chessboard& board) {
  return std::to_string(board.columns) + "x" + std::to_string(board.rows);
}

// Digits only, at most 4 of them (a board of 10000 corners a side is no board).
bool ParseCount(const std::string& text, int* value) {
  if (text.empty() || text.size() > 4) return false;
  int parsed = 0;
  for (const char c : text) {
    if (c < '0' || c > '9') return false;
    parsed = parsed * 10 + (c - '0');
  }
  *value = parsed;
  return true;
}

std::string LocalTime() {
  const std::time_t now = std::time(nullptr);
  std::tm local{};
  localtime_r(&now, &local);
  char text[64];
  std::strftime(text, sizeof(text), "%Y-%m-%d %H:%M:%S %z", &local);
  return text;
}

}  // namespace

bool ParseBoardSize(const std::string& text, int* columns, int* rows) {
  const size_t x = text.find('x');
  if (x == std::string::npos) return false;
  int c = 0, r = 0;
  if (!ParseCount(text.substr(0, x), &c) || !ParseCount(text.substr(x + 1), &r)) return false;
  if (c < 2 || r < 2) return false;
  *columns = c;
  *rows = r;
  return true;
}

std::vector<cv::Point2f> FindChessboardCorners(const cv::Mat& grey, const Chessboard& board,
                                               bool fast) {
  MIMIC_CHECK(grey.type() == CV_8UC1);
  int flags = cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE;
  if (fast) flags |= cv::CALIB_CB_FAST_CHECK;
  std::vector<cv::Point2f> corners;
  if (grey.empty() ||
      !cv::findChessboardCorners(grey, cv::Size(board.columns, board.rows), corners, flags)) {
    return {};
  }
  // An 11x11 window (winSize 5). OpenCV's samples pass winSize 11, a 23x23 window, which on a board
  // seen obliquely reaches the next corners' edges: on OpenCV's own left02.jpg (corners 22 px
  // apart) it puts the view's error at 1.2 px instead of 0.2, and pulls fx by 0.6 %.
  const cv::TermCriteria criteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 30, 0.001);
  cv::cornerSubPix(grey, corners, cv::Size(5, 5), cv::Size(-1, -1), criteria);
  return corners;
}

std::vector<cv::Point3f> ChessboardPoints(const Chessboard& board) {
  std::vector<cv::Point3f> points;
  points.reserve(static_cast<size_t>(board.columns) * board.rows);
  for (int r = 0; r < board.rows; ++r) {
    for (int c = 0; c < board.columns; ++c) {
      points.emplace_back(static_cast<float>(c * board.square_size),
                          static_cast<float>(r * board.square_size), 0.0f);
    }
  }
  return points;
}

CalibrationResult Calibrate(const std::vector<CalibrationView>& views, const Chessboard& board,
                            int min_views) {
  const int count = static_cast<int>(views.size());
  if (count < min_views) {
    throw Error((count == 0 ? std::string("no view")
                            : "only " + std::to_string(count) + " view" + (count == 1 ? "" : "s")) +
                " of the " + BoardText(board) + " board, at least " + std::to_string(min_views) +
                " needed (--min-views)");
  }
  const size_t corner_count = static_cast<size_t>(board.columns) * board.rows;
  const cv::Size size = views.front().image_size;
  std::vector<std::vector<cv::Point2f>> image_points;
  for (const CalibrationView& view : views) {
    if (view.image_size != size) {
      throw Error(view.name + ": " + SizeText(view.image_size) + ", but " + views.front().name +
                  " is " + SizeText(size) + ": every view must have the same size");
    }
    if (view.corners.size() != corner_count) {
      throw Error(view.name + ": " + std::to_string(view.corners.size()) + " corners, the " +
                  BoardText(board) + " board has " + std::to_string(corner_count));
    }
    image_points.push_back(view.corners);
  }
  const std::vector<std::vector<cv::Point3f>> object_points(views.size(), ChessboardPoints(board));

  cv::Mat k, d;
  std::vector<cv::Mat> rotations, translations;
  try {
    // No flags: k1 k2 p1 p2 k3, fx and fy free. More iterations than the default 30, which can
    // stop short when the first guess is far (strong distortion).
    const cv::TermCriteria criteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100,
                                    DBL_EPSILON);
    cv::calibrateCamera(object_points, image_points, size, k, d, rotations, translations, 0,
                        criteria);
  } catch (const cv::Exception& e) {
    std::string what = e.err;
    std::replace(what.begin(), what.end(), '\n', ' ');
    throw Error("calibration failed (" + what + "): are the views all alike?");
  }

  CalibrationResult result;
  Camera& camera = result.camera;
  camera.width = size.width;
  camera.height = size.height;
  camera.fx = k.at<double>(0, 0);
  camera.fy = k.at<double>(1, 1);
  camera.cx = k.at<double>(0, 2);
  camera.cy = k.at<double>(1, 2);
  camera.distortion_count = 5;
  for (int i = 0; i < 5; ++i) camera.distortion[i] = d.at<double>(i);
  if (!cv::checkRange(k) || !cv::checkRange(d) || !(camera.fx > 0) || !(camera.fy > 0)) {
    throw Error("calibration failed (no finite, positive focal length): are the views all alike?");
  }

  // calibrateCamera's own figure is this total; the per-view ones tell which view is off.
  double total = 0;
  for (size_t i = 0; i < views.size(); ++i) {
    std::vector<cv::Point2f> projected;
    cv::projectPoints(object_points[i], rotations[i], translations[i], k, d, projected);
    double sum = 0;
    for (size_t j = 0; j < projected.size(); ++j) {
      const cv::Point2f e = projected[j] - image_points[i][j];
      sum += static_cast<double>(e.x) * e.x + static_cast<double>(e.y) * e.y;
    }
    total += sum;
    result.view_rms.push_back(std::sqrt(sum / static_cast<double>(projected.size())));
    result.views.push_back(views[i].name);
  }
  result.rms = std::sqrt(total / static_cast<double>(corner_count * views.size()));
  return result;
}

void CheckReprojectionError(const CalibrationResult& result, double max_rms) {
  if (result.rms <= max_rms) return;
  std::string worst;
  if (!result.view_rms.empty()) {
    const size_t i = static_cast<size_t>(
        std::max_element(result.view_rms.begin(), result.view_rms.end()) - result.view_rms.begin());
    worst = "; the worst view is " + result.views[i] + " at " + Px(result.view_rms[i]) + " px";
  }
  throw Error("RMS reprojection error " + Px(result.rms) + " px is above the limit of " +
              Px(max_rms) + " px (--max-rms)" + worst);
}

void SaveCalibration(const CalibrationResult& result, const Chessboard& board,
                     const std::string& path) {
  CalibrationRecord record;
  record.calibration_time = LocalTime();
  record.board_width = board.columns;
  record.board_height = board.rows;
  record.square_size = board.square_size;
  record.avg_reprojection_error = result.rms;
  record.per_view_reprojection_errors = result.view_rms;
  record.views = result.views;
  SaveCamera(result.camera, path, &record);
}

double BoardDisplacement(const std::vector<cv::Point2f>& a, const std::vector<cv::Point2f>& b,
                         const Chessboard& board) {
  MIMIC_CHECK(a.size() == b.size());
  MIMIC_CHECK(a.size() == static_cast<size_t>(board.columns) * board.rows);
  const int columns = board.columns, rows = board.rows;
  // Where corner (r, c) of A is in B under each numbering.
  std::vector<std::function<int(int, int)>> orders = {
      [columns](int r, int c) { return r * columns + c; },
      [columns, rows](int r, int c) { return (rows - 1 - r) * columns + (columns - 1 - c); },
  };
  if (columns == rows) {
    orders.push_back([columns](int r, int c) { return c * columns + (columns - 1 - r); });
    orders.push_back([columns](int r, int c) { return (columns - 1 - c) * columns + r; });
  }
  double best = std::numeric_limits<double>::infinity();
  for (const auto& order : orders) {
    double sum = 0;
    for (int r = 0; r < rows; ++r) {
      for (int c = 0; c < columns; ++c) {
        sum +=
            cv::norm(a[static_cast<size_t>(r * columns + c)] - b[static_cast<size_t>(order(r, c))]);
      }
    }
    best = std::min(best, sum / static_cast<double>(a.size()));
  }
  return best;
}

bool BoardMoved(const std::vector<cv::Point2f>& corners, const std::vector<CalibrationView>& views,
                const Chessboard& board, double min_px) {
  for (const CalibrationView& view : views) {
    if (!(BoardDisplacement(corners, view.corners, board) > min_px)) return false;
  }
  return true;
}

bool CaptureOptions::IsValid(std::string* why) const {
  std::string problem;
  if (max_views < 1) {
    problem = "max_views must be at least 1, got " + std::to_string(max_views);
  } else if (!(min_move_px >= 0 && std::isfinite(min_move_px))) {
    problem = "min_move_px must be >= 0 px, got " + FormatNumber(min_move_px);
  } else if (!(max_still_px > 0 && std::isfinite(max_still_px))) {
    problem = "max_still_px must be > 0 px, got " + FormatNumber(max_still_px);
  }
  if (why) *why = problem;
  return problem.empty();
}

CaptureResult CaptureViews(FrameSource& source, const Chessboard& board,
                           const CaptureOptions& options, const CaptureHooks& hooks) {
  std::string why;
  if (!options.IsValid(&why)) throw Error("capture options: " + why);
  CaptureResult result;
  auto stopped = [&hooks] { return hooks.stop != nullptr && hooks.stop->load(); };
  std::vector<cv::Point2f> previous;  // the board in the frame before, for "held still"
  for (;;) {
    if (stopped()) {
      result.end = CaptureEnd::kStopped;
      return result;
    }
    Frame frame;
    std::string why;
    const FrameStatus status = source.Next(&frame, &why);
    if (status == FrameStatus::kEnd) {
      result.end = stopped() ? CaptureEnd::kStopped : CaptureEnd::kSourceEnded;
      result.source_error = why;
      return result;
    }
    ++result.frames;
    if (status == FrameStatus::kUnreadable) {
      if (hooks.on_unreadable) hooks.on_unreadable(frame, why);
      previous.clear();
      continue;
    }
    const std::vector<cv::Point2f> corners = FindChessboardCorners(frame.grey, board, options.fast);
    const int key = hooks.on_frame ? hooks.on_frame(frame, corners, result.views) : -1;
    if (key == 'q' || key == 'Q' || key == 27) {
      result.end = CaptureEnd::kUserQuit;
      return result;
    }
    bool take = false, automatic = false;
    if (!corners.empty()) {
      if (!options.choose || key == ' ') {
        take = true;
      } else if (options.automatic && !previous.empty()) {
        // Held still (no motion blur) and somewhere new.
        const double min_move = options.min_move_px > 0
                                    ? options.min_move_px
                                    : 0.05 * std::hypot(frame.grey.cols, frame.grey.rows);
        take = automatic = BoardDisplacement(corners, previous, board) < options.max_still_px &&
                           BoardMoved(corners, result.views, board, min_move);
      }
    }
    previous = corners;
    if (!take) continue;
    result.views.push_back({frame.name, frame.grey.size(), corners});
    if (hooks.on_view) hooks.on_view(result.views, automatic);
    if (options.choose && static_cast<int>(result.views.size()) >= options.max_views) {
      result.end = CaptureEnd::kEnoughViews;
      return result;
    }
  }
}

cv::Mat DrawCalibrationPreview(const cv::Mat& image, const Chessboard& board,
                               const std::vector<cv::Point2f>& corners,
                               const std::vector<CalibrationView>& views, const std::string& text) {
  cv::Mat shown;
  if (image.channels() == 1) {
    cv::cvtColor(image, shown, cv::COLOR_GRAY2BGR);
  } else {
    shown = image.clone();
  }
  for (const CalibrationView& view : views) {
    for (const cv::Point2f& p : view.corners) {
      cv::circle(shown, cv::Point(cvRound(p.x), cvRound(p.y)), 2, {0, 200, 255}, cv::FILLED,
                 cv::LINE_AA);
    }
  }
  if (!corners.empty()) {
    cv::drawChessboardCorners(shown, cv::Size(board.columns, board.rows), corners, true);
  }
  if (!text.empty()) {
    int baseline = 0;
    const double scale = 0.5;
    const cv::Size extent = cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, scale, 1, &baseline);
    const cv::Point origin(8, shown.rows - 10);
    cv::rectangle(shown, origin + cv::Point(-4, baseline + 4),
                  origin + cv::Point(extent.width + 4, -extent.height - 4), {0, 0, 0}, cv::FILLED);
    cv::putText(shown, text, origin, cv::FONT_HERSHEY_SIMPLEX, scale, {255, 255, 255}, 1,
                cv::LINE_AA);
  }
  return shown;
}

}  // namespace mimic
