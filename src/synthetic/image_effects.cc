#include "mimic/synthetic/image_effects.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <filesystem>
#include <mutex>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <utility>

#include "core/image_header.h"
#include "core/text_format.h"
#include "mimic/core/check.h"
#include "mimic/core/error.h"

namespace mimic {
namespace {

// The drift's law; exact at both ends, and exactly `start` when it does not drift.
double Interpolate(double start, double end, int frame, int frames) {
  if (start == end || frames <= 1) return start;
  const double t = std::clamp(frame, 0, frames - 1) / double(frames - 1);
  return (1 - t) * start + t * end;
}

bool Fail(std::string* why, const std::string& problem) {
  if (why) *why = problem;
  return false;
}

}  // namespace

bool IlluminationDrift::Active() const {
  return gain_start != 1 || gain_end != 1 || offset_start != 0 || offset_end != 0;
}

bool IlluminationDrift::IsValid(std::string* why) const {
  const std::pair<const char*, double> gains[] = {{"gain_start", gain_start},
                                                  {"gain_end", gain_end}};
  for (const auto& [name, value] : gains) {
    if (!(value > 0 && std::isfinite(value))) {
      return Fail(why,
                  std::string("illumination.") + name + " must be > 0, got " + FormatNumber(value));
    }
  }
  const std::pair<const char*, double> offsets[] = {{"offset_start", offset_start},
                                                    {"offset_end", offset_end}};
  for (const auto& [name, value] : offsets) {
    if (!std::isfinite(value)) {
      return Fail(
          why, std::string("illumination.") + name + " must be finite, got " + FormatNumber(value));
    }
  }
  if (why) why->clear();
  return true;
}

double IlluminationDrift::GainAt(int frame, int frames) const {
  return Interpolate(gain_start, gain_end, frame, frames);
}

double IlluminationDrift::OffsetAt(int frame, int frames) const {
  return Interpolate(offset_start, offset_end, frame, frames);
}

void ApplyIllumination(cv::Mat* image, double gain, double offset) {
  MIMIC_CHECK(image != nullptr && image->depth() == CV_32F);
  if (gain == 1 && offset == 0) return;
  const int values_per_row = image->cols * image->channels();
  for (int y = 0; y < image->rows; ++y) {
    float* row = image->ptr<float>(y);
    for (int i = 0; i < values_per_row; ++i) row[i] = static_cast<float>(gain * row[i] + offset);
  }
}

bool MotionBlur::Active() const { return samples > 1 && shutter > 0; }

bool MotionBlur::IsValid(std::string* why) const {
  if (samples < 1) {
    return Fail(why, "motion_blur.samples must be >= 1, got " + std::to_string(samples));
  }
  if (samples > 64) {
    return Fail(why, "motion_blur.samples must be <= 64, got " + std::to_string(samples));
  }
  if (!(shutter >= 0 && shutter <= 1)) {
    return Fail(why, "motion_blur.shutter must be in [0, 1], got " + FormatNumber(shutter));
  }
  if (why) why->clear();
  return true;
}

std::vector<double> MotionBlur::SampleTimes(int frame) const {
  if (!Active()) return {double(frame)};
  std::vector<double> times(samples);
  // i / (samples - 1) is exactly 0.5 at the middle of an odd count: that
  // sample is at the frame's own time.
  for (int i = 0; i < samples; ++i) {
    times[i] = frame + shutter * (double(i) / (samples - 1) - 0.5);
  }
  return times;
}

cv::Mat AverageImages(const std::vector<cv::Mat>& images) {
  MIMIC_CHECK(!images.empty());
  const cv::Mat& first = images.front();
  MIMIC_CHECK(first.depth() == CV_32F);
  if (images.size() == 1) return first.clone();
  for (const cv::Mat& image : images) {
    MIMIC_CHECK(image.size() == first.size() && image.type() == first.type());
  }
  cv::Mat mean(first.size(), first.type());
  const int values_per_row = first.cols * first.channels();
  const double scale = 1.0 / double(images.size());
  std::vector<double> sum(values_per_row);
  for (int y = 0; y < first.rows; ++y) {
    std::fill(sum.begin(), sum.end(), 0.0);
    for (const cv::Mat& image : images) {
      const float* row = image.ptr<float>(y);
      for (int i = 0; i < values_per_row; ++i) sum[i] += row[i];
    }
    float* out = mean.ptr<float>(y);
    for (int i = 0; i < values_per_row; ++i) out[i] = static_cast<float>(sum[i] * scale);
  }
  return mean;
}

// The decoder, where it is in the clip, and the frames it decoded last.
struct BackgroundVideo::State {
  // Enough for the frames GenerateSequence's threads (at most 8) ask for
  // out of order, at about 1 MB each (640 x 480 BGR).
  static constexpr size_t kKept = 16;

  std::string path;
  cv::Size size;
  int count = 0;
  std::mutex mutex;  // guards what follows
  cv::VideoCapture capture;
  int next = 0;                              // the index the next read decodes
  std::deque<std::pair<int, cv::Mat>> kept;  // CV_8UC3 at `size`, oldest first

  std::string Name() const { return "background video " + path; }

  void Open(cv::VideoCapture* video) const {
    std::string reason;
    try {
      video->open(path, cv::CAP_FFMPEG);
    } catch (const cv::Exception& e) {
      reason = std::string(" (") + e.what() + ")";
      std::replace(reason.begin(), reason.end(), '\n', ' ');
    }
    if (!video->isOpened()) throw Error(Name() + ": cannot be opened as a video" + reason);
  }

  // Decodes the frame at `next` without converting it.
  void Skip() {
    bool ok = false;
    try {
      ok = capture.grab();
    } catch (const cv::Exception&) {
      ok = false;
    }
    if (!ok) throw Error(Name() + ": frame " + std::to_string(next) + " cannot be decoded");
    ++next;
  }

  // Reads the frame at `next` as CV_8UC3 at `size`.
  cv::Mat Decode() {
    cv::Mat raw;
    bool ok = false;
    try {
      ok = capture.read(raw);
    } catch (const cv::Exception&) {
      ok = false;
    }
    if (!ok || raw.empty() || raw.depth() != CV_8U) {
      throw Error(Name() + ": frame " + std::to_string(next) + " cannot be decoded");
    }
    cv::Mat bgr;
    if (raw.channels() == 1) {
      cv::cvtColor(raw, bgr, cv::COLOR_GRAY2BGR);
    } else if (raw.channels() == 4) {
      cv::cvtColor(raw, bgr, cv::COLOR_BGRA2BGR);
    } else {
      bgr = raw;
    }
    // As Renderer::Render resizes a still background.
    if (bgr.size() != size) cv::resize(bgr, bgr, size, 0, 0, cv::INTER_AREA);
    ++next;
    return bgr;
  }
};

BackgroundVideo::BackgroundVideo(const std::string& path, cv::Size size)
    : state_(std::make_unique<State>()) {
  MIMIC_CHECK(size.width > 0 && size.height > 0);
  state_->path = path;
  state_->size = size;
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw Error(state_->Name() + ": no such file");
  cv::VideoCapture counter;
  state_->Open(&counter);
  // Every frame is decoded (and resized); its size, from the stream's header, first.
  const std::string large = CheckImageSize(std::llround(counter.get(cv::CAP_PROP_FRAME_WIDTH)),
                                           std::llround(counter.get(cv::CAP_PROP_FRAME_HEIGHT)));
  if (!large.empty()) throw Error(state_->Name() + ": its frames are " + large);
  try {
    while (counter.grab()) ++state_->count;
  } catch (const cv::Exception&) {
    // A broken stream ends where it breaks.
  }
  if (state_->count == 0) throw Error(state_->Name() + ": holds no frames");
  state_->Open(&state_->capture);
}

BackgroundVideo::~BackgroundVideo() = default;

cv::Mat BackgroundVideo::Frame(int index) const {
  State& s = *state_;
  const int wanted = (index % s.count + s.count) % s.count;
  std::lock_guard<std::mutex> lock(s.mutex);
  cv::Mat frame;
  for (const auto& [kept_index, kept_frame] : s.kept) {
    if (kept_index == wanted) frame = kept_frame;
  }
  if (frame.empty()) {
    if (wanted < s.next) {  // behind the decoder and no longer kept: from the start
      s.capture.release();
      s.Open(&s.capture);
      s.next = 0;
    }
    // Frames that would not stay kept are only decoded, not converted.
    while (s.next + int(State::kKept) <= wanted) s.Skip();
    while (s.next <= wanted) {
      const int decoded = s.next;
      frame = s.Decode();
      s.kept.emplace_back(decoded, frame);
      if (s.kept.size() > State::kKept) s.kept.pop_front();
    }
  }
  cv::Mat image;
  frame.convertTo(image, CV_32FC3);
  return image;
}

int BackgroundVideo::frame_count() const { return state_->count; }

cv::Size BackgroundVideo::size() const { return state_->size; }

const std::string& BackgroundVideo::path() const { return state_->path; }

}  // namespace mimic
