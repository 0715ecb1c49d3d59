#include <gtest/gtest.h>

#include <chrono>
#include <memory>
#include <opencv2/imgproc.hpp>
#include <string>
#include <thread>
#include <vector>

#include "fake_v4l2_device.h"
#include "mimic/core/error.h"
#include "mimic/io/v4l2_camera.h"

namespace mimic {
namespace {

using testing::FakeCameraConfig;
using testing::FakeV4l2Device;

// Distinct, smooth frames (JPEG keeps smooth images close), each with a bright square that moves,
// so that a wrong frame or a wrong row stride shows.
std::vector<cv::Mat> Pattern(int count, int width = 64, int height = 48) {
  std::vector<cv::Mat> frames;
  for (int k = 0; k < count; ++k) {
    cv::Mat m(height, width, CV_8UC1);
    for (int y = 0; y < height; ++y) {
      for (int x = 0; x < width; ++x)
        m.at<uchar>(y, x) = static_cast<uchar>(20 + 2 * x + y + 5 * k);
    }
    cv::rectangle(m, cv::Rect(4 + 3 * k, 10, 12, 12), cv::Scalar(230), cv::FILLED);
    cv::GaussianBlur(m, m, cv::Size(5, 5), 1.0);
    frames.push_back(m);
  }
  return frames;
}

struct Rig {
  std::shared_ptr<FakeV4l2Device> fake;
  std::unique_ptr<V4l2Camera> camera;
};

Rig Open(FakeCameraConfig config, V4l2Options options = {}) {
  if (config.frames.empty()) config.frames = Pattern(8, config.width, config.height);
  Rig rig;
  rig.fake = std::make_shared<FakeV4l2Device>(config);
  rig.camera = std::make_unique<V4l2Camera>(config.path, options, rig.fake);
  return rig;
}

std::string OpenError(FakeCameraConfig config, const std::string& path = "/dev/video0") {
  auto fake = std::make_shared<FakeV4l2Device>(config);
  try {
    V4l2Camera camera(path, {}, fake);
  } catch (const Error& e) {
    EXPECT_EQ(fake->open_fds(), 0) << "a failed open leaks the fd";
    EXPECT_EQ(fake->mapped(), 0);
    return e.what();
  }
  ADD_FAILURE() << "no error";
  return "";
}

double MaxDiff(const cv::Mat& a, const cv::Mat& b) {
  double max = 0;
  cv::Mat d;
  cv::absdiff(a, b, d);
  cv::minMaxLoc(d, nullptr, &max);
  return max;
}

TEST(V4l2CameraTest, PrefersGreyThenYuyvThenMjpeg) {
  FakeCameraConfig config;
  config.formats = {"MJPG", "YUYV", "GREY"};
  EXPECT_EQ(Open(config).camera->pixel_format(), "GREY");
  config.formats = {"MJPG", "YUYV"};
  EXPECT_EQ(Open(config).camera->pixel_format(), "YUYV");
  config.formats = {"MJPG"};
  EXPECT_EQ(Open(config).camera->pixel_format(), "MJPG");
  // Advertised but refused at S_FMT (the driver substitutes): the next one is taken.
  config.formats = {"GREY", "YUYV", "MJPG"};
  config.refused = {"GREY"};
  EXPECT_EQ(Open(config).camera->pixel_format(), "YUYV");
}

TEST(V4l2CameraTest, RefusesACameraWithNoUsableFormat) {
  FakeCameraConfig config;
  config.formats = {"RGB3", "H264"};
  const std::string message = OpenError(config);
  EXPECT_NE(message.find("/dev/video0"), std::string::npos) << message;
  EXPECT_NE(message.find("RGB3"), std::string::npos) << message;
  EXPECT_NE(message.find("H264"), std::string::npos) << message;
  config.formats = {"GREY"};
  config.refused = {"GREY"};
  EXPECT_NE(OpenError(config).find("GREY"), std::string::npos);
}

TEST(V4l2CameraTest, ReportsTheSizeAndRateTheDriverChose) {
  FakeCameraConfig config;
  config.fps = 15;
  V4l2Options options;  // asks for 640x480 at 30
  Rig rig = Open(config, options);
  EXPECT_EQ(rig.camera->width(), 64);
  EXPECT_EQ(rig.camera->height(), 48);
  EXPECT_DOUBLE_EQ(rig.camera->Fps(), 15);
  EXPECT_EQ(rig.camera->FrameCount(), -1);
  EXPECT_NE(rig.camera->Description().find("Fake Camera"), std::string::npos);
  EXPECT_EQ(rig.fake->buffer_count(), 4u);
}

void ExpectStreamMatches(const std::string& format, double tolerance, int row_padding = 0) {
  SCOPED_TRACE(format);
  FakeCameraConfig config;
  config.formats = {format};
  config.row_padding = row_padding;
  config.frames = Pattern(5);
  Rig rig = Open(config);
  ASSERT_EQ(rig.camera->pixel_format(), format);
  std::vector<Frame> frames;
  for (int k = 0; k < 10; ++k) {
    Frame frame;
    std::string error;
    ASSERT_EQ(rig.camera->Next(&frame, &error), FrameStatus::kOk) << error;
    EXPECT_EQ(frame.index, k);
    ASSERT_EQ(frame.grey.type(), CV_8UC1);
    ASSERT_EQ(frame.color.type(), CV_8UC3);
    ASSERT_EQ(frame.grey.size(), cv::Size(64, 48));
    ASSERT_EQ(frame.color.size(), cv::Size(64, 48));
    EXPECT_LE(MaxDiff(frame.grey, config.frames[k % 5]), tolerance) << "frame " << k;
    frames.push_back(frame);
  }
  // New buffers every frame: frames kept are not overwritten by later ones.
  EXPECT_LE(MaxDiff(frames[0].grey, config.frames[0]), tolerance);
  EXPECT_EQ(rig.camera->dropped_total(), 0);
}

TEST(V4l2CameraTest, StreamsGreyExactly) {
  ExpectStreamMatches("GREY", 0);
  ExpectStreamMatches("GREY", 0, /*row_padding=*/16);  // bytesperline > width
}

TEST(V4l2CameraTest, StreamsYuyvLumaExactly) { ExpectStreamMatches("YUYV", 0, 8); }

TEST(V4l2CameraTest, StreamsMjpegWithinJpegError) { ExpectStreamMatches("MJPG", 6); }

TEST(V4l2CameraTest, ACorruptJpegFrameIsUnreadableAndTheStreamGoesOn) {
  FakeCameraConfig config;
  config.formats = {"MJPG"};
  config.corrupt_frame = 1;
  Rig rig = Open(config);
  Frame frame;
  std::string error;
  ASSERT_EQ(rig.camera->Next(&frame, &error), FrameStatus::kOk);
  EXPECT_EQ(rig.camera->Next(&frame, &error), FrameStatus::kUnreadable);
  EXPECT_EQ(frame.index, 1);
  EXPECT_TRUE(frame.grey.empty());
  EXPECT_EQ(error, "/dev/video0: frame 1: JPEG frame cannot be decoded");
  ASSERT_EQ(rig.camera->Next(&frame, &error), FrameStatus::kOk);
  EXPECT_EQ(frame.index, 2);
}

TEST(V4l2CameraTest, TimestampsComeFromTheDriverClock) {
  FakeCameraConfig config;
  config.fps = 25;
  Rig rig = Open(config);
  Frame frame;
  double last = -1;
  for (int k = 0; k < 10; ++k) {
    ASSERT_EQ(rig.camera->Next(&frame), FrameStatus::kOk);
    if (k == 0) {
      EXPECT_DOUBLE_EQ(frame.timestamp, 0);  // relative to the first frame
    } else {
      EXPECT_NEAR(frame.timestamp - last, 1.0 / 25, 2e-6);
    }
    last = frame.timestamp;
  }
}

TEST(V4l2CameraTest, SlowConsumerGetsTheNewestFrameAndCountsDrops) {
  FakeCameraConfig config;
  config.frames = Pattern(8);
  Rig rig = Open(config);
  Frame frame;
  ASSERT_EQ(rig.camera->Next(&frame), FrameStatus::kOk);
  for (int i = 1; i <= 5; ++i) {
    rig.fake->Advance(3 / config.fps);  // three frames fall due while "tracking"
    std::string error;
    ASSERT_EQ(rig.camera->Next(&frame, &error), FrameStatus::kOk) << error;
    const int64_t newest = rig.fake->produced() - 1;
    EXPECT_EQ(frame.index, newest);
    EXPECT_EQ(frame.index, 3 * i);
    EXPECT_NEAR(frame.timestamp, rig.fake->FrameTime(newest),
                2e-6);  // latency <= 1 frame
    EXPECT_EQ(MaxDiff(frame.grey, config.frames[newest % 8]), 0);
    EXPECT_EQ(frame.dropped_before, 2);
    EXPECT_EQ(rig.camera->dropped_total(), 2 * i);
  }
  // A fast consumer again: nothing more is dropped.
  ASSERT_EQ(rig.camera->Next(&frame), FrameStatus::kOk);
  EXPECT_EQ(frame.dropped_before, 0);
  EXPECT_EQ(rig.camera->dropped_total(), 10);
}

TEST(V4l2CameraTest, MoreDueFramesThanBuffersStillYieldTheNewestQueued) {
  FakeCameraConfig config;
  Rig rig = Open(config);  // 4 buffers
  Frame frame;
  ASSERT_EQ(rig.camera->Next(&frame), FrameStatus::kOk);
  rig.fake->Advance(10 / config.fps);  // 10 frames due; only 4 buffers to put them in
  ASSERT_EQ(rig.camera->Next(&frame), FrameStatus::kOk);
  EXPECT_EQ(frame.index, 4);  // the driver lost 5..10 for want of buffers
  EXPECT_EQ(frame.dropped_before, 3);
  ASSERT_EQ(rig.camera->Next(&frame), FrameStatus::kOk);
  EXPECT_EQ(frame.index, 11);
  EXPECT_EQ(frame.dropped_before, 6);  // the driver's losses count too
  EXPECT_EQ(rig.camera->dropped_total(), 9);
}

TEST(V4l2CameraTest, CaptureTimeIsTheDriversMonotonicTimestamp) {
  FakeCameraConfig config;
  config.clock_start = 5000;
  Rig rig = Open(config);
  Frame frame;
  for (int k = 0; k < 3; ++k) {
    ASSERT_EQ(rig.camera->Next(&frame), FrameStatus::kOk);
    EXPECT_NEAR(frame.capture_time, 5000 + (k + 1) / config.fps, 2e-6);
  }
}

TEST(V4l2CameraTest, WithoutSequenceNumbersOnlyTheDropsSeenHereCount) {
  FakeCameraConfig config;
  config.sequence_stuck = true;
  Rig rig = Open(config);
  Frame frame;
  ASSERT_EQ(rig.camera->Next(&frame), FrameStatus::kOk);
  for (int i = 1; i <= 3; ++i) {
    rig.fake->Advance(3 / config.fps);
    ASSERT_EQ(rig.camera->Next(&frame), FrameStatus::kOk);
    EXPECT_EQ(frame.index, 3 * i);  // numbered by what was drained here
    EXPECT_EQ(frame.dropped_before, 2);
  }
  ASSERT_EQ(rig.camera->Next(&frame), FrameStatus::kOk);
  EXPECT_EQ(frame.index, 10);
  EXPECT_EQ(frame.dropped_before, 0);
}

TEST(V4l2CameraTest, ANonMonotonicDriverClockFallsBackToTheDequeueTime) {
  FakeCameraConfig config;
  config.clock_not_monotonic = true;  // and its clock reads 1000 s, far from ours
  Rig rig = Open(config);
  Frame frame;
  ASSERT_EQ(rig.camera->Next(&frame), FrameStatus::kOk);
  EXPECT_NEAR(frame.capture_time, MonotonicNow(), 0.5);
}

TEST(V4l2CameraTest, CancelEndsAWaitingNextWithoutAFault) {
  FakeCameraConfig config;
  config.real_time = true;
  config.stop_after = 1;
  V4l2Options options;
  options.timeout_ms = 5000;
  Rig rig = Open(config, options);
  Frame frame;
  ASSERT_EQ(rig.camera->Next(&frame), FrameStatus::kOk);
  std::thread canceller([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    rig.camera->Cancel();
  });
  const double start = MonotonicNow();
  std::string error;
  EXPECT_EQ(rig.camera->Next(&frame, &error), FrameStatus::kEnd);
  EXPECT_LT(MonotonicNow() - start, 1.0);  // not the 5 s timeout
  EXPECT_EQ(error, "interrupted");
  EXPECT_EQ(rig.camera->last_fault(), V4l2Fault::kNone);
  canceller.join();
}

TEST(V4l2CameraTest, GreyOnlyCamerasSkipTheColourImage) {
  for (const char* format : {"GREY", "YUYV", "MJPG"}) {
    FakeCameraConfig config;
    config.formats = {format};
    config.frames = Pattern(2);
    V4l2Options options;
    options.color = false;
    Rig rig = Open(config, options);
    Frame frame;
    ASSERT_EQ(rig.camera->Next(&frame), FrameStatus::kOk) << format;
    EXPECT_TRUE(frame.color.empty()) << format;
    EXPECT_LE(MaxDiff(frame.grey, config.frames[0]), 6) << format;
  }
}

TEST(V4l2CameraTest, TimeoutEndsTheSourceWithAFault) {
  FakeCameraConfig config;
  config.stop_after = 3;
  V4l2Options options;
  options.timeout_ms = 500;
  Rig rig = Open(config, options);
  Frame frame;
  for (int k = 0; k < 3; ++k) ASSERT_EQ(rig.camera->Next(&frame), FrameStatus::kOk);
  EXPECT_EQ(rig.camera->last_fault(), V4l2Fault::kNone);
  std::string error;
  EXPECT_EQ(rig.camera->Next(&frame, &error), FrameStatus::kEnd);
  EXPECT_EQ(rig.camera->last_fault(), V4l2Fault::kTimeout);
  EXPECT_EQ(error, "/dev/video0: no frame for 500 ms (camera stopped delivering)");
  error.clear();
  EXPECT_EQ(rig.camera->Next(&frame, &error), FrameStatus::kEnd);  // stays ended
  EXPECT_NE(error.find("no frame"), std::string::npos);
}

TEST(V4l2CameraTest, UnpluggingEndsTheSourceAsDisconnected) {
  FakeCameraConfig config;
  config.vanish_after = 2;
  Rig rig = Open(config);
  Frame frame;
  for (int k = 0; k < 2; ++k) ASSERT_EQ(rig.camera->Next(&frame), FrameStatus::kOk);
  std::string error;
  EXPECT_EQ(rig.camera->Next(&frame, &error), FrameStatus::kEnd);
  EXPECT_EQ(rig.camera->last_fault(), V4l2Fault::kDisconnected);
  EXPECT_EQ(error, "/dev/video0: disconnected");
  rig.camera.reset();  // the destructor copes with a vanished device
  EXPECT_EQ(rig.fake->open_fds(), 0);
}

TEST(V4l2CameraTest, DestructorStopsUnmapsAndCloses) {
  Rig rig = Open({});
  Frame frame;
  ASSERT_EQ(rig.camera->Next(&frame), FrameStatus::kOk);
  EXPECT_TRUE(rig.fake->streaming());
  EXPECT_EQ(rig.fake->mapped(), 4);
  rig.camera.reset();
  EXPECT_FALSE(rig.fake->streaming());
  EXPECT_EQ(rig.fake->mapped(), 0);
  EXPECT_EQ(rig.fake->open_fds(), 0);
  EXPECT_FALSE(frame.grey.empty());  // frames outlive the camera
}

TEST(V4l2CameraTest, OpenErrorsNameTheDeviceAndTheCause) {
  FakeCameraConfig config;
  EXPECT_EQ(OpenError(config, "/dev/video7"), "/dev/video7: no such device");
  config.busy = true;
  EXPECT_EQ(OpenError(config), "/dev/video0: busy (another program uses it)");
  config.busy = false;
  config.not_capture = true;
  EXPECT_EQ(OpenError(config), "/dev/video0: not a video capture device");
}

TEST(V4l2CameraTest, ListCamerasShowsCardFormatsSizesAndRates) {
  FakeCameraConfig config;
  config.card = "Fake Cam 9000";
  config.formats = {"YUYV", "MJPG"};
  FakeV4l2Device fake(config);
  const std::vector<std::string> lines = ListCameras(fake, {"/dev/video0", "/dev/video5"});
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_EQ(lines[0], "/dev/video0: Fake Cam 9000; YUYV 64x48@30fps; MJPG 64x48@30fps");
  EXPECT_EQ(lines[1], "/dev/video5: no such device");
  EXPECT_EQ(fake.open_fds(), 0);
}

// The real libv4l2 path, as far as a machine without a camera allows.
TEST(V4l2CameraTest, SystemDeviceReportsAMissingCamera) {
  try {
    V4l2Camera camera("/dev/video-mimic-test-none");
    ADD_FAILURE() << "opened a camera that does not exist";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "/dev/video-mimic-test-none: no such device");
  }
  const std::vector<std::string> lines =
      ListCameras(*SystemV4l2Device(), {"/dev/video-mimic-test-none"});
  EXPECT_EQ(lines, std::vector<std::string>{"/dev/video-mimic-test-none: no such device"});
}

TEST(V4l2CameraTest, RefusesOutOfRangeOptionsNamingThem) {
  FakeCameraConfig config;
  auto fake = std::make_shared<FakeV4l2Device>(config);
  V4l2Options options;
  options.fps = 0;
  try {
    V4l2Camera camera("/dev/video0", options, fake);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()),
              "/dev/video0: camera options: fps must be in (0, 10000], got 0");
  }
  EXPECT_EQ(fake->open_fds(), 0);
  std::string why;
  options = {};
  options.buffers = 0;
  EXPECT_FALSE(options.IsValid(&why));
  EXPECT_EQ(why, "buffers must be in [1, 32], got 0");
  options = {};
  options.width = 0;
  EXPECT_FALSE(options.IsValid(&why));
  EXPECT_EQ(why, "width and height must be in [1, 16384], got 0x480");
}

}  // namespace
}  // namespace mimic
