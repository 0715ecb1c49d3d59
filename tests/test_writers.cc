// The CSV writers on a full disk: a file-size limit (RLIMIT_FSIZE, as `ulimit -f` sets it) with
// SIGXFSZ ignored makes write() fail with EFBIG, as mimic-track runs. The error names the file and
// the last frame kept, and every file is left with complete lines, all ending at that frame.
#include <gtest/gtest.h>
#include <sys/resource.h>

#include <csignal>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "mimic/core/camera.h"
#include "mimic/core/error.h"
#include "mimic/io/writers.h"
#include "mimic/model/model.h"

namespace mimic {
namespace {

namespace fs = std::filesystem;

const char* const kFiles[] = {"joints.csv", "motion.csv", "poses.csv", "stats.csv"};

std::string TempDir(const std::string& name) {
  const fs::path dir = fs::path(MIMIC_TEST_TMP_DIR) / "writers" / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir.string();
}

std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// The frame numbers of a CSV file's rows (its first field), checking every line is complete: a
// newline at the end and the header's number of fields on each.
std::vector<int> FramesOf(const std::string& path) {
  const std::string text = ReadText(path);
  EXPECT_FALSE(text.empty()) << path;
  if (text.empty()) return {};
  EXPECT_EQ(text.back(), '\n') << path << " ends in a partial line";
  std::istringstream in(text);
  std::string line;
  std::getline(in, line);
  const auto commas = [](const std::string& s) { return std::count(s.begin(), s.end(), ','); };
  const auto columns = commas(line);
  std::vector<int> frames;
  while (std::getline(in, line)) {
    EXPECT_EQ(commas(line), columns) << path << ": " << line;
    frames.push_back(std::stoi(line));
  }
  return frames;
}

// Runs BODY with the soft file-size limit at BYTES and SIGXFSZ ignored, then restores both.
void WithFileSizeLimit(rlim_t bytes, const std::function<void()>& body) {
  rlimit old{};
  ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &old), 0);
  ASSERT_TRUE(old.rlim_max == RLIM_INFINITY || old.rlim_max >= bytes);
  void (*old_handler)(int) = std::signal(SIGXFSZ, SIG_IGN);
  rlimit limit = old;
  limit.rlim_cur = bytes;
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &limit), 0);
  body();
  setrlimit(RLIMIT_FSIZE, &old);
  std::signal(SIGXFSZ, old_handler);
}

struct WriterFixture {
  Model model = LoadModel(std::string(MIMIC_DATA_DIR) + "/models/right_arm.yaml");
  Camera camera = LoadCamera(std::string(MIMIC_DATA_DIR) + "/cameras/seed_640x480.yaml");

  FrameEstimate Estimate(int k) const {
    FrameEstimate e;
    e.frame = k;
    e.timestamp = k / 30.0;
    for (size_t l = 0; l < model.links.size(); ++l) {
      e.pose.cam_from_link.push_back(Rigid3d::FromVectors(Eigen::Vector3d(0.1, 0.01 * k, 0),
                                                          Eigen::Vector3d(0.01 * k, 0.1 * l, 2)));
    }
    e.joints = JointPositions(model, e.pose);
    e.motion.assign(model.links.size(), LinkMotion{});
    e.message = "a message, long enough to make the stats row end beyond the limit";
    return e;
  }
};

TEST(CsvWriters, AFullDiskNamesTheFileAndLeavesEveryFileCompleteAtOneFrame) {
  const WriterFixture f;
  for (const rlim_t limit : {1500, 2000, 2345, 4096}) {
    SCOPED_TRACE("limit " + std::to_string(limit));
    const std::string dir = TempDir("full_" + std::to_string(limit));
    std::string message;
    WithFileSizeLimit(limit, [&] {
      TrackWriter writer(dir, f.model, f.camera);
      try {
        for (int k = 0; k < 1000; ++k) writer.Write(f.Estimate(k));
      } catch (const Error& e) {
        message = e.what();
      }
    });
    // joints.csv, the widest, fills first.
    ASSERT_NE(message.find(dir + "/joints.csv: cannot be written (File too large); the output "
                                 "ends at frame "),
              std::string::npos)
        << message;
    const int last = std::stoi(message.substr(message.rfind(' ') + 1));
    EXPECT_EQ(message.find('\n'), std::string::npos);
    for (const char* name : kFiles) {
      SCOPED_TRACE(name);
      const std::vector<int> frames = FramesOf(dir + "/" + name);
      ASSERT_FALSE(frames.empty());
      EXPECT_EQ(frames.front(), 0);
      EXPECT_EQ(frames.back(), last);
    }
    EXPECT_LE(fs::file_size(dir + "/joints.csv"), limit);
  }
}

TEST(CsvWriters, AHeaderThatDoesNotFitNamesTheFile) {
  const WriterFixture f;
  const std::string dir = TempDir("header");
  std::string message;
  WithFileSizeLimit(20, [&] {
    try {
      TrackWriter writer(dir, f.model, f.camera);
    } catch (const Error& e) {
      message = e.what();
    }
  });
  EXPECT_EQ(message, dir + "/joints.csv: cannot be written (File too large)");
}

TEST(CsvWriters, RobotJointsStopAtTheirLastCompleteFrame) {
  const std::string dir = TempDir("robot");
  const std::map<std::string, double> posture = {
      {"r2/right_arm/joint0", 0.125}, {"r2/right_arm/joint1", -1.5}, {"r2/right_arm/joint2", 2}};
  std::string message;
  int written = 0;
  WithFileSizeLimit(1000, [&] {
    RobotJointsWriter writer(dir);
    try {
      for (; written < 1000; ++written) writer.Write(written, posture);
    } catch (const Error& e) {
      message = e.what();
    }
  });
  EXPECT_EQ(message, dir +
                         "/robot_joints.csv: cannot be written (File too large); the output "
                         "ends at frame " +
                         std::to_string(written - 1));
  const std::vector<int> frames = FramesOf(dir + "/robot_joints.csv");
  ASSERT_EQ(frames.size(), 3u * written);
  EXPECT_EQ(frames.back(), written - 1);
  // And it reads back.
  EXPECT_EQ(ReadRobotJoints(dir + "/robot_joints.csv").size(), static_cast<size_t>(written));
}

TEST(CsvWriters, AnUnwritableFileIsNamedWithTheReason) {
  const WriterFixture f;
  const std::string dir = TempDir("unwritable");
  fs::create_directories(dir + "/stats.csv");  // a folder where the file should go
  std::string message;
  try {
    TrackWriter writer(dir, f.model, f.camera);
  } catch (const Error& e) {
    message = e.what();
  }
  EXPECT_EQ(message, dir + "/stats.csv: cannot be written (Is a directory)");
}

// ---- the other files mimic writes ----------------------------------------------

// A noisy frame (each ~ as large as a raw one in MJPEG or PNG), numbered.
cv::Mat NoisyFrame(int k, cv::Size size = {320, 240}) {
  cv::Mat image(size, CV_8UC3);
  cv::randu(image, 0, 255);
  cv::putText(image, std::to_string(k), {20, 40}, cv::FONT_HERSHEY_SIMPLEX, 1, {255, 255, 255});
  return image;
}

// cv::FileStorage said nothing when its file could not be written, and the half-written
// file was renamed into place: the camera, model, init and sequence files are now
// written by mimic, the reason given and nothing left under either name.
TEST(YamlFiles, AFullDiskNamesTheFileAndLeavesNoPartialFile) {
  const std::string dir = TempDir("yaml");
  const std::string path = dir + "/camera.yaml";
  std::string message;
  WithFileSizeLimit(100, [&] {
    try {
      SaveCamera(WriterFixture().camera, path);
    } catch (const Error& e) {
      message = e.what();
    }
  });
  EXPECT_EQ(message, path + ": cannot be written (File too large)");
  EXPECT_FALSE(fs::exists(path));
  EXPECT_FALSE(fs::exists(path + ".tmp"));
  SaveCamera(WriterFixture().camera, path);  // and without the limit it is written whole
  EXPECT_EQ(LoadCamera(path).width, 640);
}

TEST(ImageFiles, AFullDiskNamesTheFileAndRemovesThePartialImage) {
  const std::string dir = TempDir("image");
  const std::string path = dir + "/000000.png";
  std::string message;
  WithFileSizeLimit(50000, [&] {
    try {
      WriteImageFile(path, NoisyFrame(0));  // about 230 kB
    } catch (const Error& e) {
      message = e.what();
    }
  });
  EXPECT_EQ(message, path + ": cannot be written (File too large)");
  EXPECT_FALSE(fs::exists(path));
  WriteImageFile(path, NoisyFrame(0));
  EXPECT_EQ(cv::imread(path).size(), cv::Size(320, 240));
}

TEST(OverlayWriter, AFolderOnAFullDiskKeepsItsCompleteFrames) {
  const std::string dir = TempDir("overlay_folder") + "/";
  std::string message;
  int written = 0;
  // The limit is per file: three black frames fit (a few kB each), the noisy fourth
  // (a PNG of 640 x 480 noise is over 900 kB) does not.
  WithFileSizeLimit(500000, [&] {
    OverlayWriter writer(dir, {640, 480}, 30);
    try {
      for (; written < 10; ++written) {
        writer.Write(written < 3 ? cv::Mat(480, 640, CV_8UC3, cv::Scalar::all(0))
                                 : NoisyFrame(written, {640, 480}));
      }
      writer.Close();
    } catch (const Error& e) {
      message = e.what();
    }
  });
  EXPECT_EQ(written, 3);
  EXPECT_EQ(message, dir +
                         "000003.png: cannot be written (File too large); the folder holds "
                         "its first 3 frames");
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(cv::imread(dir + "00000" + std::to_string(k) + ".png").size(), cv::Size(640, 480));
  }
  EXPECT_FALSE(fs::exists(dir + "000003.png"));
}

// cv::VideoWriter reports no failed write: the video is checked when it is closed.
TEST(OverlayWriter, AVideoTheDiskCutShortIsNamedWithTheFramesItHolds) {
  for (const char* name : {"overlay.avi", "overlay.mp4"}) {
    SCOPED_TRACE(name);
    const std::string path = TempDir("overlay_video") + "/" + name;
    std::string message;
    WithFileSizeLimit(1 << 20, [&] {
      OverlayWriter writer(path, {320, 240}, 30);
      for (int k = 0; k < 40; ++k) writer.Write(NoisyFrame(k));
      try {
        writer.Close();
      } catch (const Error& e) {
        message = e.what();
      }
    });
    ASSERT_EQ(message.find(path + ": cannot be written in full: it holds "), 0u) << message;
    EXPECT_NE(message.find(" of the 40 frames written (the disk is full, or a write failed)"),
              std::string::npos)
        << message;
    EXPECT_EQ(message.find('\n'), std::string::npos);
    const int held = std::stoi(message.substr(message.find("holds ") + 6));
    // The frames it says it holds all decode (MJPEG: 1 MB holds a few of the ~200 kB
    // frames; an MP4 without its index, written last, holds none).
    EXPECT_LT(held, 40);
    cv::VideoCapture video(path, cv::CAP_FFMPEG);
    cv::Mat frame;
    for (int k = 0; k < held; ++k) ASSERT_TRUE(video.read(frame)) << k;

    // Without the limit the same video is whole: no error.
    OverlayWriter whole(path, {320, 240}, 30);
    for (int k = 0; k < 40; ++k) whole.Write(NoisyFrame(k));
    EXPECT_NO_THROW(whole.Close());
    EXPECT_EQ(whole.Finish(), "");  // once
  }
}

}  // namespace
}  // namespace mimic
