#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "mimic/core/error.h"
#include "mimic/synthetic/synthetic.h"

namespace mimic {
namespace {

const std::string kSeedArm = std::string(MIMIC_DATA_DIR) + "/scenarios/seed_arm.yaml";
const std::string kScenarios[] = {"seed_arm", "wave_noisy", "reach_hand"};

TEST(Synthetic, SameSeedSameFramesDifferentSeedDifferentNoise) {
  Scenario scenario = LoadScenario(kSeedArm);
  scenario.noise_sigma = 2.0;
  const Renderer renderer(scenario.camera, scenario.render);
  const cv::Mat a = RenderScenarioFrame(scenario, renderer, 5);
  const cv::Mat b = RenderScenarioFrame(scenario, renderer, 5);
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0);
  scenario.seed += 1;
  const cv::Mat c = RenderScenarioFrame(scenario, renderer, 5);
  EXPECT_GT(cv::norm(a, c, cv::NORM_L1) / a.total(), 1.0);
  // Noise is also different from frame to frame of one sequence.
  scenario.trajectory.oscillations.clear();  // frames 5 and 6 then show the same arm
  EXPECT_GT(cv::norm(RenderScenarioFrame(scenario, renderer, 5),
                     RenderScenarioFrame(scenario, renderer, 6), cv::NORM_L1) /
                a.total(),
            1.0);
}

TEST(Synthetic, NoiseHasTheRequestedSigma) {
  Scenario scenario = LoadScenario(kSeedArm);
  scenario.color = false;
  scenario.noise_sigma = 0;
  const Renderer renderer(scenario.camera, scenario.render);
  cv::Mat clean, noisy;
  RenderScenarioFrame(scenario, renderer, 0).convertTo(clean, CV_64F);
  scenario.noise_sigma = 2.0;
  RenderScenarioFrame(scenario, renderer, 0).convertTo(noisy, CV_64F);
  cv::Scalar mean, stddev;
  cv::meanStdDev(noisy - clean, mean, stddev);
  EXPECT_NEAR(mean[0], 0.0, 0.02);
  // Rounding to 8 bits adds 1/12 grey level^2 of variance on each of the two images.
  EXPECT_NEAR(stddev[0], std::sqrt(4.0 + 1.0 / 12), 0.05);
}

TEST(Synthetic, KeyframesAreMetAndTheMotionStartsAtRest) {
  const Scenario s = LoadScenario(std::string(MIMIC_DATA_DIR) + "/scenarios/reach_hand.yaml");
  ASSERT_GE(s.trajectory.keyframes.size(), 3u);
  const Keyframe& key = s.trajectory.keyframes[1];
  const Articulation a = s.trajectory.At(s.model, key.frame);
  EXPECT_LT((a.cam_from_root.translation - s.trajectory.initial.cam_from_root.translation -
             key.root_translation)
                .norm(),
            1e-12);
  const Eigen::Matrix3d expected = s.trajectory.initial.cam_from_root.rotation *
                                   RotationFromVector(key.rotations.at("upper_arm"));
  EXPECT_LT((a.cam_from_root.rotation - expected).norm(), 1e-12);
  // Zero velocity at the first keyframe, continuous in between.
  const Articulation a0 = s.trajectory.At(s.model, 0), a1 = s.trajectory.At(s.model, 1e-3);
  EXPECT_LT((a1.cam_from_root.translation - a0.cam_from_root.translation).norm(), 1e-7);
  const Articulation b0 = s.trajectory.At(s.model, key.frame - 1e-4);
  const Articulation b1 = s.trajectory.At(s.model, key.frame + 1e-4);
  EXPECT_LT((b1.cam_from_root.translation - b0.cam_from_root.translation).norm(), 1e-6);
}

TEST(Synthetic, SeedArmStartsParallelToTheImagePlane) {
  const Scenario s = LoadScenario(kSeedArm);
  const ModelPose pose = ForwardKinematics(s.model, s.trajectory.At(s.model, 0));
  for (const Rigid3d& cam_from_link : pose.cam_from_link) {
    EXPECT_NEAR(cam_from_link.rotation.col(2).z(), 0.0, 1e-6);  // limb axis in the image plane
  }
  // Forearm roll at the model's default: its x axis stays along the upper arm's.
  EXPECT_LT((pose.cam_from_link[1].rotation.col(0) - pose.cam_from_link[0].rotation.col(0)).norm(),
            1e-6);
}

TEST(Synthetic, SeedArmDisplacementMatchesTheSeedWithinTenPercent) {
  const Scenario s = LoadScenario(kSeedArm);
  EXPECT_EQ(s.frames, 400);
  EXPECT_EQ(s.camera.width, 640);
  EXPECT_EQ(s.camera.height, 480);
  const std::vector<DisplacementStats> d = MeasureDisplacement(s.camera, ScenarioJointTrack(s));
  ASSERT_EQ(d.size(), 3u);
  const double cm[] = {0.5, 1.15, 1.89}, px[] = {2.22, 4.95, 9.15};
  for (int j = 0; j < 3; ++j) {
    EXPECT_NEAR(d[j].max_3d * 100 / cm[j], 1.0, 0.10) << d[j].joint;
    EXPECT_NEAR(d[j].max_image / px[j], 1.0, 0.10) << d[j].joint;
  }
}

TEST(Synthetic, EveryBundledScenarioLoadsAndStaysInTheImage) {
  for (const std::string& name : kScenarios) {
    const Scenario s = LoadScenario(std::string(MIMIC_DATA_DIR) + "/scenarios/" + name + ".yaml");
    for (const std::vector<JointPosition>& frame : ScenarioJointTrack(s)) {
      for (const JointPosition& j : frame) {
        ASSERT_GT(j.position_in_cam.z(), 0.3) << name;
        ASSERT_TRUE(s.camera.Contains(s.camera.Project(j.position_in_cam), -20))
            << name << " " << j.name;
      }
    }
  }
}

std::string ReadAll(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST(Synthetic, GeneratedFolderIsCompleteAndReproducible) {
  Scenario s = LoadScenario(kSeedArm);
  s.frames = 3;
  const std::string root = std::string(MIMIC_TEST_TMP_DIR) + "/synthetic";
  std::filesystem::remove_all(root);
  std::filesystem::create_directories(root);
  GenerateSequence(s, root + "/a");
  GenerateSequence(s, root + "/b");
  for (const char* file : {"camera.yaml", "model.yaml", "init.yaml", "sequence.yaml",
                           "frames/000000.png", "frames/000002.png", "ground_truth/joints.csv",
                           "ground_truth/poses.csv", "ground_truth/motion.csv"}) {
    const std::string a = ReadAll(root + "/a/" + file);
    EXPECT_FALSE(a.empty()) << file;
    EXPECT_EQ(a, ReadAll(root + "/b/" + file)) << file;
  }
  EXPECT_FALSE(std::filesystem::exists(root + "/a/frames/000003.png"));
  // What it wrote reads back.
  const Camera camera = LoadCamera(root + "/a/camera.yaml");
  EXPECT_EQ(camera.width, s.camera.width);
  EXPECT_EQ(LoadModel(root + "/a/model.yaml").links.size(), s.model.links.size());
  // 1 header + 3 frames x 3 joints.
  std::ifstream joints(root + "/a/ground_truth/joints.csv");
  int lines = 0;
  for (std::string line; std::getline(joints, line);) ++lines;
  EXPECT_EQ(lines, 10);
  // Only the two finished folders: no temporary left.
  int entries = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(root)) ++entries;
  EXPECT_EQ(entries, 2);
}

TEST(Synthetic, AFailedRunLeavesNothingBehind) {
  Scenario s = LoadScenario(kSeedArm);
  s.frames = 2;
  const std::string root = std::string(MIMIC_TEST_TMP_DIR) + "/synthetic_fail";
  std::filesystem::remove_all(root);
  std::filesystem::create_directories(root + "/not_a_sequence");
  std::ofstream(root + "/not_a_sequence/precious.txt") << "keep me";
  EXPECT_THROW(GenerateSequence(s, root + "/not_a_sequence"), Error);
  EXPECT_EQ(ReadAll(root + "/not_a_sequence/precious.txt"), "keep me");
  // A pose that puts the model behind the camera still renders (background only).
  s.trajectory.initial.cam_from_root.translation.z() = -2;
  EXPECT_NO_THROW(GenerateSequence(s, root + "/behind"));
  int entries = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(root)) ++entries;
  EXPECT_EQ(entries, 2);
}

TEST(Synthetic, BadScenariosAreRefusedNamingTheField) {
  const std::string dir = std::string(MIMIC_TEST_TMP_DIR) + "/scenario";
  std::filesystem::create_directories(dir);
  const std::string data = MIMIC_DATA_DIR;
  const std::string base = "%YAML:1.0\n---\nmodel: " + data +
                           "/models/right_arm.yaml\ncamera: " + data +
                           "/cameras/seed_640x480.yaml\n";
  const std::string trajectory =
      "trajectory: { root_position: [0, 0, 1.5], root_rotation: [0, 0, 0] }\n";
  const std::pair<std::string, std::string> cases[] = {
      {base + "frames: 0\n" + trajectory, "frames"},
      {base + "noise_sigma: -1\n" + trajectory, "noise_sigma"},
      {base + "appearance: [ { link: upper_arm, texture: nope.png } ]\n" + trajectory,
       "appearance[0].texture"},
      {base + "appearance: [ { link: tail, color: [1, 2, 3] } ]\n" + trajectory,
       "appearance[0].link"},
      {base + "dimensions: [ { link: forearm, length: 0 } ]\n" + trajectory,
       "dimensions[0].length"},
      {base, "trajectory"},
      {base + "trajectory: { root_position: [0, 0], root_rotation: [0, 0, 0] }\n",
       "trajectory.root_position"},
      {base + "trajectory: { root_position: [0, 0, 1], root_rotation: [0, 0, 0],"
              " oscillations: [ { target: knee, axis: 0, amplitude: 1, period: 10 } ] }\n",
       "trajectory.oscillations[0].target"},
      {base + "trajectory: { root_position: [0, 0, 1], root_rotation: [0, 0, 0],"
              " keyframes: [ { frame: 5 }, { frame: 2 } ] }\n",
       "trajectory.keyframes[1].frame"},
  };
  int n = 0;
  for (const auto& [text, field] : cases) {
    const std::string path = dir + "/bad" + std::to_string(n++) + ".yaml";
    std::ofstream(path) << text;
    try {
      LoadScenario(path);
      ADD_FAILURE() << field << " accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  }
}

// A scenario's background (or texture) is decoded whole before it is resized: its size is
// read from its header first (a 2.6 MB PNG of 30000 x 30000 black pixels took 24 s and
// 5.4 GB), and a background video's from its stream.
TEST(Synthetic, ImagesLargerThanAnyCameraAreRefusedBeforeDecoding) {
  const std::string dir = std::string(MIMIC_TEST_TMP_DIR) + "/scenario";
  std::filesystem::create_directories(dir);
  auto big32 = [](uint32_t v) {
    return std::string{char(v >> 24), char(v >> 16), char(v >> 8), char(v)};
  };
  const std::string huge = dir + "/huge.png";
  std::ofstream(huge, std::ios::binary)
      << std::string("\x89PNG\r\n\x1a\n", 8) + big32(13) + "IHDR" + big32(30000) + big32(30000) +
             std::string("\x08\x02\0\0\0", 5) + std::string(64, '\0');
  const std::string data = MIMIC_DATA_DIR;
  const std::string base = "%YAML:1.0\n---\nmodel: " + data +
                           "/models/right_arm.yaml\ncamera: " + data +
                           "/cameras/seed_640x480.yaml\n"
                           "trajectory: { root_position: [0, 0, 1.5], root_rotation: [0, 0, 0] }\n";
  const std::pair<std::string, std::string> cases[] = {
      {base + "background: huge.png\n", "background: " + huge},
      {base + "appearance: [ { link: upper_arm, texture: huge.png } ]\n",
       "appearance[0].texture: " + huge},
  };
  for (const auto& [text, field] : cases) {
    const std::string path = dir + "/huge_image.yaml";
    std::ofstream(path) << text;
    try {
      LoadScenario(path);
      ADD_FAILURE() << field << " accepted";
    } catch (const Error& e) {
      EXPECT_EQ(std::string(e.what()),
                path + ": " + field + ": a PNG of 30000 x 30000 pixels, more than 16384 on a side");
    }
  }
}

// ---- real motion: motion capture, camera placement, image effects -----------

const std::string kRealScenarios[] = {
    "real_cmu_jumps_calm",  "real_cmu_jumps_slow",       "real_boxing_calm",
    "real_boxing_slow",     "real_fx_illumination",      "real_fx_shading",
    "real_fx_blur",         "real_fx_background",        "real_fx_combined",
    "real_cmu_jumps_whole", "real_cmu_jumps_turn_whole", "real_boxing_whole"};

Scenario LoadBundled(const std::string& name) {
  return LoadScenario(std::string(MIMIC_DATA_DIR) + "/scenarios/" + name + ".yaml");
}

TEST(RealMotion, FrameZeroLinksAreParallelToTheImagePlaneAndEveryJointStaysInView) {
  for (const std::string& name : kRealScenarios) {
    const Scenario s = LoadBundled(name);
    ASSERT_TRUE(s.motion) << name;
    const ModelPose first = s.PoseAt(0);
    for (size_t l = 0; l < s.model.links.size(); ++l) {
      const Eigen::Vector3d along = first.cam_from_link[l].rotation.col(2);  // +z: the limb
      EXPECT_LT(std::asin(std::abs(along.z())) * 180 / M_PI, 0.01) << name << " link " << l;
    }
    const std::vector<std::vector<JointPosition>> track = ScenarioJointTrack(s);
    ASSERT_EQ(static_cast<int>(track.size()), s.frames);
    for (size_t k = 0; k < track.size(); ++k) {
      for (const JointPosition& j : track[k]) {
        ASSERT_TRUE(s.camera.Contains(s.camera.Project(j.position_in_cam), 0))
            << name << " frame " << k << " " << j.name;
      }
    }
  }
}

TEST(RealMotion, LinksAreTheSkeletonsBonesAndStayJoined) {
  const Scenario s = LoadBundled("real_cmu_jumps_calm");
  // CMU subject 1's upper arm, 5.2419 file units of 1/0.45 inch.
  EXPECT_NEAR(s.model.links[0].length, 5.2419 * 0.0254 / 0.45, 1e-3);
  for (int k = 0; k < s.frames; k += 7) {
    const ModelPose pose = s.PoseAt(k);
    const Eigen::Vector3d elbow =
        pose.cam_from_link[0] * Eigen::Vector3d(0, 0, s.model.links[0].length);
    EXPECT_LT((elbow - pose.cam_from_link[1].translation).norm(), 1e-9) << k;
  }
}

TEST(RealMotion, EffectsOffLeaveTheFrameAsWithoutThem) {
  Scenario plain = LoadBundled("real_cmu_jumps_slow");
  Scenario effects = LoadBundled("real_fx_combined");
  const Renderer renderer(plain.camera, plain.render);
  const cv::Mat a = RenderScenarioFrame(plain, renderer, 10);
  effects.illumination = {};
  effects.motion_blur = {};
  effects.background_video = nullptr;
  effects.render.lambert_shading = false;
  effects.noise_sigma = plain.noise_sigma;
  const cv::Mat b = RenderScenarioFrame(effects, Renderer(effects.camera, effects.render), 10);
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0);
  // And on, each changes it.
  const cv::Mat unchanged = RenderScenarioFrame(plain, renderer, 140);
  for (const auto& [name, least] : {std::pair<const char*, double>{"real_fx_illumination", 20},
                                    {"real_fx_shading", 0.3},
                                    {"real_fx_blur", 0.01},
                                    {"real_fx_background", 20}}) {
    const Scenario fx = LoadBundled(name);
    const cv::Mat c = RenderScenarioFrame(fx, Renderer(fx.camera, fx.render), 140);
    // Mean absolute change per pixel and channel, grey levels (the arm covers a few percent).
    EXPECT_GT(cv::norm(unchanged, c, cv::NORM_L1) / (c.total() * c.channels()), least) << name;
  }
}

TEST(RealMotion, GenerationIsReproducible) {
  Scenario s = LoadBundled("real_fx_combined");
  s.frames = 2;
  const std::string root = std::string(MIMIC_TEST_TMP_DIR) + "/real_motion";
  std::filesystem::remove_all(root);
  GenerateSequence(s, root + "/a");
  GenerateSequence(s, root + "/b");
  for (const char* file : {"frames/000000.png", "frames/000001.png", "ground_truth/joints.csv",
                           "ground_truth/poses.csv", "init.yaml", "model.yaml"}) {
    const std::string a = ReadAll(root + "/a/" + file);
    EXPECT_FALSE(a.empty()) << file;
    EXPECT_EQ(a, ReadAll(root + "/b/" + file)) << file;
  }
}

TEST(RealMotion, BadMotionIsRefusedNamingTheFileAndTheField) {
  const std::string dir = std::string(MIMIC_TEST_TMP_DIR) + "/real_motion_bad";
  std::filesystem::create_directories(dir);
  const std::string data = MIMIC_DATA_DIR;
  const std::string bvh = "/usr/share/assimp/models/BVH/01_01.bvh";
  const std::string base = "%YAML:1.0\n---\nmodel: " + data +
                           "/models/right_arm.yaml\ncamera: " + data +
                           "/cameras/seed_640x480.yaml\nframes: 30\n";
  auto motion = [&](const std::string& file, const std::string& elbow, double start) {
    return "motion: { file: " + file + ", joint_nodes: { shoulder: RightArm, elbow: " + elbow +
           ", wrist: RightHand }, start: " + std::to_string(start) +
           ", unit_scale: 0.056444 }\ncamera_placement: { arm_pixels: 100 }\n";
  };
  const std::string no_animation = "/usr/share/assimp/models/OBJ/box.obj";
  const std::pair<std::string, std::vector<std::string>> cases[] = {
      {base + motion(no_animation, "RightForeArm", 0), {"motion", no_animation, "no animation"}},
      {base + motion(bvh, "RightKnee", 0), {"motion", "joint_nodes.elbow", "RightKnee"}},
      {base + motion(bvh, "RightForeArm", 1000), {"motion", "start"}},
      {base + "motion: { file: " + bvh +
           ", joint_nodes: { shoulder: RightArm, elbow: RightForeArm, wrist: RightHand }, start: 1,"
           " unit_scale: 0.056444 }\ncamera_placement: { arm_pixels: 5000 }\n",
       {"camera_placement", "arm_pixels"}},
      {base + motion(bvh, "RightForeArm", 1) + "dimensions: [ { link: forearm, length: 0.3 } ]\n",
       {"dimensions[0].length", "skeleton"}},
      {base + motion(bvh, "RightForeArm", 1) + "motion_blur: { samples: 0, shutter: 0.5 }\n",
       {"motion_blur", "samples"}},
      {base + motion(bvh, "RightForeArm", 1) + "illumination: { gain: [0, 1] }\n",
       {"illumination", "gain"}},
      {base + motion(bvh, "RightForeArm", 1) + "background_video: nope.avi\n",
       {"background_video", "nope.avi"}},
  };
  int n = 0;
  for (const auto& [text, fragments] : cases) {
    const std::string path = dir + "/bad" + std::to_string(n++) + ".yaml";
    std::ofstream(path) << text;
    try {
      LoadScenario(path);
      ADD_FAILURE() << fragments[0] << " accepted";
    } catch (const Error& e) {
      const std::string what = e.what();
      EXPECT_EQ(what.find('\n'), std::string::npos) << what;
      EXPECT_NE(what.find(path), std::string::npos) << what;
      for (const std::string& fragment : fragments) {
        EXPECT_NE(what.find(fragment), std::string::npos) << fragment << " in " << what;
      }
    }
  }
}

}  // namespace
}  // namespace mimic
