// ClickJoints (click_init.h): JointClicker in a window.
#include <opencv2/highgui.hpp>
#include <opencv2/imgproc.hpp>

#include "mimic/core/error.h"
#include "mimic/io/writers.h"
#include "mimic/ui/click_init.h"
#include "mimic/ui/window.h"

namespace mimic {
namespace {

struct ClickState {
  JointClicker* clicker;
  bool changed = true;
};

extern "C" void OnMouse(int event, int x, int y, int, void* data) {
  auto* state = static_cast<ClickState*>(data);
  if (event != cv::EVENT_LBUTTONDOWN) return;
  state->clicker->Click(x, y);
  state->changed = true;
}

}  // namespace

bool ClickJoints(const cv::Mat& image, const Model& model, const Camera& camera, InitData* init,
                 const std::atomic<bool>& stop) {
  JointClicker clicker(InitJointNames(model));
  ClickState state{&clicker};
  // The pose the clicks give; false with why when they give none (two joints
  // on one pixel).
  auto place = [&](ModelPose* pose, std::string* why) {
    InitData clicked = *init;
    clicked.joint_pixels = clicker.Pixels();
    try {
      *pose = ForwardKinematics(model, InitialArticulation(model, camera, clicked));
      return true;
    } catch (const Error& e) {
      *why = e.what();
      return false;
    }
  };
  Window window("mimic");
  cv::setMouseCallback(window.name(), OnMouse, &state);
  for (;;) {
    if (stop) return false;
    if (state.changed) {
      state.changed = false;
      cv::Mat shown = clicker.Draw(image);
      ModelPose pose;
      std::string why;
      if (clicker.Complete()) {
        if (place(&pose, &why)) {
          shown = clicker.Draw(DrawOverlay(image, model, camera, pose, ""));
        } else {
          cv::putText(shown, why + "; r: redo", {10, shown.rows - 12}, cv::FONT_HERSHEY_SIMPLEX,
                      0.5, {0, 0, 255}, 1, cv::LINE_AA);
        }
      }
      window.Show(shown);
    }
    const int key = window.WaitKey(30);
    if (key == Window::kClosed) return false;  // closing the window is cancelling
    const JointClicker::Action action = clicker.Key(key);
    if (action == JointClicker::Action::kCancelled) return false;
    if (action == JointClicker::Action::kConfirmed) {
      // Checked now, not at the last drawing: a click may have come with the key.
      ModelPose pose;
      std::string why;
      if (place(&pose, &why)) {
        init->joint_pixels = clicker.Pixels();
        return true;
      }
    }
    if (action != JointClicker::Action::kNone) state.changed = true;
  }
}

}  // namespace mimic
