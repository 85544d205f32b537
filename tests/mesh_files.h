// Mesh files written by the tests (OBJ as text, PLY as text or binary), from a TriangleMesh, for
// the reader to read back (src/mesh.cc reads them with assimp).
#ifndef PHONGFIT_TESTS_MESH_FILES_H_
#define PHONGFIT_TESTS_MESH_FILES_H_

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "phongfit/image/mesh.h"

namespace phongfit::testing {

// 17 significant digits: a double read back is the double written.
inline std::string Number(double x) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.17g", x);
  return text;
}

inline void WriteObj(const std::filesystem::path& path, const TriangleMesh& mesh) {
  std::ofstream out(path);
  for (const glm::dvec3& p : mesh.position) {
    out << "v " << Number(p.x) << " " << Number(p.y) << " " << Number(p.z) << "\n";
  }
  for (const glm::dvec3& n : mesh.normal) {
    out << "vn " << Number(n.x) << " " << Number(n.y) << " " << Number(n.z) << "\n";
  }
  for (const glm::dvec2& uv : mesh.uv) out << "vt " << Number(uv.x) << " " << Number(uv.y) << "\n";
  for (const auto& t : mesh.triangle) {
    out << "f";
    for (uint32_t i : t) {
      // OBJ counts from 1; v/vt/vn, with the absent ones left empty.
      const std::string k = std::to_string(i + 1);
      out << " " << k;
      if (mesh.HasUvs() || mesh.HasNormals()) out << "/" << (mesh.HasUvs() ? k : "");
      if (mesh.HasNormals()) out << "/" << k;
    }
    out << "\n";
  }
}

// A PLY file with float positions (and normals), little-endian binary or ASCII.
inline void WritePly(const std::filesystem::path& path, const TriangleMesh& mesh, bool binary) {
  std::ofstream out(path, std::ios::binary);
  out << "ply\nformat " << (binary ? "binary_little_endian" : "ascii") << " 1.0\n"
      << "element vertex " << mesh.position.size() << "\n"
      << "property float x\nproperty float y\nproperty float z\n";
  if (mesh.HasNormals()) out << "property float nx\nproperty float ny\nproperty float nz\n";
  out << "element face " << mesh.triangle.size() << "\n"
      << "property list uchar int vertex_indices\nend_header\n";
  auto put_float = [&](double x) {
    const float f = static_cast<float>(x);
    if (binary) {
      out.write(reinterpret_cast<const char*>(&f), sizeof(f));
    } else {
      out << Number(f) << " ";
    }
  };
  for (size_t i = 0; i < mesh.position.size(); ++i) {
    for (int c = 0; c < 3; ++c) put_float(mesh.position[i][c]);
    if (mesh.HasNormals()) {
      for (int c = 0; c < 3; ++c) put_float(mesh.normal[i][c]);
    }
    if (!binary) out << "\n";
  }
  for (const auto& t : mesh.triangle) {
    if (binary) {
      const unsigned char three = 3;
      out.write(reinterpret_cast<const char*>(&three), 1);
      for (uint32_t i : t) {
        const auto index = static_cast<int32_t>(i);
        out.write(reinterpret_cast<const char*>(&index), sizeof(index));
      }
    } else {
      out << "3 " << t[0] << " " << t[1] << " " << t[2] << "\n";
    }
  }
}

}  // namespace phongfit::testing

#endif  // PHONGFIT_TESTS_MESH_FILES_H_
