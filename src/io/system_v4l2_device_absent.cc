// MIMIC_WITH_V4L2=OFF: a build without libv4l2. Files and videos still
// play; opening a camera is refused with this reason. (V4l2Camera's logic is
// still built: the fake-camera tests run it behind the same seam.)
#include <cerrno>

#include "mimic/core/error.h"
#include "mimic/io/v4l2_camera.h"

namespace mimic {
namespace {

class AbsentDevice : public V4l2Device {
 public:
  int Open(const std::string& path, int) override {
    throw Error(path + ": this mimic was built without camera support (MIMIC_WITH_V4L2=OFF)");
  }
  int Ioctl(int, unsigned long, void*) override { return Refuse(); }
  void* Mmap(size_t, int, int, int, int64_t) override {
    Refuse();
    return reinterpret_cast<void*>(-1);  // MAP_FAILED
  }
  int Munmap(void*, size_t) override { return Refuse(); }
  int Poll(pollfd*, nfds_t, int) override { return Refuse(); }
  int Close(int) override { return Refuse(); }

 private:
  static int Refuse() {
    errno = ENOSYS;
    return -1;
  }
};

}  // namespace

std::unique_ptr<V4l2Device> SystemV4l2Device() { return std::make_unique<AbsentDevice>(); }

}  // namespace mimic
