// Tests of src/mesh: OBJ and PLY files written here read back with their positions, normals, UVs
// and triangles; bad files (no faces, a NaN vertex, unreadable) refused naming the file; the
// tessellated sphere's size, winding and distance from the sphere.
#include "phongfit/image/mesh.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <glm/geometric.hpp>
#include <string>
#include <utility>
#include <vector>

#include "mesh_files.h"
#include "phongfit/core/error.h"

namespace phongfit {
namespace {

namespace fs = std::filesystem;

fs::path TempDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("phongfit_mesh_test_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

// A unit square in z = 0 as two triangles, with normals tilted per vertex and UVs = (x, y).
TriangleMesh Square() {
  TriangleMesh mesh;
  mesh.position = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  for (const glm::dvec3& p : mesh.position) {
    mesh.normal.push_back(glm::normalize(glm::dvec3(0.1 * p.x, -0.2 * p.y, 1.0)));
    mesh.uv.emplace_back(p.x, p.y);
  }
  mesh.triangle = {{0, 1, 2}, {0, 2, 3}};
  return mesh;
}

// The message of the InputError `read` throws ("" if none).
template <typename Fn>
std::string ErrorOf(const Fn& read) {
  try {
    read();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

// Every triangle of `read` is one of `truth`'s with the same corners (assimp may reorder the
// vertices and, in a triangle, start at another corner), to `tolerance`.
void ExpectSameSurface(const TriangleMesh& truth, const TriangleMesh& read, double tolerance) {
  ASSERT_EQ(read.NumTriangles(), truth.NumTriangles());
  for (size_t f = 0; f < truth.NumTriangles(); ++f) {
    // assimp keeps the faces' order.
    for (int k = 0; k < 3; ++k) {
      const uint32_t a = truth.triangle[f][k], b = read.triangle[f][k];
      EXPECT_LT(glm::length(read.position[b] - truth.position[a]), tolerance) << "face " << f;
      if (truth.HasNormals()) {
        EXPECT_LT(glm::length(read.normal[b] - truth.normal[a]), tolerance) << "face " << f;
      }
      if (truth.HasUvs()) EXPECT_LT(glm::length(read.uv[b] - truth.uv[a]), tolerance);
    }
  }
}

TEST(ReadMeshTest, ObjWithNormalsAndUvs) {
  const fs::path dir = TempDir("obj");
  const TriangleMesh truth = Square();
  testing::WriteObj(dir / "square.obj", truth);
  const TriangleMesh mesh = ReadMesh(dir / "square.obj");
  EXPECT_EQ(mesh.file, dir / "square.obj");
  ASSERT_TRUE(mesh.HasNormals());
  ASSERT_TRUE(mesh.HasUvs());
  // assimp reads OBJ numbers as float (ai_real).
  ExpectSameSurface(truth, mesh, 1e-6);
}

TEST(ReadMeshTest, ObjWithoutNormalsIsFlat) {
  const fs::path dir = TempDir("flat");
  TriangleMesh truth = Square();
  truth.normal.clear();
  truth.uv.clear();
  testing::WriteObj(dir / "square.obj", truth);
  const TriangleMesh mesh = ReadMesh(dir / "square.obj");
  EXPECT_FALSE(mesh.HasNormals());
  EXPECT_FALSE(mesh.HasUvs());
  ExpectSameSurface(truth, mesh, 1e-6);
}

TEST(ReadMeshTest, PolygonsAreTriangulatedAndDegenerateTrianglesDropped) {
  const fs::path dir = TempDir("polygon");
  // A quad, a triangle of zero area (three points on a line) and a line element.
  std::ofstream(dir / "quad.obj") << "v 0 0 0\nv 2 0 0\nv 2 1 0\nv 0 1 0\nv 4 0 0\n"
                                  << "f 1 2 3 4\nf 1 2 5\nl 1 3\n";
  const TriangleMesh mesh = ReadMesh(dir / "quad.obj");
  EXPECT_EQ(mesh.NumTriangles(), 2u);
}

TEST(ReadMeshTest, PlyBinaryAndAscii) {
  const fs::path dir = TempDir("ply");
  const TriangleMesh truth = TessellatedSphere({0.5, -1.0, 2.0}, 1.5, 2, true);
  for (bool binary : {true, false}) {
    const fs::path path = dir / (binary ? "binary.ply" : "ascii.ply");
    testing::WritePly(path, truth, binary);
    const TriangleMesh mesh = ReadMesh(path);
    EXPECT_TRUE(mesh.HasNormals());
    EXPECT_FALSE(mesh.HasUvs());
    // Float coordinates: within 2^-24 relative of a coordinate ≤ 3.5.
    ExpectSameSurface(truth, mesh, 1e-6);
  }
}

TEST(ReadMeshTest, BadFilesNameTheFile) {
  const fs::path dir = TempDir("bad");
  // Vertices and no face, in OBJ and PLY.
  std::ofstream(dir / "points.obj") << "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
  std::ofstream(dir / "points.ply") << "ply\nformat ascii 1.0\nelement vertex 3\n"
                                    << "property float x\nproperty float y\nproperty float z\n"
                                    << "element face 0\nproperty list uchar int vertex_indices\n"
                                    << "end_header\n0 0 0\n1 0 0\n0 1 0\n";
  // Every triangle degenerate: no surface either.
  std::ofstream(dir / "line.obj") << "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n";
  for (const char* name : {"points.obj", "points.ply", "line.obj"}) {
    const std::string error = ErrorOf([&] { ReadMesh(dir / name); });
    EXPECT_NE(error.find((dir / name).string()), std::string::npos) << error;
    // assimp itself refuses a file with no face ("no output meshes") for some formats: either
    // way the message says what is missing.
    EXPECT_TRUE(error.find("no faces") != std::string::npos ||
                error.find("No output meshes") != std::string::npos)
        << error;
  }
  // A NaN vertex on line 3 (assimp reads "nan" as NaN).
  std::ofstream(dir / "nan.obj") << "v 0 0 0\nv 1 0 0\nv 0 nan 0\nf 1 2 3\n";
  const std::string nan_error = ErrorOf([&] { ReadMesh(dir / "nan.obj"); });
  EXPECT_NE(nan_error.find((dir / "nan.obj").string() + ":3: "), std::string::npos) << nan_error;
  EXPECT_NE(nan_error.find("a vertex has a non-finite position"), std::string::npos) << nan_error;
  // A face referring to a vertex that does not exist: assimp's message, after the file's name.
  std::ofstream(dir / "index.obj") << "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n";
  const std::string index_error = ErrorOf([&] { ReadMesh(dir / "index.obj"); });
  EXPECT_EQ(index_error.rfind((dir / "index.obj").string() + ": cannot read the mesh: ", 0), 0u)
      << index_error;
  const std::string missing = ErrorOf([&] { ReadMesh(dir / "missing.obj"); });
  EXPECT_NE(missing.find("missing.obj: no such mesh file"), std::string::npos) << missing;
}

// An OBJ face without texture coordinates (no vt index) among faces with them: assimp gives its
// corners UV (0, 0), which the texture-space fit pooled into one texel (issue 31, item 18). The
// mesh is read without UVs, and says which face lacks them; a `vt` holding a non-finite number
// is refused with its line (assimp reads "nan" there as 0).
TEST(ReadMeshTest, ObjFacesWithoutTextureCoordinatesLeaveTheMeshWithoutUvs) {
  const fs::path dir = TempDir("partial_uv");
  const fs::path partial = dir / "partial.obj";
  std::ofstream(partial) << "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
                         << "vt 0 0\nvt 1 0\nvt 1 1\n"
                         << "f 1/1 2/2 3/3\nf 1 3 4\n";
  const TriangleMesh mesh = ReadMesh(partial);
  EXPECT_EQ(mesh.NumTriangles(), 2u);
  EXPECT_FALSE(mesh.HasUvs());
  EXPECT_EQ(mesh.uvs_missing.rfind(partial.string() + ":9: ", 0), 0u) << mesh.uvs_missing;
  EXPECT_NE(mesh.uvs_missing.find("1 of 2 faces"), std::string::npos) << mesh.uvs_missing;
  // Every face with its texture coordinates: the UVs are read, and nothing is missing.
  std::ofstream(dir / "full.obj") << "v 0 0 0\nv 1 0 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\n"
                                  << "f 1/1 2/2 3/3\n";
  const TriangleMesh full = ReadMesh(dir / "full.obj");
  EXPECT_TRUE(full.HasUvs());
  EXPECT_EQ(full.uvs_missing, "");
  for (const char* value : {"nan", "inf", "-inf", "1e999"}) {
    SCOPED_TRACE(value);
    const fs::path path = dir / "nan_uv.obj";
    std::ofstream(path) << "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt " << value << " 0\nvt 0 1\n"
                        << "f 1/1 2/2 3/3\n";
    const std::string error = ErrorOf([&] { ReadMesh(path); });
    EXPECT_EQ(error.rfind(path.string() + ":5: a vertex has a non-finite UV", 0), 0u) << error;
  }
}

// A PLY face index that names no vertex is refused with the index, before any vertex is read
// through it (it crashed the reader: the degenerate-triangle pass read the vertices first). ASCII
// PLY, whose indices assimp passes through unchecked: -1 (read as 2^32 - 1) and 7 of 3.
TEST(ReadMeshTest, PlyFaceIndexOutOfRangeIsRefusedNamingIt) {
  const fs::path dir = TempDir("ply_index");
  for (const auto& [index, read_as] :
       std::vector<std::pair<std::string, std::string>>{{"-1", "4294967295"}, {"7", "7"}}) {
    SCOPED_TRACE(index);
    const fs::path path = dir / ("index_" + index + ".ply");
    std::ofstream(path) << "ply\nformat ascii 1.0\nelement vertex 3\n"
                        << "property float x\nproperty float y\nproperty float z\n"
                        << "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
                        << "0 0 0\n1 0 0\n0 1 0\n3 0 1 " << index << "\n";
    const std::string error = ErrorOf([&] { ReadMesh(path); });
    EXPECT_NE(
        error.find(path.string() + ": face 0 refers to vertex " + read_as + ", and the mesh has 3"),
        std::string::npos)
        << error;
  }
}

TEST(CheckMeshTest, RefusesIndicesOutOfRangeAndMismatchedNormals) {
  TriangleMesh mesh = Square();
  mesh.file = "memory";
  EXPECT_NO_THROW(CheckMesh(mesh));
  mesh.triangle.push_back({0, 1, 4});
  EXPECT_NE(ErrorOf([&] { CheckMesh(mesh); }).find("face 2 refers to vertex 4"), std::string::npos);
  mesh.triangle.pop_back();
  mesh.normal.pop_back();
  EXPECT_NE(ErrorOf([&] { CheckMesh(mesh); }).find("normals are not one per vertex"),
            std::string::npos);
}

TEST(TessellatedSphereTest, SizeWindingAndDistanceFromTheSphere) {
  const glm::dvec3 center(1.0, 2.0, -3.0);
  const double radius = 2.5;
  for (int s = 0; s <= 5; ++s) {
    const TriangleMesh mesh = TessellatedSphere(center, radius, s, true);
    EXPECT_EQ(mesh.NumTriangles(), 20u << (2 * s));
    // Euler: V − E + F = 2, E = 3F/2.
    EXPECT_EQ(mesh.position.size(), 2 + mesh.NumTriangles() / 2);
    double deepest = 0.0;
    for (const auto& t : mesh.triangle) {
      const glm::dvec3 &a = mesh.position[t[0]], &b = mesh.position[t[1]], &c = mesh.position[t[2]];
      const glm::dvec3 centroid = (a + b + c) / 3.0;
      // Counter-clockwise seen from outside: the face normal points away from the centre.
      EXPECT_GT(glm::dot(glm::cross(b - a, c - a), centroid - center), 0.0);
      deepest = std::max(deepest, radius - glm::length(centroid - center));
    }
    for (size_t i = 0; i < mesh.position.size(); ++i) {
      EXPECT_NEAR(glm::length(mesh.position[i] - center), radius, 1e-12);
      EXPECT_NEAR(glm::length(mesh.normal[i] - (mesh.position[i] - center) / radius), 0.0, 1e-12);
    }
    // The header's bound on how far inside the sphere the faces lie.
    EXPECT_LT(deepest, radius * 0.35 / std::pow(4.0, s)) << "subdivisions " << s;
    std::printf("subdivisions %d: deepest face centroid %.3g radii inside\n", s, deepest / radius);
  }
}

}  // namespace
}  // namespace phongfit
