// Where frames come from: one interface over a sequence folder, an image
// folder or printf-style pattern, a video file, and a live camera
// (v4l2_camera.h, read on its own thread through live_source.h). Frames are
// handed over as 8-bit grey images, the tracker's working format, together
// with the original colour frame for overlays.
#pragma once

#include <cmath>
#include <memory>
#include <opencv2/core.hpp>
#include <string>

namespace mimic {

struct Frame {
  int index = 0;         // 0 for the first frame of the source
  double timestamp = 0;  // seconds since the first frame (from fps when the source has none)
  cv::Mat grey;          // CV_8UC1
  cv::Mat color;         // CV_8UC3 (BGR); the grey image replicated for grey sources;
                         // empty when a camera was asked for grey only
  std::string name;      // file name or "frame N", for messages
  // Live sources: when the frame was captured, in seconds on the monotonic
  // clock (CLOCK_MONOTONIC, std::chrono::steady_clock), and how many frames
  // were dropped between the previous frame handed over and this one. Files
  // leave capture_time NaN and drop nothing.
  double capture_time = NAN;
  int dropped_before = 0;
};

enum class FrameStatus {
  kOk,          // a frame was read
  kUnreadable,  // this frame could not be decoded; the source goes on with the next
  kEnd,         // no more frames
};

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  // Reads the next frame. On kUnreadable, `frame->index` and `frame->name`
  // say which frame was lost (its index is used up) and `error` (if given)
  // why, in one line. Every frame gets new image buffers, so shallow copies
  // kept of earlier frames stay valid.
  virtual FrameStatus Next(Frame* frame, std::string* error = nullptr) = 0;
  // Frames in the source when known, else -1 (a camera, some videos). For a
  // video it is what the container says, which can be an estimate.
  virtual int FrameCount() const = 0;
  virtual double Fps() const = 0;
  virtual std::string Description() const = 0;
  // The exposure, a fraction of the frame interval, when the source states
  // it (a sequence folder's sequence.yaml `exposure`); NaN when it does not.
  virtual double Exposure() const { return NAN; }
  // From another thread: a Next() waiting for a frame (a camera's) returns
  // kEnd soon, and so does every Next() after it. Sources that never wait
  // need not do anything.
  virtual void Cancel() {}
};

// Opens SOURCE: a sequence folder (see IsSequenceFolder; its frames/ are
// read as an image folder, at sequence.yaml's fps and exposure if it has
// them), an image
// folder (its .png/.jpg/.jpeg/.bmp/.pgm/.ppm/.tif/.tiff files, any case,
// hidden files skipped, in name order with digit runs compared by value:
// f2.png before f10.png), a printf pattern such as "frames/%06d.png" (from
// index 0, or 1 when there is no 0, to the first missing index), or a video
// file OpenCV's FFmpeg backend reads. Throws mimic::Error naming the source
// when it does not exist, holds no images, or cannot be opened. `fps` is
// used when the source does not state its own (image folders).
std::unique_ptr<FrameSource> OpenFrameSource(const std::string& source, double fps = 30);

// Now on the clock of Frame::capture_time, in seconds.
double MonotonicNow();

// True when SOURCE is a sequence folder: a folder with a frames/ subfolder
// and a camera.yaml (then model.yaml and init.yaml are looked for in it too).
bool IsSequenceFolder(const std::string& source);

}  // namespace mimic
