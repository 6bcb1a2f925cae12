// Closed meshes built from dimensions: the built-in objects and the shapes tests need.
// Faces have their own vertices (flat shading) and outward normals; coordinates in the units
// given (the built-in objects are made in millimetres, as CAD files are).
#pragma once

#include <filesystem>
#include <vector>

#include <Eigen/Core>

#include "core/mesh.h"

namespace cad2skill::assets {

// Axis-aligned box centred on the origin.
Mesh MakeBox(const Eigen::Vector3d& size);

// Prism: a simple polygon in the xy-plane (counter-clockwise, star-shaped with respect to its
// vertex centroid) extruded from z = 0 to z = height.
Mesh MakePrism(const std::vector<Eigen::Vector2d>& polygon, double height);

// Prism of any simple polygon (either winding; holes not allowed) extruded from z = 0 to
// z = height; the caps are triangulated by ear clipping. Throws Error for a polygon that is not
// simple or has under three vertices.
Mesh MakeExtrusion(const std::vector<Eigen::Vector2d>& polygon, double height);

// A prism with a through hole: the region between `outer` and `inner` (same vertex count,
// counter-clockwise, vertex i of each on one ray from the origin, `inner` inside `outer`),
// extruded from z = 0 to z = height. See LoopAtAngles for loops that pair up.
Mesh MakeTube(const std::vector<Eigen::Vector2d>& outer, const std::vector<Eigen::Vector2d>& inner,
              double height);

// A solid between two convex polygons of the same vertex count, counter-clockwise, `bottom` at
// z = 0 and `top` at z = height (a frustum, a pyramid with a small top).
Mesh MakeLoft(const std::vector<Eigen::Vector2d>& bottom, const std::vector<Eigen::Vector2d>& top,
              double height);

// Where the rays from the origin at `angles_rad` (increasing, within one turn) leave a polygon
// that is star-shaped with respect to the origin: a loop with a vertex per angle.
std::vector<Eigen::Vector2d> LoopAtAngles(const std::vector<Eigen::Vector2d>& polygon,
                                          const std::vector<double>& angles_rad);

// Triangles of a simple counter-clockwise polygon by ear clipping (indices into `polygon`,
// counter-clockwise). Throws Error when the polygon is not simple.
std::vector<Eigen::Vector3i> TriangulatePolygon(const std::vector<Eigen::Vector2d>& polygon);

// Signed area (positive for counter-clockwise).
double PolygonArea(const std::vector<Eigen::Vector2d>& polygon);

// Open-top container: outer size, wall and floor thickness; bottom at z = 0, centred in x, y.
Mesh MakeOpenBox(const Eigen::Vector3d& outer_size, double wall, double floor);

// UV sphere centred on the origin with smooth normals.
Mesh MakeSphere(double radius, int rings = 32, int segments = 64);

// Regular n-gon of circumradius r; a star of `points` tips with outer and inner radii;
// a parallelogram with sides a (along x) and b at angle `angle_rad`. All centred on the origin.
std::vector<Eigen::Vector2d> RegularPolygon(int n, double r, double phase_rad = 0);
std::vector<Eigen::Vector2d> StarPolygon(int points, double outer_r, double inner_r);
std::vector<Eigen::Vector2d> Parallelogram(double a, double b, double angle_rad);

// Writes a Wavefront OBJ (positions, normals, faces), atomically.
void WriteObj(const Mesh& mesh, const std::filesystem::path& path);

// Writes a binary STL (facet normals from the winding), atomically.
void WriteStl(const Mesh& mesh, const std::filesystem::path& path);

}  // namespace cad2skill::assets
