#include "phongfit/image/ray_tracer.h"

#include <embree3/rtcore.h>

#include <algorithm>
#include <cmath>
#include <glm/geometric.hpp>
#include <stdexcept>
#include <string>

namespace phongfit {

namespace {

// Embree reports errors through its device; the library's own failures (out of memory, an
// unsupported CPU) are not the user's input, so they surface as runtime errors.
void CheckDevice(RTCDevice device, const char* what) {
  const RTCError error = rtcGetDeviceError(device);
  if (error != RTC_ERROR_NONE) {
    if (error == RTC_ERROR_OUT_OF_MEMORY) throw std::bad_alloc();
    throw std::runtime_error(std::string("Embree: ") + what + " failed (error " +
                             std::to_string(static_cast<int>(error)) + ")");
  }
}

// Embree's float range for a double one: infinity stays infinity, and t_min ≥ 0.
float ToFloatDistance(double t) {
  if (!(t < static_cast<double>(std::numeric_limits<float>::max()))) {
    return std::numeric_limits<float>::infinity();
  }
  return static_cast<float>(std::max(t, 0.0));
}

}  // namespace

struct RayTracer::Impl {
  TriangleMesh mesh;
  glm::dvec3 center{0.0};  // of the bounding box: Embree's vertices are relative to it
  double diagonal = 0.0;
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;

  ~Impl() {
    if (scene != nullptr) rtcReleaseScene(scene);
    if (device != nullptr) rtcReleaseDevice(device);
  }

  void FillHit(const glm::dvec3& origin, const glm::dvec3& direction, uint32_t f, float embree_t,
               float embree_u, float embree_v, RayHit* hit) const;

  void SetRay(const glm::dvec3& origin, const glm::dvec3& direction, double t_min, double t_max,
              RTCRay* ray) const {
    const glm::dvec3 o = origin - center;
    ray->org_x = static_cast<float>(o.x);
    ray->org_y = static_cast<float>(o.y);
    ray->org_z = static_cast<float>(o.z);
    ray->dir_x = static_cast<float>(direction.x);
    ray->dir_y = static_cast<float>(direction.y);
    ray->dir_z = static_cast<float>(direction.z);
    ray->tnear = ToFloatDistance(t_min);
    ray->tfar = ToFloatDistance(t_max);
    ray->time = 0.0f;
    ray->mask = ~0u;
    ray->id = 0;
    ray->flags = 0;
  }
};

RayTracer::RayTracer(TriangleMesh mesh) : impl_(std::make_unique<Impl>()) {
  CheckMesh(mesh);
  Impl& m = *impl_;
  m.mesh = std::move(mesh);
  glm::dvec3 lo(std::numeric_limits<double>::infinity()), hi(-lo);
  for (const glm::dvec3& p : m.mesh.position) {
    lo = glm::min(lo, p);
    hi = glm::max(hi, p);
  }
  m.center = 0.5 * (lo + hi);
  m.diagonal = glm::length(hi - lo);
  m.device = rtcNewDevice(nullptr);
  if (m.device == nullptr) CheckDevice(nullptr, "creating the device");
  m.scene = rtcNewScene(m.device);
  // Robust: a ray through an edge or a vertex of a watertight mesh meets one of its triangles
  // (the fast mode may let it slip between them, a background pixel inside the object).
  rtcSetSceneFlags(m.scene, RTC_SCENE_FLAG_ROBUST);
  RTCGeometry geometry = rtcNewGeometry(m.device, RTC_GEOMETRY_TYPE_TRIANGLE);
  const size_t num_vertices = m.mesh.position.size();
  auto* vertices = static_cast<float*>(rtcSetNewGeometryBuffer(
      geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), num_vertices));
  auto* indices = static_cast<unsigned*>(
      rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                              3 * sizeof(unsigned), m.mesh.triangle.size()));
  CheckDevice(m.device, "allocating the mesh");
  for (size_t i = 0; i < num_vertices; ++i) {
    const glm::dvec3 p = m.mesh.position[i] - m.center;
    vertices[3 * i + 0] = static_cast<float>(p.x);
    vertices[3 * i + 1] = static_cast<float>(p.y);
    vertices[3 * i + 2] = static_cast<float>(p.z);
  }
  for (size_t f = 0; f < m.mesh.triangle.size(); ++f) {
    for (int k = 0; k < 3; ++k) indices[3 * f + k] = m.mesh.triangle[f][k];
  }
  rtcCommitGeometry(geometry);
  rtcAttachGeometry(m.scene, geometry);
  rtcReleaseGeometry(geometry);
  rtcCommitScene(m.scene);
  CheckDevice(m.device, "building the ray tracer's scene");
}

RayTracer::~RayTracer() = default;

const TriangleMesh& RayTracer::mesh() const { return impl_->mesh; }

double RayTracer::Diagonal() const { return impl_->diagonal; }

double RayTracer::ShadowOffset() const { return 1e-5 * impl_->diagonal; }

bool RayTracer::Intersect(const glm::dvec3& origin, const glm::dvec3& direction, RayHit* hit,
                          double t_min, double t_max) const {
  const Impl& m = *impl_;
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRayHit ray_hit;
  m.SetRay(origin, direction, t_min, t_max, &ray_hit.ray);
  ray_hit.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  ray_hit.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(m.scene, &context, &ray_hit);
  if (ray_hit.hit.geomID == RTC_INVALID_GEOMETRY_ID) return false;

  impl_->FillHit(origin, direction, ray_hit.hit.primID, ray_hit.ray.tfar, ray_hit.hit.u,
                 ray_hit.hit.v, hit);
  return true;
}

void RayTracer::IntersectMany(size_t n, const glm::dvec3* origin, const glm::dvec3* direction,
                              RayHit* hit, uint8_t* met) const {
  const Impl& m = *impl_;
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  // Neighbouring pixels' rays are coherent: Embree traces them 16 at a time.
  context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  alignas(64) RTCRayHit16 packet;
  alignas(64) int valid[16];
  for (size_t begin = 0; begin < n; begin += 16) {
    const size_t count = std::min<size_t>(16, n - begin);
    for (size_t j = 0; j < 16; ++j) {
      valid[j] = j < count ? -1 : 0;
      if (j >= count) continue;
      RTCRay ray;
      m.SetRay(origin[begin + j], direction[begin + j], 0.0,
               std::numeric_limits<double>::infinity(), &ray);
      packet.ray.org_x[j] = ray.org_x;
      packet.ray.org_y[j] = ray.org_y;
      packet.ray.org_z[j] = ray.org_z;
      packet.ray.dir_x[j] = ray.dir_x;
      packet.ray.dir_y[j] = ray.dir_y;
      packet.ray.dir_z[j] = ray.dir_z;
      packet.ray.tnear[j] = ray.tnear;
      packet.ray.tfar[j] = ray.tfar;
      packet.ray.time[j] = 0.0f;
      packet.ray.mask[j] = ~0u;
      packet.ray.id[j] = 0;
      packet.ray.flags[j] = 0;
      packet.hit.geomID[j] = RTC_INVALID_GEOMETRY_ID;
      packet.hit.instID[0][j] = RTC_INVALID_GEOMETRY_ID;
    }
    rtcIntersect16(valid, m.scene, &context, &packet);
    for (size_t j = 0; j < count; ++j) {
      met[begin + j] = packet.hit.geomID[j] != RTC_INVALID_GEOMETRY_ID;
      if (!met[begin + j]) continue;
      m.FillHit(origin[begin + j], direction[begin + j], packet.hit.primID[j], packet.ray.tfar[j],
                packet.hit.u[j], packet.hit.v[j], &hit[begin + j]);
    }
  }
}

// The hit of triangle f by the ray, recomputed in double precision from Embree's (t, u, v).
void RayTracer::Impl::FillHit(const glm::dvec3& origin, const glm::dvec3& direction, uint32_t f,
                              float embree_t, float embree_u, float embree_v, RayHit* hit) const {
  const Impl& m = *this;
  const std::array<uint32_t, 3>& tri = m.mesh.triangle[f];
  const glm::dvec3& p0 = m.mesh.position[tri[0]];
  const glm::dvec3& p1 = m.mesh.position[tri[1]];
  const glm::dvec3& p2 = m.mesh.position[tri[2]];
  // Möller–Trumbore in double precision on Embree's triangle.
  const glm::dvec3 e1 = p1 - p0, e2 = p2 - p0;
  const glm::dvec3 pvec = glm::cross(direction, e2);
  const double det = glm::dot(e1, pvec);
  double t = embree_t, b1 = embree_u, b2 = embree_v;
  // A ray in the triangle's plane to rounding (|det| relative to |e1|·|e2| below 1e-12) has no
  // well-defined double hit: Embree's float one stands.
  if (std::abs(det) > 1e-12 * glm::length(e1) * glm::length(e2)) {
    const glm::dvec3 tvec = origin - p0;
    const glm::dvec3 qvec = glm::cross(tvec, e1);
    t = glm::dot(e2, qvec) / det;
    b1 = glm::dot(tvec, pvec) / det;
    b2 = glm::dot(direction, qvec) / det;
  }
  // Embree's hit may lie a float's rounding outside the triangle in double precision: the
  // barycentrics that interpolate are held inside it (the point stays on the ray).
  b1 = std::clamp(b1, 0.0, 1.0);
  b2 = std::clamp(b2, 0.0, 1.0 - b1);
  const double b0 = 1.0 - b1 - b2;
  hit->t = t;
  hit->point = origin + t * direction;
  hit->triangle = f;
  hit->barycentric = glm::dvec3(b0, b1, b2);
  glm::dvec3 n_g = glm::normalize(glm::cross(e1, e2));
  if (glm::dot(n_g, direction) > 0.0) n_g = -n_g;  // the side the ray comes from
  hit->face_normal = n_g;
  hit->normal = n_g;
  if (m.mesh.HasNormals()) {
    const glm::dvec3 n =
        b0 * m.mesh.normal[tri[0]] + b1 * m.mesh.normal[tri[1]] + b2 * m.mesh.normal[tri[2]];
    const double length = glm::length(n);
    // A vertex without a normal (0, 0, 0), or normals that cancel: the face normal.
    const bool usable = length > 0.0 && glm::length(m.mesh.normal[tri[0]]) > 0.0 &&
                        glm::length(m.mesh.normal[tri[1]]) > 0.0 &&
                        glm::length(m.mesh.normal[tri[2]]) > 0.0;
    if (usable) hit->normal = glm::dot(n, n_g) < 0.0 ? -n / length : n / length;
  }
  hit->uv = glm::dvec2(0.0);
  if (m.mesh.HasUvs()) {
    hit->uv = b0 * m.mesh.uv[tri[0]] + b1 * m.mesh.uv[tri[1]] + b2 * m.mesh.uv[tri[2]];
  }
}

bool RayTracer::Occluded(const glm::dvec3& origin, const glm::dvec3& direction, double t_min,
                         double t_max) const {
  const Impl& m = *impl_;
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRay ray;
  m.SetRay(origin, direction, t_min, t_max, &ray);
  rtcOccluded1(m.scene, &context, &ray);
  // Embree marks an occluded ray with tfar = −∞.
  return ray.tfar < 0.0f;
}

bool RayTracer::ShadowBlocked(const glm::dvec3& point, const glm::dvec3& face_normal,
                              const glm::dvec3& to_light, double distance) const {
  const double offset = ShadowOffset();
  const glm::dvec3 side = glm::dot(face_normal, to_light) >= 0.0 ? face_normal : -face_normal;
  // Stopping short of a point light by the offset too: a light placed on the surface (a lamp
  // modelled in the scan) does not shadow itself.
  return Occluded(point + offset * side, to_light, 0.0, distance - offset);
}

}  // namespace phongfit
