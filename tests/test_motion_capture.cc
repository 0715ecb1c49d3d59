#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <sstream>

#include "mimic/core/error.h"
#include "mimic/model/model.h"
#include "mimic/synthetic/motion_capture.h"

namespace mimic {
namespace {

const std::string kBvhDir = std::string(MIMIC_ASSIMP_MODELS_DIR) + "/BVH/";
const std::string kCmu = kBvhDir + "01_01.bvh";
const std::string kCmu3 = kBvhDir + "01_03.bvh";
const std::string kBoxing = kBvhDir + "Boxing_Toes.bvh";
const double kCmuUnit = 0.0254 / 0.45;  // the ASF's `length 0.45`: 1/0.45 inch
const double kBoxingUnit = 0.01;        // centimetres

// assimp keeps BVH values as float (ai_real) and builds each key's rotation
// in float, so a world frame is only as good as float data: over every key
// of the arm nodes, the worst is 8.3e-7 rad and 5.4e-7 of the distance from
// the origin (3.5e-5 units at Boxing_Toes' 100 cm): no absolute 1e-6 units.
const double kRotationTolerance = 1e-6;  // rad
const double kPositionTolerance = 1e-6;  // relative to max(1, the node's distance from the origin)

// ---- An independent reading of a BVH file ---------------------------------

struct BvhJoint {
  std::string name;
  int parent = -1;
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();
  std::vector<std::string> channels;
  int first_value = 0;  // index of its first channel in a frame's values
};

struct Bvh {
  std::vector<BvhJoint> joints;  // depth-first, parents first
  int frames = 0;
  double frame_time = 0;
  std::vector<std::vector<double>> values;  // [frame][channel]

  int Find(const std::string& name) const {
    for (size_t i = 0; i < joints.size(); ++i) {
      if (joints[i].name == name) return static_cast<int>(i);
    }
    ADD_FAILURE() << "no joint " << name;
    return 0;
  }
};

class BvhParser {
 public:
  explicit BvhParser(const std::string& path) {
    std::ifstream in(path);
    std::stringstream text;
    text << in.rdbuf();
    std::string token;
    while (text >> token) tokens_.push_back(token);
  }

  Bvh Parse() {
    Expect("HIERARCHY");
    Expect("ROOT");
    ParseJoint(-1);
    Expect("MOTION");
    Expect("Frames:");
    bvh_.frames = std::stoi(Next());
    Expect("Frame");
    Expect("Time:");
    bvh_.frame_time = std::stod(Next());
    for (int f = 0; f < bvh_.frames; ++f) {
      std::vector<double> row(channel_count_);
      for (double& v : row) v = std::stod(Next());
      bvh_.values.push_back(row);
    }
    return bvh_;
  }

 private:
  std::string Next() {
    if (at_ >= tokens_.size()) throw std::runtime_error("unexpected end of BVH");
    return tokens_[at_++];
  }
  void Expect(const std::string& word) {
    const std::string got = Next();
    if (got != word) throw std::runtime_error("expected " + word + ", got " + got);
  }
  Eigen::Vector3d ReadVector() {
    Eigen::Vector3d v;
    for (int i = 0; i < 3; ++i) v[i] = std::stod(Next());
    return v;
  }
  void ParseJoint(int parent) {
    BvhJoint joint;
    joint.name = Next();
    joint.parent = parent;
    const int index = static_cast<int>(bvh_.joints.size());
    bvh_.joints.push_back(joint);
    Expect("{");
    while (true) {
      const std::string token = Next();
      if (token == "OFFSET") {
        bvh_.joints[index].offset = ReadVector();
      } else if (token == "CHANNELS") {
        const int n = std::stoi(Next());
        bvh_.joints[index].first_value = channel_count_;
        for (int c = 0; c < n; ++c) bvh_.joints[index].channels.push_back(Next());
        channel_count_ += n;
      } else if (token == "JOINT") {
        ParseJoint(index);
      } else if (token == "End") {
        Expect("Site");
        Expect("{");
        BvhJoint site;
        site.name = "EndSite_" + bvh_.joints[index].name;  // assimp's name for it
        site.parent = index;
        Expect("OFFSET");
        site.offset = ReadVector();
        Expect("}");
        bvh_.joints.push_back(site);
      } else if (token == "}") {
        return;
      } else {
        throw std::runtime_error("unexpected " + token);
      }
    }
  }

  std::vector<std::string> tokens_;
  size_t at_ = 0;
  int channel_count_ = 0;
  Bvh bvh_;
};

Bvh ReadBvh(const std::string& path) { return BvhParser(path).Parse(); }

// A joint's transform in its parent at one frame: the offset plus any
// position channels, the rotation channels multiplied in the order listed.
Rigid3d LocalFrame(const Bvh& bvh, int joint, int frame) {
  const BvhJoint& j = bvh.joints[joint];
  Rigid3d local(Eigen::Matrix3d::Identity(), j.offset);
  for (size_t c = 0; c < j.channels.size(); ++c) {
    const double v = bvh.values[frame][j.first_value + c];
    const std::string& name = j.channels[c];
    const int axis = name[0] - 'X';
    if (name.substr(1) == "position") {
      local.translation[axis] += v;
    } else {
      local.rotation =
          local.rotation * Eigen::AngleAxisd(v * M_PI / 180, Eigen::Vector3d::Unit(axis)).matrix();
    }
  }
  return local;
}

// Forward kinematics with a given local frame per joint.
Rigid3d World(const Bvh& bvh, int joint, const std::function<Rigid3d(int)>& local) {
  Rigid3d world = local(joint);
  for (int p = bvh.joints[joint].parent; p >= 0; p = bvh.joints[p].parent) world = local(p) * world;
  return world;
}

Rigid3d WorldAtFrame(const Bvh& bvh, int joint, int frame) {
  return World(bvh, joint, [&](int j) { return LocalFrame(bvh, j, frame); });
}

double AngleBetween(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(Eigen::Quaterniond(a.transpose() * b)).angle();
}

std::string ErrorOf(const std::function<void()>& run) {
  try {
    run();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

// ---- MotionClip --------------------------------------------------------------

struct ArmCase {
  std::string file;
  std::vector<std::string> nodes;  // checked against the independent reading
};

TEST(MotionClip, ReadsTheFileAsAnIndependentParserDoes) {
  const ArmCase cases[] = {
      {kCmu,
       {"Hips", "RightShoulder", "RightArm", "RightForeArm", "RightHand", "RThumb",
        "EndSite_RThumb", "LeftArm", "LeftForeArm", "LeftHand"}},
      {kBoxing,
       {"Hips", "RightCollar", "RightShoulder", "RightElbow", "RightWrist", "EndSite_RightWrist",
        "LeftShoulder", "LeftElbow", "LeftWrist"}},
  };
  for (const ArmCase& c : cases) {
    SCOPED_TRACE(c.file);
    const Bvh bvh = ReadBvh(c.file);
    const MotionClip clip = MotionClip::Load(c.file);
    // The same nodes in the same order, End Sites included: assimp adds none.
    std::vector<std::string> names;
    for (const BvhJoint& j : bvh.joints) names.push_back(j.name);
    EXPECT_EQ(clip.NodeNames(), names);
    EXPECT_EQ(clip.root_node(), bvh.joints[0].name);
    // One key per frame, Frame Time apart (assimp reads it as a float).
    ASSERT_EQ(clip.key_times().size(), static_cast<size_t>(bvh.frames));
    EXPECT_NEAR(clip.key_interval(), bvh.frame_time, 1e-9);
    EXPECT_NEAR(clip.duration(), (bvh.frames - 1) * bvh.frame_time, 1e-7 * clip.duration());
    EXPECT_TRUE(clip.world_up().isApprox(Eigen::Vector3d::UnitY()));

    double worst_angle = 0, worst_position = 0, worst_absolute = 0;
    for (int frame = 0; frame < bvh.frames; ++frame) {
      const double t = clip.key_times()[frame];
      EXPECT_NEAR(t, frame * bvh.frame_time, 1e-7 * std::max(1.0, t));
      for (const std::string& node : c.nodes) {
        SCOPED_TRACE(node + " at key " + std::to_string(frame));
        const Rigid3d expected = WorldAtFrame(bvh, bvh.Find(node), frame);
        const Rigid3d got = clip.WorldFromNode(node, t);
        const double angle = AngleBetween(expected.rotation, got.rotation);
        const double position = (expected.translation - got.translation).norm() /
                                std::max(1.0, expected.translation.norm());
        EXPECT_LT(angle, kRotationTolerance);
        EXPECT_LT(position, kPositionTolerance);
        worst_angle = std::max(worst_angle, angle);
        worst_position = std::max(worst_position, position);
        worst_absolute = std::max(worst_absolute, (expected.translation - got.translation).norm());
      }
    }
    std::cout << c.file << ": worst rotation " << worst_angle << " rad, worst position "
              << worst_position << " relative, " << worst_absolute << " file units\n";
  }
}

TEST(MotionClip, ArmChainsAndEndSitesHaveTheseNames) {
  const MotionClip cmu = MotionClip::Load(kCmu);
  EXPECT_EQ(cmu.ParentOf("RightHand"), "RightForeArm");
  EXPECT_EQ(cmu.ParentOf("RightForeArm"), "RightArm");
  EXPECT_EQ(cmu.ParentOf("RightArm"), "RightShoulder");
  EXPECT_EQ(cmu.ParentOf("RightShoulder"), "Spine1");
  EXPECT_EQ(cmu.ParentOf("Hips"), "");
  EXPECT_TRUE(cmu.HasNode("EndSite_RFingers"));
  EXPECT_FALSE(cmu.HasNode("RFingers_End"));
  const MotionClip cmu3 = MotionClip::Load(kCmu3);
  EXPECT_EQ(cmu3.NodeNames(), cmu.NodeNames());
  EXPECT_EQ(cmu3.key_times().size(), 4511u);
  const MotionClip boxing = MotionClip::Load(kBoxing);
  EXPECT_EQ(boxing.ParentOf("EndSite_RightWrist"), "RightWrist");
  EXPECT_EQ(boxing.ParentOf("RightWrist"), "RightElbow");
  EXPECT_EQ(boxing.ParentOf("RightElbow"), "RightShoulder");
  EXPECT_EQ(boxing.ParentOf("RightShoulder"), "RightCollar");
  EXPECT_EQ(boxing.key_times().size(), 3069u);
  EXPECT_NEAR(boxing.key_interval(), 0.01, 1e-9);
}

TEST(MotionClip, BetweenKeysRotationsAreSlerpedAndPositionsLerped) {
  const Bvh bvh = ReadBvh(kCmu);
  const MotionClip clip = MotionClip::Load(kCmu);
  const double f = 0.3;
  // Key 0 is the T-pose the CMU conversion adds, far from key 1: there a
  // per-component blend of the quaternions differs from the slerp clearly.
  for (int key : {0, 1000}) {
    const double t =
        clip.key_times()[key] + f * (clip.key_times()[key + 1] - clip.key_times()[key]);
    const auto blended = [&](bool slerp) {
      return [&bvh, key, f, slerp](int j) {
        const Rigid3d a = LocalFrame(bvh, j, key), b = LocalFrame(bvh, j, key + 1);
        const Eigen::Quaterniond qa(a.rotation), qb(b.rotation);
        Eigen::Quaterniond q;
        if (slerp) {
          q = qa.slerp(f, qb);
        } else {
          const double sign = qa.dot(qb) < 0 ? -1 : 1;
          q = Eigen::Quaterniond(qa.coeffs() * (1 - f) + sign * qb.coeffs() * f).normalized();
        }
        return Rigid3d(q.toRotationMatrix(), a.translation + f * (b.translation - a.translation));
      };
    };
    double worst_nlerp = 0;
    for (const std::string node : {"Hips", "RightArm", "RightForeArm", "RightHand", "LeftHand"}) {
      SCOPED_TRACE(node + std::string(" after key ") + std::to_string(key));
      const int j = bvh.Find(node);
      const Rigid3d expected = World(bvh, j, blended(true));
      const Rigid3d got = clip.WorldFromNode(node, t);
      EXPECT_LT(AngleBetween(expected.rotation, got.rotation), kRotationTolerance);
      EXPECT_LT((expected.translation - got.translation).norm() /
                    std::max(1.0, expected.translation.norm()),
                kPositionTolerance);
      worst_nlerp =
          std::max(worst_nlerp, AngleBetween(World(bvh, j, blended(false)).rotation, got.rotation));
    }
    // The test can tell the two apart (at the T-pose step only: 8 ms apart,
    // later keys differ too little for nlerp to stray).
    if (key == 0) {
      EXPECT_GT(worst_nlerp, 100 * kRotationTolerance);
      std::cout << "per-component blend after the T-pose key: " << worst_nlerp << " rad off\n";
    }
  }
}

TEST(MotionClip, TimeIsClampedIntoTheClip) {
  const MotionClip clip = MotionClip::Load(kBoxing);
  const Rigid3d first = clip.WorldFromNode("RightWrist", 0);
  const Rigid3d before = clip.WorldFromNode("RightWrist", -1);
  EXPECT_EQ(first.translation, before.translation);
  const Rigid3d last = clip.WorldFromNode("RightWrist", clip.duration());
  const Rigid3d after = clip.WorldFromNode("RightWrist", clip.duration() + 5);
  EXPECT_EQ(last.translation, after.translation);
  EXPECT_EQ(ErrorOf([&] { clip.WorldFromNode("RightHand", 0); }),
            kBoxing + ": no node 'RightHand'");
}

// ---- SampleMotion --------------------------------------------------------------

MotionSource CmuRightArm() {
  MotionSource source;
  source.file = kCmu;
  source.joint_nodes = {
      {"shoulder", "RightArm"}, {"elbow", "RightForeArm"}, {"wrist", "RightHand"}};
  source.unit_scale = kCmuUnit;
  return source;
}

const Model& RightArm() {
  static const Model model = LoadModel(std::string(MIMIC_DATA_DIR) + "/models/right_arm.yaml");
  return model;
}

TEST(SampleMotion, BonesAreRigidAndLinksFollowTheSkeleton) {
  const MotionClip clip = MotionClip::Load(kCmu);
  const MotionSource source = CmuRightArm();
  const Model& model = RightArm();
  // The whole clip at its own rate.
  const int frames = static_cast<int>(clip.key_times().size());
  const MotionTrack track = SampleMotion(clip, source, model, frames, 1 / clip.key_interval());
  ASSERT_EQ(track.world_from_link.size(), static_cast<size_t>(frames));
  ASSERT_EQ(track.link_lengths.size(), 2u);
  EXPECT_EQ(track.joint_names, (std::vector<std::string>{"shoulder", "elbow", "wrist"}));
  EXPECT_EQ(track.root_node, "Hips");
  EXPECT_TRUE(track.world_up.isApprox(Eigen::Vector3d::UnitY()));
  // Subject 01's upper arm: 5.2419 units; forearm 3.44417.
  EXPECT_NEAR(track.link_lengths[0], 5.24190 * kCmuUnit, 1e-6);
  EXPECT_NEAR(track.link_lengths[1], 3.44417 * kCmuUnit, 1e-6);
  EXPECT_NEAR(track.link_lengths[0], 0.296, 0.001);

  Eigen::Matrix3d node_from_link[2];
  for (int f = 0; f < frames; ++f) {
    SCOPED_TRACE("frame " + std::to_string(f));
    const std::vector<Rigid3d>& links = track.world_from_link[f];
    const std::vector<Eigen::Vector3d>& joints = track.joint_positions[f];
    // Origins at the joints, +z at the distal joint, lengths constant.
    for (int l = 0; l < 2; ++l) {
      EXPECT_LT((links[l].translation - joints[l]).norm(), 1e-9);
      const Eigen::Vector3d bone = joints[l + 1] - joints[l];
      EXPECT_NEAR(bone.norm(), track.link_lengths[l], 1e-9);
      EXPECT_LT((links[l].rotation.col(2) - bone.normalized()).norm(), 1e-9);
      EXPECT_LT((links[l] * Eigen::Vector3d(0, 0, track.link_lengths[l]) - joints[l + 1]).norm(),
                1e-9);
      EXPECT_LT(
          (links[l].rotation.transpose() * links[l].rotation - Eigen::Matrix3d::Identity()).norm(),
          1e-12);
      // The twist is the skeleton's: a constant rotation from the node's frame.
      const Rigid3d node = clip.WorldFromNode(l == 0 ? "RightArm" : "RightForeArm", track.times[f]);
      const Eigen::Matrix3d r = node.rotation.transpose() * links[l].rotation;
      if (f == 0) node_from_link[l] = r;
      EXPECT_LT((r - node_from_link[l]).norm(), 1e-9);
    }
    // The forearm hangs on the upper arm's distal end.
    EXPECT_LT(
        (links[0] * Eigen::Vector3d(0, 0, track.link_lengths[0]) - links[1].translation).norm(),
        1e-9);
    EXPECT_LT((track.root_positions[f] -
               kCmuUnit * clip.WorldFromNode("Hips", track.times[f]).translation)
                  .norm(),
              1e-12);
  }
  // The minimal rotation: it takes the bone's direction in the node's frame
  // (CMU's right arm bones run along -x) to +z, with no turn about it.
  const Eigen::Vector3d along = node_from_link[0] * Eigen::Vector3d::UnitZ();
  EXPECT_LT((along - Eigen::Vector3d(-1, 0, 0)).norm(), 1e-9);
  EXPECT_NEAR(Eigen::AngleAxisd(node_from_link[0]).angle(), M_PI / 2, 1e-9);
}

TEST(SampleMotion, HandAndEndSiteOnBoxing) {
  const MotionClip clip = MotionClip::Load(kBoxing);
  MotionSource source;
  source.file = kBoxing;
  source.joint_nodes = {{"shoulder", "RightShoulder"},
                        {"elbow", "RightElbow"},
                        {"wrist", "RightWrist"},
                        {"fingertips", "EndSite_RightWrist"}};
  source.unit_scale = kBoxingUnit;
  source.start = 10;
  const Model model = LoadModel(std::string(MIMIC_DATA_DIR) + "/models/right_arm_hand.yaml");
  const MotionTrack track = SampleMotion(clip, source, model, 60, 30);
  ASSERT_EQ(track.link_lengths.size(), 3u);
  EXPECT_NEAR(track.link_lengths[0], 0.25590265, 1e-7);
  EXPECT_NEAR(track.link_lengths[1], 0.2345179, 1e-7);
  EXPECT_NEAR(track.link_lengths[2], 0.15000001, 1e-7);
  EXPECT_DOUBLE_EQ(track.times[0], 10);
  EXPECT_NEAR(track.times[59], 10 + 59 / 30.0, 1e-12);
  for (size_t f = 0; f < track.times.size(); ++f) {
    for (int l = 0; l < 3; ++l) {
      const Eigen::Vector3d bone = track.joint_positions[f][l + 1] - track.joint_positions[f][l];
      EXPECT_NEAR(bone.norm(), track.link_lengths[l], 1e-9);
      EXPECT_LT((track.world_from_link[f][l].rotation.col(2) - bone.normalized()).norm(), 1e-9);
    }
  }
}

TEST(SampleMotion, HalfTimeScaleIsTwiceTheFrameRate) {
  const MotionClip clip = MotionClip::Load(kCmu);
  MotionSource source = CmuRightArm();
  source.start = 2;
  const Model& model = RightArm();
  const MotionTrack normal = SampleMotion(clip, source, model, 50, 30);
  const MotionTrack fast_camera = SampleMotion(clip, source, model, 99, 60);
  source.time_scale = 0.5;
  const MotionTrack slow = SampleMotion(clip, source, model, 99, 30);
  const MotionTrack slow_fast_camera = SampleMotion(clip, source, model, 197, 60);
  // At time_scale 0.5 every other frame is a time_scale 1 frame, exactly;
  // and time_scale 0.5 is what a camera of twice the frame rate sees.
  for (int k = 0; k < 50; ++k) {
    for (int l = 0; l < 2; ++l) {
      const Rigid3d& a = normal.world_from_link[k][l];
      const Rigid3d& b = slow.world_from_link[2 * k][l];
      EXPECT_EQ(a.rotation, b.rotation);
      EXPECT_EQ(a.translation, b.translation);
    }
  }
  for (int k = 0; k < 99; ++k) {
    for (int l = 0; l < 2; ++l) {
      const Rigid3d& a = fast_camera.world_from_link[k][l];
      const Rigid3d& b = slow.world_from_link[k][l];
      const Rigid3d& c = slow_fast_camera.world_from_link[2 * k][l];
      EXPECT_LT((a.rotation - b.rotation).norm(), 1e-12);
      EXPECT_LT((a.translation - b.translation).norm(), 1e-12);
      EXPECT_LT((c.rotation - b.rotation).norm(), 1e-12);
    }
  }
}

// ---- Refusals ------------------------------------------------------------------

void ExpectOneLineNaming(const std::string& message, const std::vector<std::string>& parts) {
  EXPECT_EQ(message.find('\n'), std::string::npos) << message;
  for (const std::string& part : parts) {
    EXPECT_NE(message.find(part), std::string::npos) << "'" << part << "' not in: " << message;
  }
}

TEST(MotionClip, RefusesMissingFilesAndFilesWithoutAnimation) {
  const std::string missing = kBvhDir + "no_such_clip.bvh";
  EXPECT_EQ(ErrorOf([&] { MotionClip::Load(missing); }), missing + ": no such file");
  EXPECT_EQ(ErrorOf([&] { MotionClip::Load(kBvhDir); }), kBvhDir + ": not a regular file");

  const std::filesystem::path dir = std::filesystem::path(MIMIC_TEST_TMP_DIR) / "motion_capture";
  std::filesystem::create_directories(dir);
  const std::string mesh = (dir / "triangle.obj").string();
  std::ofstream(mesh) << "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
  EXPECT_EQ(ErrorOf([&] { MotionClip::Load(mesh); }), mesh + ": no animation");

  // A BVH that stops after its hierarchy: assimp refuses it, we say so.
  const std::string cut = (dir / "no_motion.bvh").string();
  std::ofstream(cut) << "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 3 Zrotation Xrotation "
                        "Yrotation\n  End Site\n  {\n    OFFSET 0 1 0\n  }\n}\n";
  ExpectOneLineNaming(ErrorOf([&] { MotionClip::Load(cut); }),
                      {cut + ": assimp cannot read it", "MOTION"});
}

TEST(SampleMotion, RefusesWhatItCannotSample) {
  const MotionClip clip = MotionClip::Load(kCmu);
  const Model& model = RightArm();
  const auto error = [&](const std::function<void(MotionSource*)>& change, int frames = 10,
                         double fps = 30) {
    MotionSource source = CmuRightArm();
    change(&source);
    return ErrorOf([&] { SampleMotion(clip, source, model, frames, fps); });
  };
  EXPECT_EQ(error([](MotionSource*) {}), "");
  EXPECT_EQ(error([](MotionSource* s) { s->joint_nodes["elbow"] = "RightForArm"; }),
            kCmu + ": joint_nodes.elbow: no node 'RightForArm' in the skeleton");
  ExpectOneLineNaming(error([](MotionSource* s) { s->joint_nodes.erase("wrist"); }),
                      {kCmu + ": joint_nodes: ", "'wrist'"});
  ExpectOneLineNaming(error([](MotionSource* s) { s->joint_nodes["knee"] = "RightLeg"; }),
                      {kCmu + ": joint_nodes.knee: ", "'knee'"});
  // RightForeArm is no fixed point of RightShoulder's frame: RightArm turns between.
  ExpectOneLineNaming(error([](MotionSource* s) { s->joint_nodes["shoulder"] = "RightShoulder"; }),
                      {kCmu + ": joint_nodes: ", "'RightShoulder'", "'RightForeArm'", "not rigid"});
  // CMU's RightShoulder sits on Spine1 itself (OFFSET 0 0 0).
  ExpectOneLineNaming(error([](MotionSource* s) {
                        s->joint_nodes = {{"shoulder", "Spine1"},
                                          {"elbow", "RightShoulder"},
                                          {"wrist", "RightArm"}};
                      }),
                      {kCmu + ": joint_nodes: ", "'Spine1'", "'RightShoulder'", "zero length"});
  ExpectOneLineNaming(error([](MotionSource* s) { s->start = 100; }),
                      {kCmu + ": start: 100 s is past the clip's end"});
  ExpectOneLineNaming(error([](MotionSource* s) { s->start = -1; }), {kCmu + ": start: "});
  ExpectOneLineNaming(error([](MotionSource* s) { s->time_scale = 0; }),
                      {kCmu + ": time_scale: must be positive"});
  ExpectOneLineNaming(error([](MotionSource* s) { s->unit_scale = -1; }),
                      {kCmu + ": unit_scale: must be positive"});
  ExpectOneLineNaming(error([](MotionSource*) {}, 0), {kCmu + ": frames: must be positive"});
  ExpectOneLineNaming(error([](MotionSource*) {}, 10, 0), {kCmu + ": fps: must be positive"});

  // Frames that run past the end: the message says how many fit, and they do.
  const auto from_20 = [](MotionSource* s) { s->start = 20; };
  const std::string too_many = error(from_20, 1000);
  ExpectOneLineNaming(too_many, {kCmu + ": frames: 1000 frames at 30 fps", "past the clip's end"});
  const size_t at = too_many.rfind("; ");
  ASSERT_NE(at, std::string::npos);
  const int fit = std::stoi(too_many.substr(at + 2));
  EXPECT_EQ(fit, static_cast<int>(std::floor((clip.duration() - 20) * 30)) + 1);
  EXPECT_EQ(error(from_20, fit), "");
  EXPECT_NE(error(from_20, fit + 1), "");
}

}  // namespace
}  // namespace mimic
