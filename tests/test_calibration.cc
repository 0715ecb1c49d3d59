#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <functional>
#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <string>
#include <vector>

#include "mimic/calibration/calibration.h"
#include "mimic/core/camera.h"
#include "mimic/core/error.h"
#include "mimic/core/geometry.h"
#include "mimic/io/frame_source.h"

namespace mimic {
namespace {

namespace fs = std::filesystem;

const Chessboard kBoard{9, 6, 0.025};
// OpenCV's own calibration of its photographs (opencv-doc's left_intrinsics.yml, copied).
const std::string kShippedCalibration = MIMIC_DATA_DIR "/cameras/opencv_left_intrinsics.yml";

std::string TempDir(const std::string& name) {
  const fs::path dir = fs::path(MIMIC_TEST_TMP_DIR) / "calibration" / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir.string();
}

// OpenCV's 13 photographs of a 9x6 board, 25 mm squares (opencv-doc: left01.jpg to left14.jpg;
// there is no left10).
std::vector<std::string> LeftImagePaths() {
  std::vector<std::string> paths;
  for (int i = 1; i <= 14; ++i) {
    if (i == 10) continue;
    char name[32];
    std::snprintf(name, sizeof(name), "/left%02d.jpg", i);
    paths.push_back(MIMIC_OPENCV_SAMPLES_DIR + std::string(name));
  }
  return paths;
}

cv::Mat ReadGrey(const std::string& path) {
  const cv::Mat image = cv::imread(path, cv::IMREAD_GRAYSCALE);
  EXPECT_FALSE(image.empty()) << path << ": missing (Debian's opencv-doc installs it)";
  return image;
}

std::vector<CalibrationView> LeftViews() {
  std::vector<CalibrationView> views;
  for (const std::string& path : LeftImagePaths()) {
    const cv::Mat grey = ReadGrey(path);
    if (grey.empty()) continue;
    const std::vector<cv::Point2f> corners = FindChessboardCorners(grey, kBoard);
    EXPECT_EQ(corners.size(), 54u) << path << ": board not found";
    if (corners.empty()) continue;
    views.push_back({fs::path(path).filename().string(), grey.size(), corners});
  }
  return views;
}

// A camera like a webcam's, with a lens that bends straight lines visibly.
Camera KnownCamera() {
  Camera camera;
  camera.width = 640;
  camera.height = 480;
  camera.fx = 812.5;
  camera.fy = 806.0;
  camera.cx = 331.25;
  camera.cy = 228.75;
  camera.distortion_count = 5;
  camera.distortion = {-0.28, 0.11, 0.0012, -0.0008, -0.02, 0, 0, 0};
  return camera;
}

// Board poses seen whole by CAMERA: tilted up to about 40 degrees, 0.35 to 0.7 m away; each as
// camera-from-board rotation vector and translation.
struct Pose {
  Eigen::Vector3d rotation, translation;
};

Eigen::Vector3d BoardToCamera(const Pose& pose, const cv::Point3f& p) {
  return RotationFromVector(pose.rotation) * Eigen::Vector3d(p.x, p.y, p.z) + pose.translation;
}

std::vector<Pose> BoardPoses(const Camera& camera, const Chessboard& board, int count,
                             unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> tilt(-0.7, 0.7), turn(-0.3, 0.3), depth(0.35, 0.7),
      lateral(-0.5, 0.5);
  const std::vector<cv::Point3f> points = ChessboardPoints(board);
  const Eigen::Vector3d centre(board.columns - 1, board.rows - 1, 0);
  std::vector<Pose> poses;
  while (static_cast<int>(poses.size()) < count) {
    Pose pose;
    pose.rotation = Eigen::Vector3d(tilt(rng), tilt(rng), turn(rng));
    const double z = depth(rng);
    // The board's centre at (x, y, z), so that it is in the picture.
    const Eigen::Vector3d at(lateral(rng) * 0.3 * z, lateral(rng) * 0.25 * z, z);
    pose.translation = at - RotationFromVector(pose.rotation) * (centre * 0.5 * board.square_size);
    bool inside = true;
    for (const cv::Point3f& p : points) {
      const Eigen::Vector3d q = BoardToCamera(pose, p);
      inside = inside && q.z() > 0.1 && camera.Contains(camera.Project(q), 20);
    }
    if (inside) poses.push_back(pose);
  }
  return poses;
}

// The views CAMERA sees of BOARD at POSES, projected through mimic's camera model, with Gaussian
// noise of NOISE px on every corner.
std::vector<CalibrationView> ProjectedViews(const Camera& camera, const Chessboard& board,
                                            const std::vector<Pose>& poses, double noise,
                                            unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> gauss(0.0, noise > 0 ? noise : 1.0);
  std::vector<CalibrationView> views;
  for (size_t i = 0; i < poses.size(); ++i) {
    CalibrationView view{"pose " + std::to_string(i), cv::Size(camera.width, camera.height), {}};
    for (const cv::Point3f& p : ChessboardPoints(board)) {
      const Eigen::Vector2d pixel = camera.Project(BoardToCamera(poses[i], p));
      const double dx = noise > 0 ? gauss(rng) : 0, dy = noise > 0 ? gauss(rng) : 0;
      view.corners.emplace_back(static_cast<float>(pixel.x() + dx),
                                static_cast<float>(pixel.y() + dy));
    }
    views.push_back(view);
  }
  return views;
}

// BOARD printed with a white margin of one square, PX pixels per square.
cv::Mat BoardTexture(const Chessboard& board, int px) {
  const int squares_x = board.columns + 1, squares_y = board.rows + 1;
  cv::Mat texture((squares_y + 2) * px, (squares_x + 2) * px, CV_8UC1, cv::Scalar(255));
  for (int j = 0; j < squares_y; ++j) {
    for (int i = 0; i < squares_x; ++i) {
      if ((i + j) % 2 == 0) texture(cv::Rect((i + 1) * px, (j + 1) * px, px, px)).setTo(0);
    }
  }
  return texture;
}

// What a distortion-free CAMERA sees of BOARD at POSE in front of a grey wall: the printed board
// mapped through the plane's homography at 4x4 samples per pixel, averaged (anti-aliased edges),
// then a little out of focus (Gaussian, 1 px) and noisy (2 grey levels).
cv::Mat RenderBoard(const Camera& camera, const Chessboard& board, const Pose& pose, cv::RNG& rng) {
  constexpr int kSamples = 4, kPx = 128;
  const Camera fine = camera.Scaled(kSamples);
  const Eigen::Matrix3d r = RotationFromVector(pose.rotation);
  Eigen::Matrix3d plane;  // board (X, Y, 1) in metres -> camera
  plane << r.col(0), r.col(1), pose.translation;
  const Eigen::Matrix3d image_from_board = fine.Matrix() * plane;
  // Texture pixel centres: the board's corner X = -s is the first black square's left edge,
  // (1 px in from the margin) at texture edge coordinate kPx, pixel coordinate kPx - 0.5.
  const double scale = kPx / board.square_size;
  Eigen::Matrix3d texture_from_board;
  texture_from_board << scale, 0, 2 * kPx - 0.5, 0, scale, 2 * kPx - 0.5, 0, 0, 1;
  const Eigen::Matrix3d image_from_texture = image_from_board * texture_from_board.inverse();
  cv::Mat warp(3, 3, CV_64F);
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) warp.at<double>(i, j) = image_from_texture(i, j);
  }
  cv::Mat sampled, image;
  cv::warpPerspective(BoardTexture(board, kPx), sampled, warp, cv::Size(fine.width, fine.height),
                      cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(110));
  cv::resize(sampled, image, cv::Size(camera.width, camera.height), 0, 0, cv::INTER_AREA);
  cv::GaussianBlur(image, image, cv::Size(0, 0), 1.0);
  cv::Mat noisy(image.size(), CV_32F);
  rng.fill(noisy, cv::RNG::NORMAL, 0.0, 2.0);
  noisy += cv::Mat_<float>(image);
  noisy.convertTo(image, CV_8U);  // rounded and saturated
  return image;
}

// Frames from memory, named "frame N".
class MemorySource : public FrameSource {
 public:
  explicit MemorySource(std::vector<cv::Mat> images) : images_(std::move(images)) {}
  FrameStatus Next(Frame* frame, std::string* /*error*/) override {
    if (next_ >= images_.size()) return FrameStatus::kEnd;
    frame->index = static_cast<int>(next_);
    frame->grey = images_[next_];
    frame->name = "frame " + std::to_string(next_);
    ++next_;
    return FrameStatus::kOk;
  }
  int FrameCount() const override { return static_cast<int>(images_.size()); }
  double Fps() const override { return 30; }
  std::string Description() const override { return "memory"; }

 private:
  std::vector<cv::Mat> images_;
  size_t next_ = 0;
};

void ExpectErrorMentions(const std::function<void()>& call, const std::vector<std::string>& words) {
  try {
    call();
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    const std::string message = e.what();
    EXPECT_EQ(message.find('\n'), std::string::npos) << message;
    for (const std::string& word : words) {
      EXPECT_NE(message.find(word), std::string::npos) << "'" << word << "' not in: " << message;
    }
  }
}

TEST(CalibrationTest, ParsesBoardSizesStrictly) {
  int columns = 0, rows = 0;
  ASSERT_TRUE(ParseBoardSize("9x6", &columns, &rows));
  EXPECT_EQ(columns, 9);
  EXPECT_EQ(rows, 6);
  ASSERT_TRUE(ParseBoardSize("2x12", &columns, &rows));
  EXPECT_EQ(columns, 2);
  EXPECT_EQ(rows, 12);
  for (const char* bad : {"9x6junk", "1x6", "9x1", "0x0", "x6", "9x", "9X6", " 9x6", "9x6 ", "+9x6",
                          "9x-6", "", "9", "9x6x2", "9.0x6", "99999x6", "9,6"}) {
    columns = rows = -1;
    EXPECT_FALSE(ParseBoardSize(bad, &columns, &rows)) << "'" << bad << "'";
    EXPECT_EQ(columns, -1) << "'" << bad << "'";
  }
}

TEST(CalibrationTest, BoardPointsAreRowByRowOnThePlane) {
  const std::vector<cv::Point3f> points = ChessboardPoints(kBoard);
  ASSERT_EQ(points.size(), 54u);
  EXPECT_EQ(points[0], cv::Point3f(0, 0, 0));
  EXPECT_EQ(points[1], cv::Point3f(0.025f, 0, 0));
  EXPECT_EQ(points[9], cv::Point3f(0, 0.025f, 0));
  EXPECT_EQ(points[53], cv::Point3f(0.2f, 0.125f, 0));
}

// The real photographs: the figures OpenCV's own sample gets from them.
class OpenCvPhotosTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    views_ = new std::vector<CalibrationView>(LeftViews());
    result_ = new CalibrationResult(Calibrate(*views_, kBoard, 5));
  }
  static void TearDownTestSuite() {
    delete views_;
    delete result_;
  }
  static std::vector<CalibrationView>* views_;
  static CalibrationResult* result_;
};
std::vector<CalibrationView>* OpenCvPhotosTest::views_ = nullptr;
CalibrationResult* OpenCvPhotosTest::result_ = nullptr;

TEST_F(OpenCvPhotosTest, EveryBoardIsFound) {
  ASSERT_EQ(views_->size(), 13u);
  for (const CalibrationView& view : *views_) {
    EXPECT_EQ(view.image_size, cv::Size(640, 480)) << view.name;
    EXPECT_EQ(view.corners.size(), 54u) << view.name;
  }
}

TEST_F(OpenCvPhotosTest, CalibratesLikeOpenCvsSample) {
  const CalibrationResult& result = *result_;
  const Camera shipped = LoadCamera(kShippedCalibration);
  EXPECT_LT(result.rms, 0.5);
  EXPECT_GT(result.rms, 0.05);  // real photographs: not a perfect fit
  EXPECT_NEAR(result.camera.fx, shipped.fx, 0.01 * shipped.fx);
  EXPECT_NEAR(result.camera.fy, shipped.fy, 0.01 * shipped.fy);
  EXPECT_NEAR(result.camera.cx, shipped.cx, 0.01 * shipped.width);
  EXPECT_NEAR(result.camera.cy, shipped.cy, 0.01 * shipped.height);
  EXPECT_EQ(result.camera.width, 640);
  EXPECT_EQ(result.camera.height, 480);
  EXPECT_EQ(result.camera.distortion_count, 5);
  // The coefficients trade off against each other (k2 and k3 most); the distortions they describe
  // must agree: where each pixel's ray is moved to, in pixels at fx, over the image's middle (where
  // the photos show the board) and everywhere.
  double inner = 0, everywhere = 0;
  for (int y = 0; y < 480; y += 4) {
    for (int x = 0; x < 640; x += 4) {
      const Eigen::Vector2d n = shipped.Undistort(Eigen::Vector2d(x, y));
      const double d = (result.camera.Distort(n) - shipped.Distort(n)).norm() * shipped.fx;
      everywhere = std::max(everywhere, d);
      if (x >= 64 && x <= 576 && y >= 48 && y <= 432) inner = std::max(inner, d);
    }
  }
  EXPECT_LT(inner, 1.0);       // 0.67 px
  EXPECT_LT(everywhere, 6.0);  // 4.3 px, in the corners, which no photo shows the board in
  ASSERT_EQ(result.view_rms.size(), 13u);
  ASSERT_EQ(result.views.size(), 13u);
  EXPECT_EQ(result.views.front(), "left01.jpg");
  EXPECT_EQ(result.views.back(), "left14.jpg");
  // The total is the per-view errors' root mean square (each view has 54 corners).
  double sum = 0;
  for (const double e : result.view_rms) {
    EXPECT_GT(e, 0.0);
    EXPECT_LT(e, 1.5);
    sum += e * e;
  }
  EXPECT_NEAR(result.rms, std::sqrt(sum / 13), 1e-9);
  EXPECT_NO_THROW(CheckReprojectionError(result, 1.0));
}

TEST_F(OpenCvPhotosTest, WrittenFileLoadsBackWithTheSameNumbers) {
  const std::string path = TempDir("written") + "/camera.yaml";
  SaveCalibration(*result_, kBoard, path);
  EXPECT_FALSE(fs::exists(path + ".tmp"));
  const Camera loaded = LoadCamera(path);
  const Camera& camera = result_->camera;
  EXPECT_EQ(loaded.width, camera.width);
  EXPECT_EQ(loaded.height, camera.height);
  EXPECT_EQ(loaded.fx, camera.fx);
  EXPECT_EQ(loaded.fy, camera.fy);
  EXPECT_EQ(loaded.cx, camera.cx);
  EXPECT_EQ(loaded.cy, camera.cy);
  EXPECT_EQ(loaded.distortion, camera.distortion);
  EXPECT_EQ(loaded.distortion_count, 5);
  // How it was calibrated, as OpenCV's sample writes it.
  cv::FileStorage storage(path, cv::FileStorage::READ);
  ASSERT_TRUE(storage.isOpened());
  EXPECT_EQ(static_cast<int>(storage["nframes"]), 13);
  EXPECT_EQ(static_cast<int>(storage["board_width"]), 9);
  EXPECT_EQ(static_cast<int>(storage["board_height"]), 6);
  EXPECT_DOUBLE_EQ(static_cast<double>(storage["square_size"]), 0.025);
  EXPECT_DOUBLE_EQ(static_cast<double>(storage["avg_reprojection_error"]), result_->rms);
  cv::Mat per_view;
  storage["per_view_reprojection_errors"] >> per_view;
  ASSERT_EQ(per_view.total(), 13u);
  EXPECT_DOUBLE_EQ(per_view.at<double>(1), result_->view_rms[1]);
  const cv::FileNode names = storage["views"];
  ASSERT_TRUE(names.isSeq());
  ASSERT_EQ(names.size(), 13u);
  EXPECT_EQ(static_cast<std::string>(names[12]), "left14.jpg");
  EXPECT_FALSE(static_cast<std::string>(storage["calibration_time"]).empty());
}

TEST_F(OpenCvPhotosTest, ARealViewMovedIsMovedAndOneNumberedFromTheOtherEndIsNot) {
  const CalibrationView& view = views_->front();
  std::vector<cv::Point2f> shifted = view.corners,
                           reversed(view.corners.rbegin(), view.corners.rend());
  for (cv::Point2f& p : shifted) p += cv::Point2f(6, 8);  // 10 px
  EXPECT_NEAR(BoardDisplacement(shifted, view.corners, kBoard), 10.0, 1e-4);
  EXPECT_NEAR(BoardDisplacement(reversed, view.corners, kBoard), 0.0, 1e-9);
  EXPECT_TRUE(BoardMoved(shifted, {view}, kBoard, 9.0));
  EXPECT_FALSE(BoardMoved(shifted, {view}, kBoard, 11.0));
  EXPECT_FALSE(BoardMoved(reversed, {view}, kBoard, 1.0));
  // Against every view taken: near one of them is not new.
  CalibrationView far{"far", view.image_size, shifted};
  for (cv::Point2f& p : far.corners) p += cv::Point2f(100, 0);
  EXPECT_TRUE(BoardMoved(shifted, {far}, kBoard, 50.0));
  EXPECT_FALSE(BoardMoved(shifted, {far, view}, kBoard, 11.0));
  EXPECT_TRUE(BoardMoved(shifted, {}, kBoard, 1e9));  // the first view is always new
}

TEST(CalibrationTest, SquareBoardTurnedByAQuarterIsTheSameSighting) {
  const Chessboard square{5, 5, 0.03};
  std::vector<cv::Point2f> a, turned(25);
  for (int r = 0; r < 5; ++r) {
    for (int c = 0; c < 5; ++c) a.emplace_back(100.0f + 31 * c + 2 * r, 80.0f + 29 * r - c);
  }
  // Numbered from another corner, a quarter turn on.
  for (int r = 0; r < 5; ++r) {
    for (int c = 0; c < 5; ++c) turned[static_cast<size_t>(c * 5 + (4 - r))] = a[r * 5 + c];
  }
  EXPECT_NEAR(BoardDisplacement(turned, a, square), 0.0, 1e-9);
  EXPECT_NEAR(BoardDisplacement(a, turned, square), 0.0, 1e-9);
  // A 9x6 board has no quarter turns: the same numbers mean a displaced board.
  std::vector<cv::Point2f> wide(54), swapped(54);
  for (int i = 0; i < 54; ++i) wide[i] = cv::Point2f(10.0f * (i % 9), 10.0f * (i / 9));
  for (int i = 0; i < 54; ++i) swapped[i] = wide[(i * 7) % 54];
  EXPECT_GT(BoardDisplacement(swapped, wide, kBoard), 5.0);
}

// The estimator itself: a known camera, distortion included, from its exact projections of a
// board in 12 poses (float corners: exact to about 1e-5 px), and from projections 0.1 px off.
TEST(CalibrationTest, RecoversAKnownCamera) {
  const Camera truth = KnownCamera();
  const std::vector<Pose> poses = BoardPoses(truth, kBoard, 12, 21);
  const CalibrationResult exact = Calibrate(ProjectedViews(truth, kBoard, poses, 0, 0), kBoard, 5);
  EXPECT_LT(exact.rms, 1e-3);
  EXPECT_NEAR(exact.camera.fx, truth.fx, 1e-3);
  EXPECT_NEAR(exact.camera.fy, truth.fy, 1e-3);
  EXPECT_NEAR(exact.camera.cx, truth.cx, 1e-3);
  EXPECT_NEAR(exact.camera.cy, truth.cy, 1e-3);
  for (int i = 0; i < 5; ++i) {
    EXPECT_NEAR(exact.camera.distortion[i], truth.distortion[i], 1e-4) << "coefficient " << i;
  }

  const CalibrationResult noisy =
      Calibrate(ProjectedViews(truth, kBoard, poses, 0.1, 22), kBoard, 5);
  // 0.1 px on each axis is 0.14 px from the true corner.
  EXPECT_NEAR(noisy.rms, 0.1 * std::sqrt(2.0), 0.015);
  EXPECT_NEAR(noisy.camera.fx, truth.fx, 0.001 * truth.fx);
  EXPECT_NEAR(noisy.camera.fy, truth.fy, 0.001 * truth.fy);
  EXPECT_NEAR(noisy.camera.cx, truth.cx, 1.0);
  EXPECT_NEAR(noisy.camera.cy, truth.cy, 1.0);
}

// The whole chain on pictures: boards rendered through a known camera are found to a fraction of
// a pixel, and the calibration gives that camera back.
TEST(CalibrationTest, RecoversAKnownCameraFromRenderedBoards) {
  Camera truth = KnownCamera();
  truth.distortion_count = 0;  // the homography renderer draws straight lines
  truth.distortion.fill(0.0);
  const std::vector<Pose> poses = BoardPoses(truth, kBoard, 12, 31);
  cv::RNG rng(32);
  std::vector<CalibrationView> views;
  double corner_error = 0;
  for (size_t i = 0; i < poses.size(); ++i) {
    const cv::Mat image = RenderBoard(truth, kBoard, poses[i], rng);
    const std::vector<cv::Point2f> corners = FindChessboardCorners(image, kBoard);
    ASSERT_EQ(corners.size(), 54u) << "pose " << i;
    const std::vector<cv::Point3f> points = ChessboardPoints(kBoard);
    // Either numbering: compare with the nearer.
    std::vector<cv::Point2f> expected;
    for (const cv::Point3f& p : points) {
      const Eigen::Vector2d pixel = truth.Project(BoardToCamera(poses[i], p));
      expected.emplace_back(static_cast<float>(pixel.x()), static_cast<float>(pixel.y()));
    }
    corner_error = std::max(corner_error, BoardDisplacement(corners, expected, kBoard));
    views.push_back({"pose " + std::to_string(i), image.size(), corners});
  }
  EXPECT_LT(corner_error, 0.1);  // mean px per view, the worst view
  const CalibrationResult result = Calibrate(views, kBoard, 5);
  EXPECT_LT(result.rms, 0.1);
  EXPECT_NEAR(result.camera.fx, truth.fx, 0.002 * truth.fx);
  EXPECT_NEAR(result.camera.fy, truth.fy, 0.002 * truth.fy);
  EXPECT_NEAR(result.camera.cx, truth.cx, 1.0);
  EXPECT_NEAR(result.camera.cy, truth.cy, 1.0);
}

TEST(CalibrationTest, RefusesTooFewViews) {
  const Camera truth = KnownCamera();
  const std::vector<CalibrationView> views =
      ProjectedViews(truth, kBoard, BoardPoses(truth, kBoard, 4, 41), 0, 0);
  ExpectErrorMentions([&] { Calibrate(views, kBoard, 5); }, {"only 4 views", "5", "--min-views"});
  ExpectErrorMentions([&] { Calibrate({}, kBoard, 5); }, {"no view", "9x6"});
  EXPECT_NO_THROW(Calibrate(views, kBoard, 4));
}

TEST(CalibrationTest, RefusesAnErrorAboveTheLimit) {
  const Camera truth = KnownCamera();
  const std::vector<Pose> poses = BoardPoses(truth, kBoard, 8, 51);
  std::vector<CalibrationView> views = ProjectedViews(truth, kBoard, poses, 0.05, 52);
  // One view's corners 3 px off at random: a badly found board.
  std::mt19937 rng(53);
  std::normal_distribution<float> gauss(0, 3);
  for (cv::Point2f& p : views[5].corners) p += cv::Point2f(gauss(rng), gauss(rng));
  const CalibrationResult result = Calibrate(views, kBoard, 5);
  EXPECT_GT(result.rms, 1.0);
  ExpectErrorMentions([&] { CheckReprojectionError(result, 1.0); },
                      {"RMS reprojection error", "1.000", "--max-rms", "pose 5"});
  EXPECT_NO_THROW(CheckReprojectionError(result, result.rms + 0.01));
}

TEST(CalibrationTest, RefusesViewsOfDifferentSizesNamingTheView) {
  const Camera truth = KnownCamera();
  std::vector<CalibrationView> views =
      ProjectedViews(truth, kBoard, BoardPoses(truth, kBoard, 6, 61), 0, 0);
  views[3].name = "odd_one.png";
  views[3].image_size = cv::Size(800, 600);
  ExpectErrorMentions([&] { Calibrate(views, kBoard, 5); },
                      {"odd_one.png", "800x600", "640x480", "pose 0"});
  views[3].image_size = cv::Size(640, 480);
  views[3].corners.pop_back();
  ExpectErrorMentions([&] { Calibrate(views, kBoard, 5); }, {"odd_one.png", "53 corners"});
}

TEST(CalibrationTest, NoBoardInABlankOrNoisyImage) {
  const cv::Mat blank(480, 640, CV_8UC1, cv::Scalar(128));
  EXPECT_TRUE(FindChessboardCorners(blank, kBoard).empty());
  EXPECT_TRUE(FindChessboardCorners(blank, kBoard, /*fast=*/true).empty());
  cv::Mat noise(480, 640, CV_8UC1);
  cv::randu(noise, 0, 256);
  EXPECT_TRUE(FindChessboardCorners(noise, kBoard, true).empty());
  // A real board of another size is not this board.
  const cv::Mat photo = ReadGrey(LeftImagePaths().front());
  EXPECT_TRUE(FindChessboardCorners(photo, Chessboard{7, 5, 0.025}).empty());
  EXPECT_EQ(FindChessboardCorners(photo, kBoard, true).size(), 54u);
}

TEST(CalibrationTest, CaptureFromFilesTakesEveryImageShowingTheBoard) {
  const std::string folder = TempDir("files");
  const std::vector<std::string> paths = LeftImagePaths();
  for (int i = 0; i < 3; ++i) {
    fs::copy_file(paths[i], folder + "/" + fs::path(paths[i]).filename().string());
  }
  cv::imwrite(folder + "/left02b.png", cv::Mat(480, 640, CV_8UC1, cv::Scalar(200)));
  const std::unique_ptr<FrameSource> source = OpenFrameSource(folder);
  std::vector<std::string> seen;
  CaptureHooks hooks;
  hooks.on_frame = [&](const Frame& frame, const std::vector<cv::Point2f>& corners,
                       const std::vector<CalibrationView>&) {
    seen.push_back(frame.name + (corners.empty() ? " no" : " yes"));
    return -1;
  };
  const CaptureResult result = CaptureViews(*source, kBoard, {}, hooks);
  EXPECT_EQ(result.end, CaptureEnd::kSourceEnded);
  EXPECT_EQ(result.frames, 4);
  EXPECT_EQ(seen, (std::vector<std::string>{"left01.jpg yes", "left02.jpg yes", "left02b.png no",
                                            "left03.jpg yes"}));
  ASSERT_EQ(result.views.size(), 3u);
  EXPECT_EQ(result.views[2].name, "left03.jpg");
}

TEST(CalibrationTest, LiveCaptureTakesABoardHeldStillSomewhereNew) {
  const std::vector<std::string> paths = LeftImagePaths();
  const cv::Mat a = ReadGrey(paths[0]), b = ReadGrey(paths[1]), c = ReadGrey(paths[2]);
  const cv::Mat blank(480, 640, CV_8UC1, cv::Scalar(128));
  // a moving in (one frame), then held; b once (moving through); c held; a again, held.
  MemorySource source({a, blank, a, a, a, b, blank, c, c, a, a, c});
  CaptureOptions options;
  options.choose = true;
  options.fast = true;
  std::vector<bool> automatic;
  CaptureHooks hooks;
  hooks.on_view = [&](const std::vector<CalibrationView>&, bool is_automatic) {
    automatic.push_back(is_automatic);
  };
  const CaptureResult result = CaptureViews(source, kBoard, options, hooks);
  EXPECT_EQ(result.end, CaptureEnd::kSourceEnded);
  ASSERT_EQ(result.views.size(), 2u);
  EXPECT_EQ(result.views[0].name, "frame 3");  // a, the second frame it was still
  EXPECT_EQ(result.views[1].name, "frame 8");  // c; b never held still, a again not new
  EXPECT_EQ(automatic, (std::vector<bool>{true, true}));
}

TEST(CalibrationTest, LiveCaptureTakesAViewOnSpaceAndEndsOnQOrEnoughViews) {
  const std::vector<std::string> paths = LeftImagePaths();
  const cv::Mat a = ReadGrey(paths[0]), b = ReadGrey(paths[1]);
  const cv::Mat blank(480, 640, CV_8UC1, cv::Scalar(128));
  CaptureOptions options;
  options.choose = true;
  options.automatic = false;
  CaptureHooks hooks;
  int frames = 0;
  hooks.on_frame = [&](const Frame&, const std::vector<cv::Point2f>&,
                       const std::vector<CalibrationView>&) {
    ++frames;
    return frames == 1 || frames == 2 || frames == 3 ? ' ' : frames == 5 ? 'q' : -1;
  };
  {
    MemorySource source({a, blank, a, b, b, b, b});
    const CaptureResult result = CaptureViews(source, kBoard, options, hooks);
    EXPECT_EQ(result.end, CaptureEnd::kUserQuit);
    EXPECT_EQ(frames, 5);
    // Space on a board in sight takes it, new or not; on a blank frame nothing.
    ASSERT_EQ(result.views.size(), 2u);
    EXPECT_EQ(result.views[0].name, "frame 0");
    EXPECT_EQ(result.views[1].name, "frame 2");
  }
  frames = 0;
  options.automatic = true;
  options.max_views = 2;
  hooks.on_frame = nullptr;
  {
    MemorySource source({a, a, b, b, a, a});
    const CaptureResult result = CaptureViews(source, kBoard, options, hooks);
    EXPECT_EQ(result.end, CaptureEnd::kEnoughViews);
    EXPECT_EQ(result.frames, 4);
    EXPECT_EQ(result.views.size(), 2u);
  }
  std::atomic<bool> stop{true};
  hooks.stop = &stop;
  {
    MemorySource source({a, a, b});
    const CaptureResult result = CaptureViews(source, kBoard, options, hooks);
    EXPECT_EQ(result.end, CaptureEnd::kStopped);
    EXPECT_EQ(result.frames, 0);
  }
}

TEST(CalibrationTest, PreviewIsTheImageInColourWithTheBoardDrawn) {
  const cv::Mat photo = ReadGrey(LeftImagePaths().front());
  const std::vector<cv::Point2f> corners = FindChessboardCorners(photo, kBoard);
  const cv::Mat plain = DrawCalibrationPreview(photo, kBoard, {}, {}, "");
  const cv::Mat drawn = DrawCalibrationPreview(photo, kBoard, corners, {}, "1 of 15 views");
  ASSERT_EQ(drawn.size(), photo.size());
  EXPECT_EQ(drawn.type(), CV_8UC3);
  cv::Mat grey;
  cv::cvtColor(plain, grey, cv::COLOR_BGR2GRAY);
  EXPECT_EQ(cv::norm(grey, photo, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(drawn, plain, cv::NORM_L1), 0.0);
}

TEST(CaptureViews, OutOfRangeOptionsAreNamed) {
  CaptureOptions options;
  std::string why;
  EXPECT_TRUE(options.IsValid(&why));
  options.max_views = 0;
  EXPECT_FALSE(options.IsValid(&why));
  EXPECT_EQ(why, "max_views must be at least 1, got 0");
  options = {};
  options.max_still_px = 0;
  EXPECT_FALSE(options.IsValid(&why));
  EXPECT_NE(why.find("max_still_px"), std::string::npos) << why;
}

}  // namespace
}  // namespace mimic
