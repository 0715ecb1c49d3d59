// The live capture path, per 640x480 frame, on one thread: "dequeue, convert to grey, hand over",
// which the project promises costs well under 1 ms.
//
//   BM_CameraNext/<FORMAT>_<color|grey_only>  V4l2Camera::Next() on the in-memory camera
//       (tests/fake_v4l2_device.h): DQBUF, the newest-wins drain, the grey conversion (a copy for
//       GREY, the Y channel for YUYV, a JPEG decode for MJPG), the colour image when asked
//       (V4l2Options::color), QBUF. The fake fills the buffer in Advance() (and encodes each source
//       frame once), so Advance() runs with the timer paused: exactly one frame falls due per
//       iteration and Next() never waits. Next() is then pure computation on this thread, so its
//       thread CPU time (the CPU column, and time_per_frame) is its cost, little affected by other
//       processes on a shared machine; the Time column is wall-clock. Both include the timer's
//       own Pause/ResumeTiming overhead, ~1.3 us per iteration (an empty timed body measures
//       that), which matters for GREY only.
//   BM_Handover  LatestFrameSource handing a frame from the capture thread to the tracker while
//       the tracker waits for it: the wake-ups, the mutex, the Frame move. Two threads, so the CPU
//       column and time_per_frame are the whole process's CPU time per frame (both threads); the
//       Time column is wall-clock.
//   BM_HandoverFrameReady  the same when the frame is already waiting in the slot (the tracker is
//       slower than the camera, the usual case while tracking): the lock and the move alone, timed
//       by hand around the call (Time and time_per_frame; the CPU column is meaningless here).
//
// One frame per iteration, so every per-iteration figure is per frame. Run, e.g.:
//   taskset -c 0 bench_capture --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <utility>
#include <vector>

#include "fake_v4l2_device.h"
#include "mimic/io/frame_source.h"
#include "mimic/io/live_source.h"
#include "mimic/io/v4l2_camera.h"

namespace mimic {
namespace {

using testing::FakeCameraConfig;
using testing::FakeV4l2Device;

constexpr int kWidth = 640, kHeight = 480;
constexpr int kSourceFrames = 8;

// Frames that look like camera images, not flat ones (a JPEG's decode time depends on its content):
// smoothed noise as texture on a lit background, a few objects with sharp edges (an arm-like
// limb, a head, a table edge) that move from frame to frame, and a little sensor noise on top.
std::vector<cv::Mat> TexturedFrames(int count) {
  std::vector<cv::Mat> frames;
  cv::RNG rng(20240611);
  for (int k = 0; k < count; ++k) {
    cv::Mat texture(kHeight, kWidth, CV_32FC1);
    rng.fill(texture, cv::RNG::NORMAL, 0, 60);
    cv::GaussianBlur(texture, texture, cv::Size(0, 0), 2.5);
    cv::Mat light(kHeight, kWidth, CV_32FC1);
    for (int y = 0; y < kHeight; ++y) {
      float* row = light.ptr<float>(y);
      for (int x = 0; x < kWidth; ++x) row[x] = 70.0f + 0.12f * x + 0.08f * y;
    }
    cv::Mat image = light + texture;
    const int shift = 6 * k;
    cv::rectangle(image, cv::Rect(0, 380, kWidth, 100), cv::Scalar(60), cv::FILLED);  // table
    cv::ellipse(image, cv::Point(330 + shift / 2, 110), cv::Size(55, 70), 0, 0, 360,
                cv::Scalar(190), cv::FILLED);  // head
    cv::ellipse(image, cv::Point(240 + shift, 260), cv::Size(130, 28), -25 + k, 0, 360,
                cv::Scalar(165), cv::FILLED, cv::LINE_AA);  // upper arm
    cv::ellipse(image, cv::Point(380 + shift, 200 - k), cv::Size(100, 22), 30 - 2 * k, 0, 360,
                cv::Scalar(210), cv::FILLED, cv::LINE_AA);  // forearm
    for (int i = 0; i < 12; ++i) {
      const cv::Point a(rng.uniform(0, kWidth), rng.uniform(0, kHeight));
      const cv::Point b(rng.uniform(0, kWidth), rng.uniform(0, kHeight));
      cv::line(image, a, b, cv::Scalar(rng.uniform(20, 240)), rng.uniform(1, 4), cv::LINE_AA);
    }
    cv::Mat sensor(kHeight, kWidth, CV_32FC1);
    rng.fill(sensor, cv::RNG::NORMAL, 0, 2.5);
    image += sensor;
    cv::Mat grey;
    image.convertTo(grey, CV_8UC1);  // saturates
    frames.push_back(grey);
  }
  return frames;
}

const std::vector<cv::Mat>& Frames() {
  static const std::vector<cv::Mat> frames = TexturedFrames(kSourceFrames);
  return frames;
}

// Seconds per iteration (= per frame) on the clock that drives the benchmark (this thread's CPU
// time; the whole process's with MeasureProcessCPUTime; the manual time with UseManualTime),
// printed with an SI prefix: "time_per_frame=412.3us". (A counter scaled to milliseconds would
// print as "0.4123s": an inverted rate always gets the unit "s".)
benchmark::Counter TimePerFrame() {
  return benchmark::Counter(
      1, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

void BM_CameraNext(benchmark::State& state, const char* format, bool color) {
  FakeCameraConfig config;
  config.formats = {format};
  config.width = kWidth;
  config.height = kHeight;
  config.frames = Frames();
  auto fake = std::make_shared<FakeV4l2Device>(config);
  V4l2Options options;
  options.width = kWidth;
  options.height = kHeight;
  options.color = color;
  V4l2Camera camera(config.path, options, fake);
  if (camera.pixel_format() != format || camera.width() != kWidth) {
    state.SkipWithError("the fake negotiated another format or size");
    return;
  }
  const double period = 1.0 / camera.Fps();
  Frame frame;
  std::string error;
  // Warm-up: every source frame once (the fake's JPEG cache, the allocator, the first-frame path).
  for (int k = 0; k < kSourceFrames; ++k) {
    fake->Advance(period);
    if (camera.Next(&frame, &error) != FrameStatus::kOk) {
      state.SkipWithError(error.c_str());
      return;
    }
  }
  for (auto _ : state) {
    state.PauseTiming();
    fake->Advance(period);  // one frame falls due: the fake fills a queued buffer here
    const int64_t produced = fake->produced();
    state.ResumeTiming();
    const FrameStatus status = camera.Next(&frame, &error);
    benchmark::DoNotOptimize(frame.grey.data);
    benchmark::ClobberMemory();
    // Next() took the frame that was due, without moving the fake's clock (a fill in the timed
    // part) and without dropping one.
    if (status != FrameStatus::kOk || fake->produced() != produced || frame.index != produced - 1 ||
        frame.dropped_before != 0 || frame.grey.empty() || frame.color.empty() == color) {
      state.SkipWithError(status != FrameStatus::kOk ? error.c_str() : "unexpected frame");
      break;
    }
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["time_per_frame"] = TimePerFrame();
  state.SetLabel(std::string(format) + (color ? " grey+colour" : " grey only"));
}

BENCHMARK_CAPTURE(BM_CameraNext, GREY_color, "GREY", true)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_CameraNext, GREY_grey_only, "GREY", false)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_CameraNext, YUYV_color, "YUYV", true)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_CameraNext, YUYV_grey_only, "YUYV", false)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_CameraNext, MJPG_color, "MJPG", true)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_CameraNext, MJPG_grey_only, "MJPG", false)->Unit(benchmark::kMicrosecond);

// A stand-in for the camera behind LatestFrameSource, so that the handover is measured and not
// the camera: Next() returns a pre-built 640x480 frame at once (shallow Mat copies, the next index,
// a name and a capture time as the camera sets them), but only once the consumer has taken the
// previous frame (Taken()). Producer and consumer so alternate: no frame is ever replaced in the
// slot, and the only waiting is on each other.
class AlternatingSource : public FrameSource {
 public:
  AlternatingSource() {
    cv::cvtColor(Frames()[0], color_, cv::COLOR_GRAY2BGR);
    grey_ = Frames()[0];
  }

  FrameStatus Next(Frame* frame, std::string* /*error*/) override {
    {
      std::unique_lock<std::mutex> lock(mutex_);
      ++calls_;  // call k + 1 means frame k - 1 has been put in the slot
      changed_.notify_all();
      changed_.wait(lock, [this] { return tokens_ > 0 || closed_; });
      if (closed_) return FrameStatus::kEnd;
      --tokens_;
    }
    frame->index = index_++;
    frame->timestamp = frame->index / 30.0;
    frame->grey = grey_;
    frame->color = color_;
    frame->name = "frame " + std::to_string(frame->index);
    frame->capture_time = MonotonicNow();
    frame->dropped_before = 0;
    return FrameStatus::kOk;
  }
  int FrameCount() const override { return -1; }
  double Fps() const override { return 30; }
  std::string Description() const override { return "alternating stub"; }

  void Taken() {  // the consumer has the previous frame: the next one may be made
    std::lock_guard<std::mutex> lock(mutex_);
    ++tokens_;
    changed_.notify_all();
  }
  void WaitForCalls(int64_t calls) {
    std::unique_lock<std::mutex> lock(mutex_);
    changed_.wait(lock, [&] { return calls_ >= calls; });
  }
  void Close() {  // ends the source, so that LatestFrameSource's thread can be joined
    std::lock_guard<std::mutex> lock(mutex_);
    closed_ = true;
    changed_.notify_all();
  }

 private:
  cv::Mat grey_, color_;
  int index_ = 0;  // the producer thread's only
  std::mutex mutex_;
  std::condition_variable changed_;
  int tokens_ = 1;  // the first frame may be made at once
  int64_t calls_ = 0;
  bool closed_ = false;
};

// Closes the stub before LatestFrameSource's destructor joins its thread.
struct HandoverRig {
  AlternatingSource* stub;
  std::unique_ptr<LatestFrameSource> live;
  HandoverRig() {
    auto source = std::make_unique<AlternatingSource>();
    stub = source.get();
    live = std::make_unique<LatestFrameSource>(std::move(source));
  }
  ~HandoverRig() {
    stub->Close();
    live.reset();
  }
  HandoverRig(const HandoverRig&) = delete;
  HandoverRig& operator=(const HandoverRig&) = delete;
};

bool Check(benchmark::State& state, FrameStatus status, const Frame& frame, int expected_index) {
  if (status == FrameStatus::kOk && frame.index == expected_index && frame.dropped_before == 0 &&
      frame.grey.cols == kWidth && !frame.color.empty()) {
    return true;
  }
  state.SkipWithError("the handover lost, repeated or replaced a frame");
  return false;
}

// Timed: the tracker's Next() from the moment it asks, the frame not made yet, until it has it
// (the capture thread's wake-up, making the frame, the slot under the mutex, the notify, the
// tracker's wake-up and the move), plus Taken() to let the next frame be made. On one core
// (taskset -c 0) that includes two context switches per frame; on two, cross-core wake-ups.
void BM_Handover(benchmark::State& state) {
  HandoverRig rig;
  Frame frame;
  int expected = 0;
  for (auto _ : state) {
    const FrameStatus status = rig.live->Next(&frame);
    rig.stub->Taken();
    if (!Check(state, status, frame, expected++)) break;
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["time_per_frame"] = TimePerFrame();
}
BENCHMARK(BM_Handover)->MeasureProcessCPUTime()->Unit(benchmark::kMicrosecond);

// Timed (by hand, steady_clock around the call alone): the tracker's Next() when the frame is
// already in the slot, which the stub proves by having been called for the following one. The
// clock reads are included (~28 ns together on the VM this was written on).
void BM_HandoverFrameReady(benchmark::State& state) {
  HandoverRig rig;
  Frame frame;
  int expected = 0;
  for (auto _ : state) {
    rig.stub->WaitForCalls(expected + 2);  // frame `expected` is in the slot
    const auto start = std::chrono::steady_clock::now();
    const FrameStatus status = rig.live->Next(&frame);
    const auto end = std::chrono::steady_clock::now();
    state.SetIterationTime(std::chrono::duration<double>(end - start).count());
    rig.stub->Taken();
    if (!Check(state, status, frame, expected++)) break;
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["time_per_frame"] = TimePerFrame();
}
BENCHMARK(BM_HandoverFrameReady)->UseManualTime()->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace mimic

// Google Benchmark's default --benchmark_min_time, 0.5 s of timed time per benchmark, would make a
// run take about half an hour: the untimed part of an iteration dwarfs the timed one (the fake's
// Advance() fills a GREY or YUYV buffer pixel by pixel, ~1.5 ms, against ~10 us timed for GREY;
// BM_HandoverFrameReady waits ~13 us for the producer against ~0.1 us timed). So the default here
// is 0.1 s; a --benchmark_min_time on the command line still wins (the last one given counts).
int main(int argc, char** argv) {
  std::vector<char*> args(argv, argv + argc);
  char default_min_time[] = "--benchmark_min_time=0.1";
  args.insert(args.begin() + 1, default_min_time);
  int count = static_cast<int>(args.size());
  args.push_back(nullptr);
  benchmark::Initialize(&count, args.data());
  if (benchmark::ReportUnrecognizedArguments(count, args.data())) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
