// Rays against a triangle mesh, on Embree 3 (kept out of this header). Embree finds the nearest
// triangle a ray meets, in single precision; the hit is then recomputed in double precision
// against that triangle (Möller–Trumbore on the double vertices), so that the point lies on the
// double-precision ray to rounding and the barycentrics are exact for it. The mesh is stored in
// Embree relative to its bounding box's centre, so that float precision follows the mesh's size,
// not its distance from the world origin.
//
// Normals: the geometric normal n_g (the face's, from the winding) is turned to face the ray's
// origin (a scan's winding is not to be trusted: a ray meets the side it sees). The shading normal
// n is the barycentric interpolation of the vertex normals, normalised, turned to n_g's side if it
// points the other way (a vertex normal flipped inside the surface is a scanner's error, and the
// side the camera sees is the surface); n = n_g where the triangle has no usable vertex normals.
#ifndef PHONGFIT_IMAGE_RAY_TRACER_H_
#define PHONGFIT_IMAGE_RAY_TRACER_H_

#include <cstdint>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <limits>
#include <memory>

#include "phongfit/image/mesh.h"

namespace phongfit {

struct RayHit {
  double t = 0.0;               // distance along the unit direction
  glm::dvec3 point{0.0};        // origin + t · direction
  glm::dvec3 normal{0.0};       // unit shading normal, as above
  glm::dvec3 face_normal{0.0};  // unit geometric normal, facing the ray's origin
  glm::dvec2 uv{0.0};           // interpolated, where the mesh has UVs; else (0, 0)
  uint32_t triangle = 0;        // index into mesh().triangle
  glm::dvec3 barycentric{0.0};  // of the triangle's vertices 0, 1, 2
};

class RayTracer {
 public:
  // Builds the acceleration structure (on Embree's threads). The mesh must pass CheckMesh.
  explicit RayTracer(TriangleMesh mesh);
  ~RayTracer();
  RayTracer(const RayTracer&) = delete;
  RayTracer& operator=(const RayTracer&) = delete;

  // The nearest hit of the ray origin + t · direction (direction unit) with t in (t_min, t_max);
  // false where it meets nothing.
  bool Intersect(const glm::dvec3& origin, const glm::dvec3& direction, RayHit* hit,
                 double t_min = 0.0, double t_max = std::numeric_limits<double>::infinity()) const;

  // Intersect for n rays (t in (0, ∞)): met[i] says whether ray i hit, and hit[i] is its hit if
  // so. Traced in packets of 16, faster for coherent rays (a camera's neighbouring pixels).
  void IntersectMany(size_t n, const glm::dvec3* origin, const glm::dvec3* direction, RayHit* hit,
                     uint8_t* met) const;

  // Whether anything lies on the segment origin + t · direction, t in (t_min, t_max).
  bool Occluded(const glm::dvec3& origin, const glm::dvec3& direction, double t_min,
                double t_max) const;

  // The offset that keeps a shadow ray from meeting the surface it leaves (self-intersection):
  // 1e-5 of the bounding box's diagonal. Embree's float vertices and hits are within about
  // 1e-7 of the box's size of the double ones (float's 2^-24 relative, a few roundings), so the
  // offset is 100 times that; and it is relative, so it does not depend on the mesh's units.
  // Gaps narrower than it (an object touching a plane) let light through: 1e-5 of a 1 m scene is
  // 10 µm.
  double ShadowOffset() const;

  // Whether the light from `point` (on the mesh, with face normal `face_normal`) in unit direction
  // `to_light` is blocked before `distance` (infinity for a directional light): the shadow ray
  // leaves point + ShadowOffset() · n_g, with n_g turned to the light's side of the face, and
  // stops ShadowOffset() short of a point light.
  bool ShadowBlocked(const glm::dvec3& point, const glm::dvec3& face_normal,
                     const glm::dvec3& to_light, double distance) const;

  const TriangleMesh& mesh() const;
  double Diagonal() const;  // the bounding box's

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace phongfit

#endif  // PHONGFIT_IMAGE_RAY_TRACER_H_
