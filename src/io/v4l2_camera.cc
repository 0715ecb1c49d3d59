#include "mimic/io/v4l2_camera.h"

#include <fcntl.h>
#include <linux/videodev2.h>
#include <sys/eventfd.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <utility>

#include "core/image_header.h"
#include "core/text_format.h"
#include "mimic/core/error.h"

namespace mimic {
namespace {

std::string FourccName(uint32_t fourcc) {
  std::string name;
  for (int i = 0; i < 4; ++i) {
    const char c = static_cast<char>((fourcc >> (8 * i)) & 0xff);
    if (c != ' ' && c != '\0') name += c;  // "Y8  " style padding
  }
  return name;
}

// EINTR is a signal (Ctrl-C handlers), not a failure.
int RetryIoctl(V4l2Device& device, int fd, unsigned long request, void* arg) {
  int r;
  do {
    r = device.Ioctl(fd, request, arg);
  } while (r < 0 && errno == EINTR);
  return r;
}

std::string OpenErrorCause(int err) {
  switch (err) {
    case ENOENT:
    case ENODEV:
    case ENXIO: return "no such device";
    case EBUSY: return "busy (another program uses it)";
    case EACCES:
    case EPERM: return "permission denied (is the user in the 'video' group?)";
    default: return std::string("cannot be opened (") + std::strerror(err) + ")";
  }
}

bool IsCapture(const v4l2_capability& cap) {
  const uint32_t caps =
      (cap.capabilities & V4L2_CAP_DEVICE_CAPS) != 0 ? cap.device_caps : cap.capabilities;
  return (caps & V4L2_CAP_VIDEO_CAPTURE) != 0 && (caps & V4L2_CAP_STREAMING) != 0;
}

std::vector<uint32_t> EnumFormats(V4l2Device& device, int fd) {
  std::vector<uint32_t> formats;
  for (uint32_t i = 0; i < 64; ++i) {  // bounded: a broken driver must not loop forever
    v4l2_fmtdesc desc{};
    desc.index = i;
    desc.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (RetryIoctl(device, fd, VIDIOC_ENUM_FMT, &desc) < 0) break;
    formats.push_back(desc.pixelformat);
  }
  return formats;
}

std::string Rates(V4l2Device& device, int fd, uint32_t fourcc, uint32_t width, uint32_t height) {
  std::string rates;
  for (uint32_t i = 0; i < 32; ++i) {
    v4l2_frmivalenum ival{};
    ival.index = i;
    ival.pixel_format = fourcc;
    ival.width = width;
    ival.height = height;
    if (RetryIoctl(device, fd, VIDIOC_ENUM_FRAMEINTERVALS, &ival) < 0) break;
    if (ival.type == V4L2_FRMIVAL_TYPE_DISCRETE) {
      if (ival.discrete.numerator == 0) continue;
      rates +=
          (rates.empty() ? "@" : ",") +
          FormatNumber(static_cast<double>(ival.discrete.denominator) / ival.discrete.numerator);
    } else {
      const v4l2_fract& fast = ival.stepwise.min;  // the shortest interval
      const v4l2_fract& slow = ival.stepwise.max;
      if (fast.numerator == 0 || slow.numerator == 0) break;
      rates = "@" + FormatNumber(static_cast<double>(slow.denominator) / slow.numerator) + "-" +
              FormatNumber(static_cast<double>(fast.denominator) / fast.numerator);
      break;
    }
  }
  return rates + (rates.empty() ? "" : "fps");
}

std::string Sizes(V4l2Device& device, int fd, uint32_t fourcc) {
  std::string sizes;
  for (uint32_t i = 0; i < 64; ++i) {
    v4l2_frmsizeenum size{};
    size.index = i;
    size.pixel_format = fourcc;
    if (RetryIoctl(device, fd, VIDIOC_ENUM_FRAMESIZES, &size) < 0) break;
    if (size.type == V4L2_FRMSIZE_TYPE_DISCRETE) {
      sizes += " " + std::to_string(size.discrete.width) + "x" +
               std::to_string(size.discrete.height) +
               Rates(device, fd, fourcc, size.discrete.width, size.discrete.height);
    } else {
      const v4l2_frmsize_stepwise& s = size.stepwise;
      sizes += " " + std::to_string(s.min_width) + "x" + std::to_string(s.min_height) + "-" +
               std::to_string(s.max_width) + "x" + std::to_string(s.max_height) +
               Rates(device, fd, fourcc, s.max_width, s.max_height);
      break;
    }
  }
  return sizes;
}

}  // namespace

V4l2Camera::V4l2Camera(const std::string& path, const V4l2Options& options,
                       std::shared_ptr<V4l2Device> device)
    : path_(path), options_(options), device_(std::move(device)) {
  if (!device_) device_ = SystemV4l2Device();
  // The destructor does not run when the constructor throws.
  try {
    Setup();
  } catch (...) {
    Release();
    throw;
  }
}

V4l2Camera::~V4l2Camera() { Release(); }

int V4l2Camera::Xioctl(unsigned long request, void* arg) {
  return RetryIoctl(*device_, fd_, request, arg);
}

void V4l2Camera::Fail(const std::string& what) const {
  const int err = errno;
  if (err == EBUSY) throw Error(path_ + ": busy (another program uses it)");
  if (err == ENODEV) throw Error(path_ + ": disconnected");
  throw Error(path_ + ": " + what + " failed (" + std::strerror(err) + ")");
}

bool V4l2Options::IsValid(std::string* why) const {
  std::string problem;
  if (width < 1 || width > 16384 || height < 1 || height > 16384) {
    problem = "width and height must be in [1, 16384], got " + std::to_string(width) + "x" +
              std::to_string(height);
  } else if (!(fps > 0 && fps <= 10000)) {
    problem = "fps must be in (0, 10000], got " + FormatNumber(fps);
  } else if (buffers < 1 || buffers > 32) {
    problem = "buffers must be in [1, 32], got " + std::to_string(buffers);
  } else if (timeout_ms < 1) {
    problem = "timeout_ms must be at least 1, got " + std::to_string(timeout_ms);
  }
  if (why) *why = problem;
  return problem.empty();
}

void V4l2Camera::Setup() {
  std::string why;
  if (!options_.IsValid(&why)) throw Error(path_ + ": camera options: " + why);
  wake_fd_ = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  if (wake_fd_ < 0) throw Error(path_ + ": eventfd failed (" + std::strerror(errno) + ")");
  // Non-blocking, so that draining queued frames never waits.
  fd_ = device_->Open(path_, O_RDWR | O_NONBLOCK);
  if (fd_ < 0) throw Error(path_ + ": " + OpenErrorCause(errno));
  v4l2_capability cap{};
  if (Xioctl(VIDIOC_QUERYCAP, &cap) < 0 || !IsCapture(cap)) {
    throw Error(path_ + ": not a video capture device");
  }
  card_ = reinterpret_cast<const char*>(cap.card);
  NegotiateFormat();
  SetFrameRate();
  StartStreaming();
}

void V4l2Camera::NegotiateFormat() {
  const std::vector<uint32_t> offered = EnumFormats(*device_, fd_);
  for (uint32_t wanted : {V4L2_PIX_FMT_GREY, V4L2_PIX_FMT_YUYV, V4L2_PIX_FMT_MJPEG}) {
    if (std::find(offered.begin(), offered.end(), wanted) == offered.end()) continue;
    v4l2_format fmt{};
    fmt.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    fmt.fmt.pix.width = static_cast<uint32_t>(options_.width);
    fmt.fmt.pix.height = static_cast<uint32_t>(options_.height);
    fmt.fmt.pix.pixelformat = wanted;
    fmt.fmt.pix.field = V4L2_FIELD_NONE;
    if (Xioctl(VIDIOC_S_FMT, &fmt) < 0) {
      if (errno == EBUSY || errno == ENODEV) Fail("VIDIOC_S_FMT");
      continue;
    }
    // A driver substitutes a format it cannot deliver instead of failing.
    if (fmt.fmt.pix.pixelformat != wanted) continue;
    fourcc_ = wanted;
    width_ = static_cast<int>(fmt.fmt.pix.width);
    height_ = static_cast<int>(fmt.fmt.pix.height);
    const size_t min_line = static_cast<size_t>(width_) * (wanted == V4L2_PIX_FMT_YUYV ? 2 : 1);
    bytes_per_line_ = std::max<size_t>(fmt.fmt.pix.bytesperline, min_line);
    if (width_ <= 0 || height_ <= 0) break;
    return;
  }
  std::string names;
  for (uint32_t f : offered) names += (names.empty() ? "" : ", ") + FourccName(f);
  throw Error(path_ + ": delivers none of GREY, YUYV, MJPG (it offers: " +
              (names.empty() ? std::string("nothing") : names) + ")");
}

void V4l2Camera::SetFrameRate() {
  v4l2_streamparm parm{};
  parm.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  parm.parm.capture.timeperframe.numerator = 1000;
  parm.parm.capture.timeperframe.denominator =
      static_cast<uint32_t>(std::lround(options_.fps * 1000));
  // Best effort: many drivers have a fixed rate; what they report afterwards is what counts.
  if (Xioctl(VIDIOC_S_PARM, &parm) < 0) {
    parm = {};
    parm.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (Xioctl(VIDIOC_G_PARM, &parm) < 0) parm = {};
  }
  const v4l2_fract& t = parm.parm.capture.timeperframe;
  fps_ = t.numerator > 0 && t.denominator > 0 ? static_cast<double>(t.denominator) / t.numerator
                                              : options_.fps;
}

void V4l2Camera::StartStreaming() {
  v4l2_requestbuffers req{};
  req.count = static_cast<uint32_t>(options_.buffers);
  req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  req.memory = V4L2_MEMORY_MMAP;
  if (Xioctl(VIDIOC_REQBUFS, &req) < 0) Fail("VIDIOC_REQBUFS");
  // Dropping needs one buffer being filled while another is held.
  if (req.count < 2) throw Error(path_ + ": the driver grants fewer than 2 buffers");
  for (uint32_t i = 0; i < req.count; ++i) {
    v4l2_buffer buf{};
    buf.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    buf.memory = V4L2_MEMORY_MMAP;
    buf.index = i;
    if (Xioctl(VIDIOC_QUERYBUF, &buf) < 0) Fail("VIDIOC_QUERYBUF");
    void* start = device_->Mmap(buf.length, PROT_READ | PROT_WRITE, MAP_SHARED, fd_, buf.m.offset);
    if (start == MAP_FAILED) Fail("mmap");
    buffers_.push_back({start, buf.length});
    if (Xioctl(VIDIOC_QBUF, &buf) < 0) Fail("VIDIOC_QBUF");
  }
  int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (Xioctl(VIDIOC_STREAMON, &type) < 0) Fail("VIDIOC_STREAMON");
  streaming_ = true;
}

void V4l2Camera::Cancel() {
  cancelled_ = true;
  const uint64_t one = 1;
  if (wake_fd_ >= 0) [[maybe_unused]]
    const ssize_t written = write(wake_fd_, &one, sizeof one);
}

void V4l2Camera::Release() noexcept {
  if (wake_fd_ >= 0) {
    close(wake_fd_);
    wake_fd_ = -1;
  }
  if (fd_ < 0) return;
  if (streaming_) {
    int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    Xioctl(VIDIOC_STREAMOFF, &type);
    streaming_ = false;
  }
  for (const Buffer& b : buffers_) device_->Munmap(b.start, b.length);
  if (!buffers_.empty()) {
    v4l2_requestbuffers req{};  // frees the driver's buffers now, not at close
    req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    req.memory = V4L2_MEMORY_MMAP;
    Xioctl(VIDIOC_REQBUFS, &req);
    buffers_.clear();
  }
  device_->Close(fd_);
  fd_ = -1;
}

std::string V4l2Camera::pixel_format() const { return FourccName(fourcc_); }

std::string V4l2Camera::Description() const {
  return "camera " + path_ + " (" + card_ + ", " + std::to_string(width_) + "x" +
         std::to_string(height_) + " " + pixel_format() + ", " + FormatNumber(fps_) + " fps)";
}

FrameStatus V4l2Camera::End(V4l2Fault fault, std::string* error) {
  if (fault_ == V4l2Fault::kNone) {  // the first fault is the one that stays
    fault_ = fault;
    fault_message_ = fault == V4l2Fault::kTimeout
                         ? path_ + ": no frame for " + std::to_string(options_.timeout_ms) +
                               " ms (camera stopped delivering)"
                         : path_ + ": disconnected";
  }
  if (error != nullptr) *error = fault_message_;
  return FrameStatus::kEnd;
}

FrameStatus V4l2Camera::Next(Frame* frame, std::string* error) {
  if (fault_ != V4l2Fault::kNone) return End(fault_, error);
  auto interrupted = [error] {
    if (error != nullptr) *error = "interrupted";
    return FrameStatus::kEnd;
  };
  if (cancelled_) return interrupted();
  auto dequeue = [this](v4l2_buffer* buf) {
    *buf = {};
    buf->type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    buf->memory = V4L2_MEMORY_MMAP;
    return Xioctl(VIDIOC_DQBUF, buf) == 0;
  };
  auto requeue = [this](v4l2_buffer* buf) { return Xioctl(VIDIOC_QBUF, buf) == 0; };

  // Wait for a filled buffer; a wake-up without one (EAGAIN) waits again, within the timeout.
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::milliseconds(options_.timeout_ms);
  v4l2_buffer buf{};
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
                          deadline - std::chrono::steady_clock::now())
                          .count();
    pollfd p[2] = {{fd_, POLLIN, 0}, {wake_fd_, POLLIN, 0}};
    const int r = device_->Poll(p, 2, static_cast<int>(std::max<int64_t>(left, 0)));
    if (r < 0 && errno == EINTR) continue;
    if (cancelled_) return interrupted();
    if (r < 0 || (p[0].revents & (POLLERR | POLLHUP | POLLNVAL)) != 0) {
      return End(V4l2Fault::kDisconnected, error);
    }
    if (r == 0) return End(V4l2Fault::kTimeout, error);
    if (dequeue(&buf)) break;
    if (errno != EAGAIN) return End(V4l2Fault::kDisconnected, error);
    if (left <= 0) return End(V4l2Fault::kTimeout, error);
  }

  // Newest wins: hand back any buffers filled meanwhile, keeping only the last.
  int dropped = 0;
  for (;;) {
    pollfd p{fd_, POLLIN, 0};
    if (device_->Poll(&p, 1, 0) <= 0 || (p.revents & POLLIN) == 0) break;
    v4l2_buffer newer{};
    if (!dequeue(&newer)) break;  // a disconnect shows at the next Next()
    requeue(&buf);
    buf = newer;
    ++dropped;
  }

  const bool monotonic =
      (buf.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) == V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC;
  const double stamp = static_cast<double>(buf.timestamp.tv_sec) + buf.timestamp.tv_usec * 1e-6;
  // Latency needs the clock of MonotonicNow(); without it, the dequeue time is the best guess.
  const double time = monotonic && stamp > 0 ? stamp : MonotonicNow();
  if (!have_first_) {
    have_first_ = true;
    last_sequence_ = buf.sequence;
    first_time_ = time;
    frame->index = 0;
    frame->dropped_before = 0;
  } else {
    // Some drivers leave the sequence number at 0: then only the drops counted here are known.
    const uint32_t step = buf.sequence - last_sequence_;  // wraps like the driver's
    // A jump of a million frames or more (hours) is a driver's reset, not drops.
    const int gap = step > 0 && step < (1u << 20) ? static_cast<int>(step) : dropped + 1;
    frame->index = last_index_ + gap;
    frame->dropped_before = gap - 1;
  }
  last_sequence_ = buf.sequence;
  last_index_ = frame->index;
  dropped_total_ += frame->dropped_before;
  frame->capture_time = time;
  frame->timestamp = time - first_time_;
  frame->name = "frame " + std::to_string(frame->index);

  // Copy out before re-queueing: the driver overwrites the buffer; every frame gets new Mats.
  const Buffer& mem = buffers_.at(buf.index);
  std::string why;
  frame->grey.release();
  frame->color.release();
  if ((buf.flags & V4L2_BUF_FLAG_ERROR) != 0) {
    why = "the driver marked the frame as corrupt";
  } else if (fourcc_ == V4L2_PIX_FMT_MJPEG) {
    const size_t used = std::min<size_t>(buf.bytesused, mem.length);
    const std::string large = CheckImageHeader(static_cast<const unsigned char*>(mem.start), used);
    if (used == 0) {
      why = "empty JPEG frame";
    } else if (!large.empty()) {
      why = large;  // decoding would allocate it whole first
    } else {
      try {
        const cv::Mat bytes(1, static_cast<int>(used), CV_8UC1, mem.start);
        if (options_.color) {
          frame->color = cv::imdecode(bytes, cv::IMREAD_COLOR);
          if (!frame->color.empty()) cv::cvtColor(frame->color, frame->grey, cv::COLOR_BGR2GRAY);
        } else {
          // The JPEG's own luma plane: no chroma upsampling or colour conversion.
          frame->grey = cv::imdecode(bytes, cv::IMREAD_GRAYSCALE);
        }
      } catch (const cv::Exception&) {
        frame->grey.release();
      }
      if (frame->grey.empty()) why = "JPEG frame cannot be decoded";
    }
  } else if (bytes_per_line_ * height_ > mem.length) {
    why = "buffer smaller than the frame";
  } else if (fourcc_ == V4L2_PIX_FMT_YUYV) {
    const cv::Mat yuyv(height_, width_, CV_8UC2, mem.start, bytes_per_line_);
    cv::extractChannel(yuyv, frame->grey, 0);
    if (options_.color) cv::cvtColor(yuyv, frame->color, cv::COLOR_YUV2BGR_YUYV);
  } else {
    const cv::Mat grey(height_, width_, CV_8UC1, mem.start, bytes_per_line_);
    frame->grey = grey.clone();
    if (options_.color) cv::cvtColor(frame->grey, frame->color, cv::COLOR_GRAY2BGR);
  }
  requeue(&buf);  // a failure (unplugged) shows at the next poll
  if (!why.empty()) {
    frame->grey.release();
    frame->color.release();
    if (error != nullptr) *error = path_ + ": " + frame->name + ": " + why;
    return FrameStatus::kUnreadable;
  }
  return FrameStatus::kOk;
}

std::vector<std::string> ListCameras(V4l2Device& device, const std::vector<std::string>& paths) {
  std::vector<std::string> lines;
  for (const std::string& path : paths) {
    const int fd = device.Open(path, O_RDWR | O_NONBLOCK);
    if (fd < 0) {
      lines.push_back(path + ": " + OpenErrorCause(errno));
      continue;
    }
    v4l2_capability cap{};
    if (RetryIoctl(device, fd, VIDIOC_QUERYCAP, &cap) < 0) {
      lines.push_back(path + ": not a V4L2 device");
    } else {
      std::string line = path + ": " + reinterpret_cast<const char*>(cap.card);
      if (!IsCapture(cap)) {
        line += ": not a video capture device";
      } else {
        for (uint32_t fourcc : EnumFormats(device, fd)) {
          line += "; " + FourccName(fourcc) + Sizes(device, fd, fourcc);
        }
      }
      lines.push_back(line);
    }
    device.Close(fd);
  }
  return lines;
}

std::vector<std::string> VideoDevicePaths() {
  namespace fs = std::filesystem;
  std::vector<std::pair<int, std::string>> numbered;
  std::error_code ec;
  for (fs::directory_iterator it("/dev", ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.size() <= 5 || name.compare(0, 5, "video") != 0) continue;
    const std::string digits = name.substr(5);
    if (!std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; }) ||
        digits.size() > 6) {
      continue;
    }
    numbered.emplace_back(std::stoi(digits), it->path().string());
  }
  std::sort(numbered.begin(), numbered.end());
  std::vector<std::string> paths;
  for (auto& entry : numbered) paths.push_back(std::move(entry.second));
  return paths;
}

bool IsCameraPath(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_character_file(path, ec)) return true;
  return path.rfind("/dev/video", 0) == 0 && !std::filesystem::exists(path, ec);
}

}  // namespace mimic
