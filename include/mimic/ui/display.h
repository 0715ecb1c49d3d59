// Whether a window can be opened. OpenCV's window backends end the process
// when there is no display to connect to, so the apps look first.
#pragma once

#include <string>

namespace mimic {

// "" when a display seems available (DISPLAY or WAYLAND_DISPLAY set and, for
// a local X display, its server's socket present), else why not, as a clause
// ("no display is available (...)").
std::string MissingDisplay();

}  // namespace mimic
