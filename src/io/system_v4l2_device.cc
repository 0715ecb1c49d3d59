// The system's V4L2 calls, through libv4l2 (its format conversions let
// cameras that deliver only vendor formats be read too). Built when
// MIMIC_WITH_V4L2 is ON; system_v4l2_device_absent.cc otherwise.
#include <libv4l2.h>
#include <poll.h>

#include "mimic/io/v4l2_camera.h"

namespace mimic {
namespace {

class SystemDevice : public V4l2Device {
 public:
  int Open(const std::string& path, int flags) override { return v4l2_open(path.c_str(), flags); }
  int Ioctl(int fd, unsigned long request, void* arg) override {
    return v4l2_ioctl(fd, request, arg);
  }
  void* Mmap(size_t length, int prot, int flags, int fd, int64_t offset) override {
    return v4l2_mmap(nullptr, length, prot, flags, fd, offset);
  }
  int Munmap(void* addr, size_t length) override { return v4l2_munmap(addr, length); }
  int Poll(pollfd* fds, nfds_t nfds, int timeout_ms) override {
    return ::poll(fds, nfds, timeout_ms);
  }
  int Close(int fd) override { return v4l2_close(fd); }
};

}  // namespace

std::unique_ptr<V4l2Device> SystemV4l2Device() { return std::make_unique<SystemDevice>(); }

}  // namespace mimic
