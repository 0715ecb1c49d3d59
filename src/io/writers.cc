#include "mimic/io/writers.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <sstream>

#include "core/text_format.h"
#include "core/write_file.h"
#include "mimic/core/check.h"
#include "mimic/core/error.h"
#include "mimic/csv_columns.h"

namespace mimic {
namespace fs = std::filesystem;

const char* const kJointsHeader = CsvColumns("joints.csv");
const char* const kMotionHeader = CsvColumns("motion.csv");
const char* const kPosesHeader = CsvColumns("poses.csv");
const char* const kStatsHeader = CsvColumns("stats.csv");
static_assert(CsvColumns("joints.csv") && CsvColumns("motion.csv") && CsvColumns("poses.csv") &&
                  CsvColumns("stats.csv") && CsvColumns("robot_joints.csv"),
              "data/csv_columns.txt lacks a file the tracker writes");

const std::string& GroundTruthJointsHeader() {
  static const std::string header = [] {
    const std::string all = std::string(kJointsHeader) + ",";
    const size_t v = all.find(",u,v,");
    MIMIC_CHECK(v != std::string::npos);
    return all.substr(0, v + 4);
  }();
  return header;
}

namespace {

// The message of a write that failed: the file, why, and where the output now ends.
Error WriteFailed(const std::string& path, const std::string& why, int last_frame) {
  return Error(path + ": cannot be written (" + why + "); " +
               (last_frame < 0 ? std::string("the output holds no frame")
                               : "the output ends at frame " + std::to_string(last_frame)));
}

// DIR, created if needed; its name, so that a constructor can make it before its files.
const std::string& CreateFolder(const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (!fs::is_directory(dir, ec)) throw Error(dir + ": cannot create the output folder");
  return dir;
}

// A message as one CSV field: no commas, quotes or newlines to escape.
std::string CsvField(std::string text) {
  for (char& c : text) {
    if (c == ',' || c == '"' || c == '\n' || c == '\r') c = ';';
  }
  return text;
}

// frame,joint,x,y,z,u,v without the line's end.
void WriteJointFields(std::ostream& out, int frame, const std::string& joint,
                      const Eigen::Vector3d& position_in_cam, const Eigen::Vector2d& pixel) {
  const Eigen::Vector3d& p = position_in_cam;
  out << frame << ',' << joint << ',' << FormatCsvNumber(p.x()) << ',' << FormatCsvNumber(p.y())
      << ',' << FormatCsvNumber(p.z()) << ',' << FormatCsvNumber(pixel.x()) << ','
      << FormatCsvNumber(pixel.y());
}

}  // namespace

void WriteJointRow(std::ostream& out, int frame, const std::string& joint,
                   const Eigen::Vector3d& position_in_cam, const Eigen::Vector2d& pixel) {
  WriteJointFields(out, frame, joint, position_in_cam, pixel);
  out << '\n';
}

void WriteJointRows(std::ostream& out, int frame, const std::vector<JointPosition>& joints,
                    const std::vector<JointUncertainty>& uncertainty, const Camera& camera) {
  MIMIC_CHECK(uncertainty.empty() || uncertainty.size() == joints.size());
  for (size_t i = 0; i < joints.size(); ++i) {
    const Eigen::Vector3d& p = joints[i].position_in_cam;
    WriteJointFields(out, frame, joints[i].name, p,
                     p.z() > 0 ? camera.Project(p) : Eigen::Vector2d(NAN, NAN));
    const JointUncertainty u = uncertainty.empty() ? JointUncertainty{} : uncertainty[i];
    out << ',' << FormatCsvNumber(u.sigma.x()) << ',' << FormatCsvNumber(u.sigma.y()) << ','
        << FormatCsvNumber(u.sigma.z()) << ',' << FormatCsvNumber(u.sigma_px) << '\n';
  }
}

void WritePoseRows(std::ostream& out, int frame, const Model& model, const ModelPose& pose) {
  for (size_t l = 0; l < model.links.size(); ++l) {
    const Rigid3d& t = pose.cam_from_link[l];
    const Eigen::Vector3d r = t.RotationVector();
    out << frame << ',' << model.links[l].name << ',' << FormatCsvNumber(t.translation.x()) << ','
        << FormatCsvNumber(t.translation.y()) << ',' << FormatCsvNumber(t.translation.z()) << ','
        << FormatCsvNumber(r.x()) << ',' << FormatCsvNumber(r.y()) << ',' << FormatCsvNumber(r.z())
        << '\n';
  }
}

void WriteMotionRows(std::ostream& out, int frame, const Model& model,
                     const std::vector<LinkMotion>& motion) {
  for (size_t l = 0; l < model.links.size(); ++l) {
    const LinkMotion& m = motion[l];
    out << frame << ',' << model.links[l].name << ',' << FormatCsvNumber(m.translation.x()) << ','
        << FormatCsvNumber(m.translation.y()) << ',' << FormatCsvNumber(m.translation.z()) << ','
        << FormatCsvNumber(m.rotation.x()) << ',' << FormatCsvNumber(m.rotation.y()) << ','
        << FormatCsvNumber(m.rotation.z()) << '\n';
  }
}

CsvFile::CsvFile(const std::string& path, const char* header) : path_(path) {
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
  if (fd_ < 0) throw Error(path + ": cannot be written (" + std::strerror(errno) + ")");
  std::string why;
  if (!Append(std::string(header) + "\n", &why)) {
    Rollback();
    throw Error(path + ": cannot be written (" + why + ")");
  }
  Commit();
}

CsvFile::~CsvFile() {
  if (fd_ >= 0) ::close(fd_);
}

bool CsvFile::Append(const std::string& text, std::string* why) {
  size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd_, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      // A short write is retried: the retry says why the rest cannot follow
      // (EFBIG past a file-size limit, ENOSPC on a full disk).
      *why = n < 0 ? std::strerror(errno) : "nothing written";
      return false;
    }
    done += static_cast<size_t>(n);
    size_ += n;
  }
  return true;
}

void CsvFile::Commit() { committed_ = size_; }

void CsvFile::Rollback() {
  // Shrinking a file is allowed past any size limit and needs no space.
  if (size_ != committed_ && ::ftruncate(fd_, static_cast<off_t>(committed_)) == 0) {
    size_ = committed_;
  }
  ::lseek(fd_, static_cast<off_t>(size_), SEEK_SET);
}

TrackWriter::TrackWriter(const std::string& dir, const Model& model, const Camera& camera)
    : model_(model),
      camera_(camera),
      joints_(CreateFolder(dir) + "/joints.csv", kJointsHeader),
      motion_(dir + "/motion.csv", kMotionHeader),
      poses_(dir + "/poses.csv", kPosesHeader),
      stats_(dir + "/stats.csv", kStatsHeader) {}

void TrackWriter::Write(const FrameEstimate& e) {
  const int k = e.frame;
  std::ostringstream joints, motion, poses, stats;
  WriteJointRows(joints, k, e.joints, e.joint_uncertainty, camera_);
  WriteMotionRows(motion, k, model_, e.motion);
  WritePoseRows(poses, k, model_, e.pose);
  char timing[160];
  std::snprintf(timing, sizeof timing, "%.3f,%.3f,%.3f,%.3f,%d,%d,%.4f", e.ms_total, e.ms_pyramid,
                e.ms_visibility, e.ms_solve, e.iterations, e.points, e.residual_rms);
  char capture[96];
  std::snprintf(capture, sizeof capture, "%.6f,%.3f,%d", e.capture_time, e.latency_ms,
                e.dropped_before);
  stats << k << ',' << TrackStatusName(e.status) << ',' << FormatCsvNumber(e.timestamp) << ','
        << timing << ',' << capture << ',' << CsvField(e.message) << '\n';
  // Every frame complete on disk before the next one starts, in every file or in none.
  CsvFile* files[] = {&joints_, &motion_, &poses_, &stats_};
  const std::string texts[] = {joints.str(), motion.str(), poses.str(), stats.str()};
  for (int i = 0; i < 4; ++i) {
    std::string why;
    if (files[i]->Append(texts[i], &why)) continue;
    for (CsvFile* file : files) file->Rollback();
    throw WriteFailed(files[i]->path(), why, last_frame_);
  }
  for (CsvFile* file : files) file->Commit();
  last_frame_ = k;
}

RobotJointsWriter::RobotJointsWriter(const std::string& dir)
    : out_(dir + "/robot_joints.csv", CsvColumns("robot_joints.csv")) {}

void RobotJointsWriter::Write(int frame, const std::map<std::string, double>& posture) {
  std::ostringstream rows;
  for (const auto& [joint, angle] : posture)
    rows << frame << ',' << joint << ',' << FormatCsvNumber(angle) << '\n';
  std::string why;
  if (!out_.Append(rows.str(), &why)) {
    out_.Rollback();
    throw WriteFailed(out_.path(), why, last_frame_);
  }
  out_.Commit();
  last_frame_ = frame;
}

std::vector<std::pair<int, std::map<std::string, double>>> ReadRobotJoints(
    const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error(path + ": cannot be read");
  const std::string header = CsvColumns("robot_joints.csv");
  std::string line;
  std::getline(in, line);
  if (line.rfind(header, 0) != 0) throw Error(path + ": line 1: expected the header " + header);
  std::vector<std::pair<int, std::map<std::string, double>>> postures;
  int number = 1;
  while (std::getline(in, line)) {
    ++number;
    if (line.empty()) continue;
    std::stringstream fields(line);
    std::string frame, joint, angle;
    std::getline(fields, frame, ',');
    std::getline(fields, joint, ',');
    std::getline(fields, angle, ',');
    char* end = nullptr;
    const long k = std::strtol(frame.c_str(), &end, 10);
    const double a = std::strtod(angle.c_str(), nullptr);
    if (frame.empty() || *end != '\0' || joint.empty() || !std::isfinite(a)) {
      throw Error(path + ": line " + std::to_string(number) + ": malformed row");
    }
    if (postures.empty() || postures.back().first != k)
      postures.push_back({static_cast<int>(k), {}});
    postures.back().second[joint] = a;
  }
  return postures;
}

cv::Mat DrawOverlay(const cv::Mat& frame, const Model& model, const Camera& camera,
                    const ModelPose& pose, const std::string& caption) {
  cv::Mat out;
  if (frame.channels() == 1) {
    cv::cvtColor(frame, out, cv::COLOR_GRAY2BGR);
  } else {
    out = frame.clone();
  }
  static const cv::Vec3b kColors[] = {{0, 255, 255}, {255, 0, 255}, {255, 255, 0},
                                      {0, 128, 255}, {0, 255, 0},   {255, 128, 0}};
  cv::Mat depth, link_id;
  Renderer(camera, kVisibilityRendering).RenderDepth(model, pose, &depth, &link_id);
  for (int y = 1; y + 1 < out.rows; ++y) {
    for (int x = 1; x + 1 < out.cols; ++x) {
      const int l = link_id.at<int>(y, x);
      if (l < 0) continue;
      if (link_id.at<int>(y - 1, x) != l || link_id.at<int>(y + 1, x) != l ||
          link_id.at<int>(y, x - 1) != l || link_id.at<int>(y, x + 1) != l) {
        out.at<cv::Vec3b>(y, x) = kColors[l % 6];
      }
    }
  }
  const std::vector<JointPosition> joints = JointPositions(model, pose);
  auto pixel = [&](const Eigen::Vector3d& p) {
    const Eigen::Vector2d uv = camera.Project(p);
    return cv::Point(int(std::lround(uv.x())), int(std::lround(uv.y())));
  };
  for (size_t l = 0; l < model.links.size(); ++l) {
    const Rigid3d& t = pose.cam_from_link[l];
    const Eigen::Vector3d a = t.translation;
    const Eigen::Vector3d b = t * Eigen::Vector3d(0, 0, model.links[l].length);
    if (a.z() > 0 && b.z() > 0)
      cv::line(out, pixel(a), pixel(b), cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  }
  for (const JointPosition& j : joints) {
    if (j.position_in_cam.z() > 0)
      cv::circle(out, pixel(j.position_in_cam), 3, cv::Scalar(0, 0, 255), -1, cv::LINE_AA);
  }
  if (!caption.empty()) {
    cv::putText(out, caption, {8, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 3,
                cv::LINE_AA);
    cv::putText(out, caption, {8, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(255, 255, 255), 1,
                cv::LINE_AA);
  }
  return out;
}

void WriteImageFile(const std::string& path, const cv::Mat& image, const std::vector<int>& params) {
  std::vector<uchar> bytes;
  const std::string extension = fs::path(path).extension().string();
  bool encoded = false;
  try {
    encoded = cv::imencode(extension.empty() ? ".png" : extension, image, bytes, params);
  } catch (const cv::Exception& e) {
    throw Error(path + ": cannot be encoded (" + OneLine(e.err) + ")");
  }
  if (!encoded) throw Error(path + ": cannot be encoded");
  if (const std::string why = WriteWholeFile(path, bytes.data(), bytes.size()); !why.empty()) {
    throw Error(path + ": cannot be written (" + why + ")");
  }
}

namespace {

// FFmpeg's own messages ("moov atom not found") while a cut-off video is read
// back, which would make the one-line error several: OpenCV sets FFmpeg's log
// level from OPENCV_FFMPEG_LOGLEVEL at every open (AV_LOG_ERROR without it),
// so the variable is set to AV_LOG_QUIET for the check, and restored after.
class QuietFfmpeg {
 public:
  QuietFfmpeg() {
    const char* old = std::getenv(kVariable);
    had_ = old != nullptr;
    if (had_) old_ = old;
    setenv(kVariable, "-8", 1);
  }
  ~QuietFfmpeg() {
    if (had_) {
      setenv(kVariable, old_.c_str(), 1);
    } else {
      unsetenv(kVariable);
    }
  }
  QuietFfmpeg(const QuietFfmpeg&) = delete;
  QuietFfmpeg& operator=(const QuietFfmpeg&) = delete;

 private:
  static constexpr const char* kVariable = "OPENCV_FFMPEG_LOGLEVEL";
  bool had_ = false;
  std::string old_;
};

// The whole frames in the video at PATH, counted without decoding them: the
// demuxer's packets (OpenCV's raw mode), an MJPEG one only when it ends with
// JPEG's end-of-image marker (a packet the disk cut short does not). A file
// FFmpeg cannot open (an MP4 whose index, written last, is missing) holds none.
int WholeFramesIn(const std::string& path, bool mjpeg) {
  const QuietFfmpeg quiet;
  cv::VideoCapture video;
  int frames = 0;
  try {
    if (!video.open(path, cv::CAP_FFMPEG)) return 0;
    video.set(cv::CAP_PROP_FORMAT, -1);  // packets, not decoded frames
    cv::Mat packet;
    while (video.grab()) {
      if (mjpeg) {
        if (!video.retrieve(packet) || packet.total() < 2) break;
        const uchar* end = packet.ptr<uchar>() + packet.total() * packet.elemSize();
        if (end[-2] != 0xFF || end[-1] != 0xD9) break;
      }
      ++frames;
    }
  } catch (const cv::Exception&) {
    // what was counted stands
  }
  return frames;
}

}  // namespace

struct OverlayWriter::Video {
  cv::VideoWriter writer;
  bool mjpeg = true;
};

OverlayWriter::OverlayWriter(const std::string& path, cv::Size size, double fps) : path_(path) {
  const fs::path p(path);
  std::error_code ec;
  if (path.back() == '/' || !p.has_extension() || fs::is_directory(p, ec)) {
    folder_ = path;
    fs::create_directories(folder_, ec);
    if (!fs::is_directory(folder_, ec)) throw Error(path + ": cannot create the overlay folder");
    return;
  }
  std::string ext = p.extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(c));
  video_ = std::make_unique<Video>();
  video_->mjpeg = ext != ".mp4";
  const int fourcc = video_->mjpeg ? cv::VideoWriter::fourcc('M', 'J', 'P', 'G')
                                   : cv::VideoWriter::fourcc('m', 'p', '4', 'v');
  if (!video_->writer.open(path, cv::CAP_FFMPEG, fourcc, fps > 0 ? fps : 30, size, true)) {
    throw Error(path + ": cannot be written as a video (try .avi, or a folder ending in /)");
  }
}

OverlayWriter::~OverlayWriter() {
  if (video_ && !closed_) video_->writer.release();
}

void OverlayWriter::Write(const cv::Mat& image) {
  if (video_) {
    video_->writer.write(image);
  } else {
    char name[32];
    std::snprintf(name, sizeof name, folder_.back() == '/' ? "%06d.png" : "/%06d.png", count_);
    try {
      WriteImageFile(folder_ + name, image);
    } catch (const Error& e) {
      throw Error(std::string(e.what()) + "; the folder holds its first " + std::to_string(count_) +
                  " frames");
    }
  }
  ++count_;
}

std::string OverlayWriter::Finish() {
  if (!video_ || closed_) return "";
  closed_ = true;
  video_->writer.release();
  // cv::VideoWriter says nothing of a write that failed: count what the file holds.
  const int held = WholeFramesIn(path_, video_->mjpeg);
  if (held >= count_) return "";
  return path_ + ": cannot be written in full: it holds " + std::to_string(held) + " of the " +
         std::to_string(count_) + " frames written (the disk is full, or a write failed)";
}

void OverlayWriter::Close() {
  const std::string why = Finish();
  if (!why.empty()) throw Error(why);
}

}  // namespace mimic
