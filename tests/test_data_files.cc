#include <gtest/gtest.h>
#include <stdlib.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "mimic/core/data_files.h"

namespace mimic {
namespace {

namespace fs = std::filesystem;

const fs::path kData = fs::path(MIMIC_DATA_DIR).lexically_normal();

// Sets $MIMIC_DATA_DIR for one test and restores it after.
class DataDirEnv {
 public:
  explicit DataDirEnv(const std::string& value) {
    if (const char* old = getenv("MIMIC_DATA_DIR")) {
      old_ = old;
      had_ = true;
    }
    setenv("MIMIC_DATA_DIR", value.c_str(), 1);
  }
  ~DataDirEnv() { had_ ? setenv("MIMIC_DATA_DIR", old_.c_str(), 1) : unsetenv("MIMIC_DATA_DIR"); }

 private:
  std::string old_;
  bool had_ = false;
};

fs::path TempDir(const std::string& name) {
  const fs::path dir = fs::path(MIMIC_TEST_TMP_DIR) / "data_files" / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

TEST(DataFiles, BuildTreeCommandsFindTheSourceData) {
  unsetenv("MIMIC_DATA_DIR");
  // The test runs from build/tests, where no share/mimic is beside bin/.
  EXPECT_EQ(fs::path(DataDirectory()), kData);
}

TEST(DataFiles, BundledFilesByShortName) {
  const DataDirEnv env(kData.string());
  EXPECT_EQ(fs::path(ResolveDataFile(DataKind::kRobot, "r2")), kData / "robots/r2/r2.urdf.xml");
  EXPECT_EQ(fs::path(ResolveDataFile(DataKind::kRobot, "mini_arm")),
            kData / "robots/mini_arm.urdf");
  EXPECT_EQ(fs::path(ResolveDataFile(DataKind::kModel, "right_arm")),
            kData / "models/right_arm.yaml");
  EXPECT_EQ(fs::path(ResolveDataFile(DataKind::kCamera, "seed_640x480")),
            kData / "cameras/seed_640x480.yaml");
  EXPECT_EQ(fs::path(ResolveDataFile(DataKind::kScenario, "seed_arm")),
            kData / "scenarios/seed_arm.yaml");
  // A name of the wrong kind, an unknown name and a path stay as typed, so
  // the loader's error names what the user gave.
  EXPECT_EQ(ResolveDataFile(DataKind::kModel, "r2"), "r2");
  EXPECT_EQ(ResolveDataFile(DataKind::kRobot, "no_such_robot"), "no_such_robot");
  EXPECT_EQ(ResolveDataFile(DataKind::kRobot, "robots/r2"), "robots/r2");
  EXPECT_EQ(ResolveDataFile(DataKind::kRobot, ""), "");
}

TEST(DataFiles, AnExistingPathWinsOverABundledName) {
  const DataDirEnv env(kData.string());
  const fs::path dir = TempDir("cwd");
  std::ofstream(dir / "r2") << "mine";
  const fs::path old = fs::current_path();
  fs::current_path(dir);
  const std::string resolved = ResolveDataFile(DataKind::kRobot, "r2");
  fs::current_path(old);
  EXPECT_EQ(resolved, "r2");
}

TEST(DataFiles, EnvironmentVariableChoosesTheFolder) {
  const fs::path other = TempDir("other");
  fs::create_directories(other / "scenarios");
  fs::create_directories(other / "models");
  std::ofstream(other / "models" / "right_arm.yaml") << "name: other\n";
  {
    const DataDirEnv env(other.string());
    EXPECT_EQ(fs::path(DataDirectory()), other);
    EXPECT_EQ(fs::path(ResolveDataFile(DataKind::kModel, "right_arm")),
              other / "models/right_arm.yaml");
    EXPECT_NE(VersionLine().find("(data: " + other.string() + ")"), std::string::npos);
  }
  {
    // Not a folder: ignored, the next candidate is used.
    const DataDirEnv env((other / "models" / "right_arm.yaml").string());
    EXPECT_EQ(fs::path(DataDirectory()), kData);
  }
}

}  // namespace
}  // namespace mimic
