// Private to assets/: STEP and IGES through OpenCASCADE.
#pragma once

#include <filesystem>

#include "core/mesh.h"

namespace cad2skill::assets {

enum class CadFormat { kStep, kIges };

// Reads the file's shapes and tessellates every face. Coordinates in millimetres.
Mesh TessellateCad(const std::filesystem::path& file, CadFormat format, double linear_deflection_mm,
                   double angular_deflection_rad, std::size_t* faces);

}  // namespace cad2skill::assets
