#include "mimic/model/mesh.h"

#include <assimp/ai_assert.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <assimp/Importer.hpp>
#include <cctype>
#include <climits>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <system_error>
#include <utility>

#include "core/markup_checks.h"
#include "core/text_format.h"
#include "mimic/core/check.h"
#include "mimic/core/error.h"

// Debian's assimp aborts the process on a failed internal ai_assert (found
// by fuzzing: malformed PLY faces trip TriangulateProcess.cpp:238), and 5.2.4
// installs no hook for it. This definition interposes on the library's:
// it throws, Importer::ReadFile catches it and returns no scene, and
// LoadMesh says the file cannot be read.
namespace Assimp {
void aiAssertViolation(const char* failed_expression, const char* file, int line) {
  throw std::runtime_error(std::string("assimp's internal check failed: ") + failed_expression +
                           " (" + file + ":" + std::to_string(line) + ")");
}
}  // namespace Assimp

namespace mimic {
namespace {

constexpr double kPi = 3.14159265358979323846;
// Generated normals are smooth across edges flatter than this, so organic
// meshes shade smoothly and boxes keep their edges.
constexpr double kCreaseAngle = 80 * kPi / 180;

// Face normals of the triangles around each vertex, area weighted: the
// fallback for vertices whose normal is missing or degenerate.
void RepairNormals(TriangleMesh* mesh) {
  auto bad = [](const Eigen::Vector3d& n) { return !n.allFinite() || n.norm() < 0.5; };
  if (std::none_of(mesh->normals.begin(), mesh->normals.end(), bad)) return;
  std::vector<Eigen::Vector3d> sums(mesh->vertices.size(), Eigen::Vector3d::Zero());
  for (const Eigen::Vector3i& t : mesh->triangles) {
    // Twice the area times the unit normal.
    const Eigen::Vector3d n = (mesh->vertices[t[1]] - mesh->vertices[t[0]])
                                  .cross(mesh->vertices[t[2]] - mesh->vertices[t[0]]);
    for (int k = 0; k < 3; ++k) sums[t[k]] += n;
  }
  for (size_t i = 0; i < mesh->normals.size(); ++i) {
    Eigen::Vector3d& n = mesh->normals[i];
    if (!bad(n)) continue;
    // A vertex used only by degenerate triangles is never rasterised; any unit
    // vector keeps the "normals are unit" promise.
    n = sums[i].norm() > 0 ? sums[i].normalized() : Eigen::Vector3d::UnitZ();
  }
}

Eigen::Matrix4d ToEigen(const aiMatrix4x4& m) {
  Eigen::Matrix4d e;
  e << m.a1, m.a2, m.a3, m.a4, m.b1, m.b2, m.b3, m.b4, m.c1, m.c2, m.c3, m.c4, m.d1, m.d2, m.d3,
      m.d4;
  return e;
}

// Normals for a mesh whose file has none. Assimp's GenSmoothNormals assumes
// one vertex per face corner and gives indexed meshes (PLY) the normal of one
// arbitrary face per vertex, hence our own. A corner takes the area-weighted
// mean of the faces around its position (not its index, so UV seams stay
// smooth) whose normals are within kCreaseAngle of its own face's; corners of
// one vertex that end up with different normals get vertices of their own,
// so box edges stay sharp.
void GenerateNormals(TriangleMesh* mesh) {
  const double min_cos = std::cos(kCreaseAngle);
  const size_t n = mesh->triangles.size();
  std::vector<Eigen::Vector3d> face(n);  // twice the area times the unit normal
  std::vector<Eigen::Vector3d> unit(n);
  for (size_t t = 0; t < n; ++t) {
    const Eigen::Vector3i& tri = mesh->triangles[t];
    face[t] = (mesh->vertices[tri[1]] - mesh->vertices[tri[0]])
                  .cross(mesh->vertices[tri[2]] - mesh->vertices[tri[0]]);
    const double norm = face[t].norm();
    unit[t] = norm > 0 ? Eigen::Vector3d(face[t] / norm) : Eigen::Vector3d::Zero();
  }
  std::map<std::array<double, 3>, int> position_ids;
  std::vector<int> position_of(mesh->vertices.size());
  for (size_t i = 0; i < mesh->vertices.size(); ++i) {
    const Eigen::Vector3d& v = mesh->vertices[i];
    position_of[i] =
        position_ids.emplace(std::array<double, 3>{v.x(), v.y(), v.z()}, position_ids.size())
            .first->second;
  }
  std::vector<std::vector<size_t>> faces_at(position_ids.size());
  for (size_t t = 0; t < n; ++t) {
    for (int k = 0; k < 3; ++k) faces_at[position_of[mesh->triangles[t][k]]].push_back(t);
  }

  TriangleMesh out;
  std::vector<std::vector<int>> copies(mesh->vertices.size());  // new indices per old vertex
  for (size_t t = 0; t < n; ++t) {
    Eigen::Vector3i& tri = mesh->triangles[t];
    for (int k = 0; k < 3; ++k) {
      const int old = tri[k];
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      for (size_t f : faces_at[position_of[old]]) {
        if (unit[t].dot(unit[f]) >= min_cos) sum += face[f];
      }
      // Zero for degenerate faces; RepairNormals fills those in.
      const Eigen::Vector3d normal = sum.norm() > 0 ? Eigen::Vector3d(sum.normalized()) : sum;
      int index = -1;
      for (int c : copies[old]) {
        if (out.normals[c] == normal) index = c;
      }
      if (index < 0) {
        index = static_cast<int>(out.vertices.size());
        copies[old].push_back(index);
        out.vertices.push_back(mesh->vertices[old]);
        out.normals.push_back(normal);
        if (!mesh->uvs.empty()) out.uvs.push_back(mesh->uvs[old]);
      }
      tri[k] = index;
    }
  }
  out.triangles = std::move(mesh->triangles);
  *mesh = std::move(out);
}

struct Collector {
  const aiScene* scene;
  TriangleMesh mesh;
  bool all_have_uvs = true;

  void AddNode(const aiNode* node, const Eigen::Matrix4d& parent_from_root) {
    const Eigen::Matrix4d root_from_node = parent_from_root * ToEigen(node->mTransformation);
    for (unsigned i = 0; i < node->mNumMeshes; ++i) {
      AddMesh(scene->mMeshes[node->mMeshes[i]], root_from_node);
    }
    for (unsigned i = 0; i < node->mNumChildren; ++i) AddNode(node->mChildren[i], root_from_node);
  }

  void AddMesh(const aiMesh* in, const Eigen::Matrix4d& transform) {
    // SortByPType leaves each mesh with one primitive type; points and lines
    // are no surface. (Triangulate also sets aiPrimitiveType_NGONEncodingFlag,
    // hence the mask.)
    const unsigned kinds =
        in->mPrimitiveTypes & (aiPrimitiveType_POINT | aiPrimitiveType_LINE |
                               aiPrimitiveType_TRIANGLE | aiPrimitiveType_POLYGON);
    if (kinds != aiPrimitiveType_TRIANGLE || in->mNumFaces == 0) return;
    const Eigen::Matrix3d linear = transform.topLeftCorner<3, 3>();
    const Eigen::Vector3d translation = transform.topRightCorner<3, 1>();
    const Eigen::Matrix3d normal_matrix = linear.inverse().transpose();
    // A mirroring transform turns counter-clockwise faces clockwise.
    const bool mirrored = linear.determinant() < 0;
    TriangleMesh part;
    for (unsigned i = 0; i < in->mNumVertices; ++i) {
      const aiVector3D& p = in->mVertices[i];
      part.vertices.push_back(linear * Eigen::Vector3d(p.x, p.y, p.z) + translation);
      if (in->mNormals != nullptr) {
        const aiVector3D& n = in->mNormals[i];
        part.normals.push_back((normal_matrix * Eigen::Vector3d(n.x, n.y, n.z)).normalized());
      }
      if (in->HasTextureCoords(0)) {
        const aiVector3D& uv = in->mTextureCoords[0][i];
        part.uvs.emplace_back(uv.x, uv.y);
      }
    }
    if (!in->HasTextureCoords(0)) all_have_uvs = false;
    for (unsigned f = 0; f < in->mNumFaces; ++f) {
      const aiFace& face = in->mFaces[f];
      if (face.mNumIndices != 3) continue;
      Eigen::Vector3i t(static_cast<int>(face.mIndices[0]), static_cast<int>(face.mIndices[1]),
                        static_cast<int>(face.mIndices[2]));
      if (mirrored) std::swap(t[1], t[2]);
      part.triangles.push_back(t);
    }
    if (in->mNormals == nullptr) GenerateNormals(&part);

    const int base = static_cast<int>(mesh.vertices.size());
    mesh.vertices.insert(mesh.vertices.end(), part.vertices.begin(), part.vertices.end());
    mesh.normals.insert(mesh.normals.end(), part.normals.begin(), part.normals.end());
    mesh.uvs.insert(mesh.uvs.end(), part.uvs.begin(), part.uvs.end());
    for (const Eigen::Vector3i& t : part.triangles) {
      mesh.triangles.push_back(t + Eigen::Vector3i::Constant(base));
    }
  }
};

// Vertices for a band of rows around the z axis, `segments` + 1 columns (the
// seam column repeats the first at u = 1). at(row, azimuth index) returns
// {position, normal}; it must return the same position for index 0 and
// `segments`, and for every index on a pole row. A pole row (first or last)
// has one vertex per segment at its middle azimuth, so that the fan around
// the pole takes the texture of the quad column below it.
template <typename At>
void AddGrid(int segments, const std::vector<double>& vs, bool first_is_pole, bool last_is_pole,
             At at, TriangleMesh* mesh) {
  const int rows = static_cast<int>(vs.size());
  MIMIC_CHECK(rows >= 2);
  std::vector<int> row_start(rows);
  for (int r = 0; r < rows; ++r) {
    row_start[r] = static_cast<int>(mesh->vertices.size());
    const bool pole = (r == 0 && first_is_pole) || (r == rows - 1 && last_is_pole);
    const int columns = pole ? segments : segments + 1;
    for (int j = 0; j < columns; ++j) {
      const double u = (j + (pole ? 0.5 : 0.0)) / segments;
      const std::pair<Eigen::Vector3d, Eigen::Vector3d> pn = at(r, j);
      mesh->vertices.push_back(pn.first);
      mesh->normals.push_back(pn.second);
      mesh->uvs.emplace_back(u, vs[r]);
    }
  }
  // Quad (r, j), (r, j + 1), (r + 1, j + 1), (r + 1, j): azimuth grows
  // counter-clockwise seen from +z and rows grow along +z, so this order faces
  // outwards.
  for (int r = 0; r + 1 < rows; ++r) {
    const bool bottom_pole = r == 0 && first_is_pole;
    const bool top_pole = r + 1 == rows - 1 && last_is_pole;
    MIMIC_CHECK(!(bottom_pole && top_pole));
    for (int j = 0; j < segments; ++j) {
      const int a = row_start[r] + j;
      const int b = row_start[r] + j + 1;
      const int c = row_start[r + 1] + j + 1;
      const int d = row_start[r + 1] + j;
      if (bottom_pole) {
        mesh->triangles.emplace_back(a, c, d);
      } else if (top_pole) {
        mesh->triangles.emplace_back(a, b, d);
      } else {
        mesh->triangles.emplace_back(a, b, c);
        mesh->triangles.emplace_back(a, c, d);
      }
    }
  }
}

// Unit direction at azimuth index j of `segments`; exact repeat at the seam.
Eigen::Vector2d Direction(int j, int segments) {
  const double azimuth = 2 * kPi * (j % segments) / segments;
  return {std::cos(azimuth), std::sin(azimuth)};
}

std::vector<double> Linspace(double from, double to, int intervals) {
  std::vector<double> values(intervals + 1);
  for (int i = 0; i <= intervals; ++i) values[i] = from + (to - from) * i / intervals;
  values.back() = to;
  return values;
}

// A PLY header declares its element counts before any data, and assimp
// allocates for them before it reads any: a 150-byte file that declares
// 1,000,000,000 vertices took 68 s and gigabytes before assimp gave up.
// Refused here, from the header alone, when the data the counts need
// cannot fit in the file (each element at least its properties' bytes in
// binary, a digit and a separator per property in ASCII; a list at least
// its count). Anything else malformed is left to assimp.
void CheckPlyCounts(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  // Assimp's magic is the first line's first three letters, each of either case
  // ("pLy" too), whatever follows them on the line (a first line "PLY\xFF..." it
  // read as PLY, past the end of a file without end_header: a SEGV, fuzz_mesh).
  auto letter = [&line](size_t i, char c) {
    return line[i] == c || line[i] == static_cast<char>(std::toupper(c));
  };
  if (!std::getline(in, line) || line.size() < 3 || !letter(0, 'p') || !letter(1, 'l') ||
      !letter(2, 'y')) {
    return;
  }
  constexpr size_t kMaxHeaderLines = 10000;
  bool ascii = true;
  std::vector<std::pair<std::string, unsigned long long>> elements;  // name, count
  std::vector<unsigned long long> min_bytes;                         // per element
  auto type_bytes = [](const std::string& type) -> unsigned long long {
    if (type == "char" || type == "uchar" || type == "int8" || type == "uint8") return 1;
    if (type == "short" || type == "ushort" || type == "int16" || type == "uint16") return 2;
    if (type == "double" || type == "float64") return 8;
    return 4;  // int, uint, float and their sized names; an unknown type is assimp's to refuse
  };
  bool ended = false;
  for (size_t n = 0; n < kMaxHeaderLines && std::getline(in, line); ++n) {
    std::istringstream words(line);
    std::string word;
    words >> word;
    if (word == "end_header") {
      ended = true;
      break;
    }
    if (word == "format") {
      words >> word;
      ascii = word == "ascii";
    } else if (word == "element") {
      std::string name, count;
      words >> name >> count;
      if (count.empty() || count.find_first_not_of("0123456789") != std::string::npos ||
          count.size() > 19) {
        // Assimp's header parser goes on past it, and past the file's end.
        throw Error(path + ": its PLY header's element '" + name + "' has no count");
      }
      // Assimp merges a repeated element into a mesh whose face count it
      // then asserts on (an abort, found by fuzzing): one of each name.
      for (const auto& element : elements) {
        if (element.first == name) {
          throw Error(path + ": its PLY header declares the element '" + name + "' twice");
        }
      }
      elements.emplace_back(name, std::stoull(count));
      min_bytes.push_back(0);
    } else if (word == "property" && !elements.empty()) {
      std::string type, count_type;
      words >> type;
      if (type == "list") {
        words >> count_type;
        min_bytes.back() += ascii ? 2 : type_bytes(count_type);
      } else {
        min_bytes.back() += ascii ? 2 : type_bytes(type);
      }
    }
  }
  // Assimp's header parser reads past the end of a file without end_header
  // (a SEGV, found by fuzzing).
  if (!ended) {
    throw Error(path + ": its PLY header has no end_header line (in its first " +
                std::to_string(kMaxHeaderLines) + " lines)");
  }
  const std::streamoff header = in.tellg();
  std::error_code error;
  const auto size = std::filesystem::file_size(path, error);
  if (error || header < 0) return;
  const unsigned long long data = size - static_cast<unsigned long long>(header);
  unsigned long long needed = 0;
  for (size_t e = 0; e < elements.size(); ++e) {
    const auto& [name, count] = elements[e];
    const unsigned long long each = std::max(min_bytes[e], 1ULL);
    if (count > data / each || needed + count * each > data) {
      throw Error(path + ": its header declares " + std::to_string(count) + " " + name +
                  " elements, which need at least " + std::to_string(each) + " bytes each, but " +
                  std::to_string(data) + " bytes of data follow it");
    }
    needed += count * each;
  }
}

// Assimp reads an OFF file's faces twice, first their sizes (the vertices it
// allocates), then their indices, and the two passes step over a face of 0 or
// more than 9 vertices differently: the second then writes past the vertices
// the first allocated (a SEGV, found by fuzz_mesh). So every face line must
// start with a count from 1 to 9, and there must be as many as the header says.
// The lines are split as assimp splits them: from the token after the header's
// edge count (which must be a whole number, as must the other counts: "3 4"
// then a vertex read the vertex's first digits as the edge count), runs of
// characters up to a line end ('\r', '\n', '\f'; empty lines skipped), at most
// 4096 each; the first NUL ends the text.
void CheckOffFaces(const std::string& path, unsigned long long vertices, unsigned long long faces) {
  std::ifstream in(path, std::ios::binary);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  text = text.substr(0, text.find('\0'));
  const size_t n = text.size();
  auto line_end = [&](size_t i) { return text[i] == '\r' || text[i] == '\n' || text[i] == '\f'; };
  auto space = [&](size_t i) { return text[i] == ' ' || text[i] == '\t'; };
  size_t i = 0;
  // NextToken: spaces and line ends, and whole lines from a '#'.
  auto next_token = [&] {
    while (i < n && (space(i) || line_end(i))) ++i;
    while (i < n && text[i] == '#') {
      while (i < n && !line_end(i)) ++i;
      while (i < n && (space(i) || line_end(i))) ++i;
    }
  };
  auto whole_number = [&] {  // a token of digits only; false otherwise
    const size_t start = i;
    while (i < n && std::isdigit(static_cast<unsigned char>(text[i]))) ++i;
    return i > start && (i == n || space(i) || line_end(i) || text[i] == '#');
  };
  next_token();
  size_t k = i;
  if (text.compare(k, 2, "ST") == 0) k += 2;
  for (const char flag : {'C', 'N', '4', 'n'}) {
    if (k < n && text[k] == flag) ++k;
  }
  const bool keyword = text.compare(k, 3, "OFF") == 0;
  const bool dimension = keyword && text.substr(i, k - i).find('n') != std::string::npos;
  if (keyword) {
    i = k + 3;
    next_token();
  }
  if (dimension) {
    whole_number();
    next_token();
  }
  for (const char* count : {"vertex", "face", "edge"}) {
    if (!whole_number()) {
      throw Error(path + ": its OFF header's " + count + " count is not a whole number");
    }
    next_token();
  }
  // GetNextLine: the next run up to a line end, at most 4096 characters.
  auto next_line = [&](std::string* line) {
    if (i >= n) return false;
    const size_t start = i;
    while (i < n && !line_end(i) && i - start < 4096) ++i;
    *line = text.substr(start, i - start);
    while (i < n && line_end(i)) ++i;
    return true;
  };
  std::string line;
  for (unsigned long long v = 0; v < vertices; ++v) {
    if (!next_line(&line)) return;  // assimp says the vertices are too few
  }
  for (unsigned long long f = 0; f < faces; ++f) {
    if (!next_line(&line)) {
      throw Error(path + ": its OFF header declares " + std::to_string(faces) +
                  " faces, but only " + std::to_string(f) + " face lines follow the vertices");
    }
    size_t c = 0;
    while (c < line.size() && (line[c] == ' ' || line[c] == '\t')) ++c;
    unsigned long long size = 0;
    while (c < line.size() && std::isdigit(static_cast<unsigned char>(line[c])) && size < 100) {
      size = size * 10 + static_cast<unsigned long long>(line[c++] - '0');
    }
    if (size == 0 || size > 9) {
      throw Error(path + ": OFF face " + std::to_string(f) + " has " +
                  (size > 9 ? "more than 9" : "no") + " vertices (assimp reads 1 to 9)");
    }
  }
}

// OFF's header ("[ST][C][N][4][n]OFF", or none at all, then [dimensions]
// vertices faces edges) is the same trap: assimp allocates its faces from the
// count (10^8 faces declared by a 40-byte file: 7 s; 10^9: 16 GB). Refused
// when the counts cannot fit in what follows them (a vertex at least one
// number, 2 bytes; a face at least its index count, 2 bytes). Only for files
// assimp reads as OFF: named .off, or starting with the OFF keyword.
void CheckOffCounts(const std::string& path, const std::string& extension) {
  std::ifstream in(path, std::ios::binary);
  std::string token;
  auto next = [&in, &token]() {
    while (in >> token) {
      if (token[0] != '#') return true;
      std::string rest;
      std::getline(in, rest);  // a comment to the end of the line
    }
    return false;
  };
  if (!next()) return;
  size_t k = 0;
  if (token.compare(k, 2, "ST") == 0) k += 2;
  for (const char flag : {'C', 'N', '4', 'n'}) {
    if (k < token.size() && token[k] == flag) ++k;
  }
  const bool keyword = token.compare(k, std::string::npos, "OFF") == 0;
  if (!keyword && extension != ".off") return;
  const bool has_dimension = keyword && token.find('n') != std::string::npos;
  if (keyword && !next()) return;
  if (has_dimension && !next()) return;
  auto count = [&token]() -> unsigned long long {
    if (token.empty() || token.size() > 19 ||
        token.find_first_not_of("0123456789") != std::string::npos) {
      return 0;  // not a count: assimp says what is wrong with it
    }
    return std::stoull(token);
  };
  const unsigned long long vertices = count();
  if (!next()) return;
  const unsigned long long faces = count();
  const std::streamoff header = in.tellg();
  std::error_code error;
  const auto size = std::filesystem::file_size(path, error);
  if (error || header < 0) return;
  const unsigned long long data = size - std::min<unsigned long long>(size, header);
  if (vertices > data / 2 || faces > data / 2 || 2 * (vertices + faces) > data) {
    throw Error(path + ": its OFF header declares " + std::to_string(vertices) + " vertices and " +
                std::to_string(faces) + " faces, which need at least 2 bytes each, but " +
                std::to_string(data) + " bytes follow it");
  }
  CheckOffFaces(path, vertices, faces);
}

// Collada's arrays, accessors and primitives carry a count="N" (and an
// accessor a stride) that assimp reserves for before it reads the data: a
// cube's file declaring a float_array of 10^9 values asks for 4 GB at once.
// Every such count is of things written in the file, each at least a byte,
// so a tag whose count (times its stride) exceeds the file's size is refused.
// Only for Collada: named .dae, or with a <COLLADA element near its start.
// Its elements may nest at most kMaxColladaDepth deep (a skeleton's joints
// are nodes in nodes: deeper than the other files mimic reads).
constexpr int kMaxColladaDepth = 256;
void CheckColladaCounts(const std::string& path, const std::string& extension) {
  std::ifstream in(path, std::ios::binary);
  bool collada = extension == ".dae", xml = collada;
  if (!collada) {
    std::string head(4096, '\0');
    in.read(head.data(), static_cast<std::streamsize>(head.size()));
    head.resize(static_cast<size_t>(in.gcount()));
    std::transform(head.begin(), head.end(), head.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    collada = head.find("<collada") != std::string::npos;
    // Assimp's other XML formats (X3D, AMF, 3MF's model, XGL) nest too.
    const size_t first = head.find_first_not_of(" \t\r\n\xEF\xBB\xBF");
    xml = collada || (first != std::string::npos && head[first] == '<');
    if (!xml) return;
    in.clear();
    in.seekg(0);
  }
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  // Assimp recurses once per nested <node> (and its post-processing once per
  // level of the node tree): 10,000 nested nodes in 377 kB overflowed the stack.
  if (const std::string why = CheckXmlNesting(text, kMaxColladaDepth); !why.empty()) {
    throw Error(path + ": " + why);
  }
  if (!collada) return;
  const unsigned long long size = text.size();
  // The number attribute NAME = "..." in TAG holds as pugixml (assimp's XML
  // reader) reads it: spaces, a sign, decimal or 0x hex. 1 when absent or
  // not a number; ULLONG_MAX for a negative one or one too long to be real.
  auto attribute = [](std::string_view tag, std::string_view name) {
    auto space = [](char c) { return std::isspace(static_cast<unsigned char>(c)) != 0; };
    for (size_t at = tag.find(name); at != std::string_view::npos; at = tag.find(name, at + 1)) {
      if (at > 0 && !space(tag[at - 1])) continue;  // e.g. vcount
      size_t k = at + name.size();
      while (k < tag.size() && space(tag[k])) ++k;
      if (k >= tag.size() || tag[k] != '=') continue;
      ++k;
      while (k < tag.size() && space(tag[k])) ++k;
      if (k >= tag.size() || (tag[k] != '"' && tag[k] != '\'')) continue;
      const size_t close = tag.find(tag[k], k + 1);
      std::string_view value =
          tag.substr(k + 1, close == std::string_view::npos ? close : close - k - 1);
      while (!value.empty() && space(value.front())) value.remove_prefix(1);
      if (!value.empty() && value.front() == '-') return ULLONG_MAX;
      if (!value.empty() && value.front() == '+') value.remove_prefix(1);
      const bool hex = value.size() > 1 && value[0] == '0' && (value[1] == 'x' || value[1] == 'X');
      if (hex) value.remove_prefix(2);
      const char* digits = hex ? "0123456789abcdefABCDEF" : "0123456789";
      value = value.substr(0, value.find_first_not_of(digits));
      while (value.size() > 1 && value.front() == '0') value.remove_prefix(1);
      if (value.empty()) return 1ULL;
      if (value.size() > 15) return ULLONG_MAX;
      return std::stoull(std::string(value), nullptr, hex ? 16 : 10);
    }
    return 1ULL;
  };
  for (size_t begin = text.find('<'); begin != std::string::npos;
       begin = text.find('<', begin + 1)) {
    const size_t end = std::min(text.find('>', begin), text.size());
    const std::string_view tag(text.data() + begin, end - begin);
    const size_t tag_at = begin;
    const unsigned long long count = attribute(tag, "count");
    const unsigned long long stride = attribute(tag, "stride");
    if (count > size || stride > size || count * stride > size) {
      throw Error(path + ": a tag at byte " + std::to_string(begin) + " declares count " +
                  std::to_string(count) +
                  (stride > 1 ? " x stride " + std::to_string(stride) : "") + ", more than its " +
                  std::to_string(size) + " bytes can hold");
    }
    if (end == text.size()) break;
    begin = end;
    // A primitive's index list, <p> (or a hole's, <h>): assimp reads numbers until
    // the text ends, and a character that is neither a digit, a sign nor a space
    // stops it for good; it appends a 0 for ever (found by fuzz_mesh: one byte 0xA8
    // in ConcavePolygon.dae's <p> took 2.2 GB). Only those characters may be in one,
    // and comments: anything else (an element, CDATA, an entity) is refused too.
    const size_t name_end = tag.find_first_of(" \t\r\n/", 1);
    const std::string_view name =
        tag.substr(1, name_end == std::string_view::npos ? std::string_view::npos : name_end - 1);
    if ((name != "p" && name != "h") || tag.back() == '/') continue;
    for (size_t k = end + 1; k < text.size(); ++k) {
      const char c = text[k];
      if (text.compare(k, 4, "<!--") == 0) {
        k = text.find("-->", k);
        if (k == std::string::npos) break;
        k += 2;
        continue;
      }
      if (text.compare(k, 2, "</") == 0) break;
      if (std::isdigit(static_cast<unsigned char>(c)) || c == '-' || c == '+' || c == ' ' ||
          c == '\t' || c == '\r' || c == '\n' || c == '\f') {
        continue;
      }
      char shown[8];
      if (std::isprint(static_cast<unsigned char>(c))) {
        std::snprintf(shown, sizeof shown, "'%c'", c);
      } else {
        std::snprintf(shown, sizeof shown, "0x%02x", static_cast<unsigned char>(c));
      }
      throw Error(path + ": the index list <" + std::string(name) + "> at byte " +
                  std::to_string(tag_at) + " holds " + shown + " at byte " + std::to_string(k) +
                  " (only numbers: assimp would read it for ever)");
    }
  }
}

}  // namespace

double TriangleMesh::SurfaceArea() const {
  double area = 0;
  for (const Eigen::Vector3i& t : triangles) {
    area += (vertices[t[1]] - vertices[t[0]]).cross(vertices[t[2]] - vertices[t[0]]).norm();
  }
  return area / 2;
}

double TriangleMesh::Volume() const {
  // Divergence theorem: the signed tetrahedra spanned with the origin.
  double volume = 0;
  for (const Eigen::Vector3i& t : triangles) {
    volume += vertices[t[0]].dot(vertices[t[1]].cross(vertices[t[2]]));
  }
  return volume / 6;
}

Eigen::AlignedBox3d TriangleMesh::Bounds() const {
  Eigen::AlignedBox3d box;  // empty
  for (const Eigen::Vector3d& v : vertices) box.extend(v);
  return box;
}

void TriangleMesh::Scale(const Eigen::Vector3d& factors) {
  MIMIC_CHECK((factors.array() != 0).all());
  for (Eigen::Vector3d& v : vertices) v = v.cwiseProduct(factors);
  const Eigen::Vector3d inverse = factors.cwiseInverse();
  for (Eigen::Vector3d& n : normals) n = n.cwiseProduct(inverse).normalized();
  // A mirror would turn the faces inside out.
  if (factors.prod() < 0) {
    for (Eigen::Vector3i& t : triangles) std::swap(t[1], t[2]);
  }
}

TriangleMesh LoadMesh(const std::string& path) {
  std::error_code error;
  if (!std::filesystem::exists(path, error)) throw Error(path + ": no such file");
  if (!std::filesystem::is_regular_file(path, error)) throw Error(path + ": not a regular file");
  // Assimp allocates from a header's counts before reading the data: refuse
  // counts that the file cannot hold, before assimp sees them.
  std::string extension = std::filesystem::path(path).extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  CheckPlyCounts(path);
  CheckOffCounts(path, extension);
  CheckColladaCounts(path, extension);

  Assimp::Importer importer;
  // No GenNormals: see GenerateNormals. No FindInvalidData either: it drops a
  // mesh's normals when any one is zero (STL exporters write zero facet
  // normals), where RepairNormals fixes just that one.
  const unsigned flags = aiProcess_Triangulate | aiProcess_JoinIdenticalVertices |
                         aiProcess_SortByPType | aiProcess_ValidateDataStructure;
  // The importer alone first: a face with no vertex (a PLY face list of 0
  // entries) made SortByPType read through a null index array (a SIGBUS, found
  // by fuzz_mesh), so such faces are refused before the post-processing, which
  // then gives what ReadFile with the flags gives (the same meshes, checked on
  // assimp's samples and the bundled meshes).
  const aiScene* scene = importer.ReadFile(path, 0);
  if (scene != nullptr && scene->mRootNode != nullptr) {
    for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
      const aiMesh* part = scene->mMeshes[m];
      for (unsigned f = 0; f < part->mNumFaces; ++f) {
        if (part->mFaces[f].mNumIndices == 0 || part->mFaces[f].mIndices == nullptr) {
          throw Error(path + ": face " + std::to_string(f) + " of mesh " + std::to_string(m) +
                      " has no vertices");
        }
      }
    }
    scene = importer.ApplyPostProcessing(flags);
  }
  if (scene == nullptr || scene->mRootNode == nullptr) {
    throw Error(path + ": assimp cannot read it (" + OneLine(importer.GetErrorString()) + ")");
  }

  Collector collector{scene, {}};
  collector.AddNode(scene->mRootNode, Eigen::Matrix4d::Identity());
  TriangleMesh& mesh = collector.mesh;
  if (mesh.triangles.empty()) throw Error(path + ": holds no triangles");
  if (!collector.all_have_uvs) mesh.uvs.clear();
  RepairNormals(&mesh);
  return std::move(mesh);
}

const char* PrimitiveTypeName(PrimitiveType type) {
  switch (type) {
    case PrimitiveType::kTruncatedCone: return "truncated_cone";
    case PrimitiveType::kCapsule: return "capsule";
    case PrimitiveType::kEllipsoid: return "ellipsoid";
  }
  return "unknown";
}

bool ParsePrimitiveType(const std::string& name, PrimitiveType* type) {
  for (PrimitiveType t :
       {PrimitiveType::kTruncatedCone, PrimitiveType::kCapsule, PrimitiveType::kEllipsoid}) {
    if (name == PrimitiveTypeName(t)) {
      *type = t;
      return true;
    }
  }
  return false;
}

TriangleMesh MakePrimitive(const Primitive& p) {
  switch (p.type) {
    case PrimitiveType::kTruncatedCone:
      return MakeTruncatedCone(p.length, p.radius_proximal, p.radius_distal, p.segments, p.rings);
    case PrimitiveType::kCapsule:
      return MakeCapsule(p.length, p.radius_proximal, p.radius_distal, p.segments, p.rings);
    case PrimitiveType::kEllipsoid:
      return MakeEllipsoid(p.length, p.radius_proximal, p.radius_distal, p.segments, p.rings);
  }
  MIMIC_CHECK(false && "unknown primitive type");
  return {};
}

// Side: `rings` bands along z. The flat caps have their own vertices, with
// axial normals, so the rims stay sharp; they map to the v = 0 and v = 1 rows
// of the texture (u by azimuth), i.e. a cap takes the colour of the adjacent
// edge of the side, the only part of the texture a side view can observe.
TriangleMesh MakeTruncatedCone(double length, double radius_proximal, double radius_distal,
                               int segments, int rings) {
  MIMIC_CHECK(length > 0 && radius_proximal > 0 && radius_distal > 0);
  MIMIC_CHECK(segments >= 3 && rings >= 1);
  TriangleMesh mesh;
  const double r0 = radius_proximal;
  const double r1 = radius_distal;
  const Eigen::Vector2d side_normal = Eigen::Vector2d(length, r0 - r1).normalized();
  auto ring_point = [&](double r, double z, int j) {
    const Eigen::Vector2d d = Direction(j, segments);
    return Eigen::Vector3d(r * d.x(), r * d.y(), z);
  };
  // Bottom cap: centre, then rim; seen from -z.
  AddGrid(
      segments, {0.0, 0.0}, true, false,
      [&](int row, int j) {
        return std::make_pair(row == 0 ? Eigen::Vector3d::Zero() : ring_point(r0, 0, j),
                              Eigen::Vector3d(-Eigen::Vector3d::UnitZ()));
      },
      &mesh);
  const std::vector<double> vs = Linspace(0, 1, rings);
  AddGrid(
      segments, vs, false, false,
      [&](int row, int j) {
        // The last row exactly at z = length and r = r1, to meet the cap rim.
        const double t = vs[row];
        const double z = row == rings ? length : length * t;
        const double r = row == rings ? r1 : r0 + (r1 - r0) * t;
        const Eigen::Vector2d d = Direction(j, segments);
        return std::make_pair(
            ring_point(r, z, j),
            Eigen::Vector3d(side_normal.x() * d.x(), side_normal.x() * d.y(), side_normal.y()));
      },
      &mesh);
  AddGrid(
      segments, {1.0, 1.0}, false, true,
      [&](int row, int j) {
        return std::make_pair(row == 1 ? Eigen::Vector3d(0, 0, length) : ring_point(r1, length, j),
                              Eigen::Vector3d(Eigen::Vector3d::UnitZ()));
      },
      &mesh);
  return mesh;
}

// The convex hull of the spheres of radius_proximal at z = 0 and
// radius_distal at z = length: a cone side tangent to both spheres, closed by
// the spherical caps beyond the tangent circles. With equal radii the caps are
// exactly the hemispheres centred on the joints; otherwise the tangent circles
// sit at latitude alpha, sin(alpha) = (r0 - r1) / length, which keeps the
// surface and its normals smooth (a side between the equators would leave a
// crease, concave at the thinner end). When one sphere contains the other the
// hull is that sphere and the other parts degenerate to zero area.
//
// Rows: each cap gets bands of about the azimuthal step (at least 1), the side
// `rings` bands. v is the arc length along a meridian from the proximal pole
// (v = 0) to the distal pole (v = 1), so the texture has even density along
// the limb and does not bunch up near the poles.
TriangleMesh MakeCapsule(double length, double radius_proximal, double radius_distal, int segments,
                         int rings) {
  MIMIC_CHECK(length > 0 && radius_proximal > 0 && radius_distal > 0);
  MIMIC_CHECK(segments >= 3 && rings >= 1);
  const double r0 = radius_proximal;
  const double r1 = radius_distal;
  const double sin_alpha = std::clamp((r0 - r1) / length, -1.0, 1.0);
  const double alpha = std::asin(sin_alpha);
  const double step = 2 * kPi / segments;
  const int bottom_bands = std::max(1, static_cast<int>(std::lround((alpha + kPi / 2) / step)));
  const int top_bands = std::max(1, static_cast<int>(std::lround((kPi / 2 - alpha) / step)));

  // Meridian profile: radius, height and latitude (the normal's elevation).
  struct ProfilePoint {
    double r, z, latitude;
  };
  std::vector<ProfilePoint> profile;
  for (double lat : Linspace(-kPi / 2, alpha, bottom_bands)) {
    profile.push_back({r0 * std::cos(lat), r0 * std::sin(lat), lat});
  }
  profile.front().r = 0;  // exact poles, so the pole vertices coincide
  const ProfilePoint side_start = profile.back();
  const ProfilePoint side_end{r1 * std::cos(alpha), length + r1 * std::sin(alpha), alpha};
  for (int i = 1; i <= rings; ++i) {
    const double t = static_cast<double>(i) / rings;
    profile.push_back(i == rings
                          ? side_end
                          : ProfilePoint{side_start.r + (side_end.r - side_start.r) * t,
                                         side_start.z + (side_end.z - side_start.z) * t, alpha});
  }
  const std::vector<double> top = Linspace(alpha, kPi / 2, top_bands);
  for (size_t i = 1; i < top.size(); ++i) {
    profile.push_back({r1 * std::cos(top[i]), length + r1 * std::sin(top[i]), top[i]});
  }
  profile.back().r = 0;

  std::vector<double> vs(profile.size(), 0.0);
  for (size_t i = 1; i < profile.size(); ++i) {
    vs[i] =
        vs[i - 1] + std::hypot(profile[i].r - profile[i - 1].r, profile[i].z - profile[i - 1].z);
  }
  const double total = vs.back();
  for (double& v : vs) v /= total;
  vs.back() = 1;

  TriangleMesh mesh;
  AddGrid(
      segments, vs, true, true,
      [&](int row, int j) {
        const ProfilePoint& p = profile[row];
        const Eigen::Vector2d d = Direction(j, segments);
        const double c = std::cos(p.latitude);
        return std::make_pair(Eigen::Vector3d(p.r * d.x(), p.r * d.y(), p.z),
                              Eigen::Vector3d(c * d.x(), c * d.y(), std::sin(p.latitude)));
      },
      &mesh);
  return mesh;
}

// Latitude theta in `rings` equal steps (at least 2) from the proximal pole;
// each row's vertices sit at the true azimuths 2 pi j / segments (not the
// parametric angle of the ellipse), so u = atan2(y, x) / (2 pi) holds exactly
// when radius_x != radius_y. v = z / length.
TriangleMesh MakeEllipsoid(double length, double radius_x, double radius_y, int segments,
                           int rings) {
  MIMIC_CHECK(length > 0 && radius_x > 0 && radius_y > 0);
  MIMIC_CHECK(segments >= 3 && rings >= 1);
  const int bands = std::max(2, rings);
  const double a = radius_x;
  const double b = radius_y;
  const double c = length / 2;
  std::vector<double> sin_theta(bands + 1);
  std::vector<double> z(bands + 1);
  std::vector<double> vs(bands + 1);
  for (int i = 0; i <= bands; ++i) {
    const double theta = kPi * i / bands;
    sin_theta[i] = (i == 0 || i == bands) ? 0.0 : std::sin(theta);
    z[i] = i == bands ? length : c * (1 - std::cos(theta));
    vs[i] = z[i] / length;
  }
  TriangleMesh mesh;
  AddGrid(
      segments, vs, true, true,
      [&](int row, int j) {
        const Eigen::Vector2d d = Direction(j, segments);
        // Distance from the axis to the equator at this azimuth.
        const double rho = 1 / std::hypot(d.x() / a, d.y() / b);
        const Eigen::Vector3d p(sin_theta[row] * rho * d.x(), sin_theta[row] * rho * d.y(), z[row]);
        // Gradient of (x/a)^2 + (y/b)^2 + ((z-c)/c)^2.
        const Eigen::Vector3d n(p.x() / (a * a), p.y() / (b * b), (p.z() - c) / (c * c));
        return std::make_pair(p, Eigen::Vector3d(n.normalized()));
      },
      &mesh);
  return mesh;
}

}  // namespace mimic
