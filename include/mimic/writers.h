// What the tracker writes: CSV files that grow a row (or a row per joint or
// link) as each frame finishes, flushed at once so an interrupted run leaves
// complete, readable files; and an overlay of the model on the frames.
//
// Columns (README "mimic-track"):
//   joints.csv  frame,joint,x,y,z,u,v
//   motion.csv  frame,link,dtx,dty,dtz,drx,dry,drz
//   poses.csv   frame,link,tx,ty,tz,rx,ry,rz
//   stats.csv   frame,status,timestamp,ms,ms_pyramid,ms_visibility,ms_solve,
//               iterations,points,residual_rms,message
#pragma once

#include <fstream>
#include <memory>
#include <opencv2/core.hpp>
#include <string>

#include "mimic/camera.h"
#include "mimic/model.h"
#include "mimic/render.h"
#include "mimic/tracker.h"

namespace mimic {

extern const char kJointsHeader[];
extern const char kMotionHeader[];
extern const char kPosesHeader[];
extern const char kStatsHeader[];

class TrackWriter {
 public:
  // Creates `dir` if needed and starts the four files. Throws mimic::Error
  // naming the file that cannot be written.
  TrackWriter(const std::string& dir, const Model& model, const Camera& camera);
  void Write(const FrameEstimate& estimate);

 private:
  std::string dir_;
  const Model& model_;
  Camera camera_;
  std::ofstream joints_, motion_, poses_, stats_;
};

// Draws the model at a pose over a frame: each link's outline in its own
// colour, the bones between joints, the joints, and the frame's status.
cv::Mat DrawOverlay(const cv::Mat& frame, const Model& model, const Camera& camera,
                    const ModelPose& pose, const std::string& caption);

// Writes overlay frames to a video file (by its extension, through OpenCV's
// FFmpeg backend: .avi, .mp4, .mkv) or, for a path ending in '/' or without
// an extension, to an image folder of PNGs.
class OverlayWriter {
 public:
  OverlayWriter(const std::string& path, cv::Size size, double fps);
  ~OverlayWriter();
  void Write(const cv::Mat& image);

 private:
  struct Video;
  std::string path_;
  std::string folder_;
  std::unique_ptr<Video> video_;
  int count_ = 0;
};

}  // namespace mimic
