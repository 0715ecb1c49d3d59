// A live camera as a FrameSource, through Video4Linux2 (libv4l2, which also converts formats the
// driver cannot deliver natively). The system calls go through V4l2Device, a seam that tests
// replace with an in-memory camera: no camera is needed to test this code.
#pragma once

#include <poll.h>

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "mimic/io/frame_source.h"

namespace mimic {

// Exactly the calls V4l2Camera and ListCameras make; each returns what the system call returns and
// sets errno like it.
class V4l2Device {
 public:
  virtual ~V4l2Device() = default;
  virtual int Open(const std::string& path, int flags) = 0;  // fd, or -1
  virtual int Ioctl(int fd, unsigned long request, void* arg) = 0;
  virtual void* Mmap(size_t length, int prot, int flags, int fd, int64_t offset) = 0;
  virtual int Munmap(void* addr, size_t length) = 0;
  virtual int Poll(pollfd* fds, nfds_t nfds, int timeout_ms) = 0;
  virtual int Close(int fd) = 0;
};

// v4l2_open, v4l2_ioctl, v4l2_mmap, v4l2_munmap, v4l2_close and ::poll.
std::unique_ptr<V4l2Device> SystemV4l2Device();

struct V4l2Options {
  int width = 640;  // requested; the driver picks the nearest size it has
  int height = 480;
  double fps = 30;        // requested, best effort
  int buffers = 4;        // mmap buffers requested
  int timeout_ms = 2000;  // Next() gives up after this long without a frame
  bool color = true;      // also hand over Frame::color (costs a conversion per frame)
  // False, with the offending option named in *WHY, when a value is out of range.
  bool IsValid(std::string* why = nullptr) const;
};

// Why a camera ended, so that an app can choose its exit code.
enum class V4l2Fault {
  kNone,
  kTimeout,       // the camera stopped delivering frames
  kDisconnected,  // the device went away (unplugged)
};

// Streams from a V4L2 capture device. Pixel formats, in order of preference: GREY, YUYV (its Y
// plane is the grey image) and MJPEG. Next() hands over the newest frame: frames that queued up
// while the caller was busy are dropped (and counted), so latency stays bounded by one frame.
// Frame::index is the driver's sequence number relative to the first frame (gaps show the frames
// dropped here or by the driver; Frame::dropped_before counts them), Frame::capture_time the
// driver's monotonic timestamp (the dequeue time when the driver's clock is not monotonic) and
// Frame::timestamp that relative to the first frame. A timeout or a disconnect ends the source:
// Next() returns kEnd with `error` set and last_fault() saying which.
class V4l2Camera : public FrameSource {
 public:
  // Throws mimic::Error naming PATH and the cause when the device is missing, busy, not a capture
  // device, offers none of the formats above, or cannot stream. DEVICE defaults to
  // SystemV4l2Device().
  explicit V4l2Camera(const std::string& path, const V4l2Options& options = {},
                      std::shared_ptr<V4l2Device> device = nullptr);
  ~V4l2Camera() override;
  V4l2Camera(const V4l2Camera&) = delete;
  V4l2Camera& operator=(const V4l2Camera&) = delete;

  FrameStatus Next(Frame* frame, std::string* error = nullptr) override;
  // Wakes a Next() waiting in poll (error "interrupted", no fault): for
  // stopping a capture thread without waiting for the timeout.
  void Cancel() override;
  int FrameCount() const override { return -1; }
  double Fps() const override { return fps_; }
  std::string Description() const override;

  int width() const { return width_; }  // as negotiated with the driver
  int height() const { return height_; }
  std::string pixel_format() const;  // fourcc: "GREY", "YUYV" or "MJPG"
  const std::string& card() const { return card_; }
  V4l2Fault last_fault() const { return fault_; }
  int64_t dropped_total() const { return dropped_total_; }  // the sum of Frame::dropped_before

 private:
  struct Buffer {
    void* start = nullptr;
    size_t length = 0;
  };

  void Setup();
  void NegotiateFormat();
  void SetFrameRate();
  void StartStreaming();
  void Release() noexcept;
  int Xioctl(unsigned long request, void* arg);
  [[noreturn]] void Fail(const std::string& what) const;  // what failed, with errno's cause
  FrameStatus End(V4l2Fault fault, std::string* error);   // ends the source with FAULT

  std::string path_;
  V4l2Options options_;
  std::shared_ptr<V4l2Device> device_;
  int fd_ = -1;
  int wake_fd_ = -1;  // an eventfd Cancel() writes to; Next() polls it beside the camera
  std::atomic<bool> cancelled_{false};
  bool streaming_ = false;
  std::vector<Buffer> buffers_;
  std::string card_;
  uint32_t fourcc_ = 0;
  int width_ = 0, height_ = 0;
  size_t bytes_per_line_ = 0;
  double fps_ = 0;
  V4l2Fault fault_ = V4l2Fault::kNone;
  std::string fault_message_;
  bool have_first_ = false;
  uint32_t last_sequence_ = 0;
  int last_index_ = 0;
  double first_time_ = 0;
  int64_t dropped_total_ = 0;
};

// One line per path: the path, the card's name, and each pixel format (fourcc) with its frame sizes
// and rates; or the path and why it could not be queried.
std::vector<std::string> ListCameras(V4l2Device& device, const std::vector<std::string>& paths);

// /dev/video* in number order.
std::vector<std::string> VideoDevicePaths();

// Whether a SOURCE argument names a camera: a character device, or a
// /dev/video* that does not exist (so that opening it says "no such device"
// rather than treating it as a missing file).
bool IsCameraPath(const std::string& path);

}  // namespace mimic
