#include "core/yaml_io.h"

#include <cmath>
#include <cstdio>
#include <filesystem>

#include "mimic/core/error.h"

namespace mimic::yaml {
namespace fs = std::filesystem;

Node Node::operator[](const std::string& key) const {
  if (Exists() && !node.isMap()) Fail("expected a map");
  return {Exists() ? node[key] : cv::FileNode(), file, field.empty() ? key : field + "." + key};
}

Node Node::operator[](int index) const {
  return {node[index], file, field + "[" + std::to_string(index) + "]"};
}

int Node::Size() const {
  if (!Exists()) Fail("missing");
  if (!node.isSeq()) Fail("expected a list");
  return static_cast<int>(node.size());
}

std::vector<std::string> Node::Keys() const {
  if (!Exists()) return {};
  if (!node.isMap()) Fail("expected a map");
  return node.keys();
}

void Node::Fail(const std::string& what) const {
  throw Error(file + ": " + (field.empty() ? std::string("<top>") : field) + ": " + what);
}

double Node::Double() const {
  if (!Exists()) Fail("missing");
  if (!node.isReal() && !node.isInt()) Fail("expected a number");
  const double value = static_cast<double>(node);
  if (!std::isfinite(value)) Fail("not a finite number");
  return value;
}

double Node::Double(double fallback) const { return Exists() ? Double() : fallback; }

int Node::Int() const {
  if (!Exists()) Fail("missing");
  if (node.isInt()) return static_cast<int>(node);
  if (node.isReal()) {
    const double value = static_cast<double>(node);
    if (std::isfinite(value) && value == std::floor(value) && std::fabs(value) < 2e9) {
      return static_cast<int>(value);
    }
  }
  Fail("expected an integer");
}

int Node::Int(int fallback) const { return Exists() ? Int() : fallback; }

std::string Node::String() const {
  if (!Exists()) Fail("missing");
  if (!node.isString()) Fail("expected a string");
  return static_cast<std::string>(node);
}

std::string Node::String(const std::string& fallback) const {
  return Exists() ? String() : fallback;
}

Eigen::Vector3d Node::Vector3() const {
  if (!Exists()) Fail("missing");
  if (!node.isSeq() || node.size() != 3) Fail("expected a list of 3 numbers");
  Eigen::Vector3d v;
  for (int i = 0; i < 3; ++i) v[i] = (*this)[i].Double();
  return v;
}

Eigen::Vector3d Node::Vector3(const Eigen::Vector3d& fallback) const {
  return Exists() ? Vector3() : fallback;
}

cv::Mat Node::Matrix() const {
  if (!Exists()) Fail("missing");
  cv::Mat m;
  try {
    node >> m;
  } catch (const cv::Exception&) {
    Fail("expected an !!opencv-matrix");
  }
  if (m.empty()) Fail("expected a non-empty !!opencv-matrix");
  m.convertTo(m, CV_64F);
  if (!cv::checkRange(m)) Fail("not all finite");
  return m;
}

cv::FileStorage OpenForRead(const std::string& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw Error(path + ": no such file");
  cv::FileStorage storage;
  try {
    storage.open(path, cv::FileStorage::READ | cv::FileStorage::FORMAT_YAML);
  } catch (const cv::Exception& e) {
    // OpenCV 4.6 puts the parser's text ("file(20): Incorrect indentation")
    // in `func` and the function's name in `err`; keep both, on one line.
    std::string what = e.func.empty() ? e.err : e.func + " in " + e.err;
    if (what.empty()) what = "parse error";
    for (char& c : what) {
      if (c == '\n') c = ' ';
    }
    throw Error(path + ": not valid YAML (" + what + ")");
  }
  if (!storage.isOpened()) throw Error(path + ": cannot be read as YAML");
  return storage;
}

Node Root(const cv::FileStorage& storage, const std::string& path) {
  return {storage.root(), path, ""};
}

Writer::Writer(const std::string& path) : path_(path), temp_path_(path + ".tmp") {
  if (!fs_.open(temp_path_, cv::FileStorage::WRITE | cv::FileStorage::FORMAT_YAML)) {
    throw Error(path + ": cannot be written");
  }
}

Writer::~Writer() {
  if (!closed_) {
    fs_.release();
    std::remove(temp_path_.c_str());
  }
}

void Writer::Close() {
  fs_.release();
  closed_ = true;
  std::error_code ec;
  fs::rename(temp_path_, path_, ec);
  if (ec) throw Error(path_ + ": cannot be written (" + ec.message() + ")");
}

std::string DirectoryOf(const std::string& path) {
  const fs::path parent = fs::path(path).parent_path();
  return parent.empty() ? std::string(".") : parent.string();
}

std::string ResolvePath(const std::string& base_dir, const std::string& path) {
  const fs::path p(path);
  if (p.is_absolute()) return p.lexically_normal().string();
  return (fs::path(base_dir) / p).lexically_normal().string();
}

}  // namespace mimic::yaml
