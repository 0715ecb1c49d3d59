#include "mimic/core/data_files.h"

#include <unistd.h>

#include <array>
#include <cstdlib>
#include <filesystem>
#include <system_error>

namespace mimic {
namespace {

namespace fs = std::filesystem;

bool IsFolder(const fs::path& path) {
  std::error_code error;
  return fs::is_directory(path, error);
}

bool IsFile(const fs::path& path) {
  std::error_code error;
  return fs::is_regular_file(path, error);
}

// The running executable's folder, from /proc (Linux); empty when unknown.
fs::path ExecutableFolder() {
  std::array<char, 4096> buffer{};
  const ssize_t length = readlink("/proc/self/exe", buffer.data(), buffer.size() - 1);
  if (length <= 0) return {};
  return fs::path(std::string(buffer.data(), static_cast<size_t>(length))).parent_path();
}

}  // namespace

std::string DataDirectory() {
  if (const char* env = std::getenv("MIMIC_DATA_DIR"); env != nullptr && IsFolder(env)) {
    return fs::path(env).lexically_normal().string();
  }
  // MIMIC_DATA_RELATIVE_TO_BIN, MIMIC_INSTALL_DATA_DIR, MIMIC_SOURCE_DATA_DIR: set by CMake.
  const fs::path bin = ExecutableFolder();
  const fs::path candidates[] = {
      bin.empty() ? fs::path() : bin / MIMIC_DATA_RELATIVE_TO_BIN,
      fs::path(MIMIC_SOURCE_DATA_DIR),
      fs::path(MIMIC_INSTALL_DATA_DIR),
  };
  for (const fs::path& candidate : candidates) {
    // scenarios/ tells mimic's data from an unrelated share/mimic.
    if (!candidate.empty() && IsFolder(candidate / "scenarios")) {
      return candidate.lexically_normal().string();
    }
  }
  return "";
}

std::string ResolveDataFile(DataKind kind, const std::string& name_or_path) {
  if (name_or_path.empty() || fs::exists(name_or_path)) return name_or_path;
  const std::string data = DataDirectory();
  if (data.empty() || name_or_path.find('/') != std::string::npos) return name_or_path;
  fs::path file;
  switch (kind) {
    case DataKind::kRobot:
      // A robot is a folder with its URDF and meshes, or one URDF file.
      file = fs::path(data) / "robots" / name_or_path / (name_or_path + ".urdf.xml");
      if (!IsFile(file)) file = fs::path(data) / "robots" / (name_or_path + ".urdf");
      break;
    case DataKind::kModel: file = fs::path(data) / "models" / (name_or_path + ".yaml"); break;
    case DataKind::kCamera: file = fs::path(data) / "cameras" / (name_or_path + ".yaml"); break;
    case DataKind::kScenario: file = fs::path(data) / "scenarios" / (name_or_path + ".yaml"); break;
  }
  return IsFile(file) ? file.string() : name_or_path;
}

std::string VersionLine() {
  const std::string data = DataDirectory();
  return std::string("mimic ") + MIMIC_VERSION + " (data: " + (data.empty() ? "not found" : data) +
         ")";
}

}  // namespace mimic
