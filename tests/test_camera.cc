#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <random>
#include <string>
#include <vector>

#include "mimic/core/camera.h"
#include "mimic/core/error.h"

namespace mimic {
namespace {

namespace fs = std::filesystem;

const std::string kRealFile = MIMIC_DATA_DIR "/cameras/opencv_left_intrinsics.yml";

std::string TempPath(const std::string& name) {
  const fs::path dir = fs::path(MIMIC_TEST_TMP_DIR) / "camera";
  fs::create_directories(dir);
  return (dir / name).string();
}

void WriteFile(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
  ASSERT_TRUE(out.good()) << path;
}

Camera BaseCamera() {
  Camera camera;
  camera.width = 640;
  camera.height = 480;
  camera.fx = 520.0;
  camera.fy = 515.0;
  camera.cx = 322.5;
  camera.cy = 241.0;
  return camera;
}

// Plausible lens distortion, with `count` coefficients (OpenCV's order).
Camera RandomDistortedCamera(std::mt19937& rng, int count) {
  auto uniform = [&rng](double limit) {
    return std::uniform_real_distribution<double>(-limit, limit)(rng);
  };
  Camera camera = BaseCamera();
  camera.distortion_count = count;
  camera.distortion[0] = uniform(0.3);
  camera.distortion[1] = uniform(0.1);
  camera.distortion[2] = uniform(2e-3);
  camera.distortion[3] = uniform(2e-3);
  if (count >= 5) camera.distortion[4] = uniform(0.05);
  if (count == 8) {
    camera.distortion[5] = uniform(0.2);
    camera.distortion[6] = uniform(0.05);
    camera.distortion[7] = uniform(0.02);
  }
  return camera;
}

// A point in front of the camera, inside a field of view of about +-31 deg.
Eigen::Vector3d RandomPoint(std::mt19937& rng) {
  std::uniform_real_distribution<double> lateral(-0.6, 0.6), depth(0.5, 5.0);
  const double z = depth(rng);
  return {lateral(rng) * z, lateral(rng) * z, z};
}

cv::Mat DistortionMat(const Camera& camera) {
  cv::Mat d(camera.distortion_count, 1, CV_64F);
  for (int i = 0; i < camera.distortion_count; ++i) d.at<double>(i) = camera.distortion[i];
  return d;
}

cv::Mat CameraMat(const Camera& camera) {
  return (cv::Mat_<double>(3, 3) << camera.fx, 0, camera.cx, 0, camera.fy, camera.cy, 0, 0, 1);
}

// Expects LoadCamera(path) to throw a one-line mimic::Error naming the file
// and `field`.
void ExpectLoadError(const std::string& path, const std::string& field) {
  try {
    LoadCamera(path);
    ADD_FAILURE() << "no error for " << path;
  } catch (const Error& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find(path), std::string::npos) << message;
    EXPECT_NE(message.find(field), std::string::npos) << message;
    EXPECT_EQ(message.find('\n'), std::string::npos) << message;
  }
}

// A calibration file with the given camera_matrix and distortion text.
std::string CalibrationText(const std::string& width, const std::string& matrix_data,
                            const std::string& distortion) {
  return "%YAML:1.0\n---\nimage_width: " + width +
         "\nimage_height: 480\n"
         "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ " +
         matrix_data + " ]\n" + distortion;
}

const char kGoodMatrix[] = "500., 0., 320., 0., 500., 240., 0., 0., 1.";

std::string DistortionText(int rows, int cols, int count) {
  std::string data;
  for (int i = 0; i < count; ++i) data += (i ? ", " : "") + std::string("1.0e-2");
  return "distortion_coefficients: !!opencv-matrix\n   rows: " + std::to_string(rows) +
         "\n   cols: " + std::to_string(cols) + "\n   dt: d\n   data: [ " + data + " ]\n";
}

TEST(CameraTest, ProjectMatchesOpenCv) {
  std::mt19937 rng(42);
  for (const int count : {4, 5, 8}) {
    for (int trial = 0; trial < 20; ++trial) {
      const Camera camera = RandomDistortedCamera(rng, count);
      std::vector<cv::Point3d> points;
      for (int i = 0; i < 50; ++i) {
        const Eigen::Vector3d p = RandomPoint(rng);
        points.emplace_back(p.x(), p.y(), p.z());
      }
      std::vector<cv::Point2d> expected;
      cv::projectPoints(points, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), CameraMat(camera),
                        DistortionMat(camera), expected);
      for (size_t i = 0; i < points.size(); ++i) {
        const Eigen::Vector2d pixel =
            camera.Project(Eigen::Vector3d(points[i].x, points[i].y, points[i].z));
        EXPECT_NEAR(pixel.x(), expected[i].x, 1e-9) << "count " << count;
        EXPECT_NEAR(pixel.y(), expected[i].y, 1e-9) << "count " << count;
      }
    }
  }
}

TEST(CameraTest, ProjectWithoutDistortionIsPinhole) {
  const Camera camera = BaseCamera();
  EXPECT_FALSE(camera.HasDistortion());
  const Eigen::Vector2d pixel = camera.Project(Eigen::Vector3d(0.2, -0.1, 2.0));
  EXPECT_DOUBLE_EQ(pixel.x(), 520.0 * 0.1 + 322.5);
  EXPECT_DOUBLE_EQ(pixel.y(), 515.0 * -0.05 + 241.0);
  const Eigen::Vector3d homogeneous = camera.Matrix() * Eigen::Vector3d(0.2, -0.1, 2.0);
  EXPECT_LT((homogeneous.hnormalized() - pixel).norm(), 1e-12);
}

TEST(CameraTest, HasDistortion) {
  Camera camera = BaseCamera();
  camera.distortion_count = 5;  // five zeros: the lens is still ideal
  EXPECT_FALSE(camera.HasDistortion());
  camera.distortion[4] = 1e-3;
  EXPECT_TRUE(camera.HasDistortion());
}

TEST(CameraTest, MatrixLayout) {
  Eigen::Matrix3d expected;
  expected << 520.0, 0, 322.5, 0, 515.0, 241.0, 0, 0, 1;
  EXPECT_EQ(BaseCamera().Matrix(), expected);
}

TEST(CameraTest, UndistortInvertsProject) {
  std::mt19937 rng(7);
  for (const int count : {0, 4, 5, 8}) {
    for (int trial = 0; trial < 20; ++trial) {
      const Camera camera = count ? RandomDistortedCamera(rng, count) : BaseCamera();
      for (int i = 0; i < 50; ++i) {
        const Eigen::Vector3d p = RandomPoint(rng);
        const Eigen::Vector2d pixel = camera.Project(p);
        const Eigen::Vector2d n = camera.Undistort(pixel);
        EXPECT_LT((n - p.hnormalized()).norm(), 1e-11) << "count " << count;
        // Distort(Undistort(pixel)) lands back on the pixel.
        const Eigen::Vector2d back = camera.Project(Eigen::Vector3d(n.x(), n.y(), 1.0));
        EXPECT_LT((back - pixel).norm(), 1e-9) << "count " << count;
      }
    }
  }
}

TEST(CameraTest, UndistortAgreesWithOpenCv) {
  // OpenCV's fixed-point iteration with a tight criterion: a loose tolerance,
  // since it converges only linearly.
  std::mt19937 rng(8);
  const Camera camera = RandomDistortedCamera(rng, 8);
  std::vector<cv::Point2d> pixels, expected;
  for (int i = 0; i < 50; ++i) {
    const Eigen::Vector2d pixel = camera.Project(RandomPoint(rng));
    pixels.emplace_back(pixel.x(), pixel.y());
  }
  cv::undistortPoints(
      pixels, expected, CameraMat(camera), DistortionMat(camera), cv::noArray(), cv::noArray(),
      cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 200, 1e-12));
  for (size_t i = 0; i < pixels.size(); ++i) {
    const Eigen::Vector2d n = camera.Undistort(Eigen::Vector2d(pixels[i].x, pixels[i].y));
    EXPECT_NEAR(n.x(), expected[i].x, 1e-6);
    EXPECT_NEAR(n.y(), expected[i].y, 1e-6);
  }
}

TEST(CameraTest, UndistortRealLensAcrossTheImage) {
  // The real calibration has strong barrel distortion (k1 = -0.27); every
  // pixel of the image, corners included, must invert.
  const Camera camera = LoadCamera(kRealFile);
  for (double v = -0.5; v <= camera.height - 0.5; v += 23.5) {
    for (double u = -0.5; u <= camera.width - 0.5; u += 31.5) {
      const Eigen::Vector2d pixel(u, v);
      const Eigen::Vector2d n = camera.Undistort(pixel);
      const Eigen::Vector2d back = camera.Project(Eigen::Vector3d(n.x(), n.y(), 1.0));
      EXPECT_LT((back - pixel).norm(), 1e-9) << pixel.transpose();
    }
  }
}

TEST(CameraTest, UnprojectInvertsProject) {
  std::mt19937 rng(9);
  const Camera camera = RandomDistortedCamera(rng, 5);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector3d p = RandomPoint(rng);
    EXPECT_LT((camera.Unproject(camera.Project(p), p.z()) - p).norm(), 1e-10 * p.z());
  }
}

TEST(CameraTest, Contains) {
  const Camera camera = BaseCamera();
  EXPECT_TRUE(camera.Contains({0, 0}));
  EXPECT_TRUE(camera.Contains({-0.5, -0.5}));
  EXPECT_TRUE(camera.Contains({639.5, 479.5}));
  EXPECT_FALSE(camera.Contains({-0.51, 10}));
  EXPECT_FALSE(camera.Contains({10, 479.51}));
  EXPECT_FALSE(camera.Contains({639.6, 10}));
  EXPECT_TRUE(camera.Contains({2.5, 2.5}, 3.0));
  EXPECT_FALSE(camera.Contains({2.4, 100}, 3.0));
  EXPECT_FALSE(camera.Contains({636.6, 100}, 3.0));
  EXPECT_FALSE(camera.Contains({std::nan(""), 100}));
}

TEST(CameraTest, ScaledIsConsistent) {
  std::mt19937 rng(10);
  const Camera camera = RandomDistortedCamera(rng, 5);
  for (const double factor : {0.5, 0.25, 2.0, 1.5}) {
    const Camera scaled = camera.Scaled(factor);
    EXPECT_EQ(scaled.width, static_cast<int>(std::lround(640 * factor)));
    EXPECT_EQ(scaled.height, static_cast<int>(std::lround(480 * factor)));
    EXPECT_EQ(scaled.distortion, camera.distortion);
    EXPECT_EQ(scaled.distortion_count, camera.distortion_count);
    for (int i = 0; i < 20; ++i) {
      const Eigen::Vector3d p = RandomPoint(rng);
      const Eigen::Vector2d expected = (camera.Project(p).array() + 0.5) * factor - 0.5;
      EXPECT_LT((scaled.Project(p) - expected).norm(), 1e-9);
    }
  }
  // The image's outer corner stays the image's outer corner.
  const Camera half = camera.Scaled(0.5);
  EXPECT_DOUBLE_EQ(half.cx, (camera.cx + 0.5) * 0.5 - 0.5);
  const Camera back = half.Scaled(2.0);
  EXPECT_NEAR(back.cx, camera.cx, 1e-12);
  EXPECT_NEAR(back.cy, camera.cy, 1e-12);
  EXPECT_NEAR(back.fx, camera.fx, 1e-12);
  EXPECT_EQ(back.width, camera.width);
}

TEST(CameraTest, ProjectPassesJets) {
  using Jet = ceres::Jet<double, 3>;
  std::mt19937 rng(11);
  for (const int count : {0, 5, 8}) {
    const Camera camera = count ? RandomDistortedCamera(rng, count) : BaseCamera();
    for (int i = 0; i < 10; ++i) {
      const Eigen::Vector3d p = RandomPoint(rng);
      const Vector3<Jet> jp(Jet(p.x(), 0), Jet(p.y(), 1), Jet(p.z(), 2));
      const Vector2<Jet> pixel = camera.Project(jp);
      const Eigen::Vector2d value = camera.Project(p);
      // Not bit-equal: Jet divides by multiplying with the reciprocal.
      EXPECT_NEAR(pixel.x().a, value.x(), 1e-12);
      EXPECT_NEAR(pixel.y().a, value.y(), 1e-12);
      const double h = 1e-6;
      for (int k = 0; k < 3; ++k) {
        const Eigen::Vector3d dp = Eigen::Vector3d::Unit(k) * h;
        const Eigen::Vector2d numeric =
            (camera.Project(Eigen::Vector3d(p + dp)) - camera.Project(Eigen::Vector3d(p - dp))) /
            (2 * h);
        // Central difference: error O(h^2 f''') plus rounding ~1e-16 * 300 / h.
        EXPECT_NEAR(pixel.x().v[k], numeric.x(), 1e-4 * (1 + std::fabs(numeric.x())));
        EXPECT_NEAR(pixel.y().v[k], numeric.y(), 1e-4 * (1 + std::fabs(numeric.y())));
      }
    }
  }
}

TEST(CameraTest, LoadsRealOpenCvFile) {
  const Camera camera = LoadCamera(kRealFile);
  EXPECT_EQ(camera.width, 640);
  EXPECT_EQ(camera.height, 480);
  EXPECT_DOUBLE_EQ(camera.fx, 535.91573396163199);
  EXPECT_DOUBLE_EQ(camera.fy, 535.91573396163199);
  EXPECT_DOUBLE_EQ(camera.cx, 342.28315473308373);
  EXPECT_DOUBLE_EQ(camera.cy, 235.57082909788173);
  EXPECT_EQ(camera.distortion_count, 5);
  EXPECT_DOUBLE_EQ(camera.distortion[0], -0.26637260909660682);
  EXPECT_DOUBLE_EQ(camera.distortion[1], -0.038588898922304653);
  EXPECT_DOUBLE_EQ(camera.distortion[2], 0.0017831947042852964);
  EXPECT_DOUBLE_EQ(camera.distortion[3], -0.00028122100441115472);
  EXPECT_DOUBLE_EQ(camera.distortion[4], 0.23839153080878486);
  for (int i = 5; i < 8; ++i) EXPECT_EQ(camera.distortion[i], 0.0);
  EXPECT_TRUE(camera.HasDistortion());
}

void ExpectSameCamera(const Camera& a, const Camera& b) {
  EXPECT_EQ(a.width, b.width);
  EXPECT_EQ(a.height, b.height);
  EXPECT_EQ(a.fx, b.fx);
  EXPECT_EQ(a.fy, b.fy);
  EXPECT_EQ(a.cx, b.cx);
  EXPECT_EQ(a.cy, b.cy);
  EXPECT_EQ(a.distortion, b.distortion);
  EXPECT_EQ(a.distortion_count, b.distortion_count);
}

TEST(CameraTest, SaveLoadRoundTrip) {
  std::mt19937 rng(12);
  const std::string path = TempPath("round_trip.yml");
  for (const int count : {0, 4, 5, 8}) {
    Camera camera = count ? RandomDistortedCamera(rng, count) : BaseCamera();
    camera.fx = 535.91573396163199;  // needs all 17 digits to come back
    SaveCamera(camera, path);
    EXPECT_FALSE(fs::exists(path + ".tmp"));
    ExpectSameCamera(LoadCamera(path), camera);
  }
  const Camera real = LoadCamera(kRealFile);
  SaveCamera(real, path);
  ExpectSameCamera(LoadCamera(path), real);
}

TEST(CameraTest, SavedFileIsWhatOpenCvToolsRead) {
  std::mt19937 rng(13);
  const Camera camera = RandomDistortedCamera(rng, 8);
  const std::string path = TempPath("for_opencv.yml");
  SaveCamera(camera, path);
  cv::FileStorage storage(path, cv::FileStorage::READ);
  ASSERT_TRUE(storage.isOpened());
  EXPECT_EQ(static_cast<int>(storage["image_width"]), 640);
  EXPECT_EQ(static_cast<int>(storage["image_height"]), 480);
  cv::Mat k, d;
  storage["camera_matrix"] >> k;
  storage["distortion_coefficients"] >> d;
  EXPECT_EQ(k.type(), CV_64F);
  EXPECT_EQ(k.rows, 3);
  EXPECT_EQ(k.cols, 3);
  EXPECT_EQ(cv::norm(k, CameraMat(camera), cv::NORM_INF), 0.0);
  EXPECT_EQ(d.type(), CV_64F);
  EXPECT_EQ(d.rows, 8);
  EXPECT_EQ(d.cols, 1);
  EXPECT_EQ(cv::norm(d, DistortionMat(camera), cv::NORM_INF), 0.0);
}

TEST(CameraTest, LoadsRowVectorAndEmptyDistortion) {
  const std::string path = TempPath("row.yml");
  WriteFile(path, CalibrationText("640", kGoodMatrix, DistortionText(1, 4, 4)));
  Camera camera = LoadCamera(path);
  EXPECT_EQ(camera.distortion_count, 4);
  EXPECT_EQ(camera.distortion[3], 1e-2);
  EXPECT_EQ(camera.distortion[4], 0.0);

  WriteFile(path, CalibrationText("640", kGoodMatrix,
                                  "distortion_coefficients: !!opencv-matrix\n   rows: 0\n"
                                  "   cols: 0\n   dt: u\n   data: []\n"));
  camera = LoadCamera(path);
  EXPECT_EQ(camera.distortion_count, 0);
  EXPECT_FALSE(camera.HasDistortion());

  WriteFile(path, CalibrationText("640", kGoodMatrix, ""));
  camera = LoadCamera(path);
  EXPECT_EQ(camera.distortion_count, 0);
  EXPECT_EQ(camera.fx, 500.0);
  EXPECT_EQ(camera.cy, 240.0);
}

// What opencv_interactive-calibration (OpenCV 4.6, apps/interactive-calibration,
// calibDataController::saveCurrentCameraParameters) writes, the same way: it insists on .xml.
void WriteInteractiveCalibrationFile(const std::string& path, const Camera& camera) {
  cv::FileStorage writer(path, cv::FileStorage::WRITE);
  ASSERT_TRUE(writer.isOpened()) << path;
  writer << "calibrationDate"
         << "Mon Jan  1 12:00:00 2024";
  writer << "framesCount" << 22;
  writer << "cameraResolution" << cv::Size(camera.width, camera.height);
  writer << "cameraMatrix" << CameraMat(camera);
  writer << "cameraMatrix_std_dev" << cv::Mat(4, 1, CV_64F, cv::Scalar(0.5));
  cv::Mat distortion = DistortionMat(camera).t();  // calibrateCamera's 1x5
  writer << "dist_coeffs" << distortion;
  writer << "dist_coeffs_std_dev" << cv::Mat(5, 1, CV_64F, cv::Scalar(0.01));
  writer << "avg_reprojection_error" << 0.31;
  writer.release();
}

TEST(CameraTest, LoadsOpenCvInteractiveCalibrationFiles) {
  std::mt19937 rng(14);
  const Camera camera = RandomDistortedCamera(rng, 5);
  for (const char* name : {"interactive.xml", "interactive.yaml"}) {
    const std::string path = TempPath(name);
    WriteInteractiveCalibrationFile(path, camera);
    ExpectSameCamera(LoadCamera(path), camera);
  }
  // Its resolution is [width, height]; anything else is refused by name.
  const std::string path = TempPath("interactive_bad.yaml");
  const std::string matrix =
      "cameraMatrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
      "   data: [ " +
      std::string(kGoodMatrix) + " ]\n";
  WriteFile(path, "%YAML:1.0\n---\ncameraResolution: [ 640, 480, 3 ]\n" + matrix);
  ExpectLoadError(path, "cameraResolution");
  WriteFile(path, "%YAML:1.0\n---\ncameraResolution: [ 640, -480 ]\n" + matrix);
  ExpectLoadError(path, "cameraResolution[1]");
  WriteFile(path, "%YAML:1.0\n---\ncameraResolution: [ 640, 480 ]\n");
  ExpectLoadError(path, "camera_matrix");
  WriteFile(path, "%YAML:1.0\n---\ncameraResolution: [ 640, 480 ]\n" + matrix +
                      "dist_coeffs: !!opencv-matrix\n   rows: 1\n   cols: 3\n   dt: d\n"
                      "   data: [ 0.1, 0.2, 0.3 ]\n");
  ExpectLoadError(path, "dist_coeffs");
  WriteFile(path, "%YAML:1.0\n---\ncameraResolution: [ 320, 240 ]\n" + matrix);
  const Camera no_distortion = LoadCamera(path);
  EXPECT_EQ(no_distortion.width, 320);
  EXPECT_EQ(no_distortion.height, 240);
  EXPECT_EQ(no_distortion.fx, 500.0);
  EXPECT_EQ(no_distortion.distortion_count, 0);
}

TEST(CameraTest, StandardNamesWinOverInteractiveCalibrationNames) {
  const std::string path = TempPath("both_names.yaml");
  WriteFile(path, CalibrationText("640", kGoodMatrix, DistortionText(4, 1, 4)) +
                      "cameraResolution: [ 1280, 720 ]\n"
                      "cameraMatrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
                      "   data: [ 900., 0., 640., 0., 900., 360., 0., 0., 1. ]\n"
                      "dist_coeffs: !!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: d\n"
                      "   data: [ 0.5, 0.5, 0.5, 0.5, 0.5 ]\n");
  const Camera camera = LoadCamera(path);
  EXPECT_EQ(camera.width, 640);
  EXPECT_EQ(camera.height, 480);
  EXPECT_EQ(camera.fx, 500.0);
  EXPECT_EQ(camera.cx, 320.0);
  EXPECT_EQ(camera.distortion_count, 4);
  EXPECT_EQ(camera.distortion[0], 1e-2);
}

TEST(CameraTest, SavedCalibrationRecordIsWrittenAndIgnoredOnLoading) {
  std::mt19937 rng(15);
  const Camera camera = RandomDistortedCamera(rng, 5);
  CalibrationRecord record;
  record.calibration_time = "2024-01-01 12:00:00 +0000";
  record.board_width = 9;
  record.board_height = 6;
  record.square_size = 0.025;
  record.avg_reprojection_error = 0.25;
  record.per_view_reprojection_errors = {0.2, 0.3};
  record.views = {"a.png", "001.png"};
  const std::string path = TempPath("record.yml");
  SaveCamera(camera, path, &record);
  ExpectSameCamera(LoadCamera(path), camera);
  cv::FileStorage storage(path, cv::FileStorage::READ);
  ASSERT_TRUE(storage.isOpened());
  EXPECT_EQ(static_cast<std::string>(storage["calibration_time"]), record.calibration_time);
  EXPECT_EQ(static_cast<int>(storage["nframes"]), 2);
  EXPECT_EQ(static_cast<int>(storage["board_width"]), 9);
  EXPECT_EQ(static_cast<int>(storage["board_height"]), 6);
  EXPECT_EQ(static_cast<double>(storage["square_size"]), 0.025);
  EXPECT_EQ(static_cast<double>(storage["avg_reprojection_error"]), 0.25);
  cv::Mat per_view;
  storage["per_view_reprojection_errors"] >> per_view;
  ASSERT_EQ(per_view.total(), 2u);
  EXPECT_EQ(per_view.at<double>(1), 0.3);
  ASSERT_EQ(storage["views"].size(), 2u);
  EXPECT_EQ(static_cast<std::string>(storage["views"][1]), "001.png");
  // Without a record, the file is as before: the camera only.
  SaveCamera(camera, path);
  cv::FileStorage plain(path, cv::FileStorage::READ);
  EXPECT_TRUE(plain["nframes"].empty());
  EXPECT_TRUE(plain["views"].empty());
}

TEST(CameraTest, PrincipalPointOutsideTheImageIsAccepted) {
  const std::string path = TempPath("off_centre.yml");
  WriteFile(path, CalibrationText("640", "500., 0., 2000., 0., 500., -300., 0., 0., 1.", ""));
  EXPECT_EQ(LoadCamera(path).cx, 2000.0);
}

TEST(CameraErrorTest, MissingFile) {
  const std::string path = TempPath("does_not_exist.yml");
  fs::remove(path);
  ExpectLoadError(path, "");
}

TEST(CameraErrorTest, MalformedYaml) {
  const std::string path = TempPath("garbage.yml");
  WriteFile(path, std::string("\x01\x02{{{ ]]] :: : -\n  - [ \n"));
  ExpectLoadError(path, "");
  WriteFile(path, "just some words\n");
  ExpectLoadError(path, "");
}

TEST(CameraErrorTest, MissingCameraMatrix) {
  const std::string path = TempPath("no_matrix.yml");
  WriteFile(path, "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\n");
  ExpectLoadError(path, "camera_matrix");
}

TEST(CameraErrorTest, MissingOrBadSize) {
  const std::string path = TempPath("bad_size.yml");
  WriteFile(path, CalibrationText("-640", kGoodMatrix, ""));
  ExpectLoadError(path, "image_width");
  WriteFile(path, CalibrationText("0", kGoodMatrix, ""));
  ExpectLoadError(path, "image_width");
  WriteFile(path, CalibrationText("640.5", kGoodMatrix, ""));
  ExpectLoadError(path, "image_width");
  WriteFile(path, CalibrationText("200000", kGoodMatrix, ""));  // before anything is allocated
  ExpectLoadError(path, "image_width: must be at most 16384 pixels, got 200000");
  WriteFile(path, "%YAML:1.0\n---\nimage_width: 640\n");
  ExpectLoadError(path, "image_height");
  // Each side allowed, the area not: 268 megapixels (800 MB a colour frame).
  WriteFile(path,
            "%YAML:1.0\n---\nimage_width: 16384\nimage_height: 16384\n"
            "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
            "   data: [ 500., 0., 320., 0., 500., 240., 0., 0., 1. ]\n");
  ExpectLoadError(path, "image_width x image_height: 16384 x 16384 pixels, more than 134217728");
  WriteFile(path, "%YAML:1.0\n---\ncameraResolution: [ 16384, 16384 ]\n");
  ExpectLoadError(path, "cameraResolution: 16384 x 16384 pixels, more than 134217728 in all");
}

TEST(CameraErrorTest, WrongNumberOfDistortionCoefficients) {
  const std::string path = TempPath("bad_distortion.yml");
  for (const int count : {1, 3, 6, 7, 12, 14}) {
    WriteFile(path, CalibrationText("640", kGoodMatrix, DistortionText(count, 1, count)));
    ExpectLoadError(path, "distortion_coefficients");
  }
  // Thin prism and tilt models are named as such.
  try {
    LoadCamera(path);
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("14"), std::string::npos) << e.what();
  }
  WriteFile(path, CalibrationText("640", kGoodMatrix, DistortionText(2, 4, 8)));
  ExpectLoadError(path, "distortion_coefficients");
  WriteFile(path, CalibrationText("640", kGoodMatrix, "distortion_coefficients: [0.1, 0.2]\n"));
  ExpectLoadError(path, "distortion_coefficients");
}

TEST(CameraErrorTest, NonFiniteValues) {
  const std::string path = TempPath("nan.yml");
  WriteFile(path, CalibrationText("640", "500., 0., 320., 0., .nan, 240., 0., 0., 1.", ""));
  ExpectLoadError(path, "camera_matrix");
  WriteFile(path, CalibrationText("640", "500., 0., .inf, 0., 500., 240., 0., 0., 1.", ""));
  ExpectLoadError(path, "camera_matrix");
  WriteFile(path, CalibrationText("640", kGoodMatrix,
                                  "distortion_coefficients: !!opencv-matrix\n   rows: 4\n"
                                  "   cols: 1\n   dt: d\n   data: [ 0.1, .nan, 0., 0. ]\n"));
  ExpectLoadError(path, "distortion_coefficients");
}

TEST(CameraErrorTest, ImpossibleCameraMatrix) {
  const std::string path = TempPath("bad_matrix.yml");
  const char* bad[] = {
      "-500., 0., 320., 0., 500., 240., 0., 0., 1.",  // negative fx
      "500., 0., 320., 0., 0., 240., 0., 0., 1.",     // zero fy
      "500., 0.5, 320., 0., 500., 240., 0., 0., 1.",  // skew
      "500., 0., 320., 0., 500., 240., 0., 0., 2.",   // not normalised
      "500., 0., 320., 0., 500., 240., 1., 0., 1.",   // last row
  };
  for (const char* data : bad) {
    WriteFile(path, CalibrationText("640", data, ""));
    ExpectLoadError(path, "camera_matrix");
  }
  // Not 3x3.
  WriteFile(path,
            "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\n"
            "camera_matrix: !!opencv-matrix\n   rows: 2\n   cols: 3\n   dt: d\n"
            "   data: [ 500., 0., 320., 0., 500., 240. ]\n");
  ExpectLoadError(path, "camera_matrix");
  // Not a matrix at all.
  WriteFile(path, "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\ncamera_matrix: 5\n");
  ExpectLoadError(path, "camera_matrix");
}

// Found by fuzzing (tests/fuzz/regressions/camera/): a matrix whose shape
// its data cannot fill is refused before OpenCV allocates the shape (80 GB
// here), and layouts on which OpenCV's YAML parser loops forever are refused
// before it sees them.
TEST(CameraErrorTest, HugeMatricesAndLayoutsThatHangOpenCvAreRefused) {
  const std::string path = TempPath("huge.yml");
  WriteFile(path,
            "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\ncamera_matrix: "
            "!!opencv-matrix\n   rows: 100000\n   cols: 100000\n   dt: d\n   data: [ 1. ]\n");
  ExpectLoadError(path, "camera_matrix: rows x cols x channels is 100000 x 100000 x 1");
  WriteFile(path, CalibrationText("640", kGoodMatrix,
                                  "distortion_coefficients: !!opencv-matrix\n   rows: 100000\n"
                                  "   cols: 100000\n   dt: d\n   data: [ 0. ]\n"));
  ExpectLoadError(path, "distortion_coefficients");
  const std::string cases[][2] = {
      {"%YAML:1.0\n----r.3\n]\ntrv-r.3\n", "line 2: '---' must be alone on its line"},
      {"%YAML:1.0\n   -\n      a v:2\ns:\n   -\n      na\n", "line 2: the top level must be a map"},
      {"%YAML:1.0\nimage_width: 640\n...\n-x\n", "line 3: '...'"},
      {"%YAML:1.0\n---\nimage_width: 640\n---\n-x\n", "line 4: a second document"},
      {"%YAML:1.0\nimage_width: " + std::string(100000, '[') + "\n", "line 2: brackets nested"},
      {"%YAML:1.0\n: 640\n", "not valid YAML"},  // OpenCV threw std::length_error
      {std::string("%YAML:1.0\n# a\x01\0b\nimage_width: 640\n", 34), "line 2: a control character"},
  };
  for (const auto& [text, fragment] : cases) {
    WriteFile(path, text);
    ExpectLoadError(path, fragment);
  }
}

// OpenCV's XML parser (and its JSON one) recurses once per nesting level:
// 100,000 levels in 700 kB overflowed the stack. XML is read (opencv_interactive-
// calibration writes it) after the same checks as YAML; JSON, which mimic never
// writes nor documents, is refused; and the text OpenCV parses is the text checked.
TEST(CameraErrorTest, XmlIsCheckedJsonRefusedAndTheCheckedTextIsParsed) {
  const std::string path = TempPath("nested.xml");
  const std::string head = "<?xml version=\"1.0\"?>\n<opencv_storage>\n";
  std::string deep;
  for (int i = 0; i < 100000; ++i) deep += "<a>";
  WriteFile(path, head + "<image_width>640</image_width>\n" + deep + "\n</opencv_storage>\n");
  ExpectLoadError(path, "line 4: XML elements nested deeper than 64");
  // Quotes hide no element: each <b a="/>"> opens one (it would close itself if read
  // without its quotes); so does any '<', here in a value.
  std::string quoted;
  for (int i = 0; i < 40; ++i) quoted += "<b a=\"/>\"><c/><d x='<'>";
  WriteFile(path, head + quoted + "</opencv_storage>\n");
  ExpectLoadError(path, "line 3: XML elements nested deeper than 64");
  WriteFile(path, head + "<image_width>6" + '\0' + "40</image_width>\n</opencv_storage>\n");
  ExpectLoadError(path, "line 3: a control character (0x00)");
  WriteFile(path, head + "<image_width>640</image_width>\n<a>\n</opencv_storage>\n");
  ExpectLoadError(path, "not valid XML (line 5: ");
  // OpenCV dereferenced a null pointer when the text ended after an attribute's '='
  // (fuzz_model: "<?xml v\t\t=\t\n"): a tag must end.
  WriteFile(path, "<?xml v\t\t=\t\n");
  ExpectLoadError(path, "line 1: a tag never closed by '>'");
  WriteFile(path, head + "<image_width x=\n");
  ExpectLoadError(path, "line 3: a tag never closed by '>'");
  WriteFile(path, head + "<!-- \n");
  ExpectLoadError(path, "line 3: a comment never closed");
  // The XML that opencv_interactive-calibration writes still loads (above); a comment's
  // content is no element.
  std::string comments;
  for (int i = 0; i < 100; ++i) comments += "<!-- <a> -->";
  WriteFile(path, head + comments + "\n<cameraResolution>640 480</cameraResolution>\n" +
                      "<cameraMatrix type_id=\"opencv-matrix\"><rows>3</rows>" +
                      "<cols>3</cols><dt>d</dt><data>500. 0. 320. 0. 500. 240. 0. 0. 1.</data>" +
                      "</cameraMatrix>\n</opencv_storage>\n");
  EXPECT_EQ(LoadCamera(path).width, 640);

  const std::string json = TempPath("camera.json");
  WriteFile(json, "{\n  \"image_width\": " + std::string(100000, '[') + "\n}\n");
  ExpectLoadError(json, "JSON is not read");
  WriteFile(json, "\xEF\xBB\xBF{ \"image_width\": 640 }\n");  // after a BOM too
  ExpectLoadError(json, "JSON is not read");

  // A name ending in .gz made OpenCV decompress the file past the checks: now the bytes
  // checked are the bytes parsed, so a compressed file is no YAML file.
  const std::string gz = TempPath("camera.yaml.gz");
  {
    cv::FileStorage compressed(gz, cv::FileStorage::WRITE | cv::FileStorage::FORMAT_YAML);
    compressed << "image_width" << 640;
  }
  ExpectLoadError(gz, "not an OpenCV YAML file");
  SaveCamera(BaseCamera(), gz);  // and mimic writes it as text, whatever the name
  EXPECT_EQ(LoadCamera(gz).width, BaseCamera().width);

  const std::string yaml = TempPath("parse_error.yaml");
  WriteFile(yaml, "%YAML:1.0\nimage_width: 640\nx: [1, 2\n");
  ExpectLoadError(yaml, "not valid YAML (line 3: ");
  WriteFile(yaml, "\n%YAML:1.0\nimage_width: 640\n");
  ExpectLoadError(yaml, "not an OpenCV YAML file (its first line must be %YAML:1.0");
  WriteFile(yaml, "");
  ExpectLoadError(yaml, "empty file");
}

TEST(CameraErrorTest, SaveToUnwritablePlace) {
  const std::string path = TempPath("no_such_dir/camera.yml");
  EXPECT_THROW(SaveCamera(BaseCamera(), path), Error);
}

}  // namespace
}  // namespace mimic
