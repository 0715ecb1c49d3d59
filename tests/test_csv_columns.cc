// The CSV columns are defined once, in data/csv_columns.txt: the generated
// header must match it, and what the writers write must be it.
#include <gtest/gtest.h>

#include <algorithm>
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
  // The ground truth's joints.csv: the defined columns through v, the first
  // of them, so that a reader of the tracker's file reads it too.
  EXPECT_EQ(GroundTruthJointsHeader(), "frame,joint,x,y,z,u,v");
  EXPECT_EQ(defined.at("joints.csv").rfind(GroundTruthJointsHeader() + ",", 0), 0u);
}

// The rows the tracker and the ground truth share: FormatCsvNumber's %.9g,
// and no pixel for a joint behind the camera; the tracker's rows add the
// uncertainty, nan where it is not known.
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
  std::ostringstream joints, unknown, truth, poses, motion;
  JointUncertainty known;
  known.sigma = {0.001, 0.0025, 0.0125};
  known.sigma_px = 0.75;
  const std::vector<JointPosition> positions = {{"j", {0.1, -0.2, 2}}, {"k", {1, 1, -1}}};
  WriteJointRows(joints, 7, positions, {known, JointUncertainty{}}, camera);
  EXPECT_EQ(joints.str(),
            "7,j,0.1,-0.2,2,5.5,4,0.001,0.0025,0.0125,0.75\n"
            "7,k,1,1,-1,nan,nan,nan,nan,nan,nan\n");
  WriteJointRows(unknown, 7, positions, {}, camera);
  EXPECT_EQ(unknown.str(),
            "7,j,0.1,-0.2,2,5.5,4,nan,nan,nan,nan\n"
            "7,k,1,1,-1,nan,nan,nan,nan,nan,nan\n");
  // The ground truth's row: the columns of GroundTruthJointsHeader.
  WriteJointRow(truth, 7, "j", {0.1, -0.2, 2}, {5.5, 4});
  EXPECT_EQ(truth.str(), "7,j,0.1,-0.2,2,5.5,4\n");
  // As many fields as their headers have columns.
  auto count = [](const std::string& line) {
    return std::count(line.begin(), line.end(), ',') + 1;
  };
  EXPECT_EQ(count(joints.str().substr(0, joints.str().find('\n'))), count(kJointsHeader));
  EXPECT_EQ(count(truth.str()), count(GroundTruthJointsHeader()));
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
