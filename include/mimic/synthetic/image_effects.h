// Image effects of a real camera, for synthetic sequences (mimic-synth):
// illumination that drifts over the clip, motion blur over the exposure and a
// moving background read from a video. Each is off by default, and off it
// leaves the frame exactly as without it. (Shading of the limbs by a light at
// the camera is the renderer's: RenderOptions::lambert_shading.)
//
// A frame with all of them, in this order:
//
//   std::vector<cv::Mat> renders;                     // motion blur
//   const cv::Mat background = video.Frame(frame);    // moving background
//   for (double t : blur.SampleTimes(frame)) {
//     const ModelPose pose = ForwardKinematics(model, trajectory.At(model, t));
//     renders.push_back(renderer.Render(model, pose, appearance, background).image);
//   }
//   cv::Mat image = AverageImages(renders);
//   ApplyIllumination(&image, drift.GainAt(frame, frames), drift.OffsetAt(frame, frames));
//   // then grey conversion, noise and quantisation to 8 bits, as before
//
// Everything is deterministic: a frame depends only on its index.
#pragma once

#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace mimic {

// Gain and offset on the grey levels (as when the scene's light or the
// camera's exposure changes), each linear from the first frame to the last:
//   t = frame / (frames - 1), frame clamped to [0, frames - 1]; t = 0 when frames <= 1
//   gain = (1 - t) * gain_start + t * gain_end, offset likewise,
// so the first frame has exactly the start values and the last exactly the end ones.
struct IlluminationDrift {
  double gain_start = 1;
  double gain_end = 1;
  double offset_start = 0;  // grey levels
  double offset_end = 0;

  // False when the drift leaves every frame unchanged (gain 1, offset 0).
  bool Active() const;
  // False, with the offending field named in *WHY: gains must be > 0, all finite.
  bool IsValid(std::string* why = nullptr) const;
  // `frame` in 0 .. frames - 1 of a clip of `frames` frames.
  double GainAt(int frame, int frames) const;
  double OffsetAt(int frame, int frames) const;
};

// Every value v of a CV_32F image (any number of channels, grey levels
// 0..255) becomes gain * v + offset, over the whole image (limbs and
// background). No clamping: quantisation to 8 bits saturates later. Gain 1
// and offset 0 leave the image untouched.
void ApplyIllumination(cv::Mat* image, double gain, double offset);

// Motion blur: a frame is the mean of `samples` renders at times spread
// evenly over the exposure and centred on the frame, so the ground truth
// (the pose at the frame's time) is at the exposure's centre:
//   t_i = frame + shutter * (i / (samples - 1) - 0.5),  i = 0 .. samples - 1
// in frames (Trajectory::At takes fractional frames). `shutter` is the
// exposure as a fraction of the frame interval: 0.5 is a 180-degree shutter,
// 1 leaves it open the whole interval.
struct MotionBlur {
  int samples = 1;     // renders per frame, in [1, 64]
  double shutter = 0;  // in [0, 1]

  // False when a frame is a single render at its own time (samples 1 or shutter 0).
  bool Active() const;
  // False, with the offending field named in *WHY.
  bool IsValid(std::string* why = nullptr) const;
  // The render times of `frame`, in increasing order; just {frame} when not Active().
  std::vector<double> SampleTimes(int frame) const;
};

// The per-pixel mean of images of one size and type (CV_32F, any number of
// channels), summed in double in the given order. One image is returned as a
// copy of itself, bit for bit.
cv::Mat AverageImages(const std::vector<cv::Mat>& images);

// A moving background: the frames of a video, resized to the image. Frame k
// of the sequence shows frame k mod frame_count() of the video, so a clip
// shorter than the sequence loops (and any index, negative too, is valid).
//
// Frames come as the renderer's background: CV_32FC3, BGR, 0..255, at the
// image size, so Render uses them without converting (resized as Render
// resizes a still background: INTER_AREA from the 8-bit frame). Frame(k) is a
// function of k only, whatever the order of calls and from whatever threads
// (GenerateSequence renders frames on several threads, nearly in order): the
// video is decoded forward and the last frames decoded are kept; asking for
// an earlier frame than those reopens the video and decodes from the start.
// Thread-safe.
class BackgroundVideo {
 public:
  // Reads with OpenCV's FFmpeg backend. Decodes the whole clip once to count
  // its frames, as containers do not always tell the exact count. Throws
  // mimic::Error naming the file when it is missing, cannot be opened as a
  // video, or holds no frames.
  BackgroundVideo(const std::string& path, cv::Size size);
  ~BackgroundVideo();
  BackgroundVideo(const BackgroundVideo&) = delete;
  BackgroundVideo& operator=(const BackgroundVideo&) = delete;

  // A new matrix each call (changing it changes nothing here). Throws
  // mimic::Error naming the file and the frame if it cannot be decoded.
  cv::Mat Frame(int index) const;
  int frame_count() const;
  cv::Size size() const;
  const std::string& path() const;

 private:
  struct State;
  std::unique_ptr<State> state_;
};

}  // namespace mimic
