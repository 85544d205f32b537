#include "phongfit/image/mesh.h"

#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <assimp/Importer.hpp>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <glm/geometric.hpp>
#include <sstream>
#include <stdexcept>
#include <string>
#include <unordered_map>

#include "phongfit/core/error.h"

namespace phongfit {

namespace fs = std::filesystem;

namespace {

bool IsFinite(const glm::dvec3& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

std::string VectorText(const glm::dvec3& v) {
  std::ostringstream out;
  out << "(" << v.x << ", " << v.y << ", " << v.z << ")";
  return out.str();
}

// The first line of a text mesh file holding a number that is not finite (assimp reads "nan" and
// "inf" as such and keeps no line numbers); 0 for a binary file or where none is found. Only to
// say where a non-finite value is: the mesh itself is assimp's reading.
size_t FirstNonFiniteLine(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  size_t number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (number == 2 && line.rfind("format binary", 0) == 0) return 0;  // a binary PLY
    std::istringstream tokens(line);
    std::string token;
    while (tokens >> token) {
      char* end = nullptr;
      const double value = std::strtod(token.c_str(), &end);
      if (end != token.c_str() && *end == '\0' && !std::isfinite(value)) return number;
    }
  }
  return 0;
}

// The index a reader gives a vertex need not be the file's (assimp splits and joins them): a text
// file's line says where the value is; otherwise the index in the mesh as read.
[[noreturn]] void FailNonFinite(const TriangleMesh& mesh, const std::string& what, size_t vertex,
                                const glm::dvec3& value) {
  const size_t line = mesh.file.empty() ? 0 : FirstNonFiniteLine(mesh.file);
  const std::string where =
      line > 0
          ? mesh.file.string() + ":" + std::to_string(line) + ": a vertex has a non-finite " + what
          : mesh.file.string() + ": vertex " + std::to_string(vertex) + " has a non-finite " + what;
  throw InputError(where + " " + VectorText(value) + " (every coordinate must be a finite number)");
}

// A face's index that names no vertex: refused before any vertex is read through it (assimp's PLY
// reader passes -1, read as 4294967295, and 7 of 3 vertices through).
[[noreturn]] void FailIndex(const std::filesystem::path& file, size_t face, uint64_t index,
                            size_t num_vertices) {
  throw InputError(file.string() + ": face " + std::to_string(face) + " refers to vertex " +
                   std::to_string(index) + ", and the mesh has " + std::to_string(num_vertices) +
                   " (vertices count from 0)");
}

bool IsObjPath(const fs::path& path) {
  std::string ext = path.extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext == ".obj";
}

// What assimp's OBJ reader does not say, from the file's text: a `vt` holding a number that is not
// finite (assimp reads "nan" there as 0) is refused with its line; a face without texture
// coordinates (no vt index) among faces with them, whose corners assimp puts at UV (0, 0), is
// returned as the first such face's line and their count ("" where every face has them, or none).
std::string CheckObjTextureCoordinates(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  size_t number = 0, faces = 0, without = 0, first_without = 0;
  auto is_space = [](char c) { return c == ' ' || c == '\t' || c == '\r'; };
  while (std::getline(in, line)) {
    ++number;
    size_t i = 0;
    while (i < line.size() && is_space(line[i])) ++i;
    const bool vt = line.compare(i, 2, "vt") == 0 && i + 2 < line.size() && is_space(line[i + 2]);
    const bool face = line.compare(i, 1, "f") == 0 && i + 1 < line.size() && is_space(line[i + 1]);
    if (!vt && !face) continue;
    i += vt ? 2 : 1;
    bool corner_without = false;
    while (true) {
      while (i < line.size() && is_space(line[i])) ++i;
      if (i >= line.size() || line[i] == '#') break;
      size_t end = i;
      while (end < line.size() && !is_space(line[end])) ++end;
      const std::string token = line.substr(i, end - i);
      i = end;
      if (vt) {
        char* parsed = nullptr;
        const double value = std::strtod(token.c_str(), &parsed);
        if (parsed != token.c_str() && *parsed == '\0' && !std::isfinite(value)) {
          throw InputError(path.string() + ":" + std::to_string(number) +
                           ": a vertex has a non-finite UV \"" + token +
                           "\" (every coordinate must be a finite number)");
        }
      } else {
        // v, v/vt, v/vt/vn or v//vn: the texture coordinate is the second field.
        const size_t slash = token.find('/');
        corner_without = corner_without || slash == std::string::npos ||
                         slash + 1 == token.size() || token[slash + 1] == '/';
      }
    }
    if (face) {
      ++faces;
      if (corner_without && without++ == 0) first_without = number;
    }
  }
  if (without == 0 || without == faces) return "";
  return path.string() + ":" + std::to_string(first_without) +
         ": a face has no texture coordinates (no vt index; " + std::to_string(without) + " of " +
         std::to_string(faces) + " faces have none)";
}

glm::dvec3 Transform(const aiMatrix4x4& m, const aiVector3D& v) {
  const aiVector3D t = m * v;
  return glm::dvec3(t.x, t.y, t.z);
}

// Appends the triangles of every mesh under `node`, with its transform (and its parents').
void AppendNode(const aiScene& scene, const aiNode& node, const aiMatrix4x4& parent,
                TriangleMesh* out, bool with_normals, bool with_uvs) {
  const aiMatrix4x4 transform = parent * node.mTransformation;
  // Normals transform with the inverse transpose of the linear part.
  aiMatrix3x3 normal_transform(transform);
  normal_transform.Inverse().Transpose();
  for (unsigned k = 0; k < node.mNumMeshes; ++k) {
    const aiMesh& mesh = *scene.mMeshes[node.mMeshes[k]];
    const auto base = static_cast<uint32_t>(out->position.size());
    for (unsigned i = 0; i < mesh.mNumVertices; ++i) {
      out->position.push_back(Transform(transform, mesh.mVertices[i]));
      if (with_normals) {
        const aiVector3D& n = mesh.mNormals[i];
        const aiVector3D t = normal_transform * n;
        glm::dvec3 normal(t.x, t.y, t.z);
        const double length = glm::length(normal);
        // A zero normal stays zero (the triangle is flat-shaded); a non-finite one is refused.
        if (length > 0.0) normal /= length;
        out->normal.push_back(normal);
      }
      if (with_uvs) {
        const aiVector3D& uv = mesh.mTextureCoords[0][i];
        out->uv.emplace_back(uv.x, uv.y);
      }
    }
    for (unsigned f = 0; f < mesh.mNumFaces; ++f) {
      const aiFace& face = mesh.mFaces[f];
      if (face.mNumIndices != 3) continue;  // a point or a line (polygons are triangulated)
      // Checked here, before `base` is added: a sum past 2^32 would wrap into range.
      for (unsigned k = 0; k < 3; ++k) {
        if (face.mIndices[k] >= mesh.mNumVertices) {
          FailIndex(out->file, out->triangle.size(), face.mIndices[k], mesh.mNumVertices);
        }
      }
      out->triangle.push_back(
          {base + face.mIndices[0], base + face.mIndices[1], base + face.mIndices[2]});
    }
  }
  for (unsigned c = 0; c < node.mNumChildren; ++c) {
    AppendNode(scene, *node.mChildren[c], transform, out, with_normals, with_uvs);
  }
}

// Drops the triangles whose area is 0 (or not finite): they have no normal, and a ray cannot
// meet them.
void DropDegenerateTriangles(TriangleMesh* mesh) {
  size_t kept = 0;
  for (const std::array<uint32_t, 3>& t : mesh->triangle) {
    const glm::dvec3 e1 = mesh->position[t[1]] - mesh->position[t[0]];
    const glm::dvec3 e2 = mesh->position[t[2]] - mesh->position[t[0]];
    if (glm::length(glm::cross(e1, e2)) > 0.0) mesh->triangle[kept++] = t;
  }
  mesh->triangle.resize(kept);
}

}  // namespace

namespace {

void CheckFiniteValues(const TriangleMesh& mesh) {
  const std::string name = mesh.file.string();
  const size_t n = mesh.position.size();
  for (size_t i = 0; i < n; ++i) {
    if (!IsFinite(mesh.position[i])) FailNonFinite(mesh, "position", i, mesh.position[i]);
  }
  if (mesh.HasNormals()) {
    if (mesh.normal.size() != n) throw InputError(name + ": the normals are not one per vertex");
    for (size_t i = 0; i < n; ++i) {
      if (!IsFinite(mesh.normal[i])) FailNonFinite(mesh, "normal", i, mesh.normal[i]);
    }
  }
  if (mesh.HasUvs()) {
    if (mesh.uv.size() != n) throw InputError(name + ": the UVs are not one per vertex");
    for (size_t i = 0; i < n; ++i) {
      const glm::dvec3 uv(mesh.uv[i].x, mesh.uv[i].y, 0.0);
      if (!IsFinite(uv)) FailNonFinite(mesh, "UV", i, uv);
    }
  }
}

// Before anything reads a triangle's vertices (DropDegenerateTriangles does).
void CheckIndices(const TriangleMesh& mesh) {
  const size_t n = mesh.position.size();
  // The ray tracer indexes with 32 bits.
  if (n > UINT32_MAX) throw InputError(mesh.file.string() + ": more than 2^32 vertices");
  for (size_t f = 0; f < mesh.triangle.size(); ++f) {
    for (uint32_t index : mesh.triangle[f]) {
      if (index >= n) FailIndex(mesh.file, f, index, n);
    }
  }
}

}  // namespace

void CheckMesh(const TriangleMesh& mesh) {
  CheckFiniteValues(mesh);
  CheckIndices(mesh);
  if (mesh.triangle.empty()) {
    throw InputError(mesh.file.string() +
                     ": the mesh has no faces (no triangle or polygon of non-zero area): a mesh "
                     "geometry needs a surface for the pixels' rays to meet");
  }
}

TriangleMesh ReadMesh(const fs::path& path) {
  if (!fs::is_regular_file(path)) {
    throw InputError(path.string() + ": no such mesh file (OBJ or PLY)");
  }
  const std::string uvs_missing = IsObjPath(path) ? CheckObjTextureCoordinates(path) : "";
  Assimp::Importer importer;
  // No normals are generated: a file without them is flat-shaded with face normals, computed from
  // the triangle, which is what a polygon soup means.
  const aiScene* scene = importer.ReadFile(path.string(), aiProcess_Triangulate);
  if (scene == nullptr) {
    throw InputError(path.string() + ": cannot read the mesh: " + importer.GetErrorString());
  }
  // A reader that gives every face corner its own vertex (assimp's OBJ reader does; its PLY
  // reader keeps the file's) has the corners shared again: a third of the memory. Only then:
  // joining costs 4 times the reading (measured, 0.6 s for 330k triangles).
  bool unshared = false;
  for (unsigned k = 0; k < scene->mNumMeshes; ++k) {
    const aiMesh& m = *scene->mMeshes[k];
    unshared = unshared || (m.mNumFaces > 1 && m.mNumVertices >= 3 * m.mNumFaces);
  }
  if (unshared) scene = importer.ApplyPostProcessing(aiProcess_JoinIdenticalVertices);
  if (scene == nullptr) {
    throw InputError(path.string() + ": cannot read the mesh: " + importer.GetErrorString());
  }
  TriangleMesh mesh;
  mesh.file = path;
  // Normals and UVs are taken where every mesh of the file has them (else a triangle's would
  // come from nowhere).
  bool with_normals = scene->mNumMeshes > 0, with_uvs = scene->mNumMeshes > 0;
  for (unsigned k = 0; k < scene->mNumMeshes; ++k) {
    with_normals = with_normals && scene->mMeshes[k]->HasNormals();
    with_uvs = with_uvs && scene->mMeshes[k]->HasTextureCoords(0);
  }
  if (scene->mRootNode != nullptr) {
    AppendNode(*scene, *scene->mRootNode, aiMatrix4x4(), &mesh, with_normals, with_uvs);
  }
  // Faces without UVs among faces with them: no UVs, rather than some at (0, 0), and why.
  if (!uvs_missing.empty()) {
    mesh.uv.clear();
    mesh.uvs_missing = uvs_missing;
  }
  // Non-finite values first: a NaN vertex makes its triangles' areas NaN, and they would be
  // dropped as degenerate without a word. The indices are in range: AppendNode checked them.
  CheckFiniteValues(mesh);
  DropDegenerateTriangles(&mesh);
  CheckMesh(mesh);
  return mesh;
}

TriangleMesh TessellatedSphere(const glm::dvec3& center, double radius, int subdivisions,
                               bool vertex_normals) {
  // The icosahedron's 12 vertices, (0, ±1, ±φ) and its cyclic permutations, and its 20 faces.
  const double phi = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<glm::dvec3> unit = {{-1, phi, 0}, {1, phi, 0}, {-1, -phi, 0}, {1, -phi, 0},
                                  {0, -1, phi}, {0, 1, phi}, {0, -1, -phi}, {0, 1, -phi},
                                  {phi, 0, -1}, {phi, 0, 1}, {-phi, 0, -1}, {-phi, 0, 1}};
  for (glm::dvec3& v : unit) v = glm::normalize(v);
  std::vector<std::array<uint32_t, 3>> faces = {
      {0, 11, 5},  {0, 5, 1},  {0, 1, 7},  {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
      {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
      {3, 8, 9},   {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
  for (int s = 0; s < subdivisions; ++s) {
    // Each edge's midpoint, once (keyed by its ordered vertex pair), pushed onto the sphere.
    std::unordered_map<uint64_t, uint32_t> midpoint;
    auto middle = [&](uint32_t a, uint32_t b) {
      const uint64_t key = (uint64_t{std::min(a, b)} << 32) | std::max(a, b);
      const auto [it, inserted] = midpoint.try_emplace(key, static_cast<uint32_t>(unit.size()));
      if (inserted) unit.push_back(glm::normalize(unit[a] + unit[b]));
      return it->second;
    };
    std::vector<std::array<uint32_t, 3>> finer;
    finer.reserve(4 * faces.size());
    for (const auto& [a, b, c] : faces) {
      const uint32_t ab = middle(a, b), bc = middle(b, c), ca = middle(c, a);
      finer.push_back({a, ab, ca});
      finer.push_back({b, bc, ab});
      finer.push_back({c, ca, bc});
      finer.push_back({ab, bc, ca});
    }
    faces = std::move(finer);
  }
  TriangleMesh mesh;
  mesh.triangle = std::move(faces);
  mesh.position.reserve(unit.size());
  for (const glm::dvec3& u : unit) mesh.position.push_back(center + radius * u);
  if (vertex_normals) mesh.normal = std::move(unit);
  return mesh;
}

TriangleMesh UvSphere(const glm::dvec3& center, double radius, int rings, int segments) {
  if (rings < 2 || segments < 3 || !(radius > 0.0)) {
    throw std::invalid_argument("UvSphere: needs rings >= 2, segments >= 3 and a radius > 0");
  }
  const double pi = std::acos(-1.0);
  TriangleMesh mesh;
  const auto vertex = [&](int i, int j) { return static_cast<uint32_t>(i * (segments + 1) + j); };
  for (int i = 0; i <= rings; ++i) {
    const double theta = pi * i / rings;
    for (int j = 0; j <= segments; ++j) {
      const double phi = 2.0 * pi * j / segments;
      const glm::dvec3 n(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi),
                         std::cos(theta));
      mesh.position.push_back(center + radius * n);
      mesh.normal.push_back(n);
      mesh.uv.emplace_back(static_cast<double>(j) / segments, 1.0 - static_cast<double>(i) / rings);
    }
  }
  for (int i = 0; i < rings; ++i) {
    for (int j = 0; j < segments; ++j) {
      // The quad (i, j), (i+1, j), (i+1, j+1), (i, j+1), counter-clockwise seen from outside; at
      // a pole one of its triangles has two vertices at the pole (no area) and is left out.
      if (i != 0) mesh.triangle.push_back({vertex(i, j), vertex(i + 1, j + 1), vertex(i, j + 1)});
      if (i != rings - 1) {
        mesh.triangle.push_back({vertex(i, j), vertex(i + 1, j), vertex(i + 1, j + 1)});
      }
    }
  }
  return mesh;
}

}  // namespace phongfit
