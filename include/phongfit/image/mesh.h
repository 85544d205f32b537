// A triangle mesh as an image scene's geometry (scene.json's images.geometry.mesh): OBJ or PLY,
// read with assimp, in world units. Positions always; vertex normals and UVs where the file has
// them. Plain data in double precision: the ray tracer (ray_tracer.h) builds its own float copy.
#ifndef PHONGFIT_IMAGE_MESH_H_
#define PHONGFIT_IMAGE_MESH_H_

#include <array>
#include <cstdint>
#include <filesystem>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <string>
#include <vector>

namespace phongfit {

struct TriangleMesh {
  std::filesystem::path file;  // where it was read from (empty for a mesh made in memory)
  std::vector<glm::dvec3> position;
  // Per vertex, unit, or empty where the file has none (then every triangle is flat-shaded with
  // its face normal). A vertex whose file normal is (0, 0, 0) keeps it: a triangle with such a
  // vertex is flat-shaded too.
  std::vector<glm::dvec3> normal;
  std::vector<glm::dvec2> uv;  // per vertex (the first UV channel), or empty where there is none
  // Why a file with texture coordinates is read without UVs: some of its faces have none (an OBJ
  // face without vt indices, which assimp puts at UV (0, 0)). "file:line: ..." naming the first
  // such face, or empty.
  std::string uvs_missing;
  std::vector<std::array<uint32_t, 3>> triangle;  // vertex indices, in the file's winding

  size_t NumTriangles() const { return triangle.size(); }
  bool HasNormals() const { return !normal.empty(); }
  bool HasUvs() const { return !uv.empty(); }
};

// Reads an OBJ or PLY file (any format assimp reads, in fact) with every mesh in it merged and the
// file's node transforms applied; polygons are triangulated, points and lines dropped, and
// zero-area triangles (no normal, never hit) dropped too. Throws InputError naming the file: for
// one assimp cannot read (with assimp's message), one with no triangles, or a non-finite vertex
// position, normal or UV (with the line of a text file where it is found). An OBJ file some of
// whose faces have texture coordinates and some not is read without UVs (uvs_missing says why).
TriangleMesh ReadMesh(const std::filesystem::path& path);

// Checks a mesh made in memory as ReadMesh checks a file's (`mesh.file` names it in messages):
// some triangle, indices in range, finite values, normals and UVs one per vertex or none.
void CheckMesh(const TriangleMesh& mesh);

// A sphere tessellated by subdividing an icosahedron `subdivisions` times (20·4^s triangles:
// 5 → 20480, 6 → 81920, 8 → 1.3M), vertices on the sphere, outward winding and, if
// `vertex_normals`, the exact sphere normals at the vertices. For tests, benchmarks and synthetic
// scenes: its faces lie less than radius · 0.35 / 4^s inside the sphere (measured: 0.29 / 4^s from
// 3 subdivisions on; 0.2 for the icosahedron).
TriangleMesh TessellatedSphere(const glm::dvec3& center, double radius, int subdivisions,
                               bool vertex_normals);

// A sphere as a latitude-longitude grid with UVs, for texture-space tests and synthetic scenes:
// `rings` ≥ 2 bands from the north pole (+z) to the south, `segments` ≥ 3 around, vertices on
// the sphere at θ = π·i/rings from +z and φ = 2π·j/segments from +x towards +y, with
// u = j/segments and v = 1 − i/rings (the seam's column and the poles repeated, so that every
// vertex has one UV), the exact sphere normals, outward winding; the poles' rings are triangles.
TriangleMesh UvSphere(const glm::dvec3& center, double radius, int rings, int segments);

}  // namespace phongfit

#endif  // PHONGFIT_IMAGE_MESH_H_
