// A window on the screen (OpenCV highgui), for the commands' --show and
// --init-click: check MissingDisplay() (display.h) before making one, since
// OpenCV ends the process when there is no display.
#pragma once

#include <opencv2/core.hpp>
#include <string>

namespace mimic {

class Window {
 public:
  static constexpr int kClosed = -2;  // WaitKey: the user closed the window

  explicit Window(std::string name);  // opens it, sized to what it shows
  ~Window();                          // closes it
  Window(const Window&) = delete;
  Window& operator=(const Window&) = delete;

  const std::string& name() const { return name_; }
  void Show(const cv::Mat& image);
  // The key pressed within MS milliseconds (masked to 0..255), -1 for none,
  // or kClosed once the window is closed.
  int WaitKey(int ms);
  // Show then WaitKey(1): true when the user is done (q, Esc or closed).
  bool ShowAndPoll(const cv::Mat& image);

 private:
  std::string name_;
};

}  // namespace mimic
