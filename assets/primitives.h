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

}  // namespace cad2skill::assets
