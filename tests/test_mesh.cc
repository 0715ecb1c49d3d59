#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "mimic/core/error.h"
#include "mimic/model/mesh.h"

namespace mimic {
namespace {

constexpr double kPi = 3.14159265358979323846;

std::string Model(const std::string& relative) {
  return std::string(MIMIC_ASSIMP_MODELS_DIR) + "/" + relative;
}

std::string TmpDir() {
  const std::string dir = std::string(MIMIC_TEST_TMP_DIR) + "/mesh";
  std::filesystem::create_directories(dir);
  return dir;
}

std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  EXPECT_TRUE(in) << path;
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

void WriteText(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  ASSERT_TRUE(out) << path;
}

// --- Counts read from the files themselves, independently of assimp. ---

// OBJ: a face of n corners becomes n - 2 triangles.
int ObjTriangleCount(const std::string& path) {
  std::istringstream in(ReadText(path));
  int triangles = 0;
  for (std::string line; std::getline(in, line);) {
    std::istringstream words(line);
    std::string word;
    if (!(words >> word) || word != "f") continue;
    int corners = 0;
    while (words >> word) ++corners;
    triangles += corners - 2;
  }
  return triangles;
}

// PLY, ASCII or binary_little_endian: walks every element's properties in
// order and counts n - 2 triangles per face list of n indices.
int PlyTriangleCount(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  struct Property {
    bool list;
    std::string count_type, type;
  };
  struct Element {
    std::string name;
    int count;
    std::vector<Property> properties;
  };
  std::vector<Element> elements;
  std::string format;
  for (std::string line; std::getline(in, line) && line.rfind("end_header", 0) != 0;) {
    std::istringstream words(line);
    std::string word;
    words >> word;
    if (word == "format") {
      words >> format;
    } else if (word == "element") {
      Element e;
      words >> e.name >> e.count;
      elements.push_back(e);
    } else if (word == "property") {
      Property p{false, "", ""};
      words >> p.type;
      if (p.type == "list") {
        p.list = true;
        words >> p.count_type >> p.type;
      }
      elements.back().properties.push_back(p);
    }
  }
  EXPECT_TRUE(format == "ascii" || format == "binary_little_endian") << format;
  const bool ascii = format == "ascii";
  auto size_of = [](const std::string& t) {
    if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
    if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
    if (t == "double" || t == "float64") return 8;
    return 4;  // int, uint, float and their sized names
  };
  // Reads one value; only list counts are needed as numbers (unsigned here).
  auto read = [&](const std::string& type) -> double {
    if (ascii) {
      double value = 0;
      in >> value;
      return value;
    }
    unsigned char bytes[8] = {};
    in.read(reinterpret_cast<char*>(bytes), size_of(type));
    uint64_t value = 0;
    for (int i = size_of(type) - 1; i >= 0; --i) value = value << 8 | bytes[i];
    return static_cast<double>(value);
  };
  int triangles = 0;
  for (const Element& e : elements) {
    for (int i = 0; i < e.count; ++i) {
      for (const Property& p : e.properties) {
        const int n = p.list ? static_cast<int>(read(p.count_type)) : 1;
        for (int k = 0; k < n; ++k) read(p.type);
        if (p.list && e.name == "face") triangles += n - 2;
      }
    }
  }
  EXPECT_TRUE(in) << path;
  return triangles;
}

int CountOccurrences(const std::string& text, const std::string& word) {
  int count = 0;
  for (size_t at = text.find(word); at != std::string::npos; at = text.find(word, at + 1)) {
    ++count;
  }
  return count;
}

// Binary STL: the facet count in the header, checked against the file size.
int BinaryStlTriangleCount(const std::string& path) {
  const std::string bytes = ReadText(path);
  EXPECT_GE(bytes.size(), 84u);
  uint32_t count = 0;
  std::memcpy(&count, bytes.data() + 80, 4);
  EXPECT_EQ(bytes.size(), 84 + 50 * static_cast<size_t>(count)) << path;
  return static_cast<int>(count);
}

struct ColladaCounts {
  int triangles = 0;
  int corners = 0;  // distinct index tuples: assimp's vertices after joining
};

// <triangles> and <polylist> primitives: triangles from the vertex counts,
// distinct corners from the interleaved index tuples of <p>.
ColladaCounts CountCollada(const std::string& path) {
  const std::string text = ReadText(path);
  ColladaCounts counts;
  // The text between <tag> and </tag> in [from, to), as numbers.
  auto numbers = [&](const std::string& tag, size_t from, size_t to) {
    std::vector<int> values;
    const size_t begin = text.find("<" + tag + ">", from);
    if (begin >= to) return values;
    const size_t end = text.find("</" + tag + ">", begin);
    std::istringstream in(text.substr(begin + tag.size() + 2, end - begin - tag.size() - 2));
    for (int v; in >> v;) values.push_back(v);
    return values;
  };
  for (const std::string kind : {"triangles", "polylist"}) {
    for (size_t at = text.find("<" + kind + " "); at != std::string::npos;
         at = text.find("<" + kind + " ", at + 1)) {
      const size_t end = text.find("</" + kind + ">", at);
      // Inputs interleave their indices; the stride is the largest offset + 1.
      int stride = 0;
      const std::string offset = "offset=\"";
      for (size_t o = text.find(offset, at); o < end; o = text.find(offset, o + 1)) {
        stride = std::max(stride, std::stoi(text.substr(o + offset.size())) + 1);
      }
      const std::vector<int> p = numbers("p", at, end);
      std::vector<int> vcount = numbers("vcount", at, end);
      if (kind == "triangles") vcount.assign(p.size() / stride / 3, 3);
      for (int n : vcount) counts.triangles += n - 2;
      std::set<std::vector<int>> tuples;
      for (size_t i = 0; i + stride <= p.size(); i += stride) {
        tuples.emplace(p.begin() + i, p.begin() + i + stride);
      }
      counts.corners += static_cast<int>(tuples.size());
    }
  }
  return counts;
}

// --- Mesh properties. ---

using Key = std::array<double, 3>;
Key KeyOf(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

void ExpectValidIndices(const TriangleMesh& mesh) {
  for (const Eigen::Vector3i& t : mesh.triangles) {
    for (int k = 0; k < 3; ++k) {
      ASSERT_GE(t[k], 0);
      ASSERT_LT(t[k], static_cast<int>(mesh.vertices.size()));
    }
  }
}

// Closed and consistently oriented, by vertex position (so duplicated seam
// and cap vertices count as one): every directed edge is used by exactly one
// triangle and its reverse by exactly one other.
void ExpectClosed(const TriangleMesh& mesh) {
  std::map<std::pair<Key, Key>, int> uses;
  for (const Eigen::Vector3i& t : mesh.triangles) {
    for (int k = 0; k < 3; ++k) {
      ++uses[{KeyOf(mesh.vertices[t[k]]), KeyOf(mesh.vertices[t[(k + 1) % 3]])}];
    }
  }
  int bad = 0;
  for (const auto& [edge, count] : uses) {
    const auto reverse = uses.find({edge.second, edge.first});
    if (count != 1 || reverse == uses.end() || reverse->second != 1) ++bad;
  }
  EXPECT_EQ(bad, 0) << "of " << uses.size() << " directed edges";
}

void ExpectUnitNormals(const TriangleMesh& mesh) {
  ASSERT_TRUE(mesh.HasNormals());
  for (const Eigen::Vector3d& n : mesh.normals) ASSERT_NEAR(n.norm(), 1, 1e-9) << n.transpose();
}

Eigen::Vector3d FaceNormal(const TriangleMesh& mesh, const Eigen::Vector3i& t) {
  return (mesh.vertices[t[1]] - mesh.vertices[t[0]])
      .cross(mesh.vertices[t[2]] - mesh.vertices[t[0]])
      .normalized();
}

// Flat shading: every corner's normal is its triangle's (counter-clockwise)
// face normal.
void ExpectFlatNormals(const TriangleMesh& mesh) {
  ASSERT_TRUE(mesh.HasNormals());
  for (const Eigen::Vector3i& t : mesh.triangles) {
    const Eigen::Vector3d face = FaceNormal(mesh, t);
    for (int k = 0; k < 3; ++k) {
      ASSERT_NEAR((mesh.normals[t[k]] - face).norm(), 0, 1e-6)
          << mesh.normals[t[k]].transpose() << " vs " << face.transpose();
    }
  }
}

// Vertex normals on the same side as their faces: the winding is
// counter-clockwise seen from where the normals point.
void ExpectNormalsAgreeWithWinding(const TriangleMesh& mesh) {
  for (const Eigen::Vector3i& t : mesh.triangles) {
    const Eigen::Vector3d face = FaceNormal(mesh, t);
    for (int k = 0; k < 3; ++k) ASSERT_GT(mesh.normals[t[k]].dot(face), 0);
  }
}

void ExpectBounds(const TriangleMesh& mesh, const Eigen::Vector3d& min, const Eigen::Vector3d& max,
                  double tolerance) {
  const Eigen::AlignedBox3d box = mesh.Bounds();
  EXPECT_NEAR((box.min() - min).cwiseAbs().maxCoeff(), 0, tolerance) << box.min().transpose();
  EXPECT_NEAR((box.max() - max).cwiseAbs().maxCoeff(), 0, tolerance) << box.max().transpose();
}

// The unit cube [0, 1]^3 as 12 outward triangles.
std::vector<std::array<Eigen::Vector3d, 3>> UnitCubeTriangles() {
  std::vector<std::array<Eigen::Vector3d, 3>> triangles;
  for (int axis = 0; axis < 3; ++axis) {
    for (int side = 0; side < 2; ++side) {
      const Eigen::Vector3d normal = (side ? 1.0 : -1.0) * Eigen::Vector3d::Unit(axis);
      const Eigen::Vector3d u = Eigen::Vector3d::Unit((axis + 1) % 3);
      const Eigen::Vector3d w = Eigen::Vector3d::Unit((axis + 2) % 3);
      const Eigen::Vector3d base = side * Eigen::Vector3d::Unit(axis);
      std::array<Eigen::Vector3d, 3> a{base, base + u, base + u + w};
      std::array<Eigen::Vector3d, 3> b{base, base + u + w, base + w};
      if ((a[1] - a[0]).cross(a[2] - a[0]).dot(normal) < 0) {
        std::swap(a[1], a[2]);
        std::swap(b[1], b[2]);
      }
      triangles.push_back(a);
      triangles.push_back(b);
    }
  }
  return triangles;
}

// --- Loading: each format, with counts from the file. ---

TEST(LoadMesh, ObjBox) {
  const std::string path = Model("OBJ/box.obj");
  const TriangleMesh mesh = LoadMesh(path);
  EXPECT_EQ(static_cast<int>(mesh.triangles.size()), ObjTriangleCount(path));
  EXPECT_EQ(mesh.triangles.size(), 12u);  // 6 quads
  // No normals in the file: generated flat across the 90 degree edges, so
  // 6 faces x 4 corners.
  EXPECT_EQ(mesh.vertices.size(), 24u);
  EXPECT_FALSE(mesh.HasUvs());  // no vt lines
  ExpectValidIndices(mesh);
  ExpectBounds(mesh, Eigen::Vector3d::Constant(-0.5), Eigen::Vector3d::Constant(0.5), 1e-12);
  ExpectUnitNormals(mesh);
  ExpectFlatNormals(mesh);
  ExpectClosed(mesh);
  EXPECT_NEAR(mesh.Volume(), 1, 1e-12);
  EXPECT_NEAR(mesh.SurfaceArea(), 6, 1e-12);
}

TEST(LoadMesh, ObjMergesMeshesAndKeepsUvs) {
  // 19 groups and 4 materials: assimp makes several meshes of it.
  const std::string path = Model("OBJ/spider.obj");
  const TriangleMesh mesh = LoadMesh(path);
  EXPECT_EQ(static_cast<int>(mesh.triangles.size()), ObjTriangleCount(path));
  EXPECT_EQ(mesh.triangles.size(), 1368u);
  EXPECT_TRUE(mesh.HasUvs());
  ExpectValidIndices(mesh);
  ExpectUnitNormals(mesh);
}

TEST(LoadMesh, ObjDropsPointsAndLines) {
  // Points (p), lines (l) and faces (f) over one set of cube corners.
  const std::string path = Model("OBJ/testmixed.obj");
  const TriangleMesh mesh = LoadMesh(path);
  EXPECT_EQ(static_cast<int>(mesh.triangles.size()), ObjTriangleCount(path));
  EXPECT_EQ(mesh.triangles.size(), 12u);
  EXPECT_EQ(mesh.vertices.size(), 24u);
  ExpectClosed(mesh);
  EXPECT_NEAR(mesh.Volume(), 1, 1e-12);
}

TEST(LoadMesh, UvsOnlyWhenEveryMeshHasThem) {
  // Two objects, only the first with texture coordinates.
  const std::string path = TmpDir() + "/half_textured.obj";
  WriteText(path,
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nvt 0 0\nvt 1 0\nvt 0 1\n"
            "o textured\nf 1/1 3/3 2/2\n"
            "o plain\nf 1 2 4\n");
  const TriangleMesh mesh = LoadMesh(path);
  EXPECT_EQ(mesh.triangles.size(), 2u);
  EXPECT_TRUE(mesh.uvs.empty());

  const std::string textured = TmpDir() + "/textured.obj";
  WriteText(textured, "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n");
  const TriangleMesh with_uvs = LoadMesh(textured);
  ASSERT_TRUE(with_uvs.HasUvs());
  for (size_t i = 0; i < with_uvs.vertices.size(); ++i) {
    // vt k sits at the position of v k here: (0,0), (1,0), (0,1).
    EXPECT_NEAR((with_uvs.uvs[i] - with_uvs.vertices[i].head<2>()).norm(), 0, 1e-12);
  }
}

TEST(LoadMesh, GeneratedNormalsAreSmoothAcrossShallowEdges) {
  // An icosahedron: the faces around a corner are at most 70 degrees apart,
  // below the crease angle, so one vertex per corner with, by symmetry, the
  // radial normal. The faces are the triples at mutual distance 2.
  const double phi = (1 + std::sqrt(5.0)) / 2;
  std::vector<Eigen::Vector3d> corners;
  for (double s : {-1.0, 1.0}) {
    for (double t : {-phi, phi}) {
      corners.emplace_back(0, s, t);
      corners.emplace_back(s, t, 0);
      corners.emplace_back(t, 0, s);
    }
  }
  std::ostringstream obj;
  obj.precision(17);
  for (const Eigen::Vector3d& c : corners)
    obj << "v " << c.x() << " " << c.y() << " " << c.z() << "\n";
  int faces = 0;
  auto edge = [&](size_t i, size_t j) {
    return std::abs((corners[i] - corners[j]).norm() - 2) < 1e-9;
  };
  for (size_t i = 0; i < corners.size(); ++i) {
    for (size_t j = i + 1; j < corners.size(); ++j) {
      for (size_t k = j + 1; k < corners.size(); ++k) {
        if (!edge(i, j) || !edge(j, k) || !edge(i, k)) continue;
        const bool outward =
            (corners[j] - corners[i]).cross(corners[k] - corners[i]).dot(corners[i]) > 0;
        obj << "f " << i + 1 << " " << (outward ? j : k) + 1 << " " << (outward ? k : j) + 1
            << "\n";
        ++faces;
      }
    }
  }
  ASSERT_EQ(faces, 20);
  const std::string path = TmpDir() + "/icosahedron.obj";
  WriteText(path, obj.str());
  const TriangleMesh mesh = LoadMesh(path);
  EXPECT_EQ(mesh.vertices.size(), 12u);
  EXPECT_EQ(mesh.triangles.size(), 20u);
  ExpectUnitNormals(mesh);
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    EXPECT_NEAR((mesh.normals[i] - mesh.vertices[i].normalized()).norm(), 0, 1e-6);  // floats
  }
  ExpectClosed(mesh);
  ExpectNormalsAgreeWithWinding(mesh);
}

TEST(LoadMesh, PlyAscii) {
  const std::string path = Model("PLY/cube.ply");
  const TriangleMesh mesh = LoadMesh(path);
  EXPECT_EQ(static_cast<int>(mesh.triangles.size()), PlyTriangleCount(path));
  EXPECT_EQ(mesh.triangles.size(), 12u);  // element face 6, all quads
  // The file shares 8 corners between faces and has no normals: generated
  // flat, which splits each corner into its 3 faces.
  EXPECT_EQ(mesh.vertices.size(), 24u);
  ExpectBounds(mesh, Eigen::Vector3d::Zero(), Eigen::Vector3d::Ones(), 1e-12);
  ExpectUnitNormals(mesh);
  ExpectFlatNormals(mesh);
  ExpectClosed(mesh);
  EXPECT_NEAR(mesh.Volume(), 1, 1e-12);
}

TEST(LoadMesh, PlyBinary) {
  const std::string path = Model("PLY/cube_binary.ply");
  ASSERT_NE(ReadText(path).find("format binary_little_endian"), std::string::npos);
  const TriangleMesh mesh = LoadMesh(path);
  EXPECT_EQ(static_cast<int>(mesh.triangles.size()), PlyTriangleCount(path));
  EXPECT_EQ(mesh.triangles.size(), 12u);
  EXPECT_EQ(mesh.vertices.size(), 24u);  // 8 shared corners, split as above
  ExpectBounds(mesh, Eigen::Vector3d::Zero(), Eigen::Vector3d::Ones(), 1e-12);
  ExpectFlatNormals(mesh);
  ExpectClosed(mesh);
  EXPECT_NEAR(mesh.Volume(), 1, 1e-6);
}

TEST(LoadMesh, PlyWithNormalsAndUvs) {
  // 24 vertices with nx ny nz s t, 6 quads: a cube of side 2.
  const std::string path = Model("PLY/cube_uv.ply");
  const TriangleMesh mesh = LoadMesh(path);
  EXPECT_EQ(static_cast<int>(mesh.triangles.size()), PlyTriangleCount(path));
  EXPECT_EQ(mesh.vertices.size(), 24u);
  ASSERT_TRUE(mesh.HasUvs());
  for (const Eigen::Vector2d& uv : mesh.uvs) {
    EXPECT_GE(uv.minCoeff(), 0);
    EXPECT_LE(uv.maxCoeff(), 1);
  }
  ExpectBounds(mesh, Eigen::Vector3d::Constant(-1), Eigen::Vector3d::Constant(1), 1e-6);
  ExpectFlatNormals(mesh);
  EXPECT_NEAR(mesh.Volume(), 8, 1e-5);
}

TEST(LoadMesh, StlAscii) {
  const std::string path = Model("STL/Spider_ascii.stl");
  const std::string text = ReadText(path);
  ASSERT_EQ(text.rfind("solid", 0), 0u);
  const TriangleMesh mesh = LoadMesh(path);
  EXPECT_EQ(static_cast<int>(mesh.triangles.size()), CountOccurrences(text, "facet normal"));
  EXPECT_EQ(mesh.triangles.size(), 1368u);
  // Vertices: joined by position and facet normal, so between the distinct
  // positions and three per facet.
  std::set<std::string> positions;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    const size_t at = line.find("vertex");
    if (at != std::string::npos) positions.insert(line.substr(at));
  }
  EXPECT_GE(mesh.vertices.size(), positions.size());
  EXPECT_LE(mesh.vertices.size(), 3 * mesh.triangles.size());
  ExpectValidIndices(mesh);
  // 56 of its facets have zero normals, which must be repaired, not kept.
  ExpectUnitNormals(mesh);
  EXPECT_FALSE(mesh.HasUvs());
}

TEST(LoadMesh, StlBinary) {
  const std::string path = Model("STL/Spider_binary.stl");
  const TriangleMesh mesh = LoadMesh(path);
  EXPECT_EQ(static_cast<int>(mesh.triangles.size()), BinaryStlTriangleCount(path));
  EXPECT_EQ(mesh.triangles.size(), 1368u);
  EXPECT_LE(mesh.vertices.size(), 3 * mesh.triangles.size());
  ExpectValidIndices(mesh);
  ExpectUnitNormals(mesh);
  // The same spider as the ASCII file.
  const TriangleMesh ascii = LoadMesh(Model("STL/Spider_ascii.stl"));
  EXPECT_NEAR(mesh.Volume(), ascii.Volume(), 1e-4 * std::abs(ascii.Volume()));
}

// A unit cube written as STL, ASCII or binary: 6 faces x 4 corners after
// joining by position and facet normal.
TEST(LoadMesh, StlCubeExactCounts) {
  const auto cube = UnitCubeTriangles();
  const std::string ascii_path = TmpDir() + "/cube_ascii.stl";
  const std::string binary_path = TmpDir() + "/cube_binary.stl";
  {
    std::ostringstream text;
    text << "solid cube\n";
    for (const auto& t : cube) {
      const Eigen::Vector3d n = (t[1] - t[0]).cross(t[2] - t[0]).normalized();
      text << " facet normal " << n.x() << " " << n.y() << " " << n.z() << "\n  outer loop\n";
      for (const Eigen::Vector3d& v : t) {
        text << "   vertex " << v.x() << " " << v.y() << " " << v.z() << "\n";
      }
      text << "  endloop\n endfacet\n";
    }
    text << "endsolid cube\n";
    WriteText(ascii_path, text.str());

    std::string bytes(80, ' ');
    const uint32_t count = static_cast<uint32_t>(cube.size());
    bytes.append(reinterpret_cast<const char*>(&count), 4);
    for (const auto& t : cube) {
      const Eigen::Vector3d n = (t[1] - t[0]).cross(t[2] - t[0]).normalized();
      for (const Eigen::Vector3d& v : {n, t[0], t[1], t[2]}) {
        const float xyz[3] = {static_cast<float>(v.x()), static_cast<float>(v.y()),
                              static_cast<float>(v.z())};
        bytes.append(reinterpret_cast<const char*>(xyz), sizeof(xyz));
      }
      bytes.append(2, '\0');  // attribute byte count
    }
    WriteText(binary_path, bytes);
  }
  for (const std::string& path : {ascii_path, binary_path}) {
    SCOPED_TRACE(path);
    const TriangleMesh mesh = LoadMesh(path);
    EXPECT_EQ(mesh.triangles.size(), 12u);
    EXPECT_EQ(mesh.vertices.size(), 24u);
    ExpectBounds(mesh, Eigen::Vector3d::Zero(), Eigen::Vector3d::Ones(), 1e-12);
    ExpectFlatNormals(mesh);
    ExpectClosed(mesh);
    EXPECT_NEAR(mesh.Volume(), 1, 1e-12);
  }
}

TEST(LoadMesh, StlZeroFacetNormalIsRepaired) {
  const std::string path = TmpDir() + "/zero_normal.stl";
  WriteText(path,
            "solid t\n facet normal 0 0 0\n  outer loop\n   vertex 0 0 0\n   vertex 1 0 0\n"
            "   vertex 0 1 0\n  endloop\n endfacet\nendsolid t\n");
  const TriangleMesh mesh = LoadMesh(path);
  ASSERT_EQ(mesh.triangles.size(), 1u);
  ExpectUnitNormals(mesh);
  ExpectFlatNormals(mesh);  // +z, from the counter-clockwise winding
}

// BoxTextured (glTF sample model): one mesh whose accessors, read by hand from
// BoxTextured.gltf, hold 24 positions, normals and texcoords and 36 indices;
// its root node rotates by -90 degrees about x, which maps the box
// [-0.5, 0.5]^3 onto itself but turns its normals, so flat normals that match
// the faces show that the node transform reached the normals too.
void ExpectBoxTextured(const std::string& path) {
  const TriangleMesh mesh = LoadMesh(path);
  EXPECT_EQ(mesh.triangles.size(), 12u);
  EXPECT_EQ(mesh.vertices.size(), 24u);
  EXPECT_TRUE(mesh.HasUvs());
  ExpectBounds(mesh, Eigen::Vector3d::Constant(-0.5), Eigen::Vector3d::Constant(0.5), 1e-6);
  ExpectUnitNormals(mesh);
  ExpectFlatNormals(mesh);
  ExpectClosed(mesh);
  EXPECT_NEAR(mesh.Volume(), 1, 1e-6);
}

TEST(LoadMesh, Gltf) { ExpectBoxTextured(Model("glTF2/BoxTextured-glTF/BoxTextured.gltf")); }

TEST(LoadMesh, Glb) { ExpectBoxTextured(Model("glTF2/BoxTextured-glTF-Binary/BoxTextured.glb")); }

TEST(LoadMesh, NodeTransformsAccumulateAndMirroringKeepsOrientation) {
  // A tetrahedron (0,0,0), (1,0,0), (0,1,0), (0,0,1), outward; its node
  // translates by (0, 5, 0) under a parent that scales x by -2 and then
  // translates by (10, 0, 0). The buffer holds 12 uint16 indices, then the
  // 12 float positions.
  const char* const kTetrahedronBase64 =
      "AAACAAEAAAABAAMAAAADAAIAAQACAAMAAAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAAAAAAAAAA"
      "AAAAAIA/";
  const std::string path = TmpDir() + "/mirrored_tetrahedron.gltf";
  WriteText(path, R"({
  "asset": {"version": "2.0"},
  "scene": 0,
  "scenes": [{"nodes": [0]}],
  "nodes": [
    {"matrix": [-2, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 10, 0, 0, 1], "children": [1]},
    {"translation": [0, 5, 0], "mesh": 0}],
  "meshes": [{"primitives": [{"attributes": {"POSITION": 1}, "indices": 0, "mode": 4}]}],
  "buffers": [{"byteLength": 72, "uri": "data:application/octet-stream;base64,)" +
                      std::string(kTetrahedronBase64) + R"("}],
  "bufferViews": [
    {"buffer": 0, "byteOffset": 0, "byteLength": 24, "target": 34963},
    {"buffer": 0, "byteOffset": 24, "byteLength": 48, "target": 34962}],
  "accessors": [
    {"bufferView": 0, "componentType": 5123, "count": 12, "type": "SCALAR"},
    {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC3",
     "min": [0, 0, 0], "max": [1, 1, 1]}]
})");
  const TriangleMesh mesh = LoadMesh(path);
  EXPECT_EQ(mesh.triangles.size(), 4u);
  // Faces meet at 109.5 degrees or more: flat, 4 x 3 corners.
  EXPECT_EQ(mesh.vertices.size(), 12u);
  ExpectBounds(mesh, Eigen::Vector3d(8, 5, 0), Eigen::Vector3d(10, 6, 1), 1e-12);
  ExpectClosed(mesh);
  EXPECT_NEAR(mesh.Volume(), 2.0 / 6, 1e-12);  // positive: still outward
  ExpectFlatNormals(mesh);
  EXPECT_FALSE(mesh.HasUvs());
}

TEST(LoadMesh, ColladaDuck) {
  const std::string path = Model("Collada/duck.dae");
  const ColladaCounts expected = CountCollada(path);
  EXPECT_EQ(expected.triangles, 4212);  // polylist of 2144 triangles to pentagons
  const TriangleMesh mesh = LoadMesh(path);
  EXPECT_EQ(static_cast<int>(mesh.triangles.size()), expected.triangles);
  EXPECT_EQ(static_cast<int>(mesh.vertices.size()), expected.corners);
  EXPECT_TRUE(mesh.HasUvs());
  ExpectValidIndices(mesh);
  ExpectUnitNormals(mesh);
}

TEST(LoadMesh, ColladaCubeInMetres) {
  // Positions +-50 with <unit meter="0.01">: assimp applies the unit.
  const std::string path = Model("Collada/cube_triangulate.dae");
  const ColladaCounts expected = CountCollada(path);
  const TriangleMesh mesh = LoadMesh(path);
  EXPECT_EQ(static_cast<int>(mesh.triangles.size()), expected.triangles);
  EXPECT_EQ(mesh.triangles.size(), 12u);
  EXPECT_EQ(static_cast<int>(mesh.vertices.size()), expected.corners);
  EXPECT_EQ(mesh.vertices.size(), 24u);
  ExpectBounds(mesh, Eigen::Vector3d::Constant(-0.5), Eigen::Vector3d::Constant(0.5), 1e-6);
  ExpectFlatNormals(mesh);
  ExpectClosed(mesh);
  EXPECT_NEAR(mesh.Volume(), 1, 1e-6);
}

// --- Loading errors: mimic::Error, one line, naming the file. ---

void ExpectLoadError(const std::string& path, const std::string& reason) {
  try {
    LoadMesh(path);
    ADD_FAILURE() << "no error for " << path;
  } catch (const Error& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find(path), std::string::npos) << message;
    EXPECT_NE(message.find(reason), std::string::npos) << message;
    EXPECT_EQ(message.find('\n'), std::string::npos) << message;
  }
}

TEST(LoadMesh, MissingFile) { ExpectLoadError(TmpDir() + "/does_not_exist.obj", "no such file"); }

TEST(LoadMesh, Directory) { ExpectLoadError(TmpDir(), "not a regular file"); }

TEST(LoadMesh, GarbageFile) {
  const std::string path = TmpDir() + "/garbage.ply";
  WriteText(path, std::string("this is\nnot a mesh\n\x01\x02\x03", 22));
  ExpectLoadError(path, "assimp cannot read it (");
}

// Counts the file cannot hold are refused from the header, before assimp
// allocates for them (it took 68 s and gigabytes on the first of these).
TEST(LoadMesh, PlyCountsTheFileCannotHoldAreRefusedAtOnce) {
  const std::string ascii = TmpDir() + "/billion_vertices.ply";
  WriteText(ascii,
            "ply\nformat ascii 1.0\nelement vertex 1000000000\nproperty float x\n"
            "property float y\nproperty float z\nelement face 1\n"
            "property list uchar int vertex_indices\nend_header\n0 0 0\n3 0 0 0\n");
  const auto start = std::chrono::steady_clock::now();
  ExpectLoadError(ascii, "declares 1000000000 vertex elements");
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 1.0);
  // Binary: 12 bytes a vertex, 2 given.
  const std::string binary = TmpDir() + "/binary_too_many.ply";
  WriteText(binary,
            "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
            "property float y\nproperty float z\nend_header\n" +
                std::string(24, '\0'));
  ExpectLoadError(binary, "declares 3 vertex elements, which need at least 12 bytes each, but 24");
  // A face list needs at least its count byte: 5 faces, 4 bytes left.
  const std::string faces = TmpDir() + "/too_many_faces.ply";
  WriteText(faces,
            "ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty float x\n"
            "property float y\nproperty float z\nelement face 5\n"
            "property list uchar int vertex_indices\nend_header\n" +
                std::string(16, '\0'));
  ExpectLoadError(faces, "declares 5 face elements");
}

// The same trap in OFF's header and Collada's count attributes, and a PLY
// header that never ends (found by fuzzing: tests/fuzz/regressions/mesh/):
// refused from the file, at once.
TEST(LoadMesh, OffAndColladaCountsTheFileCannotHoldAreRefusedAtOnce) {
  const auto start = std::chrono::steady_clock::now();
  const std::string off = TmpDir() + "/billion_faces.off";
  WriteText(off, "OFF\n3 1000000000 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  ExpectLoadError(off, "declares 3 vertices and 1000000000 faces");
  const std::string headerless = TmpDir() + "/headerless.off";
  WriteText(headerless, "3 100000000 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  ExpectLoadError(headerless, "100000000 faces");
  // Assimp's two passes over the faces disagree on a face of 0 (or over 9) vertices,
  // and the second wrote past what the first allocated (a SEGV, fuzz_mesh).
  const std::string bad_face = TmpDir() + "/face_of_no_vertices.off";
  WriteText(bad_face, "OFF\n3 3 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n0\n3 0 2 1\n");
  ExpectLoadError(bad_face, "OFF face 1 has no vertices (assimp reads 1 to 9)");
  WriteText(bad_face, "OFF\n3 2 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n12 0 1 2\n");
  ExpectLoadError(bad_face, "OFF face 1 has more than 9 vertices");
  WriteText(bad_face, "OFF\n3 2 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  ExpectLoadError(bad_face, "declares 2 faces, but only 1 face lines follow the vertices");
  // Without its edge count, the first vertex's digits were read as one.
  WriteText(bad_face, "3 1\n0.5 0.5 -0\n1 0 0\n0 1 0\n3 0 1 2\n");
  ExpectLoadError(bad_face, "its OFF header's edge count is not a whole number");
  const std::string dae = TmpDir() + "/huge_array.dae";
  WriteText(dae,
            "<?xml version=\"1.0\"?>\n<COLLADA><library_geometries><geometry><mesh><source>"
            "<float_array id=\"p\" count = \" 0x7fffffff\">0 0 0</float_array>"
            "</source></mesh></geometry></library_geometries></COLLADA>\n");
  ExpectLoadError(dae, "declares count 2147483647");
  // Assimp read a <p> index list holding anything but numbers and spaces for ever, a 0
  // more each time (fuzz_mesh: one byte 0xA8 in ConcavePolygon.dae took 2.2 GB).
  std::string polygon = ReadText(Model("Collada/ConcavePolygon.dae"));
  const size_t list = polygon.find("<p>26 22 18");
  ASSERT_NE(list, std::string::npos);
  for (const char* bad : {"\xA8", "x", "&#32;", "<![CDATA[1]]>"}) {
    SCOPED_TRACE(bad);
    const std::string broken = TmpDir() + "/index_list.dae";
    WriteText(broken, polygon.substr(0, list + 8) + bad + polygon.substr(list + 8));
    ExpectLoadError(broken, "the index list <p> at byte " + std::to_string(list) + " holds ");
  }
  // Assimp read past the end of a PLY header without end_header (a SEGV).
  const std::string no_end = TmpDir() + "/no_end_header.ply";
  WriteText(no_end, "ply\nformat binary_little_endian 1.0\nelement vertex 3\n");
  ExpectLoadError(no_end, "has no end_header line");
  // Assimp's magic is any case of "ply" at the start, whatever follows it (fuzz_mesh).
  WriteText(no_end, "PLY\xFF\xFF\xFFply\nformat binary_little_endian 1.0\nelement vertex 3\n");
  ExpectLoadError(no_end, "has no end_header line");
  WriteText(no_end, "pLy\nformat ascii 1.0\nelement vertex 3\n");
  ExpectLoadError(no_end, "has no end_header line");
  // A face of no vertices crashed assimp's SortByPType (a SIGBUS, fuzz_mesh).
  const std::string empty_face = TmpDir() + "/empty_face.ply";
  WriteText(empty_face,
            "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
            "property float z\nelement face 2\nproperty list uchar int vertex_indices\n"
            "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n0\n");
  ExpectLoadError(empty_face, "face 1 of mesh 0 has no vertices");
  // Assimp aborted on an element declared twice (ai_assert in its Triangulate).
  const std::string twice = TmpDir() + "/element_twice.ply";
  WriteText(twice,
            "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nelement vertex 1\n"
            "property float x\nend_header\n0\n0\n");
  ExpectLoadError(twice, "declares the element 'vertex' twice");
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 1.0);
  // Real files are not refused.
  EXPECT_FALSE(LoadMesh(Model("OFF/Cube.off")).triangles.empty());
  EXPECT_FALSE(LoadMesh(Model("OFF/Wuson.off")).triangles.empty());
  EXPECT_FALSE(LoadMesh(Model("Collada/cube_triangulate.dae")).triangles.empty());
  EXPECT_FALSE(LoadMesh(Model("Collada/ConcavePolygon.dae")).triangles.empty());
}

// Assimp recurses once per nested <node> (10,000 in 377 kB overflowed the stack, found
// by inspection; fuzz_mesh's regressions/mesh/collada_nodes_10000_deep): a Collada file,
// or any XML one (X3D, AMF, ...), whose elements nest deeper than 256 is refused.
TEST(LoadMesh, DeeplyNestedXmlIsRefused) {
  const std::string cube = ReadText(Model("Collada/cube_triangulate.dae"));
  const size_t node = cube.find("<node"), end = cube.find("</node>") + 7;
  ASSERT_NE(node, std::string::npos);
  auto nested = [&](int depth) {
    std::string open, close;
    for (int i = 0; i < depth; ++i) {
      open += "<node id=\"n" + std::to_string(i) + "\" name=\"n" + std::to_string(i) + "\">";
      close += "</node>";
    }
    return cube.substr(0, node) + open + cube.substr(node, end - node) + close + cube.substr(end);
  };
  const std::string fine = TmpDir() + "/nodes_200_deep.dae";
  WriteText(fine, nested(200));  // a skeleton's depth and more
  EXPECT_EQ(LoadMesh(fine).triangles.size(),
            LoadMesh(Model("Collada/cube_triangulate.dae")).triangles.size());
  const std::string deep = TmpDir() + "/nodes_10000_deep.dae";
  WriteText(deep, nested(10000));
  ExpectLoadError(deep, "XML elements nested deeper than 256");
  const std::string x3d = TmpDir() + "/deep.x3d";
  std::string text = "<?xml version=\"1.0\"?>\n<X3D><Scene>\n";
  for (int i = 0; i < 100000; ++i) text += "<Transform>";
  WriteText(x3d, text + "\n");
  ExpectLoadError(x3d, "line 3: XML elements nested deeper than 256");
}

TEST(LoadMesh, NoTriangles) {
  ExpectLoadError(Model("OBJ/testpoints.obj"), "holds no triangles");
  ExpectLoadError(Model("OBJ/testline.obj"), "holds no triangles");
}

// --- TriangleMesh measures. ---

TriangleMesh Tetrahedron() {
  TriangleMesh mesh;
  mesh.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  mesh.triangles = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  return mesh;
}

TEST(TriangleMesh, Measures) {
  TriangleMesh mesh = Tetrahedron();
  EXPECT_FALSE(mesh.HasNormals());
  EXPECT_FALSE(mesh.HasUvs());
  EXPECT_NEAR(mesh.Volume(), 1.0 / 6, 1e-15);
  EXPECT_NEAR(mesh.SurfaceArea(), 1.5 + std::sqrt(3.0) / 2, 1e-15);
  ExpectBounds(mesh, Eigen::Vector3d::Zero(), Eigen::Vector3d::Ones(), 0);
  ExpectClosed(mesh);
  // The volume of a closed mesh does not depend on the origin.
  for (Eigen::Vector3d& v : mesh.vertices) v += Eigen::Vector3d(3, -7, 11);
  EXPECT_NEAR(mesh.Volume(), 1.0 / 6, 1e-12);
  // Inside out: negative.
  for (Eigen::Vector3i& t : mesh.triangles) std::swap(t[1], t[2]);
  EXPECT_NEAR(mesh.Volume(), -1.0 / 6, 1e-12);
  EXPECT_TRUE(TriangleMesh().Bounds().isEmpty());
  EXPECT_EQ(TriangleMesh().Volume(), 0);
}

TEST(TriangleMesh, ScaleTransformsNormalsByInverseTranspose) {
  // A sphere of radius 1 centred at z = 1, stretched into an ellipsoid with
  // semi-axes a, b, c: the normal at p is along (x/a^2, y/b^2, (z-c)/c^2).
  TriangleMesh mesh = MakeEllipsoid(2, 1, 1);
  const double volume = mesh.Volume();
  const Eigen::Vector3d factors(1.5, 0.5, 2);
  mesh.Scale(factors);
  const double a = 1.5, b = 0.5, c = 2;
  ExpectUnitNormals(mesh);
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    const Eigen::Vector3d& p = mesh.vertices[i];
    const Eigen::Vector3d expected =
        Eigen::Vector3d(p.x() / (a * a), p.y() / (b * b), (p.z() - c) / (c * c)).normalized();
    ASSERT_NEAR((mesh.normals[i] - expected).norm(), 0, 1e-9) << p.transpose();
  }
  EXPECT_NEAR(mesh.Volume(), volume * factors.prod(), 1e-12);
  ExpectBounds(mesh, Eigen::Vector3d(-a, -b, 0), Eigen::Vector3d(a, b, 2 * c), 1e-12);
}

TEST(TriangleMesh, MirroringScaleKeepsOutwardOrientation) {
  TriangleMesh mesh = MakeTruncatedCone(0.3, 0.05, 0.03);
  const double volume = mesh.Volume();
  mesh.Scale(Eigen::Vector3d(-1, 1, 2));
  EXPECT_NEAR(mesh.Volume(), 2 * volume, 1e-12);
  ExpectClosed(mesh);
  ExpectUnitNormals(mesh);
  ExpectNormalsAgreeWithWinding(mesh);
}

// --- Primitives. ---

// Shared by all primitives: closed, outward, unit normals that agree with the
// winding and point away from the axis, the u = azimuth and v ranges.
void ExpectWellFormedPrimitive(const TriangleMesh& mesh) {
  ExpectValidIndices(mesh);
  ExpectClosed(mesh);
  ExpectUnitNormals(mesh);
  ExpectNormalsAgreeWithWinding(mesh);
  EXPECT_GT(mesh.Volume(), 0);
  ASSERT_TRUE(mesh.HasUvs());
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    const Eigen::Vector3d& p = mesh.vertices[i];
    const Eigen::Vector2d& uv = mesh.uvs[i];
    ASSERT_GE(uv.minCoeff(), 0) << p.transpose();
    ASSERT_LE(uv.maxCoeff(), 1) << p.transpose();
    if (std::hypot(p.x(), p.y()) < 1e-12) continue;  // on the axis: azimuth undefined
    double azimuth = std::atan2(p.y(), p.x());
    if (azimuth < 0) azimuth += 2 * kPi;
    const double u = azimuth / (2 * kPi);
    // The seam column repeats u = 0 as u = 1.
    ASSERT_TRUE(std::abs(uv.x() - u) < 1e-9 || (u < 1e-12 && uv.x() == 1))
        << p.transpose() << " u " << uv.x() << " expected " << u;
    const Eigen::Vector3d radial(p.x(), p.y(), 0);
    if (std::abs(mesh.normals[i].z()) < 1 - 1e-12) {  // not on a flat cap
      ASSERT_GT(mesh.normals[i].dot(radial), 0) << p.transpose();
    }
  }
}

TEST(Primitive, Names) {
  for (PrimitiveType type :
       {PrimitiveType::kTruncatedCone, PrimitiveType::kCapsule, PrimitiveType::kEllipsoid}) {
    PrimitiveType parsed = PrimitiveType::kTruncatedCone;
    if (type == parsed) parsed = PrimitiveType::kEllipsoid;
    ASSERT_TRUE(ParsePrimitiveType(PrimitiveTypeName(type), &parsed));
    EXPECT_EQ(parsed, type);
  }
  EXPECT_STREQ(PrimitiveTypeName(PrimitiveType::kTruncatedCone), "truncated_cone");
  EXPECT_STREQ(PrimitiveTypeName(PrimitiveType::kCapsule), "capsule");
  EXPECT_STREQ(PrimitiveTypeName(PrimitiveType::kEllipsoid), "ellipsoid");
  PrimitiveType type = PrimitiveType::kCapsule;
  EXPECT_FALSE(ParsePrimitiveType("cone", &type));
  EXPECT_FALSE(ParsePrimitiveType("Capsule", &type));
  EXPECT_FALSE(ParsePrimitiveType("", &type));
  EXPECT_EQ(type, PrimitiveType::kCapsule);
}

TEST(Primitive, MakePrimitiveDispatches) {
  auto same = [](const TriangleMesh& a, const TriangleMesh& b) {
    return a.vertices == b.vertices && a.normals == b.normals && a.uvs == b.uvs &&
           a.triangles == b.triangles;
  };
  Primitive p;
  p.length = 0.3;
  p.radius_proximal = 0.05;
  p.radius_distal = 0.04;
  p.segments = 12;
  p.rings = 5;
  p.type = PrimitiveType::kTruncatedCone;
  EXPECT_TRUE(same(MakePrimitive(p), MakeTruncatedCone(0.3, 0.05, 0.04, 12, 5)));
  p.type = PrimitiveType::kCapsule;
  EXPECT_TRUE(same(MakePrimitive(p), MakeCapsule(0.3, 0.05, 0.04, 12, 5)));
  p.type = PrimitiveType::kEllipsoid;
  EXPECT_TRUE(same(MakePrimitive(p), MakeEllipsoid(0.3, 0.05, 0.04, 12, 5)));
  EXPECT_FALSE(same(MakeCapsule(0.3, 0.05, 0.04, 12, 5), MakeEllipsoid(0.3, 0.05, 0.04, 12, 5)));
}

TEST(Primitive, TruncatedCone) {
  const double length = 0.4, r0 = 0.06, r1 = 0.035;
  const TriangleMesh mesh = MakeTruncatedCone(length, r0, r1);
  ExpectWellFormedPrimitive(mesh);
  const double volume = kPi * length / 3 * (r0 * r0 + r0 * r1 + r1 * r1);
  EXPECT_NEAR(mesh.Volume(), volume, 0.01 * volume);
  const double slant = std::hypot(length, r0 - r1);
  const double area = kPi * (r0 + r1) * slant + kPi * (r0 * r0 + r1 * r1);
  EXPECT_NEAR(mesh.SurfaceArea(), area, 0.01 * area);
  // 48 segments put vertices on the +-x and +-y axes.
  ExpectBounds(mesh, Eigen::Vector3d(-r0, -r0, 0), Eigen::Vector3d(r0, r0, length), 1e-12);
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    const Eigen::Vector3d& p = mesh.vertices[i];
    const Eigen::Vector3d& n = mesh.normals[i];
    // v along the limb; the caps take the rows v = 0 and v = 1.
    ASSERT_NEAR(mesh.uvs[i].y(), p.z() / length, 1e-12);
    if (std::abs(n.z()) == 1) {
      // Cap: axial normal, outward.
      ASSERT_EQ(n.z(), p.z() == 0 ? -1 : 1) << p.transpose();
      ASSERT_TRUE(p.z() == 0 || p.z() == length);
    } else {
      // Side: on the cone, normal perpendicular to the slant line.
      const Eigen::Vector2d radial = p.head<2>().normalized();
      const double r = r0 + (r1 - r0) * p.z() / length;
      ASSERT_NEAR(p.head<2>().norm(), r, 1e-12);
      const Eigen::Vector3d slant_direction((r1 - r0) * radial.x(), (r1 - r0) * radial.y(), length);
      ASSERT_NEAR(n.dot(slant_direction), 0, 1e-12);
    }
  }
}

TEST(Primitive, TruncatedConeCounts) {
  const int segments = 8, rings = 3;
  const TriangleMesh mesh = MakeTruncatedCone(1, 0.5, 0.25, segments, rings);
  // Side grid with a seam column, plus per cap a rim and a centre per segment.
  EXPECT_EQ(static_cast<int>(mesh.vertices.size()),
            (rings + 1) * (segments + 1) + 2 * (2 * segments + 1));
  EXPECT_EQ(static_cast<int>(mesh.triangles.size()), 2 * rings * segments + 2 * segments);
  ExpectWellFormedPrimitive(mesh);
}

// The capsule is the convex hull of the spheres (0, r0) and ((0, 0, L), r1):
// every vertex is that hull's support point in the direction of its normal,
// n . p = max(r0, n.z L + r1), which checks positions and normals together.
void ExpectOnSphereHull(const TriangleMesh& mesh, double length, double r0, double r1) {
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    const Eigen::Vector3d& n = mesh.normals[i];
    ASSERT_NEAR(n.dot(mesh.vertices[i]), std::max(r0, n.z() * length + r1), 1e-12)
        << mesh.vertices[i].transpose();
  }
}

// v runs monotonically with z from the proximal pole (0) to the distal (1).
void ExpectVMonotonicInZ(const TriangleMesh& mesh) {
  std::vector<std::pair<double, double>> zv;
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    zv.emplace_back(mesh.vertices[i].z(), mesh.uvs[i].y());
  }
  std::sort(zv.begin(), zv.end());
  EXPECT_EQ(zv.front().second, 0);
  EXPECT_EQ(zv.back().second, 1);
  for (size_t i = 1; i < zv.size(); ++i) ASSERT_GE(zv[i].second, zv[i - 1].second);
}

TEST(Primitive, CapsuleEqualRadii) {
  const double length = 0.3, r = 0.05;
  const TriangleMesh mesh = MakeCapsule(length, r, r);
  ExpectWellFormedPrimitive(mesh);
  const double volume = kPi * r * r * length + 4.0 / 3 * kPi * r * r * r;
  EXPECT_NEAR(mesh.Volume(), volume, 0.01 * volume);
  const double area = 2 * kPi * r * length + 4 * kPi * r * r;
  EXPECT_NEAR(mesh.SurfaceArea(), area, 0.01 * area);
  ExpectBounds(mesh, Eigen::Vector3d(-r, -r, -r), Eigen::Vector3d(r, r, length + r), 1e-12);
  // Hemispheres centred on the joints: the normal points from the nearest
  // point of the axis segment.
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    const Eigen::Vector3d& p = mesh.vertices[i];
    const Eigen::Vector3d axis(0, 0, std::clamp(p.z(), 0.0, length));
    ASSERT_NEAR((p - axis).norm(), r, 1e-12) << p.transpose();
    ASSERT_NEAR((mesh.normals[i] - (p - axis) / r).norm(), 0, 1e-9) << p.transpose();
  }
  ExpectOnSphereHull(mesh, length, r, r);
  ExpectVMonotonicInZ(mesh);
}

TEST(Primitive, CapsuleTapered) {
  const double length = 0.3, r0 = 0.06, r1 = 0.035;
  const TriangleMesh mesh = MakeCapsule(length, r0, r1);
  ExpectWellFormedPrimitive(mesh);
  ExpectOnSphereHull(mesh, length, r0, r1);
  ExpectVMonotonicInZ(mesh);
  // Volume of the hull: the side touches the spheres at latitude alpha,
  // sin(alpha) = s = (r0 - r1) / L; spherical caps of heights r0 (1 + s) and
  // r1 (1 - s) and a frustum between the tangent circles.
  const double s = (r0 - r1) / length;
  const double c = std::sqrt(1 - s * s);
  auto cap = [](double h, double r) { return kPi * h * h * (3 * r - h) / 3; };
  const double rho0 = r0 * c, rho1 = r1 * c;
  const double frustum = kPi * length * c * c / 3 * (rho0 * rho0 + rho0 * rho1 + rho1 * rho1);
  const double volume = cap(r0 * (1 + s), r0) + frustum + cap(r1 * (1 - s), r1);
  EXPECT_NEAR(mesh.Volume(), volume, 0.01 * volume);
  // It reaches beyond both joints by the radii.
  const Eigen::AlignedBox3d box = mesh.Bounds();
  EXPECT_NEAR(box.min().z(), -r0, 1e-12);
  EXPECT_NEAR(box.max().z(), length + r1, 1e-12);
  EXPECT_NEAR(box.max().x(), r0, 0.01 * r0);
  // Also thicker at the far end.
  const TriangleMesh reversed = MakeCapsule(length, r1, r0);
  ExpectWellFormedPrimitive(reversed);
  ExpectOnSphereHull(reversed, length, r1, r0);
  EXPECT_NEAR(reversed.Volume(), mesh.Volume(), 1e-3 * volume);
}

TEST(Primitive, CapsuleOneSphereInsideTheOther) {
  // |r0 - r1| >= length: the hull is the larger sphere; still closed.
  const TriangleMesh mesh = MakeCapsule(0.01, 0.05, 0.02, 24, 4);
  ExpectValidIndices(mesh);
  ExpectClosed(mesh);
  ExpectUnitNormals(mesh);
  const double volume = 4.0 / 3 * kPi * std::pow(0.05, 3);
  EXPECT_NEAR(mesh.Volume(), volume, 0.03 * volume);
}

// The ellipsoid's support function in direction n is
// n.z c + sqrt(a^2 nx^2 + b^2 ny^2 + c^2 nz^2), attained where the normal is n.
TEST(Primitive, Ellipsoid) {
  const double length = 0.25, a = 0.05, b = 0.03, c = length / 2;
  const TriangleMesh mesh = MakeEllipsoid(length, a, b);
  ExpectWellFormedPrimitive(mesh);
  const double volume = 4.0 / 3 * kPi * a * b * c;
  EXPECT_NEAR(mesh.Volume(), volume, 0.01 * volume);
  ExpectBounds(mesh, Eigen::Vector3d(-a, -b, 0), Eigen::Vector3d(a, b, length), 1e-12);
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    const Eigen::Vector3d& p = mesh.vertices[i];
    const Eigen::Vector3d& n = mesh.normals[i];
    const double on_surface =
        std::pow(p.x() / a, 2) + std::pow(p.y() / b, 2) + std::pow((p.z() - c) / c, 2);
    ASSERT_NEAR(on_surface, 1, 1e-12) << p.transpose();
    const double support = n.z() * c + std::sqrt(std::pow(a * n.x(), 2) + std::pow(b * n.y(), 2) +
                                                 std::pow(c * n.z(), 2));
    ASSERT_NEAR(n.dot(p), support, 1e-12) << p.transpose();
    ASSERT_NEAR(mesh.uvs[i].y(), p.z() / length, 1e-12);
  }
}

TEST(Primitive, CoarseAndOddTessellationsStayClosed) {
  for (int segments : {3, 4, 7}) {
    for (int rings : {1, 2, 5}) {
      SCOPED_TRACE(std::to_string(segments) + " segments, " + std::to_string(rings) + " rings");
      ExpectWellFormedPrimitive(MakeTruncatedCone(1, 0.3, 0.2, segments, rings));
      ExpectWellFormedPrimitive(MakeCapsule(1, 0.3, 0.2, segments, rings));
      ExpectWellFormedPrimitive(MakeEllipsoid(1, 0.3, 0.2, segments, rings));
    }
  }
}

TEST(Primitive, VolumeConvergesWithTessellation) {
  // Inscribed polyhedra: below the exact volume, approaching it.
  const double exact = 4.0 / 3 * kPi * 0.3 * 0.2 * 0.5;
  const double coarse = MakeEllipsoid(1, 0.3, 0.2, 12, 8).Volume();
  const double fine = MakeEllipsoid(1, 0.3, 0.2, 96, 64).Volume();
  EXPECT_LT(coarse, fine);
  EXPECT_LT(fine, exact);
  EXPECT_NEAR(fine, exact, 0.002 * exact);
}

}  // namespace
}  // namespace mimic
