// What the tracker writes: CSV files that grow a row (or a row per joint or
// link) as each frame finishes, written at once so an interrupted run leaves
// complete, readable files; and an overlay of the model on the frames. A
// write that fails (a full disk, a file-size limit: EFBIG with SIGXFSZ
// ignored) takes the files back to the end of the last frame they all hold
// and throws mimic::Error naming the file, so they stay complete then too.
//
// Columns: data/csv_columns.txt, the one definition (README "mimic-track").
#pragma once

#include <fstream>
#include <map>
#include <memory>
#include <opencv2/core.hpp>
#include <ostream>
#include <string>
#include <utility>
#include <vector>

#include "mimic/core/camera.h"
#include "mimic/model/model.h"
#include "mimic/model/render.h"
#include "mimic/tracking/joint_uncertainty.h"
#include "mimic/tracking/tracker.h"

namespace mimic {

// The header rows, from data/csv_columns.txt (mimic/csv_columns.h).
extern const char* const kJointsHeader;
extern const char* const kMotionHeader;
extern const char* const kPosesHeader;
extern const char* const kStatsHeader;
// joints.csv as mimic-synth writes the ground truth: kJointsHeader's columns
// through v (WriteJointRow's), without the tracker's uncertainty columns.
const std::string& GroundTruthJointsHeader();

// The rows of one frame of joints.csv, poses.csv and motion.csv, as the
// tracker writes them (TrackWriter) and mimic-synth its ground truth, so that
// the two compare number for number (FormatCsvNumber).
//
// A joint's ground-truth row (GroundTruthJointsHeader): its camera
// coordinates and PIXEL.
void WriteJointRow(std::ostream& out, int frame, const std::string& joint,
                   const Eigen::Vector3d& position_in_cam, const Eigen::Vector2d& pixel);
// The tracker's row per joint (kJointsHeader): WriteJointRow's columns, the
// pixel NaN for a joint not in front of the camera, then the joint's
// uncertainty: sigma_x, sigma_y, sigma_z (m) and sigma_px (px). UNCERTAINTY is
// parallel to JOINTS, or empty: all four NaN (not known).
void WriteJointRows(std::ostream& out, int frame, const std::vector<JointPosition>& joints,
                    const std::vector<JointUncertainty>& uncertainty, const Camera& camera);
// A row per link: cam_from_link's translation and rotation vector.
void WritePoseRows(std::ostream& out, int frame, const Model& model, const ModelPose& pose);
// A row per link: translation, then rotation vector (one LinkMotion per link).
void WriteMotionRows(std::ostream& out, int frame, const Model& model,
                     const std::vector<LinkMotion>& motion);

// A CSV file written a frame at a time, unbuffered: a frame's rows go to the
// file in one write() and count once Commit() says every file has them.
class CsvFile {
 public:
  // Creates (truncates) PATH and writes HEADER and a newline. Throws
  // mimic::Error naming the file when it cannot be written.
  CsvFile(const std::string& path, const char* header);
  ~CsvFile();
  CsvFile(const CsvFile&) = delete;
  CsvFile& operator=(const CsvFile&) = delete;

  // Appends TEXT; false, with the system's reason in *WHY, when not all of
  // it reached the file.
  bool Append(const std::string& text, std::string* why);
  void Commit();    // what the file holds now is a complete frame
  void Rollback();  // back to the last Commit() (or the header)
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  int fd_ = -1;
  long long size_ = 0, committed_ = 0;
};

class TrackWriter {
 public:
  // Creates `dir` if needed and starts the four files. Throws mimic::Error
  // naming the file that cannot be written.
  TrackWriter(const std::string& dir, const Model& model, const Camera& camera);
  // Appends the frame's rows to every file. When one cannot be written, every
  // file is taken back to the previous frame and mimic::Error says, in one
  // line, which file, why, and the last frame the files hold.
  void Write(const FrameEstimate& estimate);

 private:
  const Model& model_;
  Camera camera_;
  CsvFile joints_, motion_, poses_, stats_;
  int last_frame_ = -1;  // the last frame every file holds
};

// robot_joints.csv: frame,joint,angle (radians), a row per robot joint and
// frame, written per frame like the others (and taken back to its last
// complete frame, with an error naming it, when a write fails).
class RobotJointsWriter {
 public:
  explicit RobotJointsWriter(const std::string& dir);
  void Write(int frame, const std::map<std::string, double>& posture);

 private:
  CsvFile out_;
  int last_frame_ = -1;
};

// Reads a robot_joints.csv as RobotJointsWriter writes it: (frame, joint ->
// angle) in file order, one entry per frame. Throws mimic::Error naming the
// file and the line when the header is not data/csv_columns.txt's or a row
// is malformed.
std::vector<std::pair<int, std::map<std::string, double>>> ReadRobotJoints(const std::string& path);

// Draws the model at a pose over a frame: each link's outline in its own
// colour, the bones between joints, the joints, and the frame's status.
cv::Mat DrawOverlay(const cv::Mat& frame, const Model& model, const Camera& camera,
                    const ModelPose& pose, const std::string& caption);

// Writes IMAGE to PATH, encoded as its extension says (cv::imencode with
// PARAMS; PNG without one), with write() calls whose failure is reported:
// throws mimic::Error "PATH: cannot be written (File too large)" (EFBIG past a
// file-size limit with SIGXFSZ ignored, ENOSPC on a full disk) and removes
// the partial file.
void WriteImageFile(const std::string& path, const cv::Mat& image,
                    const std::vector<int>& params = {});

// Writes overlay frames to a video file (by its extension, through OpenCV's
// FFmpeg backend: .avi, .mp4, .mkv) or, for a path ending in '/' or without
// an extension, to an image folder of PNGs.
//
// A full disk: a PNG that cannot be written throws from Write() (the file
// named, the partial one removed, and how many frames the folder holds).
// cv::VideoWriter reports no failed write, so the video is checked when it
// ends: Close() counts the whole frames the file holds (demuxing, not
// decoding: milliseconds) and throws when they are fewer than were written,
// naming the file and both counts.
class OverlayWriter {
 public:
  OverlayWriter(const std::string& path, cv::Size size, double fps);
  ~OverlayWriter();  // ends a video without checking it
  void Write(const cv::Mat& image);
  void Close();
  // Close() without throwing: "" or its message. Once: later calls return "".
  std::string Finish();
  int frames_written() const { return count_; }

 private:
  struct Video;
  std::string path_;
  std::string folder_;
  std::unique_ptr<Video> video_;
  int count_ = 0;
  bool closed_ = false;
};

}  // namespace mimic
