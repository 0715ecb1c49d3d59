// Triangle meshes in link coordinates: loaded from any format assimp reads,
// or generated as the limb primitives an anthropometric model is built of.
//
// Primitive convention: a limb runs along +z of its link frame, from its
// proximal joint at z = 0 to its distal joint at z = length. Texture
// coordinates: u = azimuth / (2 pi) around the axis (atan2(y, x), from +x
// towards +y), v = position along the limb (0 proximal, 1 distal).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>  // Eigen::AlignedBox3d
#include <string>
#include <vector>

namespace mimic {

struct TriangleMesh {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector3d> normals;    // per vertex, unit, outward; may be empty
  std::vector<Eigen::Vector2d> uvs;        // per vertex; may be empty
  std::vector<Eigen::Vector3i> triangles;  // counter-clockwise seen from outside

  bool HasNormals() const { return !vertices.empty() && normals.size() == vertices.size(); }
  bool HasUvs() const { return !vertices.empty() && uvs.size() == vertices.size(); }
  double SurfaceArea() const;
  // Signed volume enclosed (positive for an outward-oriented closed mesh).
  double Volume() const;
  Eigen::AlignedBox3d Bounds() const;
  // Multiplies the coordinates axis by axis; normals are transformed by the
  // inverse transpose and renormalised.
  void Scale(const Eigen::Vector3d& factors);
};

// Loads every mesh of a scene file with its node transforms applied,
// triangulated, with per-vertex normals (generated when the file has none)
// and the first UV channel. Throws mimic::Error naming the file when it is
// missing, unreadable, or holds no triangles.
TriangleMesh LoadMesh(const std::string& path);

enum class PrimitiveType { kTruncatedCone, kCapsule, kEllipsoid };

// A limb shape by its dimensions (metres). The truncated cone and the capsule
// have radius_proximal at z = 0 and radius_distal at z = length; the capsule
// closes both ends with hemispheres centred on the joints (so it reaches
// beyond them), the cone with flat caps. The ellipsoid spans z in
// [0, length] with semi-axes radius_proximal (x) and radius_distal (y).
// With unequal radii the capsule is the convex hull of the two joint spheres:
// its side is tangent to both, so its caps are a little more and a little less
// than hemispheres (see MakeCapsule in mesh.cc).
struct Primitive {
  PrimitiveType type = PrimitiveType::kTruncatedCone;
  double length = 0;
  double radius_proximal = 0;
  double radius_distal = 0;
  int segments = 48;  // around the axis
  int rings = 32;     // along the axis
};

const char* PrimitiveTypeName(PrimitiveType type);
// "truncated_cone", "capsule" or "ellipsoid"; false when unknown.
bool ParsePrimitiveType(const std::string& name, PrimitiveType* type);

// Closed, outward-oriented mesh with normals and UVs. Dimensions must be
// positive (asserted; validate user input before).
TriangleMesh MakePrimitive(const Primitive& primitive);
TriangleMesh MakeTruncatedCone(double length, double radius_proximal, double radius_distal,
                               int segments = 48, int rings = 32);
TriangleMesh MakeCapsule(double length, double radius_proximal, double radius_distal,
                         int segments = 48, int rings = 32);
TriangleMesh MakeEllipsoid(double length, double radius_x, double radius_y, int segments = 48,
                           int rings = 32);

}  // namespace mimic
