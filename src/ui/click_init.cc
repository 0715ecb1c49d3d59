#include "mimic/ui/click_init.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <opencv2/imgproc.hpp>
#include <set>
#include <utility>

#include "mimic/core/error.h"

namespace mimic {

std::vector<std::string> InitJointNames(const Model& model) {
  if (model.links.empty()) throw Error("model '" + model.name + "': no links to click");
  const Link& root = model.links[0];
  if (root.end_joint.empty() && model.Children(0).empty()) {
    throw Error("model '" + model.name + "': the root link '" + root.name +
                "' has neither an end joint nor a child, so no clicks can place it");
  }
  std::vector<std::string> names{root.joint};
  std::set<std::string> seen{root.joint};
  // The joint InitialArticulation points link l at (its TargetJoint when
  // every pixel is there): its end, else its first child's joint.
  std::function<void(int)> visit = [&](int l) {
    const Link& link = model.links[l];
    const std::vector<int> children = model.Children(l);
    const std::string target = !link.end_joint.empty() ? link.end_joint
                               : children.empty()      ? ""
                                                       : model.links[children[0]].joint;
    if (!target.empty() && seen.insert(target).second) names.push_back(target);
    for (int child : children) visit(child);
  };
  visit(0);
  return names;
}

JointClicker::JointClicker(std::vector<std::string> joint_names)
    : joint_names_(std::move(joint_names)) {
  if (joint_names_.empty()) throw Error("click initialisation: no joints to click");
}

void JointClicker::Click(double u, double v) {
  if (Complete() || !std::isfinite(u) || !std::isfinite(v)) return;
  pixels_.emplace_back(u, v);
}

void JointClicker::Undo() {
  if (!pixels_.empty()) pixels_.pop_back();
}

void JointClicker::Redo() { pixels_.clear(); }

std::string JointClicker::NextJoint() const {
  return Complete() ? std::string() : joint_names_[pixels_.size()];
}

std::map<std::string, Eigen::Vector2d> JointClicker::Pixels() const {
  std::map<std::string, Eigen::Vector2d> pixels;
  for (size_t i = 0; i < pixels_.size(); ++i) pixels[joint_names_[i]] = pixels_[i];
  return pixels;
}

JointClicker::Action JointClicker::Key(int key) {
  switch (key & 0xff) {
    case 10:
    case 13:
    case ' ': return Complete() ? Action::kConfirmed : Action::kNone;
    case 'r':
    case 'R':
      if (pixels_.empty()) return Action::kNone;
      Redo();
      return Action::kRedone;
    case 8:
    case 'u':
    case 'U':
      if (pixels_.empty()) return Action::kNone;
      Undo();
      return Action::kUndone;
    case 27:
    case 'q':
    case 'Q': return Action::kCancelled;
    default: return Action::kNone;
  }
}

namespace {

// Text readable on any background: a black outline under white.
void PutText(cv::Mat& image, const std::string& text, cv::Point at, double scale) {
  cv::putText(image, text, at, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(0, 0, 0), 3,
              cv::LINE_AA);
  cv::putText(image, text, at, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(255, 255, 255), 1,
              cv::LINE_AA);
}

}  // namespace

cv::Mat JointClicker::Draw(const cv::Mat& frame) const {
  if (frame.empty() || (frame.type() != CV_8UC1 && frame.type() != CV_8UC3)) {
    throw Error("click initialisation: the frame must be a non-empty 8-bit grey or colour image");
  }
  cv::Mat out;
  if (frame.channels() == 1) {
    cv::cvtColor(frame, out, cv::COLOR_GRAY2BGR);
  } else {
    out = frame.clone();
  }
  auto point = [](const Eigen::Vector2d& p) {
    return cv::Point(int(std::lround(p.x())), int(std::lround(p.y())));
  };
  for (size_t i = 1; i < pixels_.size(); ++i) {
    cv::line(out, point(pixels_[i - 1]), point(pixels_[i]), cv::Scalar(255, 255, 255), 1,
             cv::LINE_AA);
  }
  for (size_t i = 0; i < pixels_.size(); ++i) {
    const cv::Point p = point(pixels_[i]);
    cv::circle(out, p, 5, cv::Scalar(0, 0, 0), 2, cv::LINE_AA);
    cv::circle(out, p, 4, cv::Scalar(0, 0, 255), -1, cv::LINE_AA);
    PutText(out, std::to_string(i + 1) + " " + joint_names_[i], p + cv::Point(8, -8), 0.45);
  }
  const std::string prompt =
      Complete() ? std::string("Enter: start tracking, r: redo, Esc: cancel")
                 : "click the " + NextJoint() + " (" + std::to_string(pixels_.size() + 1) + " of " +
                       std::to_string(joint_names_.size()) + "); u: undo, r: redo, Esc: cancel";
  // Shrunk to fit a narrow frame, so the prompt is never cut off.
  int baseline = 0;
  const int width = cv::getTextSize(prompt, cv::FONT_HERSHEY_SIMPLEX, 0.5, 3, &baseline).width;
  const double scale = std::min(0.5, 0.5 * (out.cols - 16) / std::max(width, 1));
  PutText(out, prompt, {8, 20}, std::max(scale, 0.2));
  return out;
}

}  // namespace mimic
