#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "mimic/core/error.h"
#include "mimic/model/model.h"

namespace mimic {
namespace {

const std::string kArm = std::string(MIMIC_DATA_DIR) + "/models/right_arm.yaml";
const std::string kArmHand = std::string(MIMIC_DATA_DIR) + "/models/right_arm_hand.yaml";

std::string WriteFile(const std::string& name, const std::string& text) {
  const std::string dir = std::string(MIMIC_TEST_TMP_DIR) + "/model";
  std::filesystem::create_directories(dir);
  const std::string path = dir + "/" + name;
  std::ofstream(path) << text;
  return path;
}

// Expects LoadModel to throw an Error that names the file and the field.
void ExpectRefused(const std::string& name, const std::string& text, const std::string& field) {
  const std::string path = WriteFile(name, text);
  try {
    LoadModel(path);
    FAIL() << name << " was accepted";
  } catch (const Error& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find(path), std::string::npos) << message;
    EXPECT_NE(message.find(field), std::string::npos) << message;
    EXPECT_EQ(message.find('\n'), std::string::npos) << message;
  }
}

constexpr char kCone[] =
    "{ primitive: truncated_cone, radius_proximal: 0.05, radius_distal: 0.04 }";

std::string Links(const std::string& body) { return "%YAML:1.0\n---\nname: test\nlinks:\n" + body; }

TEST(Model, LoadsTheBundledArm) {
  const Model model = LoadModel(kArm);
  ASSERT_EQ(model.links.size(), 2u);
  EXPECT_EQ(model.links[0].name, "upper_arm");
  EXPECT_EQ(model.links[0].parent, -1);
  EXPECT_EQ(model.links[1].name, "forearm");
  EXPECT_EQ(model.links[1].parent, 0);
  EXPECT_EQ(model.JointNames(), (std::vector<std::string>{"shoulder", "elbow", "wrist"}));
  EXPECT_TRUE(model.links[1].joint_in_parent.isApprox(Eigen::Vector3d(0, 0, 0.30)));
  for (const Link& link : model.links) {
    EXPECT_GT(link.mesh.triangles.size(), 100u);
    EXPECT_TRUE(link.mesh.HasUvs());
  }
  const Model with_hand = LoadModel(kArmHand);
  EXPECT_EQ(with_hand.JointNames(),
            (std::vector<std::string>{"shoulder", "elbow", "wrist", "fingertips"}));
}

TEST(Model, ForwardKinematicsOfAKnownPose) {
  const Model model = LoadModel(kArm);
  Articulation a = ZeroArticulation(model);
  // Upper arm straight down the image (link z = camera y), link x = camera z.
  Eigen::Matrix3d r;
  r.col(0) = Eigen::Vector3d(0, 0, 1);
  r.col(1) = Eigen::Vector3d(1, 0, 0);
  r.col(2) = Eigen::Vector3d(0, 1, 0);
  a.cam_from_root = Rigid3d(r, Eigen::Vector3d(0.1, -0.2, 1.5));
  // Elbow bent by 90 degrees about the link x axis (the optical axis): the
  // forearm's z goes from camera +y to R_x(-90) z = (0, 1, 0) in link frame,
  // which is camera +x.
  a.joint_rotations[1] = Eigen::Vector3d(-M_PI / 2, 0, 0);
  const ModelPose pose = ForwardKinematics(model, a);
  const std::vector<JointPosition> joints = JointPositions(model, pose);
  ASSERT_EQ(joints.size(), 3u);
  EXPECT_EQ(joints[0].name, "shoulder");
  EXPECT_TRUE(joints[0].position_in_cam.isApprox(Eigen::Vector3d(0.1, -0.2, 1.5)));
  EXPECT_EQ(joints[1].name, "elbow");
  EXPECT_LT((joints[1].position_in_cam - Eigen::Vector3d(0.1, 0.1, 1.5)).norm(), 1e-12);
  EXPECT_EQ(joints[2].name, "wrist");
  EXPECT_LT((joints[2].position_in_cam - Eigen::Vector3d(0.36, 0.1, 1.5)).norm(), 1e-12);
  // The forearm's frame keeps its x along the optical axis.
  EXPECT_LT((pose.cam_from_link[1].rotation.col(0) - Eigen::Vector3d(0, 0, 1)).norm(), 1e-12);
}

TEST(Model, RestRotationAndJointOffsetAreApplied) {
  const std::string path = WriteFile(
      "rest.yaml",
      Links(std::string("  - { name: a, joint: j0, end: j1, length: 0.2, mesh: ") + kCone +
            " }\n"
            "  - { name: b, parent: a, joint: j1, end: j2, length: 0.1, joint_in_parent: [0.01, 0, "
            "0.2],"
            " rest_rotation: [1.5707963267948966, 0, 0], mesh: " +
            kCone + " }\n"));
  const Model model = LoadModel(path);
  const ModelPose pose = ForwardKinematics(model, ZeroArticulation(model));
  const std::vector<JointPosition> joints = JointPositions(model, pose);
  // R_x(90) maps z to -y: the end of b is 0.1 along -y from its joint.
  EXPECT_LT((joints[2].position_in_cam - Eigen::Vector3d(0.01, -0.1, 0.2)).norm(), 1e-12);
}

TEST(Model, ChildrenListedBeforeParentsAreReordered) {
  const std::string path = WriteFile(
      "order.yaml",
      Links(
          std::string("  - { name: hand, parent: forearm, joint: wrist, length: 0.1, mesh: ") +
          kCone +
          " }\n  - { name: forearm, parent: upper, joint: elbow, end: wrist, length: 0.2, mesh: " +
          kCone + " }\n  - { name: upper, joint: shoulder, end: elbow, length: 0.3, mesh: " +
          kCone + " }\n"));
  const Model model = LoadModel(path);
  ASSERT_EQ(model.links.size(), 3u);
  EXPECT_EQ(model.links[0].name, "upper");
  EXPECT_EQ(model.links[1].name, "forearm");
  EXPECT_EQ(model.links[2].name, "hand");
  EXPECT_EQ(model.links[2].parent, 1);
  EXPECT_TRUE(model.links[2].joint_in_parent.isApprox(Eigen::Vector3d(0, 0, 0.2)));
}

TEST(Model, SaveAndLoadRoundTrip) {
  const Model model = LoadModel(kArmHand);
  const std::string path = std::string(MIMIC_TEST_TMP_DIR) + "/model/saved.yaml";
  std::filesystem::create_directories(std::string(MIMIC_TEST_TMP_DIR) + "/model");
  SaveModel(model, path);
  const Model back = LoadModel(path);
  ASSERT_EQ(back.links.size(), model.links.size());
  for (size_t i = 0; i < model.links.size(); ++i) {
    const Link& a = model.links[i];
    const Link& b = back.links[i];
    EXPECT_EQ(a.name, b.name);
    EXPECT_EQ(a.parent, b.parent);
    EXPECT_EQ(a.joint, b.joint);
    EXPECT_EQ(a.end_joint, b.end_joint);
    EXPECT_DOUBLE_EQ(a.length, b.length);
    EXPECT_TRUE(a.joint_in_parent.isApprox(b.joint_in_parent));
    EXPECT_EQ(a.mesh.vertices.size(), b.mesh.vertices.size());
    EXPECT_EQ(a.mesh_source.primitive.type, b.mesh_source.primitive.type);
  }
}

TEST(Model, ScalingToAPersonMovesTheChildJointAndTheSurface) {
  const Model model = LoadModel(kArm);
  const Model scaled = ScaleModel(model, {{"upper_arm", {0.34, 0.055, 0.045}}});
  EXPECT_DOUBLE_EQ(scaled.links[0].length, 0.34);
  EXPECT_TRUE(scaled.links[1].joint_in_parent.isApprox(Eigen::Vector3d(0, 0, 0.34)));
  const Eigen::AlignedBox3d box = scaled.links[0].mesh.Bounds();
  // A capsule reaches a radius beyond each joint.
  EXPECT_NEAR(box.max().z(), 0.34 + 0.045, 1e-3);
  EXPECT_NEAR(box.min().z(), -0.055, 1e-3);
  EXPECT_NEAR(box.max().x(), 0.055, 1e-3);
  EXPECT_DOUBLE_EQ(scaled.links[1].length, model.links[1].length);
  EXPECT_THROW(ScaleModel(model, {{"tail", {0.3, 0, 0}}}), Error);
  EXPECT_THROW(ScaleModel(model, {{"forearm", {0.0, 0, 0}}}), Error);
}

TEST(Model, BadModelsAreRefusedNamingTheField) {
  const std::string a =
      std::string("  - { name: a, joint: j0, end: j1, length: 0.2, mesh: ") + kCone + " }\n";
  ExpectRefused(
      "unknown_parent.yaml",
      Links(a + "  - { name: b, parent: nobody, joint: j1, length: 0.2, mesh: " + kCone + " }\n"),
      "links[1].parent");
  ExpectRefused(
      "cycle.yaml",
      Links(a + "  - { name: b, parent: c, joint: j1, length: 0.2, mesh: " + kCone + " }\n" +
            "  - { name: c, parent: b, joint: j2, length: 0.2, mesh: " + kCone + " }\n"),
      "cycle");
  ExpectRefused(
      "zero_length.yaml",
      Links(a + "  - { name: b, parent: a, joint: j1, length: 0, mesh: " + kCone + " }\n"),
      "links[1].length");
  ExpectRefused("missing_mesh.yaml",
                Links(a + "  - { name: b, parent: a, joint: j1, length: 0.2,"
                          " mesh: { file: no_such_mesh.obj } }\n"),
                "links[1].mesh.file");
  ExpectRefused(
      "duplicate.yaml",
      Links(a + "  - { name: a, parent: a, joint: j1, length: 0.2, mesh: " + kCone + " }\n"),
      "links[1].name");
  ExpectRefused("two_roots.yaml",
                Links(a + "  - { name: b, joint: j1, length: 0.2, mesh: " + kCone + " }\n"),
                "links[1].parent");
  ExpectRefused("bad_primitive.yaml",
                Links("  - { name: a, joint: j0, length: 0.2, mesh: { primitive: cube, "
                      "radius_proximal: 1 } }\n"),
                "links[0].mesh.primitive");
  ExpectRefused("bad_radius.yaml",
                Links("  - { name: a, joint: j0, length: 0.2, mesh: { primitive: capsule, "
                      "radius_proximal: -1 } }\n"),
                "links[0].mesh.radius_proximal");
  ExpectRefused(
      "nan_length.yaml",
      Links(std::string("  - { name: a, joint: j0, length: .nan, mesh: ") + kCone + " }\n"),
      "links[0].length");
  ExpectRefused("no_links.yaml", "%YAML:1.0\n---\nname: x\n", "links");
  ExpectRefused("malformed.yaml", "%YAML:1.0\n---\nlinks: [ { name: a, joint: \n", "YAML");
  try {
    LoadModel("/no/such/model.yaml");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("/no/such/model.yaml"), std::string::npos);
  }
}

// A 130-byte file asked for a capsule of 4096 x 4096 (20 s, over 2 GB):
// the whole model's primitives are bounded, the link's mesh named.
TEST(Model, PrimitivesTooFineToRenderAreRefused) {
  ExpectRefused("huge_capsule.yaml",
                Links("  - { name: a, joint: j, length: 0.3, mesh: { primitive: capsule, "
                      "radius_proximal: 0.05, segments: 4096, rings: 4096 } }\n"),
                "links[0].mesh: the primitives need up to");
  std::string many;
  for (int i = 0; i < 40; ++i) {
    many += "  - { name: l" + std::to_string(i) + ", joint: j" + std::to_string(i) +
            (i > 0 ? ", parent: l" + std::to_string(i - 1) : std::string()) +
            ", length: 0.1, mesh: { primitive: ellipsoid, radius_proximal: 0.05, segments: 512, "
            "rings: 256 } }\n";
  }
  ExpectRefused("many_fine_links.yaml", Links(many), "links[10].mesh");
}

// Thousands of links: resolving the parents takes count^2 steps and the
// depth-first ordering recurses once per link of a chain. At most 256 links
// (so no chain is deeper), refused before anything is allocated per link.
TEST(Model, ModelsWithMoreThan256LinksAreRefused) {
  auto chain = [](int links) {
    std::string text;
    for (int i = 0; i < links; ++i) {
      text += "  - { name: l" + std::to_string(i) + ", joint: j" + std::to_string(i) +
              (i > 0 ? ", parent: l" + std::to_string(i - 1) : std::string()) +
              ", length: 0.01, mesh: { primitive: capsule, radius_proximal: 0.005, segments: 3, "
              "rings: 1 } }\n";
    }
    return Links(text);
  };
  const Model longest = LoadModel(WriteFile("chain_256.yaml", chain(kMaxModelLinks)));
  ASSERT_EQ(longest.links.size(), 256u);
  EXPECT_EQ(longest.links.back().parent, 254);
  ExpectRefused("chain_257.yaml", chain(kMaxModelLinks + 1), "links: 257 links, more than 256");
  // 100,000 links: refused as quickly (the chain would recurse 100,000 deep).
  ExpectRefused("chain_100000.yaml", chain(100000), "links: 100000 links, more than 256");
}

TEST(Model, AMeshFileIsLoadedRelativeToTheModel) {
  const std::string dir = std::string(MIMIC_TEST_TMP_DIR) + "/model";
  std::filesystem::create_directories(dir);
  // A unit right tetrahedron, outward-oriented.
  std::ofstream(dir + "/tetra.obj") << "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n"
                                       "f 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";
  const std::string path = WriteFile(
      "file_mesh.yaml",
      Links("  - { name: a, joint: j0, length: 0.2, mesh: { file: tetra.obj, scale: 0.1 } }\n"));
  const Model model = LoadModel(path);
  EXPECT_EQ(model.links[0].mesh.triangles.size(), 4u);
  EXPECT_NEAR(model.links[0].mesh.Bounds().max().z(), 0.1, 1e-12);
}

}  // namespace
}  // namespace mimic
