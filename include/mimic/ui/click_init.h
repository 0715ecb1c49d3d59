// Initialisation by clicking (mimic-track --init-click): the user clicks the
// first frame's joints in order, sees them drawn, then confirms or redoes.
// JointClicker is the window-free part: which joints to ask for, the clicks
// so far, what a key means and what to draw; ClickJoints runs it in a window.
#pragma once

#include <Eigen/Core>
#include <atomic>
#include <map>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "mimic/core/camera.h"
#include "mimic/model/model.h"
#include "mimic/tracking/initialize.h"

namespace mimic {

// The joints InitialArticulation needs pixels for, in clicking order: the
// root's joint, then, depth-first, the point each link points at (its end
// joint, or else its first child's joint), each once. A leaf without an end
// needs none. Throws mimic::Error when the root has neither an end nor a
// child: InitialArticulation could not place it from any clicks.
std::vector<std::string> InitJointNames(const Model& model);

class JointClicker {
 public:
  // What Key did.
  enum class Action { kNone, kConfirmed, kCancelled, kUndone, kRedone };

  // Throws mimic::Error when there is no joint to click.
  explicit JointClicker(std::vector<std::string> joint_names);

  // Places the next joint at pixel (u, v); ignored when complete or not
  // finite (a click can only ever be a real pixel).
  void Click(double u, double v);
  void Undo();  // removes the last placed joint, if any
  void Redo();  // removes them all: start over

  bool Complete() const { return pixels_.size() == joint_names_.size(); }
  // The joint to click next; "" when complete.
  std::string NextJoint() const;
  const std::vector<std::string>& joint_names() const { return joint_names_; }
  // The joints placed so far, as InitData::joint_pixels takes them.
  std::map<std::string, Eigen::Vector2d> Pixels() const;

  // A key from cv::waitKey (masked with 0xff here, so -1, no key, is kNone):
  // Enter (10, 13) or space confirms, only when complete; 'r'/'R' redoes;
  // Backspace (8) or 'u'/'U' undoes; Esc (27) or 'q'/'Q' cancels. kNone when
  // the key changed nothing (unknown, confirm too early, nothing to undo or
  // redo), so the caller redraws only on a real action.
  Action Key(int key);

  // A copy of the frame (CV_8UC1 or CV_8UC3; the result is CV_8UC3, same
  // size) with the placed joints as numbered, named markers, the bones
  // between consecutive ones, and a prompt on the top line: "click the
  // <joint> (n of N); u: undo, r: redo, Esc: cancel", or when complete
  // "Enter: start tracking, r: redo, Esc: cancel". Throws mimic::Error for an
  // empty frame or another type.
  cv::Mat Draw(const cv::Mat& frame) const;

 private:
  std::vector<std::string> joint_names_;
  std::vector<Eigen::Vector2d> pixels_;  // one per joint placed, in joint_names_ order
};

// The first frame's joints clicked in a window named "mimic" (check
// MissingDisplay() first), with the model drawn at the clicked pose once
// they are all placed, so that a wrong click shows before tracking starts.
// On Enter sets init->joint_pixels and returns true; false when the user
// cancelled (Esc, q, the window closed) or STOP was set.
bool ClickJoints(const cv::Mat& image, const Model& model, const Camera& camera, InitData* init,
                 const std::atomic<bool>& stop);

}  // namespace mimic
