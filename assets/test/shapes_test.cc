#include "assets/shapes.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "assets/mesh_loader.h"
#include "assets/primitives.h"
#include "core/error.h"

namespace cad2skill::assets {
namespace {

using Polygon = std::vector<Eigen::Vector2d>;

const Polygon kL = {{0, 0}, {4, 0}, {4, 1}, {1, 1}, {1, 3}, {0, 3}};  // area 4 + 2 = 6

double Cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c) {
  return (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x();
}

bool Closed(const Mesh& m) { return CountBoundaryEdges(WeldVertices(m, 1e-9)) == 0; }

TEST(Primitives, EarClippingCoversANonConvexPolygonExactly) {
  const auto tris = TriangulatePolygon(kL);
  ASSERT_EQ(tris.size(), kL.size() - 2);
  double area = 0;
  for (const auto& t : tris) {
    const double a = Cross(kL[t[0]], kL[t[1]], kL[t[2]]) / 2;
    EXPECT_GT(a, 0) << "every triangle counter-clockwise";
    area += a;
  }
  EXPECT_NEAR(area, 6, 1e-12);
  EXPECT_NEAR(PolygonArea(kL), 6, 1e-12);
  // A bow tie has no area (and is not simple); a clockwise polygon is refused.
  EXPECT_THROW(TriangulatePolygon({{0, 0}, {1, 1}, {1, 0}, {0, 1}}), Error);
  EXPECT_THROW(TriangulatePolygon({{0, 0}, {0, 1}, {1, 0}}), Error);
  EXPECT_THROW(TriangulatePolygon({{0, 0}, {1, 0}}), Error);
}

TEST(Primitives, ExtrusionTubeAndLoftHaveTheirAnalyticVolumes) {
  const Mesh l = MakeExtrusion(kL, 2);
  EXPECT_TRUE(Closed(l));
  EXPECT_NEAR(SignedVolume(l), 12, 1e-5);
  Polygon cw(kL.rbegin(), kL.rend());  // either winding extrudes the same solid
  EXPECT_NEAR(SignedVolume(MakeExtrusion(cw, 2)), 12, 1e-5);

  const Polygon outer = RegularPolygon(48, 2), inner = RegularPolygon(48, 1);
  const Mesh ring = MakeTube(outer, inner, 0.5);
  EXPECT_TRUE(Closed(ring));
  EXPECT_NEAR(SignedVolume(ring), (PolygonArea(outer) - PolygonArea(inner)) * 0.5, 1e-5);
  EXPECT_THROW(MakeTube(outer, RegularPolygon(12, 1), 1), Error);

  // Frustum of similar polygons: h / 3 (A1 + A2 + sqrt(A1 A2)).
  const Polygon bottom = RegularPolygon(4, 2), top = RegularPolygon(4, 1);
  const Mesh f = MakeLoft(bottom, top, 3);
  EXPECT_TRUE(Closed(f));
  const double a1 = PolygonArea(bottom), a2 = PolygonArea(top);
  EXPECT_NEAR(SignedVolume(f), 3.0 / 3 * (a1 + a2 + std::sqrt(a1 * a2)), 1e-5);
}

TEST(Primitives, LoopAtAnglesFindsTheBoundaryOnEachRay) {
  const Polygon square = {{-1, -1}, {1, -1}, {1, 1}, {-1, 1}};
  const auto loop = LoopAtAngles(square, {0, std::numbers::pi / 4, std::numbers::pi / 2});
  ASSERT_EQ(loop.size(), 3u);
  EXPECT_TRUE(loop[0].isApprox(Eigen::Vector2d(1, 0), 1e-12));
  EXPECT_TRUE(loop[1].isApprox(Eigen::Vector2d(1, 1), 1e-12));
  EXPECT_TRUE(loop[2].isApprox(Eigen::Vector2d(0, 1), 1e-12));
  const Polygon away = {{2, 2}, {3, 2}, {3, 3}};
  EXPECT_THROW(LoopAtAngles(away, {std::numbers::pi}), Error);
}

TEST(Shapes, EveryFamilyMakesClosedPartsOfCadSize) {
  for (const auto set : {ShapeSet::kPretrain, ShapeSet::kTransfer}) {
    for (const auto& family : ShapeFamilies(set)) {
      Rng rng(7);
      for (int k = 0; k < 5; ++k) {
        SCOPED_TRACE(family + " " + std::to_string(k));
        const Mesh m = MakeShape(family, rng);
        EXPECT_TRUE(Closed(m));
        EXPECT_GT(SignedVolume(m), 0);
        const AxisBox b = Bounds(m);
        EXPECT_NEAR(b.min.z(), 0, 1e-4);
        EXPECT_GE(b.Size().minCoeff(), 3.0);
        if (IsLargeFamily(family)) {
          // Containers and blocks: the size of the boxes small parts go into.
          EXPECT_GE(b.Size().maxCoeff(), 80.0);
          EXPECT_LE(b.Size().maxCoeff(), 330.0);
        } else {
          EXPECT_LE(b.Size().maxCoeff(), 100.0);
        }
      }
    }
  }
  // The two sets share no family: the transfer measurement sees parts pretraining did not.
  for (const auto& f : ShapeFamilies(ShapeSet::kTransfer)) {
    const auto& p = ShapeFamilies(ShapeSet::kPretrain);
    EXPECT_EQ(std::find(p.begin(), p.end(), f), p.end()) << f;
  }
  // The pretraining set holds large parts too (the detector's coarse levels learn from them).
  const auto& p = ShapeFamilies(ShapeSet::kPretrain);
  EXPECT_TRUE(std::any_of(p.begin(), p.end(), [](const auto& f) { return IsLargeFamily(f); }));
  EXPECT_FALSE(IsLargeFamily("box"));
  Rng rng(1);
  EXPECT_THROW(MakeShape("teapot", rng), Error);
  EXPECT_THROW(ParseShapeSet("all"), UsageError);
}

TEST(Shapes, SameSeedSameMesh) {
  Rng a(3), b(3);
  const Mesh m = MakeShape("gear", a), n = MakeShape("gear", b);
  ASSERT_EQ(m.positions.size(), n.positions.size());
  for (std::size_t i = 0; i < m.positions.size(); ++i) EXPECT_EQ(m.positions[i], n.positions[i]);
}

TEST(Shapes, BinaryStlRoundTripsThroughTheLoader) {
  Rng rng(5);
  const Mesh m = MakeShape("cross", rng);
  const auto path = std::filesystem::path(::testing::TempDir()) / "cross.stl";
  WriteStl(m, path);
  EXPECT_EQ(std::filesystem::file_size(path), 84 + 50 * m.triangles.size());
  LoadOptions o;  // millimetres
  LoadReport report;
  const Mesh loaded = LoadMesh(path, o, &report);
  EXPECT_EQ(report.boundary_edges, 0u);
  EXPECT_NEAR(SignedVolume(loaded), SignedVolume(m) * 1e-9, SignedVolume(m) * 1e-14);
}

}  // namespace
}  // namespace cad2skill::assets
