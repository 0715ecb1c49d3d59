#include "mimic/io/frame_source.h"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <climits>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <optional>
#include <system_error>
#include <utility>
#include <vector>

#include "core/image_header.h"
#include "core/text_format.h"
#include "core/yaml_io.h"
#include "mimic/core/error.h"

namespace mimic {
namespace {

namespace fs = std::filesystem;

bool IsDigit(char c) { return std::isdigit(static_cast<unsigned char>(c)) != 0; }

// Name order with digit runs compared by value, so unpadded numbering ("f2.png" before
// "f10.png") comes out in frame order as well as zero-padded numbering does; names equal
// by value ("f01", "f1") fall back to byte order so that the order is total.
bool NaturalLess(const std::string& a, const std::string& b) {
  size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    if (IsDigit(a[i]) && IsDigit(b[j])) {
      size_t i_end = i, j_end = j;
      while (i_end < a.size() && IsDigit(a[i_end])) ++i_end;
      while (j_end < b.size() && IsDigit(b[j_end])) ++j_end;
      while (i + 1 < i_end && a[i] == '0') ++i;  // leading zeros, keeping one digit
      while (j + 1 < j_end && b[j] == '0') ++j;
      if (i_end - i != j_end - j) return i_end - i < j_end - j;
      const int c = a.compare(i, i_end - i, b, j, j_end - j);
      if (c != 0) return c < 0;
      i = i_end;
      j = j_end;
    } else {
      if (a[i] != b[j]) return static_cast<unsigned char>(a[i]) < static_cast<unsigned char>(b[j]);
      ++i;
      ++j;
    }
  }
  if (i == a.size() && j < b.size()) return true;
  if (j == b.size() && i < a.size()) return false;
  return a < b;
}

bool HasImageExtension(const fs::path& path) {
  std::string ext = path.extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  for (const char* known : {".png", ".jpg", ".jpeg", ".bmp", ".pgm", ".ppm", ".tif", ".tiff"}) {
    if (ext == known) return true;
  }
  return false;
}

// The image files of DIR in name order. Hidden files are skipped: "._0001.png" is macOS
// metadata that copying to a FAT disk leaves next to every frame, not an image.
std::vector<std::string> ListImages(const std::string& dir) {
  std::vector<std::pair<std::string, std::string>> named;  // (file name, path)
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const fs::path& path = it->path();
    const std::string name = path.filename().string();
    std::error_code type_ec;
    if (name.empty() || name[0] == '.' || !HasImageExtension(path) ||
        !fs::is_regular_file(path, type_ec)) {
      continue;
    }
    named.emplace_back(name, path.string());
  }
  if (ec) throw Error(dir + ": cannot be listed (" + ec.message() + ")");
  if (named.empty()) throw Error(dir + ": holds no images");
  std::sort(named.begin(), named.end(),
            [](const auto& x, const auto& y) { return NaturalLess(x.first, y.first); });
  std::vector<std::string> paths;
  paths.reserve(named.size());
  for (auto& [name, path] : named) paths.push_back(std::move(path));
  return paths;
}

// A printf pattern limited to one integer field ("%d", "%06d", "%6d") and "%%": the pattern
// comes from the user, and handing e.g. "%s" to printf would be undefined behaviour.
struct Pattern {
  std::string prefix, suffix;
  int width = 0;
  bool zero_pad = false;

  std::string Format(int index) const {
    std::string digits = std::to_string(index);
    if (static_cast<int>(digits.size()) < width) {
      digits.insert(0, width - digits.size(), zero_pad ? '0' : ' ');
    }
    return prefix + digits + suffix;
  }
};

std::optional<Pattern> ParsePattern(const std::string& text) {
  Pattern pattern;
  bool have_field = false;
  for (size_t i = 0; i < text.size(); ++i) {
    std::string& out = have_field ? pattern.suffix : pattern.prefix;
    if (text[i] != '%') {
      out += text[i];
      continue;
    }
    if (i + 1 < text.size() && text[i + 1] == '%') {
      out += '%';
      ++i;
      continue;
    }
    if (have_field) return std::nullopt;
    size_t k = i + 1;
    if (k < text.size() && text[k] == '0') {
      pattern.zero_pad = true;
      ++k;
    }
    const size_t width_begin = k;
    while (k < text.size() && IsDigit(text[k])) ++k;
    if (k - width_begin > 2) return std::nullopt;
    if (k > width_begin) pattern.width = std::stoi(text.substr(width_begin, k - width_begin));
    if (k >= text.size() || (text[k] != 'd' && text[k] != 'i' && text[k] != 'u')) {
      return std::nullopt;
    }
    have_field = true;
    i = k;
  }
  if (!have_field) return std::nullopt;
  return pattern;
}

// libjpeg decodes a JPEG that was cut short (a frame still being written, a partial copy)
// without failing: it fills the missing rows with grey, which the tracker would take for
// motion. So walk the marker structure, as libjpeg does, and require the end-of-image marker.
bool JpegIsComplete(const std::vector<uchar>& d) {
  size_t i = 2;  // after SOI
  while (true) {
    while (i < d.size() && d[i] != 0xFF) ++i;  // libjpeg also skips stray bytes here
    while (i < d.size() && d[i] == 0xFF) ++i;  // fill bytes
    if (i >= d.size()) return false;
    const uchar marker = d[i++];
    if (marker == 0xD9) return true;                                     // EOI
    if (marker == 0x01 || (marker >= 0xD0 && marker <= 0xD7)) continue;  // no length
    if (i + 2 > d.size()) return false;
    const size_t length = (size_t{d[i]} << 8) | d[i + 1];
    if (length < 2) return false;
    i += length;
    if (marker == 0xDA) {
      // Entropy-coded data runs to the next marker other than a stuffed 0xFF00 or a restart.
      while (i + 1 < d.size() &&
             !(d[i] == 0xFF && d[i + 1] != 0x00 && !(d[i + 1] >= 0xD0 && d[i + 1] <= 0xD7))) {
        ++i;
      }
      if (i + 1 >= d.size()) return false;
    }
  }
}

// Grey and colour 8-bit versions of a decoded image. The results are always new buffers:
// writing into the caller's Frame Mats would overwrite any shallow copy kept of an
// earlier frame (cv::Mat::create reuses a buffer of the same size and type).
bool ToGreyAndColor(const cv::Mat& image, cv::Mat* grey, cv::Mat* color, std::string* why) {
  cv::Mat eight;
  if (image.depth() == CV_8U) {
    eight = image;
  } else if (image.depth() == CV_16U) {
    image.convertTo(eight, CV_8U, 255.0 / 65535.0);
  } else {
    *why = "unsupported pixel type " + cv::typeToString(image.type()) + " (8 or 16 bits expected)";
    return false;
  }
  cv::Mat g, c;
  switch (eight.channels()) {
    case 1:
      g = eight;
      cv::cvtColor(eight, c, cv::COLOR_GRAY2BGR);
      break;
    case 3:
      c = eight;
      cv::cvtColor(eight, g, cv::COLOR_BGR2GRAY);
      break;
    case 4:
      cv::cvtColor(eight, c, cv::COLOR_BGRA2BGR);
      cv::cvtColor(eight, g, cv::COLOR_BGRA2GRAY);
      break;
    default:
      *why = "unsupported number of channels (" + std::to_string(eight.channels()) + ")";
      return false;
  }
  *grey = g;
  *color = c;
  return true;
}

bool DecodeImageFile(const std::string& path, cv::Mat* grey, cv::Mat* color, std::string* why) {
  // Reading the bytes ourselves tells a missing or empty file from an undecodable one,
  // and lets the JPEG check see them.
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) {
    *why = "cannot be opened";
    return false;
  }
  const std::streamoff size = in.tellg();
  if (size == 0) {
    *why = "empty file";
    return false;
  }
  std::vector<uchar> data(static_cast<size_t>(size));
  in.seekg(0);
  if (size < 0 || !in.read(reinterpret_cast<char*>(data.data()), size)) {
    *why = "cannot be read";
    return false;
  }
  // The decoder allocates the whole image from the header first: refuse a
  // size no camera makes before it does.
  if (const std::string large = CheckImageHeader(data.data(), data.size()); !large.empty()) {
    *why = large;
    return false;
  }
  cv::Mat image;
  try {
    image = cv::imdecode(data, cv::IMREAD_ANYDEPTH | cv::IMREAD_ANYCOLOR);
  } catch (const cv::Exception&) {
    image.release();
  }
  if (image.empty()) {
    *why = "cannot be decoded as an image (corrupt, truncated or not an image)";
    return false;
  }
  if (data.size() >= 3 && data[0] == 0xFF && data[1] == 0xD8 && data[2] == 0xFF &&
      !JpegIsComplete(data)) {
    *why = "truncated JPEG (no end-of-image marker)";
    return false;
  }
  return ToGreyAndColor(image, grey, color, why);
}

// Image files, from a folder or a pattern, one frame each.
class ImageListSource : public FrameSource {
 public:
  ImageListSource(std::vector<std::string> paths, double fps, std::string description,
                  double exposure = NAN)
      : paths_(std::move(paths)),
        fps_(fps),
        description_(std::move(description)),
        exposure_(exposure) {}

  FrameStatus Next(Frame* frame, std::string* error) override {
    if (next_ >= paths_.size()) return FrameStatus::kEnd;
    const std::string& path = paths_[next_];
    frame->index = static_cast<int>(next_++);
    frame->timestamp = frame->index / fps_;
    frame->name = fs::path(path).filename().string();
    std::string why;
    if (!DecodeImageFile(path, &frame->grey, &frame->color, &why)) {
      frame->grey.release();
      frame->color.release();
      if (error != nullptr) *error = path + ": " + why;
      return FrameStatus::kUnreadable;
    }
    return FrameStatus::kOk;
  }

  int FrameCount() const override { return static_cast<int>(paths_.size()); }
  double Fps() const override { return fps_; }
  std::string Description() const override { return description_; }
  double Exposure() const override { return exposure_; }

 private:
  std::vector<std::string> paths_;
  double fps_;
  std::string description_;
  double exposure_;
  size_t next_ = 0;
};

class VideoSource : public FrameSource {
 public:
  VideoSource(const std::string& path, double fallback_fps) : path_(path) {
    std::string why = "not a container and codec OpenCV's FFmpeg backend reads";
    try {
      capture_.open(path, cv::CAP_FFMPEG);
    } catch (const cv::Exception& e) {
      why = e.what();
      for (char& c : why) {
        if (c == '\n') c = ' ';
      }
    }
    if (!capture_.isOpened()) throw Error(path + ": cannot be opened as a video (" + why + ")");
    // The stream's size, from its header, before a frame is decoded.
    const std::string large = CheckImageSize(std::llround(capture_.get(cv::CAP_PROP_FRAME_WIDTH)),
                                             std::llround(capture_.get(cv::CAP_PROP_FRAME_HEIGHT)));
    if (!large.empty()) throw Error(path + ": its frames are " + large);
    const double fps = capture_.get(cv::CAP_PROP_FPS);
    fps_ = std::isfinite(fps) && fps > 0 ? fps : fallback_fps;
    // FFmpeg reports INT64_MIN when the container does not say.
    const double count = capture_.get(cv::CAP_PROP_FRAME_COUNT);
    frame_count_ = std::isfinite(count) && count > 0 && count < INT_MAX
                       ? static_cast<int>(std::lround(count))
                       : -1;
  }

  FrameStatus Next(Frame* frame, std::string* error) override {
    if (ended_) return FrameStatus::kEnd;
    cv::Mat raw;  // a new Mat each time, for the reason given at ToGreyAndColor
    bool ok = false;
    try {
      ok = capture_.read(raw);
    } catch (const cv::Exception&) {
      ok = false;
    }
    // OpenCV does not tell a decoding error from the end of the stream.
    if (!ok || raw.empty()) {
      ended_ = true;
      capture_.release();
      return FrameStatus::kEnd;
    }
    frame->index = next_++;
    frame->timestamp = frame->index / fps_;
    frame->name = "frame " + std::to_string(frame->index);
    std::string why;
    if (!ToGreyAndColor(raw, &frame->grey, &frame->color, &why)) {
      frame->grey.release();
      frame->color.release();
      if (error != nullptr) *error = path_ + ": " + frame->name + ": " + why;
      return FrameStatus::kUnreadable;
    }
    return FrameStatus::kOk;
  }

  int FrameCount() const override { return frame_count_; }
  double Fps() const override { return fps_; }
  std::string Description() const override {
    return "video " + path_ + " (" +
           (frame_count_ > 0 ? std::to_string(frame_count_) + " frames, " : std::string()) +
           FormatNumber(fps_) + " fps)";
  }

 private:
  std::string path_;
  cv::VideoCapture capture_;
  double fps_ = 0;
  int frame_count_ = -1;
  int next_ = 0;
  bool ended_ = false;
};

std::unique_ptr<FrameSource> OpenSequenceFolder(const std::string& dir, double fps) {
  const std::string meta_path = (fs::path(dir) / "sequence.yaml").string();
  std::error_code ec;
  double exposure = NAN;
  if (fs::exists(meta_path, ec)) {
    const cv::FileStorage storage = yaml::OpenForRead(meta_path);
    const yaml::Node root = yaml::Root(storage, meta_path);
    if (const yaml::Node node = root["fps"]; node.Exists()) {
      fps = node.Double();
      if (fps <= 0) node.Fail("expected a positive number");
    }
    if (const yaml::Node node = root["exposure"]; node.Exists()) {
      exposure = node.Double();
      if (!(exposure >= 0 && exposure <= 1))
        node.Fail("expected a fraction of the frame interval, in [0, 1]");
    }
  }
  std::vector<std::string> paths = ListImages((fs::path(dir) / "frames").string());
  const std::string description = "sequence folder " + dir + " (" + std::to_string(paths.size()) +
                                  " frames, " + FormatNumber(fps) + " fps)";
  return std::make_unique<ImageListSource>(std::move(paths), fps, description, exposure);
}

std::unique_ptr<FrameSource> OpenPattern(const std::string& text, double fps) {
  const std::optional<Pattern> pattern = ParsePattern(text);
  if (!pattern) {
    throw Error(text + ": not a frame pattern (one %d-style field expected, e.g. %06d)");
  }
  auto exists = [](const std::string& path) {
    std::error_code ec;
    return fs::is_regular_file(path, ec);
  };
  int first = 0;
  if (!exists(pattern->Format(0))) {
    if (!exists(pattern->Format(1))) {
      throw Error(text + ": no first frame (neither " + pattern->Format(0) + " nor " +
                  pattern->Format(1) + " exists)");
    }
    first = 1;
  }
  std::vector<std::string> paths;
  for (int i = first; i < INT_MAX && exists(pattern->Format(i)); ++i) {
    paths.push_back(pattern->Format(i));
  }
  const std::string description = "image pattern " + text + " (" + std::to_string(paths.size()) +
                                  " frames from " + std::to_string(first) + ")";
  return std::make_unique<ImageListSource>(std::move(paths), fps, description);
}

}  // namespace

double MonotonicNow() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

bool IsSequenceFolder(const std::string& source) {
  std::error_code ec;
  const fs::path dir(source);
  return fs::is_directory(dir, ec) && fs::is_directory(dir / "frames", ec) &&
         fs::is_regular_file(dir / "camera.yaml", ec);
}

std::unique_ptr<FrameSource> OpenFrameSource(const std::string& source, double fps) {
  if (source.empty()) throw Error("frame source: empty path");
  if (!(std::isfinite(fps) && fps > 0)) {
    throw Error(source + ": fps must be a positive number, not " + FormatNumber(fps));
  }
  std::error_code ec;
  const fs::file_status status = fs::status(source, ec);
  if (ec && ec != std::errc::no_such_file_or_directory) {
    throw Error(source + ": " + ec.message());
  }
  if (fs::is_directory(status)) {
    if (IsSequenceFolder(source)) return OpenSequenceFolder(source, fps);
    std::vector<std::string> paths = ListImages(source);
    const std::string description =
        "image folder " + source + " (" + std::to_string(paths.size()) + " frames)";
    return std::make_unique<ImageListSource>(std::move(paths), fps, description);
  }
  if (fs::is_regular_file(status)) return std::make_unique<VideoSource>(source, fps);
  if (fs::exists(status)) throw Error(source + ": neither a folder nor a regular file");
  // An existing name containing '%' was taken as it is above.
  if (source.find('%') != std::string::npos) return OpenPattern(source, fps);
  throw Error(source + ": no such file or folder");
}

}  // namespace mimic
