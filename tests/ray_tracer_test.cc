// Tests of src/ray_tracer: a known triangle's hit (point, barycentrics, interpolated normal, UV,
// triangle index) and misses; normals turned to the ray's side; random rays against a tessellated
// sphere land within its tessellation error of the analytic sphere; shadow rays neither meet the
// surface they leave nor miss an occluder.
#include "phongfit/image/ray_tracer.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <glm/geometric.hpp>
#include <random>
#include <vector>

#include "random_trial.h"

namespace phongfit {
namespace {

// A seed from the clock, or PHONGFIT_RANDOM_SEED's to replay a failure; printed either way.
uint64_t TrialSeed() {
  const auto clock = static_cast<uint64_t>(
      std::chrono::system_clock::now().time_since_epoch().count() % 1000000007);
  const uint64_t seed = testing::EnvOr("PHONGFIT_RANDOM_SEED", clock);
  std::printf("seed %llu (replay with PHONGFIT_RANDOM_SEED=%llu)\n",
              static_cast<unsigned long long>(seed), static_cast<unsigned long long>(seed));
  return seed;
}

// One triangle in z = 1 with distinct vertex normals and UVs.
TriangleMesh OneTriangle() {
  TriangleMesh mesh;
  mesh.position = {{0, 0, 1}, {2, 0, 1}, {0, 2, 1}};
  mesh.normal = {glm::normalize(glm::dvec3(0.2, 0, 1)), glm::normalize(glm::dvec3(0, 0.3, 1)),
                 glm::dvec3(0, 0, 1)};
  mesh.uv = {{0.0, 0.0}, {1.0, 0.0}, {0.0, 0.5}};
  mesh.triangle = {{0, 1, 2}};
  return mesh;
}

TEST(RayTracerTest, HitsAKnownTriangle) {
  const TriangleMesh mesh = OneTriangle();
  const RayTracer tracer(mesh);
  // Straight down from above the point with barycentrics (0.5, 0.3, 0.2): (0.6, 0.4, 1).
  const glm::dvec3 b(0.5, 0.3, 0.2);
  const glm::dvec3 p = b.x * mesh.position[0] + b.y * mesh.position[1] + b.z * mesh.position[2];
  RayHit hit;
  ASSERT_TRUE(tracer.Intersect(p + glm::dvec3(0, 0, 3), {0, 0, -1}, &hit));
  EXPECT_EQ(hit.triangle, 0u);
  EXPECT_NEAR(hit.t, 3.0, 1e-15);
  EXPECT_NEAR(glm::length(hit.point - p), 0.0, 1e-15);
  EXPECT_NEAR(glm::length(hit.barycentric - b), 0.0, 1e-15);
  const glm::dvec3 n =
      glm::normalize(b.x * mesh.normal[0] + b.y * mesh.normal[1] + b.z * mesh.normal[2]);
  EXPECT_NEAR(glm::length(hit.normal - n), 0.0, 1e-15);
  EXPECT_EQ(hit.face_normal, glm::dvec3(0, 0, 1));
  EXPECT_NEAR(hit.uv.x, 0.3, 1e-15);
  EXPECT_NEAR(hit.uv.y, 0.1, 1e-15);
  // Misses: beside the triangle, pointing away, beyond t_max.
  EXPECT_FALSE(tracer.Intersect({1.5, 1.5, 3}, {0, 0, -1}, &hit));
  EXPECT_FALSE(tracer.Intersect(p + glm::dvec3(0, 0, 3), {0, 0, 1}, &hit));
  EXPECT_FALSE(tracer.Intersect(p + glm::dvec3(0, 0, 3), {0, 0, -1}, &hit, 0.0, 2.9));
}

TEST(RayTracerTest, NormalsFaceTheRay) {
  const RayTracer tracer(OneTriangle());
  // From below: the face normal and the shading normal are turned to the ray's side.
  RayHit hit;
  ASSERT_TRUE(tracer.Intersect({0.5, 0.5, -2}, {0, 0, 1}, &hit));
  EXPECT_EQ(hit.face_normal, glm::dvec3(0, 0, -1));
  EXPECT_LT(hit.normal.z, 0.0);
  // A vertex normal flipped into the surface (a scan's error) is turned back.
  TriangleMesh flipped = OneTriangle();
  for (glm::dvec3& n : flipped.normal) n = -n;
  const RayTracer flipped_tracer(flipped);
  ASSERT_TRUE(flipped_tracer.Intersect({0.5, 0.5, 2}, {0, 0, -1}, &hit));
  EXPECT_GT(hit.normal.z, 0.0);
  // Without vertex normals: the face normal.
  TriangleMesh flat = OneTriangle();
  flat.normal.clear();
  const RayTracer flat_tracer(flat);
  ASSERT_TRUE(flat_tracer.Intersect({0.5, 0.5, 2}, {0, 0, -1}, &hit));
  EXPECT_EQ(hit.normal, glm::dvec3(0, 0, 1));
}

TEST(RayTracerTest, RandomRaysMeetTheTessellatedSphereNearTheSphere) {
  const uint64_t seed = TrialSeed();
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  const glm::dvec3 center(100.0, -50.0, 20.0);  // far from the origin: float must not matter
  const double radius = 3.0;
  const int subdivisions = 5;
  const RayTracer tracer(TessellatedSphere(center, radius, subdivisions, true));
  // mesh.h's bound on the faces' distance inside the sphere; the normals, interpolated between
  // exact vertex normals, are off by at most about the edges' angle squared (≈ (1.1/2^s)² rad).
  const double depth = radius * 0.35 / std::pow(4.0, subdivisions);
  const double normal_error = std::pow(1.1 / std::pow(2.0, subdivisions), 2);
  int hits = 0;
  for (int i = 0; i < 2000; ++i) {
    const glm::dvec3 origin = center + 10.0 * glm::dvec3(uniform(rng), uniform(rng), uniform(rng));
    const glm::dvec3 target = center + 2.0 * glm::dvec3(uniform(rng), uniform(rng), uniform(rng));
    const glm::dvec3 d = glm::normalize(target - origin);
    // The analytic sphere's near hit.
    const glm::dvec3 oc = origin - center;
    if (glm::length(oc) < 1.1 * radius) continue;  // inside, it would see the inner side
    const double bb = glm::dot(oc, d), disc = bb * bb - (glm::dot(oc, oc) - radius * radius);
    RayHit hit;
    const bool met = tracer.Intersect(origin, d, &hit);
    if (!met) {
      // A ray that misses the polyhedron passes within `depth` of the sphere, if it meets it.
      if (disc > 0.0) EXPECT_LT(radius - std::sqrt(glm::dot(oc, oc) - bb * bb), depth);
      continue;
    }
    ++hits;
    ASSERT_GT(disc, 0.0) << "seed " << seed;  // the polyhedron is inside the sphere
    const double r = glm::length(hit.point - center);
    EXPECT_LE(r, radius + 1e-12);
    EXPECT_GT(r, radius - depth);
    // On the double-precision ray.
    EXPECT_NEAR(glm::length(glm::cross(hit.point - origin, d)), 0.0, 1e-12);
    EXPECT_LT(glm::length(hit.normal - (hit.point - center) / r), normal_error + depth / radius);
    EXPECT_LT(glm::dot(hit.normal, d), 0.0);
  }
  EXPECT_GT(hits, 500);
}

// Packets against single rays for one seed's 1000 rays (the checks of
// PacketsGiveTheSingleRaysHits).
void ExpectPacketsGiveTheSingleRaysHits(uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  const RayTracer tracer(TessellatedSphere({0, 0, 0}, 1.0, 4, true));
  // 1000 rays (not a multiple of 16: the last packet is partial) from outside at the sphere.
  std::vector<glm::dvec3> origin, direction;
  for (int i = 0; i < 1000; ++i) {
    origin.push_back(glm::dvec3(0, 0, 4) + glm::dvec3(uniform(rng), uniform(rng), 0.0));
    direction.push_back(
        glm::normalize(1.3 * glm::dvec3(uniform(rng), uniform(rng), 0.0) - origin.back()));
  }
  std::vector<RayHit> hits(origin.size());
  std::vector<uint8_t> met(origin.size());
  tracer.IntersectMany(origin.size(), origin.data(), direction.data(), hits.data(), met.data());
  size_t count = 0;
  for (size_t i = 0; i < origin.size(); ++i) {
    RayHit single;
    ASSERT_EQ(met[i] != 0, tracer.Intersect(origin[i], direction[i], &single)) << "seed " << seed;
    if (!met[i]) continue;
    ++count;
    if (hits[i].triangle != single.triangle) {
      // A ray through an edge or a vertex: Embree's packet and single-ray kernels (float) may
      // each give either triangle (seed 538951265: triangles 4063 and 4061, 3.9e-9 apart). Both
      // are then hits on their common edge or vertex: the same point to float precision.
      const auto& a = tracer.mesh().triangle[hits[i].triangle];
      const auto& b = tracer.mesh().triangle[single.triangle];
      int shared = 0;
      for (uint32_t u : a) shared += u == b[0] || u == b[1] || u == b[2];
      EXPECT_GE(shared, 1) << "seed " << seed << ", ray " << i;
      EXPECT_NEAR(glm::length(hits[i].point - single.point), 0.0, 1e-6) << "seed " << seed;
      continue;
    }
    EXPECT_NEAR(glm::length(hits[i].point - single.point), 0.0, 1e-12) << "seed " << seed;
    EXPECT_EQ(hits[i].normal, single.normal) << "seed " << seed;
  }
  EXPECT_GT(count, 300u);
  EXPECT_LT(count, 1000u);
}

TEST(RayTracerTest, PacketsGiveTheSingleRaysHits) {
  // A seed that sent a ray through an edge (kept as a regression case), then the clock's.
  ExpectPacketsGiveTheSingleRaysHits(538951265);
  ExpectPacketsGiveTheSingleRaysHits(TrialSeed());
}

TEST(RayTracerTest, ShadowRaysLeaveTheirSurfaceAndMeetOccluders) {
  const uint64_t seed = TrialSeed();
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> gauss;
  // A sphere and, beside it along +x, a second one (a triangle list of both).
  TriangleMesh mesh = TessellatedSphere({0, 0, 0}, 1.0, 4, true);
  const TriangleMesh other = TessellatedSphere({3, 0, 0}, 1.0, 4, true);
  const auto base = static_cast<uint32_t>(mesh.position.size());
  mesh.position.insert(mesh.position.end(), other.position.begin(), other.position.end());
  mesh.normal.insert(mesh.normal.end(), other.normal.begin(), other.normal.end());
  for (const auto& t : other.triangle)
    mesh.triangle.push_back({base + t[0], base + t[1], base + t[2]});
  const RayTracer tracer(mesh);
  EXPECT_NEAR(tracer.ShadowOffset(), 1e-5 * tracer.Diagonal(), 0.0);
  int blocked_expected = 0;
  for (int i = 0; i < 2000; ++i) {
    // A point on the first sphere, hit from outside, lit by a light in the outward hemisphere.
    const glm::dvec3 dir = glm::normalize(glm::dvec3(gauss(rng), gauss(rng), gauss(rng)));
    RayHit hit;
    ASSERT_TRUE(tracer.Intersect(5.0 * dir, -dir, &hit));
    if (glm::length(hit.point - glm::dvec3(0.0)) > 1.5) continue;  // it met the other sphere
    glm::dvec3 l = glm::normalize(glm::dvec3(gauss(rng), gauss(rng), gauss(rng)));
    if (glm::dot(l, hit.face_normal) < 0.0) l = -l;
    // Grazing lights meet the neighbouring faces of a polyhedron for real: keep N·L > 0.1.
    if (glm::dot(l, hit.face_normal) < 0.1) continue;
    // Whether the ray from the point meets the second sphere (of radius 1, centre (3, 0, 0)),
    // shrunk and grown by its tessellation depth for the cases that decide.
    const glm::dvec3 oc = hit.point - glm::dvec3(3, 0, 0);
    const double b = glm::dot(oc, l);
    const double miss_distance = std::sqrt(std::max(0.0, glm::dot(oc, oc) - b * b));
    if (std::abs(miss_distance - 1.0) < 0.01) continue;
    const bool expected = b < 0.0 && miss_distance < 1.0;
    blocked_expected += expected;
    // Directional, and a point light beyond the occluder, and one short of it.
    EXPECT_EQ(tracer.ShadowBlocked(hit.point, hit.face_normal, l,
                                   std::numeric_limits<double>::infinity()),
              expected)
        << "seed " << seed << " ray " << i;
    EXPECT_EQ(tracer.ShadowBlocked(hit.point, hit.face_normal, l, 10.0), expected);
    EXPECT_FALSE(tracer.ShadowBlocked(hit.point, hit.face_normal, l, 0.5));
  }
  EXPECT_GT(blocked_expected, 10);
}

}  // namespace
}  // namespace phongfit
