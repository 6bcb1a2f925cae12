// A mesh file's materials for the renderers: the factors and textures assimp read
// (assets::MaterialInfo) turned into render::PartMaterial, the textures decoded once (files
// beside the mesh, or embedded in it) into linear floats with their mip chains.
#pragma once

#include <filesystem>
#include <memory>
#include <vector>

#include "assets/mesh_loader.h"
#include "render/material.h"
#include "scene/scene_config.h"

namespace cad2skill::render {

enum class MissingTexture {
  kError,  // a texture that is missing or cannot be decoded stops the load, naming it
  kWarn,   // a warning naming it; the material keeps its flat factor
};

// Whether the file has materials of its own: any material the triangles use that is not the
// importer's stand-in (an STL, a PLY, an OBJ without its MTL file have none).
bool HasOwnMaterials(const assets::LoadReport& report);

// The look of `mesh_file` from what LoadMesh reported of it. Base colour and emissive textures
// are sRGB and made linear; normal, metallic-roughness, metallic and roughness maps are data.
// Textures named by a path are read relative to the mesh file's folder ('\\' read as '/').
// Bump (height) maps are not used: a warning names them. Throws Error naming the file, the
// material, the texture's role and path when `missing` is kError and a texture is missing or
// cannot be decoded.
ObjectLook LoadObjectLook(const assets::LoadReport& report, const std::filesystem::path& mesh_file,
                          MissingTexture missing = MissingTexture::kError);

// The looks of loaded objects, one per object: null for an object drawn in its colour
// (appearance: color, or auto with a file that has no materials of its own, or a built-in
// shape). Throws Error naming the object as LoadObjectLook does.
std::vector<std::unique_ptr<ObjectLook>> LoadObjectLooks(
    const std::vector<scene::LoadedObject>& objects);

// Raw pointers into `looks`, as RandomizeScene and BopSceneRenderer take them.
std::vector<const ObjectLook*> LookPointers(const std::vector<std::unique_ptr<ObjectLook>>& looks);

}  // namespace cad2skill::render
