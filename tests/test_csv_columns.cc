// The CSV columns are defined once, in data/csv_columns.txt: the generated
// header must match it, and what the writers write must be it.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <string>

#include "mimic/core/error.h"
#include "mimic/csv_columns.h"
#include "mimic/io/writers.h"

namespace mimic {
namespace {

std::map<std::string, std::string> ReadColumnsFile() {
  std::ifstream in(std::string(MIMIC_DATA_DIR) + "/csv_columns.txt");
  std::map<std::string, std::string> columns;
  const std::regex line_pattern(R"(^([a-z_]+\.csv):\s*(.*?)\s*$)");
  for (std::string line; std::getline(in, line);) {
    std::smatch m;
    if (!std::regex_match(line, m, line_pattern)) continue;
    columns[m[1]] = std::regex_replace(std::string(m[2]), std::regex(R"(\s*\|\s*)"), ",");
  }
  return columns;
}

std::string FirstLine(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  return line;
}

TEST(CsvColumns, GeneratedHeaderMatchesTheDefinition) {
  const std::map<std::string, std::string> defined = ReadColumnsFile();
  ASSERT_GE(defined.size(), 5u);
  for (const auto& [file, columns] : defined) {
    ASSERT_NE(CsvColumns(file), nullptr) << file;
    EXPECT_EQ(columns, CsvColumns(file)) << file;
  }
  EXPECT_EQ(CsvColumns("nonsense.csv"), nullptr);
}

TEST(CsvColumns, WritersWriteTheDefinedHeaders) {
  const std::map<std::string, std::string> defined = ReadColumnsFile();
  const std::string dir = std::string(MIMIC_TEST_TMP_DIR) + "/csv_columns";
  std::filesystem::remove_all(dir);
  Model model;
  Link link;
  link.name = "a";
  link.joint = "j";
  link.length = 1;
  model.links.push_back(link);
  Camera camera;
  camera.width = camera.height = 10;
  camera.fx = camera.fy = 10;
  {
    TrackWriter writer(dir, model, camera);
    RobotJointsWriter robot(dir);
  }
  for (const char* file :
       {"joints.csv", "motion.csv", "poses.csv", "stats.csv", "robot_joints.csv"}) {
    EXPECT_EQ(FirstLine(dir + "/" + file), defined.at(file)) << file;
  }
}

// The rows the tracker and the ground truth share: FormatCsvNumber's %.9g,
// and no pixel for a joint behind the camera.
TEST(CsvRows, RowWritersWriteTheDefinedColumns) {
  Model model;
  Link link;
  link.name = "a";
  link.joint = "j";
  link.length = 1;
  model.links.push_back(link);
  Camera camera;
  camera.width = camera.height = 10;
  camera.fx = camera.fy = 10;
  camera.cx = camera.cy = 5;
  std::ostringstream joints, poses, motion;
  WriteJointRows(joints, 7, {{"j", {0.1, -0.2, 2}}, {"k", {1, 1, -1}}}, camera);
  EXPECT_EQ(joints.str(), "7,j,0.1,-0.2,2,5.5,4\n7,k,1,1,-1,nan,nan\n");
  ModelPose pose;
  pose.cam_from_link.push_back(Rigid3d::FromVectors({0, 0, 0.5}, {1.0 / 3, 0, 1}));
  WritePoseRows(poses, 7, model, pose);
  EXPECT_EQ(poses.str(), "7,a,0.333333333,0,1,0,0,0.5\n");
  LinkMotion m;
  m.translation = {0.001, 0, 0};
  m.rotation = {0, -0.25, 0};
  WriteMotionRows(motion, 7, model, {m});
  EXPECT_EQ(motion.str(), "7,a,0.001,0,0,0,-0.25,0\n");
}

TEST(RobotJoints, ReadBackWhatTheWriterWrote) {
  const std::string dir = std::string(MIMIC_TEST_TMP_DIR) + "/robot_joints";
  std::filesystem::create_directories(dir);
  {
    RobotJointsWriter writer(dir);
    writer.Write(3, {{"right/j0", 0.25}, {"right/j1", -1.5}});
    writer.Write(4, {{"right/j0", 0.125}, {"right/j1", 1e-9}});
  }
  const auto postures = ReadRobotJoints(dir + "/robot_joints.csv");
  ASSERT_EQ(postures.size(), 2u);
  EXPECT_EQ(postures[0].first, 3);
  EXPECT_EQ(postures[1].first, 4);
  EXPECT_EQ(postures[0].second.at("right/j1"), -1.5);
  EXPECT_EQ(postures[1].second.at("right/j1"), 1e-9);

  const std::string bad = dir + "/bad.csv";
  auto refused = [&](const std::string& text) {
    std::ofstream(bad) << text;
    try {
      ReadRobotJoints(bad);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(refused("frame,angle\n"), bad + ": line 1: expected the header frame,joint,angle");
  EXPECT_EQ(refused("frame,joint,angle\n0,right/j0,0.5\nx,right/j0,0.5\n"),
            bad + ": line 3: malformed row");
  EXPECT_EQ(refused("frame,joint,angle\n0,right/j0,nan\n"), bad + ": line 2: malformed row");
  EXPECT_EQ(refused("frame,joint,angle\n,right/j0,1\n"), bad + ": line 2: malformed row");
}

}  // namespace
}  // namespace mimic
