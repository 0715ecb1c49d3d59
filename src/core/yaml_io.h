// cv::FileStorage with errors that name the file and the field. Internal to
// the library: every loader reads through these, so every message has the
// same shape, "FILE: FIELD: what is wrong".
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace mimic::yaml {

// A node and where it came from, for messages.
struct Node {
  cv::FileNode node;
  std::string file;
  std::string field;  // dotted path, e.g. "links[1].mesh.radius_distal"

  bool Exists() const { return !node.empty() && !node.isNone(); }
  Node operator[](const std::string& key) const;
  Node operator[](int index) const;
  int Size() const;                       // elements of a sequence; throws if it is not one
  std::vector<std::string> Keys() const;  // keys of a map; throws if it is not one

  [[noreturn]] void Fail(const std::string& what) const;

  double Double() const;  // required, finite
  double Double(double fallback) const;
  int Int() const;
  int Int(int fallback) const;
  std::string String() const;
  std::string String(const std::string& fallback) const;
  Eigen::Vector3d Vector3() const;  // [x, y, z], finite
  Eigen::Vector3d Vector3(const Eigen::Vector3d& fallback) const;
  cv::Mat Matrix() const;  // !!opencv-matrix, as CV_64F
};

// Opens a file for reading: OpenCV's YAML (%YAML:1.0 first) or XML (<?xml),
// parsed from memory after the checks that keep OpenCV's parsers from looping
// forever or recursing without bound (a layout mimic never writes, brackets or
// elements nested more than kMaxMarkupDepth deep, control characters). Throws
// mimic::Error naming the file (and the line) when it is missing, is another
// format (JSON too) or is not valid. The storage must outlive its nodes.
cv::FileStorage OpenForRead(const std::string& path);
Node Root(const cv::FileStorage& storage, const std::string& path);

// Writes into memory; Close() writes the text to `path + ".tmp"` and renames
// it, so that neither a crash nor a full disk leaves a half-written file under
// the final name. Close() throws mimic::Error naming the file and the reason
// (File too large, No space left on device) when the text cannot be written.
class Writer {
 public:
  explicit Writer(const std::string& path);
  ~Writer();
  cv::FileStorage& fs() { return fs_; }
  void Close();

 private:
  std::string path_;
  std::string temp_path_;
  cv::FileStorage fs_;
  bool closed_ = false;
};

// Directory of a file path, and a path resolved against a directory
// (absolute paths are kept).
std::string DirectoryOf(const std::string& path);
std::string ResolvePath(const std::string& base_dir, const std::string& path);

}  // namespace mimic::yaml
