#include "core/write_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace mimic {

std::string WriteWholeFile(const std::string& path, const void* data, size_t size) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
  if (fd < 0) return std::strerror(errno);
  const char* bytes = static_cast<const char*>(data);
  std::string why;
  for (size_t done = 0; done < size && why.empty();) {
    const ssize_t n = ::write(fd, bytes + done, size - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      why = n < 0 ? std::strerror(errno) : "nothing written";
    } else {
      done += static_cast<size_t>(n);
    }
  }
  if (::close(fd) != 0 && why.empty()) why = std::strerror(errno);
  if (!why.empty()) ::unlink(path.c_str());
  return why;
}

}  // namespace mimic
