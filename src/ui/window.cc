#include "mimic/ui/window.h"

#include <opencv2/highgui.hpp>
#include <utility>

namespace mimic {

Window::Window(std::string name) : name_(std::move(name)) {
  cv::namedWindow(name_, cv::WINDOW_AUTOSIZE | cv::WINDOW_GUI_NORMAL);
}

Window::~Window() {
  // Take the events still queued (a key's release) first: destroyed with a
  // key still down, the next window on the display got that key (Xvfb).
  for (int i = 0; i < 5; ++i) cv::waitKey(10);
  cv::destroyWindow(name_);
}

void Window::Show(const cv::Mat& image) { cv::imshow(name_, image); }

int Window::WaitKey(int ms) {
  const int key = cv::waitKey(ms);
  if (cv::getWindowProperty(name_, cv::WND_PROP_VISIBLE) < 1) return kClosed;
  return key < 0 ? -1 : key & 0xff;
}

bool Window::ShowAndPoll(const cv::Mat& image) {
  Show(image);
  const int key = WaitKey(1);
  return key == 'q' || key == 27 || key == kClosed;
}

}  // namespace mimic
