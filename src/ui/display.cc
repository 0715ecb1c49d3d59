#include "mimic/ui/display.h"

#include <sys/stat.h>

#include <cstdlib>

namespace mimic {

std::string MissingDisplay() {
  const char* x11 = std::getenv("DISPLAY");
  const char* wayland = std::getenv("WAYLAND_DISPLAY");
  const bool has_x11 = x11 != nullptr && *x11 != '\0';
  const bool has_wayland = wayland != nullptr && *wayland != '\0';
  if (!has_x11 && !has_wayland) {
    return "no display is available (neither DISPLAY nor WAYLAND_DISPLAY is set)";
  }
  if (has_x11 && !has_wayland && x11[0] == ':') {  // a local X server listens on its socket
    std::string number = x11 + 1;
    number = number.substr(0, number.find('.'));
    struct stat info {};
    if (stat(("/tmp/.X11-unix/X" + number).c_str(), &info) != 0) {
      return std::string("no display is available (DISPLAY=") + x11 + " has no X server)";
    }
  }
  return "";
}

}  // namespace mimic
