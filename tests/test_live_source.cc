#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "fake_v4l2_device.h"
#include "mimic/core/error.h"
#include "mimic/io/live_source.h"
#include "mimic/io/v4l2_camera.h"

namespace mimic {
namespace {

using testing::FakeCameraConfig;
using testing::FakeV4l2Device;

// A camera on the real clock, read on its own thread.
std::unique_ptr<LatestFrameSource> LiveCamera(FakeCameraConfig config, int timeout_ms = 2000,
                                              const std::atomic<bool>* cancel = nullptr) {
  config.real_time = true;
  for (int k = 0; k < 8; ++k) {
    config.frames.emplace_back(config.height, config.width, CV_8UC1, cv::Scalar(20 * k));
  }
  V4l2Options options;
  options.timeout_ms = timeout_ms;
  auto camera =
      std::make_unique<V4l2Camera>(config.path, options, std::make_shared<FakeV4l2Device>(config));
  return std::make_unique<LatestFrameSource>(std::move(camera), cancel);
}

void Sleep(double seconds) { std::this_thread::sleep_for(std::chrono::duration<double>(seconds)); }

TEST(LatestFrameSourceTest, SlowConsumerSeesDropsGrowAndLatencyStayBounded) {
  FakeCameraConfig config;
  config.fps = 100;
  auto live = LiveCamera(config);
  Frame frame;
  ASSERT_EQ(live->Next(&frame), FrameStatus::kOk);
  int last_index = frame.index;
  int64_t last_total = live->dropped_total();
  for (int i = 0; i < 8; ++i) {
    Sleep(0.05);  // "tracking" for five frame periods
    ASSERT_EQ(live->Next(&frame), FrameStatus::kOk);
    const double latency = MonotonicNow() - frame.capture_time;
    // The newest frame: captured within about one period of being handed over.
    EXPECT_LT(latency, 0.06) << "frame " << frame.index;  // a busy machine may add a period
    EXPECT_GE(latency, 0);
    EXPECT_GE(frame.dropped_before, 2) << "frame " << frame.index;
    EXPECT_EQ(frame.dropped_before, frame.index - last_index - 1);
    EXPECT_EQ(live->dropped_total(), last_total + frame.dropped_before);
    EXPECT_EQ(cv::mean(frame.grey)[0], 20 * (frame.index % 8));  // the frame its index says
    last_index = frame.index;
    last_total = live->dropped_total();
  }
  EXPECT_GE(last_total, 8 * 2);
}

TEST(LatestFrameSourceTest, FastConsumerGetsEveryFrame) {
  FakeCameraConfig config;
  config.fps = 50;
  auto live = LiveCamera(config);
  Frame frame;
  for (int k = 0; k < 20; ++k) {
    ASSERT_EQ(live->Next(&frame), FrameStatus::kOk);
    EXPECT_GE(frame.index, k);
  }
  // A busy CI machine may deschedule the consumer for a period now and then.
  EXPECT_LE(live->dropped_total(), 3);
  EXPECT_EQ(frame.index, 19 + live->dropped_total());
}

TEST(LatestFrameSourceTest, CameraTimeoutEndsAfterTheLastFrame) {
  FakeCameraConfig config;
  config.fps = 100;
  config.stop_after = 5;
  auto live = LiveCamera(config, 200);
  Frame frame;
  std::string error;
  int frames = 0;
  while (live->Next(&frame, &error) == FrameStatus::kOk) ++frames;
  EXPECT_GE(frames, 1);
  EXPECT_LE(frames, 5);
  EXPECT_EQ(error, "/dev/video0: no frame for 200 ms (camera stopped delivering)");
  const auto& camera = dynamic_cast<const V4l2Camera&>(live->source());
  EXPECT_EQ(camera.last_fault(), V4l2Fault::kTimeout);
  EXPECT_EQ(live->Next(&frame, &error), FrameStatus::kEnd);  // stays ended
}

TEST(LatestFrameSourceTest, UnpluggedCameraEndsAsDisconnected) {
  FakeCameraConfig config;
  config.fps = 100;
  config.vanish_after = 5;
  auto live = LiveCamera(config);
  Frame frame;
  std::string error;
  while (live->Next(&frame, &error) == FrameStatus::kOk) {
  }
  EXPECT_EQ(error, "/dev/video0: disconnected");
  EXPECT_EQ(dynamic_cast<const V4l2Camera&>(live->source()).last_fault(), V4l2Fault::kDisconnected);
}

TEST(LatestFrameSourceTest, CancelEndsTheWaitPromptly) {
  FakeCameraConfig config;
  config.stop_after = 1;  // then quiet: Next() would wait for the timeout
  std::atomic<bool> cancel{false};
  auto live = LiveCamera(config, 1000, &cancel);
  Frame frame;
  ASSERT_EQ(live->Next(&frame), FrameStatus::kOk);
  std::thread signal([&] {
    Sleep(0.1);
    cancel = true;
  });
  const double start = MonotonicNow();
  std::string error;
  EXPECT_EQ(live->Next(&frame, &error), FrameStatus::kEnd);
  EXPECT_EQ(error, "interrupted");
  EXPECT_LT(MonotonicNow() - start, 0.5);
  signal.join();
  // The capture thread waits in poll for the 1 s timeout; stopping wakes it.
  const double stopping = MonotonicNow();
  live.reset();
  EXPECT_LT(MonotonicNow() - stopping, 0.2);
}

TEST(LatestFrameSourceTest, StopEndsTheSource) {
  FakeCameraConfig config;
  config.fps = 100;
  auto live = LiveCamera(config);
  Frame frame;
  ASSERT_EQ(live->Next(&frame), FrameStatus::kOk);
  live->Stop();
  std::string error;
  EXPECT_EQ(live->Next(&frame, &error), FrameStatus::kEnd);
  EXPECT_EQ(dynamic_cast<const V4l2Camera&>(live->source()).last_fault(), V4l2Fault::kNone);
  live->Stop();  // twice is fine
}

// A source whose second read throws, as a driver bug or an allocation failure would.
class ThrowingSource : public FrameSource {
 public:
  FrameStatus Next(Frame* frame, std::string*) override {
    if (calls_++ > 0) throw Error("/dev/video0: broken driver");
    frame->grey = cv::Mat(4, 4, CV_8UC1, cv::Scalar(1));
    return FrameStatus::kOk;
  }
  int FrameCount() const override { return -1; }
  double Fps() const override { return 30; }
  std::string Description() const override { return "throwing"; }

 private:
  int calls_ = 0;
};

TEST(LatestFrameSourceTest, AnExceptionInTheCaptureThreadEndsTheSource) {
  LatestFrameSource live(std::make_unique<ThrowingSource>());
  Frame frame;
  std::string error;
  EXPECT_EQ(live.Next(&frame, &error), FrameStatus::kOk);
  EXPECT_EQ(live.Next(&frame, &error), FrameStatus::kEnd);
  EXPECT_EQ(error, "/dev/video0: broken driver");
}

}  // namespace
}  // namespace mimic
