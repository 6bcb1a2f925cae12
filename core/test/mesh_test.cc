#include "core/mesh.h"

#include <cmath>

#include <gtest/gtest.h>

namespace cad2skill {
namespace {

// Unit cube [0,1]^3 with shared vertices, outward winding.
Mesh Cube(double s = 1.0) {
  Mesh m;
  for (int i = 0; i < 8; ++i) {
    m.positions.emplace_back(float(s * (i & 1)), float(s * ((i >> 1) & 1)),
                             float(s * ((i >> 2) & 1)));
  }
  const int f[12][3] = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                        {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  for (const auto& t : f) m.triangles.emplace_back(t[0], t[1], t[2]);
  return m;
}

TEST(Mesh, RayMeshDistanceHitsTheNearestFaceBeyondMinT) {
  const Mesh m = Cube(2.0);
  const Eigen::Vector3d centre(1, 1, 1);
  EXPECT_NEAR(RayMeshDistance(m, centre, -Eigen::Vector3d::UnitZ(), 1e-9), 1.0, 1e-12);
  EXPECT_NEAR(RayMeshDistance(m, {1, 1, 5}, -Eigen::Vector3d::UnitZ(), 1e-9), 3.0, 1e-12);
  // Beyond the near face, the far one; away from the cube, nothing.
  EXPECT_NEAR(RayMeshDistance(m, {1, 1, 5}, -Eigen::Vector3d::UnitZ(), 3.5), 5.0, 1e-12);
  EXPECT_TRUE(std::isinf(RayMeshDistance(m, {1, 1, 5}, Eigen::Vector3d::UnitZ(), 1e-9)));
  EXPECT_TRUE(std::isinf(RayMeshDistance(m, {5, 5, 5}, -Eigen::Vector3d::UnitZ(), 1e-9)));
}

TEST(Mesh, VolumeAndMassPropertiesOfACube) {
  const Mesh m = Cube(2.0);
  EXPECT_NEAR(SignedVolume(m), 8.0, 1e-9);
  const MassProperties mp = ComputeMassProperties(m, 1.0);
  EXPECT_NEAR(mp.volume, 8.0, 1e-9);
  EXPECT_TRUE(mp.center_of_mass.isApprox(Eigen::Vector3d(1, 1, 1), 1e-9));
  // Solid cube of side a and mass m: I = m a^2 / 6 about each axis through the centre.
  const double expected = 4.0 / 6.0;
  EXPECT_TRUE(mp.inertia_about_com.isApprox(expected * Eigen::Matrix3d::Identity(), 1e-9));
}

TEST(Mesh, TopologyAndDegenerates) {
  Mesh m = Cube();
  EXPECT_EQ(CountBoundaryEdges(m), 0u);
  m.triangles.pop_back();
  EXPECT_EQ(CountBoundaryEdges(m), 3u);
  m.triangles.emplace_back(0, 0, 1);  // repeated index
  m.positions.emplace_back(0.5f, 0.f, 0.f);
  m.triangles.emplace_back(0, 1, 8);  // collinear: zero area
  EXPECT_EQ(RemoveDegenerateTriangles(m), 2u);
  EXPECT_EQ(m.triangles.size(), 11u);
}

TEST(Mesh, WeldMergesCoincidentVertices) {
  Mesh soup;
  const Mesh cube = Cube();
  for (const auto& t : cube.triangles) {
    const int base = static_cast<int>(soup.positions.size());
    for (int k = 0; k < 3; ++k) soup.positions.push_back(cube.positions[t[k]]);
    soup.triangles.emplace_back(base, base + 1, base + 2);
  }
  EXPECT_GT(CountBoundaryEdges(soup), 0u);
  const Mesh welded = WeldVertices(soup, 1e-6);
  EXPECT_EQ(welded.positions.size(), 8u);
  EXPECT_EQ(CountBoundaryEdges(welded), 0u);
}

}  // namespace
}  // namespace cad2skill
