#include "core/yaml_io.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/markup_checks.h"
#include "core/text_format.h"
#include "core/write_file.h"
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
  // One line even when WHAT quotes a value with a line break in it.
  throw Error(OneLine(file + ": " + (field.empty() ? std::string("<top>") : field) + ": " + what));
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

namespace {

// The values per element that an !!opencv-matrix's `dt` declares ("d": 1,
// "3f": 3, "dd": 2); 0 when it is not such a format.
int ChannelsOf(const std::string& dt) {
  int channels = 0;
  size_t i = 0;
  while (i < dt.size()) {
    int count = 0;
    while (i < dt.size() && dt[i] >= '0' && dt[i] <= '9' && count <= 512) {
      count = count * 10 + (dt[i++] - '0');
    }
    if (i == dt.size() || std::string("ucwsifdh").find(dt[i++]) == std::string::npos) return 0;
    channels += count > 0 ? count : 1;
    if (channels > 512) return 0;  // CV_CN_MAX
  }
  return channels;
}

}  // namespace

cv::Mat Node::Matrix() const {
  if (!Exists()) Fail("missing");
  // OpenCV allocates rows x cols before it counts the data: a matrix of
  // 100000 x 100000 with one number would take 80 GB. Check the shape against
  // the data first, from the nodes, before anything is allocated.
  if (!node.isMap()) Fail("expected an !!opencv-matrix");
  const cv::FileNode rows = node["rows"], cols = node["cols"], dt = node["dt"], data = node["data"];
  if (!rows.isInt() || !cols.isInt()) Fail("expected an !!opencv-matrix (integer rows and cols)");
  if (!dt.isString()) Fail("expected an !!opencv-matrix (dt, the element type)");
  const int channels = ChannelsOf(static_cast<std::string>(dt));
  if (channels == 0)
    Fail("expected an !!opencv-matrix (dt '" + static_cast<std::string>(dt) + "')");
  if (!data.isSeq()) Fail("expected an !!opencv-matrix (data, a list)");
  const int64_t r = static_cast<int>(rows), c = static_cast<int>(cols);
  const int64_t n = static_cast<int64_t>(data.size());
  if (r <= 0 || c <= 0 || r > n || c > n || r * c * channels != n) {
    Fail("rows x cols x channels is " + std::to_string(r) + " x " + std::to_string(c) + " x " +
         std::to_string(channels) + " but data holds " + std::to_string(n) + " numbers");
  }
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

namespace {

// OpenCV 4.6's YAML parser loops forever on some layouts that mimic never
// writes, and recurses once per bracket. Its outer loop assumes that what
// follows a finished root collection is "---" or "...", steps over three
// characters and then spins on a '-' that does not start "---" (found by
// fuzzing: "%YAML:1.0\na: 1\n...\n-x", or a root indented past the first
// column followed by a line less indented). Refused here, before OpenCV sees
// the text: the root must be a block map in the first column (then it ends only
// at the end of the file), in one document (no "..." and no second "---",
// and "---" alone on its line), with brackets nested at most kMaxMarkupDepth
// deep, and no control characters but tabs. Throws naming PATH and the line.
void CheckYamlLayout(const std::string& path, const std::string& text) {
  std::istringstream in(text);
  std::string line;
  int number = 0;
  bool root = false, marker = false;
  int depth = 0;
  auto fail = [&](const std::string& what) {
    throw Error(path + ": line " + std::to_string(number) + ": " + what);
  };
  while (std::getline(in, line)) {
    ++number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    // A NUL ends OpenCV's line buffer early, and the rest of the line is
    // read as the next one: with a NUL in a comment it looped forever too.
    for (const char c : line) {
      if (static_cast<unsigned char>(c) < 0x20 && c != '\t') {
        char code[8];
        std::snprintf(code, sizeof code, "0x%02x", static_cast<unsigned char>(c));
        fail(std::string("a control character (") + code + ") in a text file");
      }
    }
    const size_t first = line.find_first_not_of(" \t");
    if (first == std::string::npos || line[first] == '#') continue;
    if (line[0] == '%' && !root) continue;  // a directive
    if (line.compare(0, 3, "---") == 0 || line.compare(0, 3, "...") == 0) {
      const bool start = line[0] == '-';
      const size_t rest = line.find_first_not_of(" \t", 3);
      if (!start) fail("'...' (the end of a document) is not supported");
      if (root || marker) fail("a second document ('---') is not supported");
      if (rest != std::string::npos && line[rest] != '#') {
        fail("'---' must be alone on its line");
      }
      marker = true;
      continue;
    }
    if (!root) {
      if (first != 0 || line[0] == '-' || line[0] == '[' || line[0] == '{') {
        fail("the top level must be a map of keys starting in column 1");
      }
      root = true;
    }
    char quote = 0;
    for (const char c : line) {
      if (quote) {
        if (c == quote) quote = 0;
      } else if (c == '"' || c == '\'') {
        quote = c;
      } else if (c == '#') {
        break;
      } else if (c == '[' || c == '{') {
        if (++depth > kMaxMarkupDepth) {
          fail("brackets nested deeper than " + std::to_string(kMaxMarkupDepth));
        }
      } else if ((c == ']' || c == '}') && depth > 0) {
        --depth;
      }
    }
  }
}

// OpenCV's XML parser recurses once per element, as deep as the file nests
// them (100,000 levels in 700 kB overflowed the stack); like YAML, no
// control characters but tabs and line ends (a NUL ends OpenCV's line buffer).
void CheckXmlLayout(const std::string& path, const std::string& text) {
  int number = 1;
  for (const char c : text) {
    if (c == '\n') ++number;
    if (static_cast<unsigned char>(c) < 0x20 && c != '\t' && c != '\n' && c != '\r') {
      char code[8];
      std::snprintf(code, sizeof code, "0x%02x", static_cast<unsigned char>(c));
      throw Error(path + ": line " + std::to_string(number) + ": a control character (" + code +
                  ") in a text file");
    }
  }
  const std::string why = CheckXmlNesting(text);
  if (!why.empty()) throw Error(path + ": " + why);
  // OpenCV's XML parser dereferences a null pointer when the text ends inside a
  // tag after an attribute's '=' ("<a x=" and spaces: a SEGV, found by
  // fuzz_model). Every '<' must find its '>' (outside quotes; comments skipped).
  number = 1;
  for (size_t i = 0; i < text.size(); ++i) {
    if (text[i] == '\n') ++number;
    if (text[i] != '<') continue;
    const int start = number;
    if (text.compare(i, 4, "<!--") == 0) {
      const size_t end = text.find("-->", i + 4);
      if (end == std::string::npos) {
        throw Error(path + ": line " + std::to_string(start) + ": a comment never closed");
      }
      number += static_cast<int>(std::count(text.begin() + i, text.begin() + end, '\n'));
      i = end + 2;
      continue;
    }
    char quote = 0;
    size_t k = i + 1;
    for (; k < text.size(); ++k) {
      const char c = text[k];
      if (c == '\n') ++number;
      if (quote != 0) {
        if (c == quote) quote = 0;
      } else if (c == '"' || c == '\'') {
        quote = c;
      } else if (c == '>') {
        break;
      }
    }
    if (k >= text.size()) {
      throw Error(path + ": line " + std::to_string(start) + ": a tag never closed by '>'");
    }
    i = k;
  }
}

// OpenCV's message for a parse error, as "line N: what" (from memory it has
// "(N): what" in `func`, the function's name in `err`), on one line.
std::string ParseErrorOf(const cv::Exception& e) {
  std::string what = e.func.empty() ? e.err : e.func;
  if (what.size() > 1 && what[0] == '(') {
    const size_t close = what.find("): ");
    if (close != std::string::npos && close > 1 &&
        what.find_first_not_of("0123456789", 1) == close) {
      what = "line " + what.substr(1, close - 1) + ": " + what.substr(close + 3);
    }
  }
  return OneLine(what.empty() ? "parse error" : what);
}

}  // namespace

cv::FileStorage OpenForRead(const std::string& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw Error(path + ": no such file");
  std::ifstream in(path, std::ios::binary);
  std::ostringstream bytes;
  bytes << in.rdbuf();
  if (!in) throw Error(path + ": cannot be read");
  std::string text = bytes.str();
  // The format as OpenCV tells it, from the first bytes after a UTF-8 BOM. The
  // text checked is the text OpenCV parses: it reads it from memory (from the
  // file, a name ending in .gz would be decompressed past the checks).
  if (text.compare(0, 3, "\xEF\xBB\xBF") == 0) text.erase(0, 3);
  std::string format;
  if (text.compare(0, 5, "%YAML") == 0) {
    format = "YAML";
    CheckYamlLayout(path, text);
  } else if (text.compare(0, 5, "<?xml") == 0) {
    format = "XML";
    CheckXmlLayout(path, text);
  } else if (text.compare(0, 1, "{") == 0) {
    // OpenCV's JSON parser recurses per bracket like the others, and mimic
    // never writes JSON nor documents reading it: not one more parser to guard.
    throw Error(path + ": JSON is not read (mimic reads OpenCV's YAML, %YAML:1.0, or XML)");
  } else {
    throw Error(path + ": " + (text.empty() ? "empty file" : "not an OpenCV YAML file") +
                " (its first line must be %YAML:1.0, or <?xml ...?> for XML)");
  }
  cv::FileStorage storage;
  try {
    storage.open(text, cv::FileStorage::READ | cv::FileStorage::MEMORY);
  } catch (const cv::Exception& e) {
    throw Error(path + ": not valid " + format + " (" + ParseErrorOf(e) + ")");
  } catch (const std::exception& e) {
    // OpenCV's parser lets the standard library's own escape (std::length_error
    // for a key that is empty, ": value").
    throw Error(path + ": not valid " + format + " (" + OneLine(e.what()) + ")");
  }
  if (!storage.isOpened()) throw Error(path + ": cannot be read as " + format);
  return storage;
}

Node Root(const cv::FileStorage& storage, const std::string& path) {
  return {storage.root(), path, ""};
}

Writer::Writer(const std::string& path) : path_(path), temp_path_(path + ".tmp") {
  // Into memory, then written by Close(): cv::FileStorage would not say that a
  // write failed (a full disk), and a file left half written would be renamed.
  if (!fs_.open(".yaml",
                cv::FileStorage::WRITE | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML)) {
    throw Error(path + ": cannot be written");
  }
}

Writer::~Writer() {
  if (!closed_) fs_.release();
}

void Writer::Close() {
  closed_ = true;
  const std::string text = fs_.releaseAndGetString();
  if (const std::string why = WriteWholeFile(temp_path_, text.data(), text.size()); !why.empty()) {
    throw Error(path_ + ": cannot be written (" + why + ")");
  }
  std::error_code ec;
  fs::rename(temp_path_, path_, ec);
  if (ec) {
    std::remove(temp_path_.c_str());
    throw Error(path_ + ": cannot be written (" + ec.message() + ")");
  }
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
